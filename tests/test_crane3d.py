"""The spatial crane (``cases/crane3d.py``, ``docs/cases/crane3d.md``): its reduction to the planar
crane, its static state, the tight slewing runs and the oracle on them, the momentum balance of
its outputs, and seeded twins of each check.

Independent references: the planar case (``crane``, its own kinematics and generator input), and
the momentum balance ``dP/dt = sum of pad forces + weights`` computed from output columns that are
written from the kinematics, not from the equations.  The KanesMethod model of the specification
(``tests/crane3d_kane.py``) is compared in ``tests/test_crane3d_kane.py``.
"""
from __future__ import annotations

import numpy as np
import pytest

from harness import mutation as mu
from harness import simulate as S
from harness.case import get_case
from harness.simulate import run

TIGHT = "DOP853:rtol=1e-12:atol=1e-14"
SLEW = "DOP853:rtol=1e-10:atol=1e-12"
PLANAR = ("y", "z", "phi", "gamma")
OUT_OF_PLANE = ("x", "theta", "chi", "delta")
#: the reduction's runs end after pad L's lift-off cluster (14 switches, 1.70-2.09 s)
T_RED = 2.5


def _col(r, name):
    return r.q[:, list(r.names).index(name)]


@pytest.fixture(scope="module")
def reduction():
    p3 = run("crane3d", TIGHT, params={"psi_law": "0", "t_end": T_RED}, output_dt=0.01)
    p2 = run("crane", TIGHT, params={"t_end": T_RED}, output_dt=0.01)
    return p3, p2


def test_reduction_to_the_planar_crane(reduction):
    """psi = 0: y, z, phi, gamma are the planar crane's to 1e-5 relative (measured 4e-10, the CSV's
    precision is not involved: both in memory), the same switches, x, theta, chi, delta zero."""
    p3, p2 = reduction
    assert p3.status == p2.status == "ok"
    np.testing.assert_allclose(p3.t, p2.t, rtol=0, atol=1e-12)
    for name in PLANAR:
        a, b = _col(p3, name), _col(p2, name)
        assert np.max(np.abs(a - b)) <= 1e-5 * np.max(np.abs(b)), name
    for name in OUT_OF_PLANE:
        assert np.max(np.abs(_col(p3, name))) < 1e-12, name
    # each planar switch of pad L is a simultaneous switch of the pair L1, L2
    t2 = [(e["t"], e["contact"], e["kind"]) for e in p2.events]
    t3 = [(e["t"], e["contact"], e["kind"]) for e in p3.events]
    assert len(t2) == 14 and len(t3) == 28
    for k, (t, contact, kind) in enumerate(t2):
        pair = t3[2 * k: 2 * k + 2]
        assert {c for _, c, _ in pair} == {contact + "1", contact + "2"}
        assert all(kd == kind and abs(tt - t) < 1e-8 for tt, _, kd in pair)   # measured 3e-10 s


def test_twin_switches_one_at_a_time_leave_the_symmetric_solution(monkeypatch, reduction):
    """Seeded: without flipping coinciding zeros together the pairs switch a round-off apart and
    the out-of-plane coordinates grow from round-off to > 1e-9 (measured 5.6e-7 by 2.5 s): the
    reduction test above would fail."""
    monkeypatch.setattr(S, "SIMULTANEOUS_SWITCH", 0.0)
    r = run("crane3d", TIGHT, params={"psi_law": "0", "t_end": T_RED}, output_dt=0.01)
    assert max(np.max(np.abs(_col(r, n))) for n in OUT_OF_PLANE) > 1e-9
    assert len(r.events) > 28 or any(e["t"] != f["t"] for e, f in zip(r.events[::2], r.events[1::2]))


def test_static_state_and_its_planar_part():
    """Spec section 5: with psi(0) = 0 the planar static state (x0 = theta0 = chi0 = 0); the chassis
    starts at rest (its accelerations at round-off) and the load with the planar gamma''(0)."""
    s3, s2 = get_case("crane3d").setup({}), get_case("crane").setup({})
    q3 = dict(zip(s3.problem.names, s3.q0))
    for k, name in enumerate(("y", "z", "phi", "gamma")):
        assert q3[name] == pytest.approx(s2.q0[k], rel=1e-9, abs=1e-15)
    assert all(q3[n] == 0 for n in ("x", "theta", "chi", "delta"))
    a = _accel(s3)
    assert np.max(np.abs(a[:6])) < 1e-10 and a[6] == pytest.approx(0.4793168, rel=1e-6)


def _accel(setup, t=0.0):
    pr = setup.problem
    y = np.concatenate([setup.q0, setup.qd0, [0.0, 0.0]])
    a, _, _ = pr.accel(t, y, pr.law_values(t), pr.contact_state(t, y))
    return np.asarray(a, float)


def test_static_state_slewed_at_start():
    """psi(0) = 30 deg and an out-of-plane cord: the six-coordinate Newton leaves the chassis at
    rest on its pads (accelerations < 1e-9), with non-zero out-of-plane coordinates."""
    s = get_case("crane3d").setup({"psi_law": "30", "delta0_deg": 10.0})
    a = _accel(s)
    assert np.max(np.abs(a[:6])) < 1e-9
    q = dict(zip(s.problem.names, s.q0))
    assert abs(q["x"]) > 1e-5 and abs(q["theta"]) > 1e-5


@pytest.fixture(scope="module")
def slewing():
    return {v: run("crane3d", SLEW, params=p, output_dt=0.005)
            for v, p in (("V", {}), ("C", {"load": "constant"}))}


def test_tight_slewing_run_keeps_C(slewing):
    """Run V (the 90-degree slew, the draining load, 100+ located pad switches): delta_E <= 1e-10
    (measured 4.5e-12); run C tips over the pad line R at 3.654 s (the summary names the stop)."""
    v, c = slewing["V"], slewing["C"]
    assert v.status == "ok" and v.delta_E <= 1e-10
    assert len(v.events) > 100
    assert {e["contact"] for e in v.events} == {"L1", "L2", "R1", "R2"}
    assert c.status == "tipped" and c.message.startswith("tip_over_R at t = 3.65")
    assert c.delta_E <= 1e-10


def test_twin_seeded_gyroscopic_error_is_flagged():
    """Seeded: the gyroscopic terms dropped (the slew is prescribed, so they do power): the same
    tight run over the slew's first 1.5 s gives delta_E > 1e-6 (measured 3.8e-6; clean 6.5e-16)."""
    params = {"t_end": 1.5}
    clean = run("crane3d", SLEW, params=params)
    bad = run("crane3d", SLEW, params=params,
              setup=mu.seeded_setup("crane3d", "drop_gyroscopic", params))
    assert clean.delta_E < 1e-12
    assert bad.delta_E > 1e-6


def _momentum_residual(r, m1=10000.0):
    """``max |dP/dt - (pad forces + weights)|`` over the run [N], by central differences of the
    output ``P`` (paper law: the shed mass leaves at rest, no extra force)."""
    c, t = r.columns, r.t
    pads = ("L1", "L2", "R1", "R2")
    F = np.stack([sum(c[f"Hx_{p}"] for p in pads), sum(c[f"Hy_{p}"] for p in pads),
                  sum(c[f"R_{p}"] for p in pads) - 9.81 * (m1 + 6000 + 2000 + c["m4"])])
    P = np.stack([c["P_x"], c["P_y"], c["P_z"]])
    dP = (P[:, 2:] - P[:, :-2]) / (t[2:] - t[:-2])
    return np.max(np.abs(dP - F[:, 1:-1]))


def test_momentum_balance_between_switches():
    """The outputs' momentum balance on a smooth stretch (the slew's start, before the first
    lift-off at 1.09 s): dP/dt = pad forces + weights to 5 N of the 2.1e5 N weight (measured 2.8 N,
    the O(dt^2) error of central differences at 1 ms on the 3.6-8 Hz base modes); seeded: the
    balance with a 1 % heavier chassis (98 kg, 981 N) is off by > 500 N."""
    r = run("crane3d", TIGHT, params={"t_end": 1.0}, output_dt=0.001)
    assert _momentum_residual(r) < 5.0
    assert _momentum_residual(r, m1=10100.0) > 500.0
