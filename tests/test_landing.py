"""Landing on events with fixed-step solvers (``land_on_events=True``): breakpoints and contacts.

The kinked oscillator (``law=kinked``) has a jump in ``m'`` at ``t_kink`` and an exact solution.  The
parameters make the kink's effect dominate the smooth error: a slow oscillator (``k = 4``), a large
jump of the mass rate (0.05 -> 0.5 kg/s), the kink near a velocity maximum and off every step grid.
"""
import math

import numpy as np
import pytest

from harness.case import get_case
from harness.simulate import run
from solvers.base import StepState
from solvers.newmark import NewmarkAvg
from testmodels import BouncingBall, bounce_times

KINK = {"law": "kinked", "k": 4.0, "mu": 0.05, "mu2": 0.5, "t_kink": 0.7871}
T_END = 1.5
HS = [0.02, 0.01, 0.005, 0.0025]


def order_on_kink(solver, land):
    case = get_case("oscillator")
    exact = case.exact(case.resolve(KINK))
    errs = []
    for h in HS:
        r = run(case, solver, h=h, t_end=T_END, params=KINK, land_on_events=land)
        assert r.status == "ok"
        x, v = exact(r.t[-1])
        errs.append(max(abs(r.q[-1, 0] - x), abs(r.qd[-1, 0] - v) / 2.0))
    return float(np.polyfit(np.log(HS), np.log(errs), 1)[0]), errs


def test_rk4_landing_restores_order_4():
    land, errs = order_on_kink("rk4", True)
    assert abs(land - 4) < 0.2, land
    plain, errs_plain = order_on_kink("rk4", False)
    # the plain fixed step: the step across the jump costs O(h h_frac), erratic with where the kink
    # falls inside the step (fitted orders 0.4-2.4 for various kinks); far from 4 in any case
    assert plain < 3.0, plain
    assert min(errs_plain) > 100 * errs[-1]


@pytest.mark.parametrize("spec", ["newmark-avg", "hht", "genalpha", "genalpha:rho_inf=0.3"])
def test_newmark_landing_keeps_order_2(spec):
    land, _ = order_on_kink(spec, True)
    assert abs(land - 2) < 0.1, land
    plain, _ = order_on_kink(spec, False)
    assert plain < 1.6, plain


class StaleAcceleration(NewmarkAvg):
    """Seeded error: the carried acceleration is not moved by the jump at the breakpoint."""

    def step(self, ev, t, state, h):
        return super().step(ev, t, StepState(state.y, dict(state.extra, qdd=None)), h)


def test_stale_acceleration_across_breakpoint_is_caught():
    # the twin: carrying the left-sided acceleration into the new law piece loses the order
    stale, errs_stale = order_on_kink(StaleAcceleration(), True)
    good, errs_good = order_on_kink("newmark-avg", True)
    assert stale < 1.7 and errs_stale[-1] > 3 * errs_good[-1], (stale, errs_stale, errs_good)


Bounce = BouncingBall


@pytest.mark.parametrize("spec", ["rk4", "newmark-avg", "genalpha"])
def test_landing_on_contact_switches(spec):
    exact = bounce_times()
    errs = []
    for h in (2e-3, 1e-3):
        r = run(Bounce(), spec, h=h, land_on_events=True)
        assert r.status == "ok"
        assert [e["kind"] for e in r.events] == ["closing", "opening", "closing"]
        assert all(e["located"] for e in r.events)
        errs.append(max(abs(e["t"] - te) for e, te in zip(r.events, exact)))
        # steps end on the located switches
        for e in r.events:
            assert np.min(np.abs(r.step_t - e["t"])) < 1e-12
    order = math.log(errs[0] / errs[1]) / math.log(2)
    expected = 4 if spec == "rk4" else 2
    assert order > expected - 0.5, (spec, errs)
    # the plain fixed step only interpolates the switch between step points
    r = run(Bounce(), spec, h=2e-3)
    assert not any(e["located"] for e in r.events)
