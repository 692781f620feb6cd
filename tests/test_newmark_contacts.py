"""Implicit steps across contact switches: the contact states are frozen inside Newton's iteration."""
import pytest

from harness.simulate import run


@pytest.mark.parametrize("solver", ["newmark-avg", "hht", "genalpha"])
def test_newmark_family_crosses_the_crane_lift_offs_in_plain_mode(solver):
    # run V loses pad L first at 1.708 s; iterates that switch the gated damper on and off
    # made Newton fail there before the states were frozen per iteration
    r = run("crane", solver, h=0.01, t_end=2.2)
    assert r.status == "ok", r.message
    assert any(e["contact"] == "L" and e["kind"] == "opening" for e in r.events)
    assert r.delta_E < 1e-5
