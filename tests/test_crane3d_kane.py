"""crane3d and excavator3d against a second formulation: sympy.physics.mechanics KanesMethod of
their specification pages (``tests/crane3d_kane.py``, written from ``docs/cases/crane3d.md`` and
``docs/cases/excavator3d.md`` alone, no harness code), accelerations at random states and
trajectories through the contact switches, each with a seeded twin.

Measured (2 cores, loaded): accelerations agree to 7e-14 relative over 40 random states per
variant; trajectories to 5e-13 (crane, [0, 3] s, 2 switches) and 6e-14 (excavator B, 4 switches),
the switch times to 1e-12 s; over the crane's whole 8 s (119 switches) the difference grows to
2.5e-10 in [7, 8] s with the integration tolerance (the motion amplifies it through the switches:
docs/cases/crane3d.md, section 8).
"""
from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

import crane3d_kane as K
from harness.case import get_case
from harness.simulate import run

TIGHT = "DOP853:rtol=1e-12:atol=1e-14"
HERE = Path(__file__).parent
#: law breakpoints of the default runs (the harness takes the new piece within 1e-9 s before each,
#: the Kane laws at the breakpoint: states are drawn away from them)
BREAKS = (0.5, 1.5, 2.0, 3.0, 3.5, 4.5, 5.0, 5.5, 6.5)

VARIANTS = {
    "crane-paper": ("crane3d", {}, None),
    "crane-comoving": ("crane3d", {"mass_flow": "comoving"}, "comoving"),
    "crane-expressions": ("crane3d", {"load": "constant", "psi_law": "20*t+5*sin(3*t)",
                                      "beta_law": "40+3*sin(2*t)", "delta0_deg": 10.0}, None),
    "excavator-A": ("excavator3d", {"example": "A"}, None),
    "excavator-B": ("excavator3d", {"example": "B"}, None),
}


def _kane(case, params, flow):
    if case == "crane3d":
        return K.crane3d(params, flow)
    return K.excavator3d(params)


def _states(setup, rng, k):
    """``k`` random ``(t, q, q', J)`` near the initial state, ``t`` away from the breakpoints."""
    n = setup.problem.n
    out = []
    while len(out) < k:
        t = rng.uniform(0.0, setup.t_end)
        if min(abs(t - b) for b in BREAKS) < 1e-3:
            continue
        q = setup.q0 + rng.normal(0, 0.02, n)
        qd = rng.normal(0, 0.3, n)
        J = rng.integers(0, 2, len(setup.problem.contact_names)).astype(float)
        out.append((t, q, qd, J))
    return out


def _harness_accel(problem, t, q, qd, J):
    y = np.concatenate([q, qd, [0.0, 0.0]])
    a, _, _ = problem.accel(t, y, problem.law_values(t), list(J))
    return np.asarray(a, float)


@pytest.mark.parametrize("variant", [pytest.param(v, marks=[pytest.mark.slow] if v == "excavator-A" else [])
                                     for v in VARIANTS])
def test_accelerations_equal_kane(variant):
    """q'' of the harness equals KanesMethod's at 12 random states (random t, q near q0, q', pad
    states) to 1e-10 relative (measured 7e-14); the Kane model's initial state is the harness's
    to 1e-12."""
    case, params, flow = VARIANTS[variant]
    setup = get_case(case).setup(params)
    km = _kane(case, params, flow)
    assert km.names == list(setup.problem.names)
    np.testing.assert_allclose(km.x0[:setup.problem.n], setup.q0, rtol=0, atol=1e-12)
    rng = np.random.default_rng(29)
    for t, q, qd, J in _states(setup, rng, 12):
        a_h = _harness_accel(setup.problem, t, q, qd, J)
        a_k = K.accelerations(km, t, q, qd, J)
        assert np.max(np.abs(a_h - a_k)) <= 1e-10 * np.max(np.abs(a_k)), (t, J)


@pytest.mark.parametrize("case,key", [("crane3d", "m3"),
                                      pytest.param("excavator3d", "mL", marks=pytest.mark.slow)])
def test_twin_a_heavier_body_is_seen(case, key):
    """Seeded: the Kane model with the jib (crane) / the bucket's load (excavator) 5 % heavier
    differs from the harness's accelerations by > 1e-4 relative at the same states."""
    p = {} if case == "crane3d" else {"example": "A"}
    setup = get_case(case).setup(p)
    base = K.CRANE3D_DEFAULTS if case == "crane3d" else K.EXCAVATOR3D_DEFAULTS
    km = _kane(case, {**p, key: 1.05 * base[key]}, None)
    worst = 0.0
    for t, q, qd, J in _states(setup, np.random.default_rng(5), 6):
        a_h, a_k = _harness_accel(setup.problem, t, q, qd, J), K.accelerations(km, t, q, qd, J)
        worst = max(worst, np.max(np.abs(a_h - a_k)) / np.max(np.abs(a_k)))
    assert worst > 1e-4


def _compare(case, params, flow, t_end, dt):
    r = run(case, TIGHT, params={**params, "t_end": t_end}, output_dt=dt)
    km = _kane(case, params, flow)
    cols, switches, status = K.run(km, r.t, t_end=t_end)
    dq = max(np.max(np.abs(cols[n] - r.q[:, i])) for i, n in enumerate(r.names))
    return r, cols, switches, status, dq


def test_crane_trajectory_through_the_first_lift_offs():
    """Run V over [0, 1.5] s (the slew's first ramp, pads L1, L2 lifting off at 1.089 and 1.296
    s): q to 1e-9 (measured 5e-13), the same switches at the same times to 1e-9 s."""
    r, cols, switches, status, dq = _compare("crane3d", {}, None, 1.5, 0.01)
    assert r.status == "ok" and dq < 1e-9
    assert [(s[1], s[2]) for s in switches] == [("L1", "open"), ("L2", "open")]
    assert [e["contact"] for e in r.events] == ["L1", "L2"]
    assert max(abs(s[0] - e["t"]) for s, e in zip(switches, r.events)) < 1e-9


@pytest.mark.slow
@pytest.mark.parametrize("case,params,t_end,tol", [
    ("crane3d", {}, 3.0, 1e-9),
    ("crane3d", {"load": "constant"}, 4.0, 1e-9),
    ("excavator3d", {"example": "A"}, 6.0, 1e-10),
    ("excavator3d", {"example": "B"}, 6.0, 1e-10),
])
def test_trajectories_equal_kane(case, params, t_end, tol):
    """Tight trajectories of both formulations: crane V [0, 3] s (measured 5e-13), C to its
    tip-over over pad line R at 3.6536 s (8.7e-12), excavator A and B with the swing (5.2e-14,
    5.7e-14); the same switches (times to 1e-9 s) and the same end."""
    r, cols, switches, status, dq = _compare(case, params, None, t_end, 0.01)
    assert dq < tol
    assert len(switches) - (status != "ok") == len(r.events)
    for s, e in zip(switches, r.events):
        assert abs(s[0] - e["t"]) < 1e-9 and s[1] == e["contact"]
    if r.status == "tipped":
        assert status == "tip_over_R" and switches[-1][0] == pytest.approx(r.t_stop, abs=1e-9)


@pytest.mark.slow
def test_check_judges_the_kane_export(tmp_path):
    """``harness check`` of the Kane model's CSV (excavator B, 1 ms) at ``--max-delta-E 1e-8``:
    exit 0 (measured delta_E 1.3e-13); judged against the case with 5 % more load in the bucket
    it exits 1 (measured 1.0e-2)."""
    out = tmp_path / "kane.csv"
    subprocess.run([sys.executable, str(HERE / "crane3d_kane.py"), "excavator3d", "--set",
                    "example=B", "--out", str(out)], check=True, cwd=tmp_path)
    check = [sys.executable, "-m", "harness", "check", str(out), "--case", "excavator3d",
             "--set", "example=B", "--max-delta-E", "1e-8", "--out", str(tmp_path / "checks")]
    ok = subprocess.run(check, capture_output=True, text=True, cwd=tmp_path)
    assert ok.returncode == 0, ok.stdout + ok.stderr
    bad = subprocess.run(check + ["--set", "mL=1470"], capture_output=True, text=True,
                         cwd=tmp_path)
    assert bad.returncode == 1, bad.stdout + bad.stderr
