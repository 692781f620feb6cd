"""Adaptive runs see a contact switch that opens and closes inside one step (harness.simulate).

``solve_ivp`` tests the event functions' signs at the step ends only.  A short lift-off of a pad in
contact is pulled back by the (frozen) closed spring within the step: both ends have the same sign,
the switch is missed and the run goes on with a spring in tension, which ``C`` shows.  The driver
checks the gaps at ``MISS_SAMPLES`` interior points of every step on the dense output and restarts
at the crossing.  Found by the slow random-tree property: seed 1751 (3 bodies, floating base), where
DOP853 at rtol 1e-10 missed pad R's 4.6 ms lift-off at 0.5889 s (15 instead of 17 switches,
``delta_E = 1.1e-7``).
"""
from collections import Counter

import numpy as np
import pytest

import harness.simulate as S
from harness.simulate import run

TREE = {"seed": 1751, "bodies": 3}
LOOSE, TIGHT = "DOP853:rtol=1e-10:atol=1e-10", "DOP853:rtol=1e-12:atol=1e-12"
#: the independent switch count: another integrator family (LSODA, Adams/BDF multistep) at a tight
#: tolerance, run *without* the interior check under test (MISS_SAMPLES = 0): its 2459 steps of
#: 0.8 ms on average are short against the 4.6 ms lift-off, so the step-end sign test sees every
#: switch (measured: the same 17 switches, their times within 1e-11 s of TIGHT's)
INDEPENDENT = "LSODA:rtol=1e-12:atol=1e-12"


@pytest.fixture(scope="module")
def tight():
    return run("random-tree", TIGHT, params=TREE)


@pytest.fixture(scope="module")
def independent():
    with pytest.MonkeyPatch.context() as mp:
        mp.setattr(S, "MISS_SAMPLES", 0)
        return run("random-tree", INDEPENDENT, params=TREE)


def _switches(r):
    return [(e["contact"], e["kind"]) for e in r.events]


def _times(r):
    return np.array([e["t"] for e in r.events])


def test_independent_count(tight, independent):
    """The reference switch sequence (17 switches, pad R's 4.6 ms lift-off at 0.5889 s among
    them) is the same from two integrator families, one of them without the interior check;
    times within 1e-8 s (measured 1e-11 s)."""
    assert _switches(independent) == _switches(tight)
    assert np.max(np.abs(_times(independent) - _times(tight))) < 1e-8
    opens = [e["t"] for e in independent.events if e["contact"] == "padR" and e["kind"] == "opening"]
    closes = [e["t"] for e in independent.events if e["contact"] == "padR" and e["kind"] == "closing"]
    assert min(c - o for o, c in zip(opens, closes)) == pytest.approx(4.6e-3, abs=1e-4)


def test_switch_inside_a_step_is_located(tight, independent):
    """The loose run sees every switch of the independent count (LSODA without the interior
    check), times within 1e-6 s (measured 1.2e-10 s)."""
    r = run("random-tree", LOOSE, params=TREE)
    assert _switches(r) == _switches(independent)
    assert np.max(np.abs(_times(r) - _times(independent))) < 1e-6
    assert r.delta_E < 1e-9 and tight.delta_E < 1e-11      # measured 1.1e-10 and 3.7e-13
    assert all(np.isfinite(r.C)) and r.status == "ok"


def test_twin_without_the_check_the_lift_off_is_missed(independent, monkeypatch):
    """Seeded failure: without the interior check the loose run misses exactly pad R's short
    lift-off of the independent count (an opening and a closing) and records nothing else."""
    monkeypatch.setattr(S, "MISS_SAMPLES", 0)
    r = run("random-tree", LOOSE, params=TREE)
    missed = Counter(_switches(independent)) - Counter(_switches(r))
    assert missed == Counter([("padR", "opening"), ("padR", "closing")])
    assert not Counter(_switches(r)) - Counter(_switches(independent))
    assert r.delta_E > 1e-8                                  # measured 1.1e-7: C shows the miss


@pytest.mark.parametrize("solver", ["RK45:rtol=1e-9", "Radau:rtol=1e-9", "LSODA:rtol=1e-10"])
def test_every_adaptive_solver_sees_the_same_switches(solver, tight):
    r = run("random-tree", solver, params=TREE)
    assert _switches(r) == _switches(tight)
