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


@pytest.fixture(scope="module")
def tight():
    return run("random-tree", TIGHT, params=TREE)


def _switches(r):
    return [(e["contact"], e["kind"]) for e in r.events]


def test_switch_inside_a_step_is_located(tight):
    r = run("random-tree", LOOSE, params=TREE)
    assert _switches(r) == _switches(tight) and len(r.events) == 17
    assert np.max(np.abs(np.array([e["t"] for e in r.events]) - [e["t"] for e in tight.events])) < 1e-6
    assert r.delta_E < 1e-9 and tight.delta_E < 1e-11      # measured 1.1e-10 and 3.7e-13
    assert all(np.isfinite(r.C)) and r.status == "ok"


def test_twin_without_the_check_the_lift_off_is_missed(tight, monkeypatch):
    monkeypatch.setattr(S, "MISS_SAMPLES", 0)
    r = run("random-tree", LOOSE, params=TREE)
    missed = Counter(_switches(tight)) - Counter(_switches(r))
    assert missed == Counter([("padR", "opening"), ("padR", "closing")]) and len(r.events) == 15
    assert r.delta_E > 1e-8                                  # measured 1.1e-7: C shows the miss


@pytest.mark.parametrize("solver", ["RK45:rtol=1e-9", "Radau:rtol=1e-9", "LSODA:rtol=1e-10"])
def test_every_adaptive_solver_sees_the_same_switches(solver, tight):
    r = run("random-tree", solver, params=TREE)
    assert _switches(r) == _switches(tight)
