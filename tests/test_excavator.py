"""Tests of the ``excavator`` case against its specification (docs/cases/excavator.md).

Independent references: the spec's check values (static equilibrium, pad forces, positions,
energies, natural frequencies, initial accelerations and rates, to 4 significant digits), the
Lagrange form of the same model (a second generator), the spec's RK4 ``delta_E`` table (2 digits),
its amplitude ratios and the jumps of ``C`` at the breakpoints of example B, and RK4's linear
theory (the 8.9 Hz horizontal mode is damped by ``|R(i w h)|`` per step), a second integrator
family (Radau) for the lift-off times, and hand-written closed forms of the oscillator and the
pendulum (tests/closed_forms.py) for the value of ``delta_K``.  Every oracle test has a
seeded-failure twin.  Each run is made once per module (fixtures); the full ``h`` table and the
normalisation study are ``slow``.
"""
from __future__ import annotations

import math

import numpy as np
import pytest

from cases.excavator import AMPLITUDE_WINDOWS, amplitude_ratio, linearized_modes
from harness import checking
from harness.case import get_case
from harness.mutation import seeded_setup
from harness.simulate import run
from solvers.rk4 import RK4
from solvers.scipy_ivp import DOP853

from closed_forms import Oscillator, Pendulum, oracle, rk4_replay

G = 9.81
#: the spec's tight solver
TIGHT = dict(rtol=1e-12, atol=1e-13)
#: output grid of the tight runs [s], a divisor of every RK4 step of the table
DT_OUT = 0.0025
BREAKS_B = (2.0, 3.0, 3.5, 4.5, 5.0)


def sig(x, digits=4):
    """``x`` rounded to ``digits`` significant digits (the spec's precision)."""
    return float(f"{x:.{digits - 1}e}")


def state_at_zero(setup):
    """``(q'', Z_T', Z', {T, V, V_g, V_s, outputs...})`` at ``t = 0`` of a case setup."""
    pr = setup.problem
    y = np.concatenate([setup.q0, setup.qd0, [0.0, 0.0]])
    lv = pr.law_values(0.0)
    J = pr.contact_state(0.0, y, lv)
    qdd, zt, z = pr.accel(0.0, y, lv, J)
    vals = pr.post(0.0, y, qdd, lv, J)
    return np.array(qdd), zt, z, dict(zip(["T", "V", "V_g", "V_s"] + pr.output_names, vals))


@pytest.fixture(scope="module")
def case():
    return get_case("excavator")


@pytest.fixture(scope="module")
def setups(case):
    return {ex: case.setup({"example": ex}) for ex in "AB"}


@pytest.fixture(scope="module")
def tight():
    return {ex: run("excavator", DOP853(**TIGHT), params={"example": ex}, output_dt=DT_OUT)
            for ex in "AB"}


@pytest.fixture(scope="module")
def rk4():
    """RK4 runs, key ``(example, h, aware)``; the default suite's configurations only."""
    cfg = [("A", 0.005, False), ("A", 0.03, False), ("A", 0.005, True),
           ("B", 0.005, False), ("B", 0.03, False), ("B", 0.005, True), ("B", 0.03, True),
           ("B", 0.01, False)]
    return {(ex, h, aw): run("excavator", RK4(), h=h, params={"example": ex}, breakpoint_aware=aw)
            for ex, h, aw in cfg}


# -- check values at t = 0 -----------------------------------------------------------------------
SPEC_T0 = {
    "u_z_rear": 5.452e-3, "u_z_front": 1.485e-2,
    "A_y": 0.5051, "A_z": 1.939, "B_y": 6.175, "B_z": 1.355, "C_y": 6.373, "C_z": -1.539,
    "r3_y": 3.091, "r3_z": 1.672, "r4_y": 6.250, "r4_z": 0.2572, "r5_y": 5.811, "r5_z": -1.956,
    "z_G": 0.7334, "V_g": 1.489e5, "V_s": 1252.0,
}


def check_values_t0(setup):
    """The spec's static check values as (name, measured, published) triples."""
    qdd, zt, z, d = state_at_zero(setup)
    out = [(k, d[k], v) for k, v in SPEC_T0.items()]
    out += [("q_s." + nm, x, v) for nm, x, v in zip("y z phi".split(), setup.q0,
                                                    (1.306e-3, -1.016e-2, -2.612e-3))]
    out += [("F_z_rear [kN]", d["F_z_rear"] / 1e3, 54.52), ("F_z_front [kN]", d["F_z_front"] / 1e3, 148.5),
            ("sum F_z [kN]", (d["F_z_rear"] + d["F_z_front"]) / 1e3, 203.1),
            ("m g [kN]", 20700 * G / 1e3, 203.1)]
    return out


def mismatches(triples, digits=4):
    return [(k, x, v) for k, x, v in triples if sig(x, digits) != v]


def test_static_equilibrium_and_positions(setups):
    for ex in "AB":
        assert mismatches(check_values_t0(setups[ex])) == []
    _, _, _, d = state_at_zero(setups["A"])
    # the pads carry the whole weight: sum of pad forces = (m1 + .. + m5) g to round-off
    assert d["F_z_rear"] + d["F_z_front"] == pytest.approx(20700 * G, rel=1e-10)
    assert d["m5"] == 2000.0 and d["j5"] == pytest.approx(321.5)


def test_static_check_values_twin(case):
    """Seeded failure: a 5 % stiffer ground moves q_s and the compressions off the spec values."""
    s = case.setup({"example": "A", "c_z": 1.05e7})
    bad = {k for k, _, _ in mismatches(check_values_t0(s))}
    assert {"q_s.z", "u_z_rear", "u_z_front"} <= bad


def test_energies_at_zero(setups):
    _, _, _, a = state_at_zero(setups["A"])
    _, _, _, b = state_at_zero(setups["B"])
    assert sig(a["T"]) == 2740.0 and sig(a["T"] + a["V"]) == 1.529e5
    assert b["T"] == 0.0 and sig(b["T"] + b["V"]) == 1.502e5


def test_natural_frequencies(setups):
    f, modes = linearized_modes(setups["A"].problem, setups["A"].q0)
    assert [sig(x) for x in f] == [2.854, 5.224, 8.913]
    # the characters the spec names: pitch-, bounce-, horizontal-dominated (largest component)
    assert [int(np.argmax(np.abs(modes[:, k]) * [1, 1, 1.8])) for k in range(3)] == [2, 1, 0]


def test_initial_accelerations_and_rates(setups):
    qa, zta, za, _ = state_at_zero(setups["A"])
    qb, ztb, zb, _ = state_at_zero(setups["B"])
    assert [sig(x) for x in qa] == [0.03824, -0.01462, -0.005139]
    assert [sig(x) for x in qb] == [-0.1268, -0.07767, -0.1396]
    assert sig(zta) == 121.8 and sig(za) == -4.010e4
    assert ztb == 0.0 and zb == 0.0


def test_initial_accelerations_twin(case):
    """Seeded failure: the wrong sign of gravity in the equations (V, and so q_s, stay correct)
    gives accelerations far from the spec's.  (Nielsen's factor before dT/dq cannot be seen at
    t = 0: there q' = 0 and T0 does not depend on q, so dT/dq = 0.)"""
    s = seeded_setup(case, "gravity_sign", {"example": "A"})
    qa, _, _, _ = state_at_zero(s)
    assert np.max(np.abs(qa - [0.03824, -0.01462, -0.005139])) > 1.0


# -- tight runs ----------------------------------------------------------------------------------
def test_tight_runs(tight):
    a, b = tight["A"], tight["B"]
    for r in (a, b):
        assert r.status == "ok" and not r.events
        assert r.max_abs_C < 1e-9          # spec: < 1e-9 J (the issue asks < 1e-6 J)
        assert r.delta_E < 1e-14
    assert sig(a.max_scale) == 4.010e5 and sig(b.max_scale) == 3.607e5
    assert sig(a.columns["E"][-1]) == 4.010e5 and sig(a.columns["E"][0]) == 1.529e5
    assert sig(np.min(a.columns["Z"]), 2) == -2.5e5
    # A at t = 5 s (spec orientation values, 5 digits)
    k = int(np.argmin(np.abs(a.t - 5.0)))
    assert [sig(x, 5) for x in a.q[k]] == [1.2328e-3, -1.0128e-2, -2.4454e-3]
    # both pads stay compressed, minimum 3.7 mm
    umin = min(np.min(r.columns[c]) for r in (a, b) for c in ("u_z_rear", "u_z_front"))
    assert sig(umin, 2) == 3.7e-3


def test_tight_C_twin():
    """Seeded failure: dropping the mass-rate terms (B discharges 1400 kg/s) makes C drift."""
    r = run("excavator", DOP853(rtol=1e-10, atol=1e-12),
            setup=seeded_setup("excavator", "drop_mass_rate", {"example": "B"}))
    assert r.max_abs_C > 1.0


def lagrange_agrees(tight, ex):
    """The Lagrange form, tight, against the Nielsen tight run at t = 0, 1, .., 6 s."""
    lag = run("excavator", DOP853(**TIGHT), params={"example": ex}, form="lagrange", output_dt=1.0)
    assert lag.max_abs_C < 1e-9
    idx = np.rint(lag.t / DT_OUT).astype(int)
    assert np.max(np.abs(lag.q - tight[ex].q[idx])) < 1e-9


def test_nielsen_and_lagrange_agree_B(tight):
    """B (breakpoints, discharge): the two generators agree to 1e-9 at t = 0, 1, .., 6 s."""
    lagrange_agrees(tight, "B")


@pytest.mark.slow
def test_nielsen_and_lagrange_agree_A(tight):
    lagrange_agrees(tight, "A")


def test_lagrange_twin_sees_what_C_cannot(rk4):
    """Seeded failure C is blind to: a power-free skew term G q' in Nielsen's equations.  C stays
    at the correct run's level, the Lagrange form disagrees by far more than the round-off."""
    G_skew = [[0.0, 2.0e4, 0.0], [-2.0e4, 0.0, 0.0], [0.0, 0.0, 0.0]]
    kw = dict(h=0.005, params={"example": "B"}, breakpoint_aware=True)
    good = rk4[("B", 0.005, True)]
    lag = run("excavator", RK4(), form="lagrange", **kw)
    bad = run("excavator", RK4(), h=0.005, breakpoint_aware=True,
              setup=seeded_setup("excavator", "skew", {"example": "B"}, skew=G_skew))
    assert np.max(np.abs(lag.q - good.q)) < 1e-12
    assert np.max(np.abs(bad.q - lag.q)) > 1e-7
    assert bad.max_abs_C < 10 * good.max_abs_C


# -- fixed-step RK4 ------------------------------------------------------------------------------
#: the spec's table: h -> (A, B plain, B aware, amp A, amp B plain)
SPEC_RK4 = {0.0025: (3.0e-12, 9.1e-5, 2.0e-10, 1.000, 0.999),
            0.005: (9.5e-11, 1.8e-4, 6.3e-9, 1.000, 0.998),
            0.01: (2.5e-9, 3.7e-4, 1.7e-7, 0.998, 0.98),
            0.02: (9.5e-9, 7.3e-4, 8.1e-7, 0.83, 0.78),
            0.03: (1.1e-8, 1.8e-3, 1.7e-6, 0.75, 0.63)}


def check_rk4_row(h, runs, tight):
    dA, dBp, dBa, ampA, ampB = SPEC_RK4[h]
    got = (runs[("A", h, False)].delta_E, runs[("B", h, False)].delta_E, runs[("B", h, True)].delta_E)
    assert [sig(x, 2) for x in got] == [dA, dBp, dBa], got
    aA = amplitude_ratio(runs[("A", h, False)], tight["A"], AMPLITUDE_WINDOWS["A"])
    aB = amplitude_ratio(runs[("B", h, False)], tight["B"], AMPLITUDE_WINDOWS["B"])
    assert abs(aA - ampA) < 0.02 and abs(aB - ampB) < 0.02, (aA, aB)


@pytest.mark.parametrize("h", [0.005, 0.03])
def test_rk4_delta_E_table(h, rk4, tight):
    check_rk4_row(h, rk4, tight)


def test_rk4_grid_and_datum(rk4):
    r = rk4[("B", 0.03, False)]
    assert r.t_stop == pytest.approx(6.0) and len(r.step_t) == 201 and r.datum == 0.0


def test_rk4_damping_matches_linear_theory(setups, rk4, tight):
    """At h = 0.03 the 8.9 Hz mode decays by RK4's |R(i w h)| = 0.89 per step: gone within 1 s,
    while the 2.9 Hz ripple survives; the spec's amplitude ratio 0.75 in [0.5, 1.5]."""
    f, _ = linearized_modes(setups["A"].problem, setups["A"].q0)
    wh = 2 * math.pi * f * 0.03
    R = np.abs(1 + 1j * wh - wh**2 / 2 - 1j * wh**3 / 6 + wh**4 / 24)
    assert sig(wh[2], 3) == 1.68 and sig(R[2], 2) == 0.89 and R[0] > 0.9997
    assert R[2] ** (1.0 / 0.03) < 0.03     # < 3 % left after 1 s
    assert amplitude_ratio(rk4[("A", 0.005, False)], tight["A"], AMPLITUDE_WINDOWS["A"]) > 0.999


def test_plain_and_aware_coincide_on_A(rk4):
    """A has no breakpoint in (0, 6]: the aware run takes the very same steps."""
    p, a = rk4[("A", 0.005, False)], rk4[("A", 0.005, True)]
    assert len(p.step_t) == len(a.step_t)
    assert np.array_equal(p.step_C, a.step_C)


def c_jumps(r, h):
    """``C(t_b + 2.5 h) - C(t_b - 2.5 h)`` at B's breakpoints [J]: the step of C there."""
    t, C = r.step_t, r.step_C
    return np.array([C[np.searchsorted(t, tb + 2.5 * h)] - C[np.searchsorted(t, tb - 2.5 * h)]
                     for tb in BREAKS_B])


def test_C_jumps_at_breakpoints(rk4):
    """Plain RK4, B, h = 0.005: |dC| = 8.8, 8.8, 48, 60, 0.05 J at t = 2, 3, 3.5, 4.5, 5 (spec),
    proportional to h (h = 0.01 doubles them); splitting the steps removes them; elsewhere flat."""
    j5 = c_jumps(rk4[("B", 0.005, False)], 0.005)
    spec = np.array([8.8, 8.8, 48.0, 60.0, 0.05])
    assert np.all(np.abs(np.abs(j5[:4]) - spec[:4]) < 0.02 * spec[:4]), j5
    assert sig(abs(j5[4]), 1) == 0.05
    j10 = c_jumps(rk4[("B", 0.01, False)], 0.01)
    assert np.all(np.abs(j10 / j5 - 2.0) < 0.1), j10 / j5
    r = rk4[("B", 0.005, False)]
    # flat between the jumps: C changes by < 1e-3 J over [0, 1.9] and [5.1, 6]
    t, C = r.step_t, r.step_C
    for a, b in ((0.0, 1.9), (5.1, 6.0)):
        seg = C[(t >= a) & (t <= b)]
        assert np.ptp(seg) < 1e-3
    assert np.max(np.abs(c_jumps(rk4[("B", 0.005, True)], 0.005))) < 1e-4


# -- contact events (a variant with a lift-off) --------------------------------------------------
LIFT = {"example": "B", "boom_scale": 4.0, "shear": "f", "t_end": 1.5}


@pytest.fixture(scope="module")
def lift_tight():
    return run("excavator", DOP853(rtol=1e-10, atol=1e-12), params=LIFT)


#: the independent family for the switch times: implicit Runge-Kutta (Radau IIA, order 5)
LIFT_RADAU = "Radau:rtol=1e-8:atol=1e-10"


def test_lift_off_located_by_adaptive_solver(lift_tight):
    """The rear pad opens and closes once, both switches located.  The times are checked against
    an independent integrator family (implicit Radau IIA against explicit DOP853): measured
    agreement 2e-11 s; 1e-8 s allows 500 times that and is below the error of DOP853 at rtol 1e-6
    (7e-8 s, seeded).  The documented opening time (docs/cases/excavator.md, section 9: 1.23457 s)
    is the Radau time to its 5 decimals."""
    r = lift_tight
    kinds = [(e["contact"], e["kind"], e["located"]) for e in r.events]
    assert kinds == [("pad_rear_z", "opening", True), ("pad_rear_z", "closing", True)]
    radau = run("excavator", LIFT_RADAU, params=LIFT)
    assert [(e["contact"], e["kind"]) for e in radau.events] == [k[:2] for k in kinds]
    t_dop, t_radau = (np.array([e["t"] for e in x.events]) for x in (r, radau))
    assert np.max(np.abs(t_dop - t_radau)) < 1e-8, t_dop - t_radau
    assert abs(t_radau[0] - 1.23457) <= 5e-6
    assert np.min(r.columns["u_z_rear"]) < -1e-3        # the rear pad really lifts
    assert r.max_abs_C < 1e-6                            # shear springs in f: C stays continuous


def test_lift_off_twin_shear_in_V():
    """Seeded failure: shear springs kept in V lose their stored energy at the opening; C jumps."""
    r = run("excavator", DOP853(rtol=1e-10, atol=1e-12), params={**LIFT, "shear": "V"})
    assert len(r.events) == 2 and r.max_abs_C > 1.0


def test_lift_off_fixed_step(lift_tight):
    """Plain RK4 records the switches between step points; with land_on_events it ends a step on
    each located switch (within 1e-4 s of the tight times: RK4's own error at h = 0.005)."""
    t_ref = [e["t"] for e in lift_tight.events]
    plain = run("excavator", RK4(), h=0.005, params=LIFT)
    assert [e["located"] for e in plain.events] == [False, False]
    assert np.all(np.abs(np.array([e["t"] for e in plain.events]) - t_ref) < 0.005)
    land = run("excavator", RK4(), h=0.005, params=LIFT, land_on_events=True)
    t_land = [e["t"] for e in land.events]
    assert [e["located"] for e in land.events] == [True, True]
    assert np.all(np.abs(np.array(t_land) - t_ref) < 1e-4)
    for te in t_land:
        assert np.min(np.abs(land.step_t - te)) < 1e-12
    assert land.max_abs_C < plain.max_abs_C


def test_no_switch_in_the_examples(rk4):
    assert all(not r.events for r in rk4.values())


# -- the normalisation (docs/error_measure.md) ---------------------------------------------------
EPS = 1e-2


def test_delta_K_separates_where_delta_E_does_not(rk4, tight):
    """delta_K = sup|C| / sup T_rel puts h = 0.005 below 1e-2 and h = 0.03 above it on A and on B
    (breakpoint-aware); the paper's delta_E stays below 1e-5 on all four (its seeded twin).

    Its scale ``max|C| / delta_K`` is the peak kinetic energy of the generalized velocities of the
    motion, which the tight DOP853 run (another solver family, its own grid) gives independently:
    0.0794 J on A (the base vibration; ``T`` itself peaks at 2765 J), 16.8 J on B.  At h = 0.005
    the RK4 run's scale agrees to 5e-3 (measured 5e-4 on A: a 8.9 Hz vibration sampled on 5 ms
    against 2.5 ms); at h = 0.03 to 5e-2 (RK4 damps the 8.9 Hz mode: measured 0.8 % on A,
    2.7 % on B).  Both bounds exclude a scale of ``T`` or ``T_rel + range V_s`` (167 J on A) by
    orders of magnitude.  The value of delta_K itself is checked against closed forms in
    test_delta_K_on_exact_systems."""
    for key5, key30 in ((("A", 0.005, False), ("A", 0.03, False)),
                        (("B", 0.005, True), ("B", 0.03, True))):
        assert rk4[key5].delta_K < EPS / 10 and rk4[key30].delta_K > 3 * EPS
        assert rk4[key5].delta_E < 1e-5 and rk4[key30].delta_E < 1e-5
        sup_T_rel = np.max(tight[key5[0]].columns["T_rel"])
        for key, rel in ((key5, 5e-3), (key30, 5e-2)):
            r = rk4[key]
            assert r.max_abs_C / r.delta_K == pytest.approx(sup_T_rel, rel=rel), key


def test_delta_K_on_exact_systems():
    """delta_K against an independent oracle: the oscillator's and the pendulum's equations, ``C``
    and relative kinetic energy written by hand (tests/closed_forms.py: ``T_rel = m x'^2 / 2`` and
    ``m l^2 theta'^2 / 2``, the degree-2 part of ``T``), integrated by a textbook RK4 on the same
    steps.  The two RK4s agree to round-off (measured 3e-14 and 5e-10 relative in delta_K: the
    pendulum's C is 1e-4 J against energies of 200 J), so 1e-6 relative is far above any CPU's
    round-off; a scale of the whole ``T`` (the pendulum's pivot terms) or of ``T_rel + range V_s``
    (the oscillator's spring) is off by 24 % and 100 %.  Besides: on the oscillator (all energy
    dynamic) delta_K equals delta_E to 2 %; on the pendulum (no spring) it is finite."""
    cases = (("oscillator", Oscillator(), [0.1, 0.0, 0.0, 0.0]),
             ("pendulum", Pendulum(), [0.3, 0.0, 0.0, 0.0]))
    runs = {}
    for name, model, y0 in cases:
        r = runs[name] = run(name, RK4(), h=0.05)
        ref = oracle(model, r.step_t, rk4_replay(model.F, r.step_t, y0))
        assert r.delta_K == pytest.approx(ref["delta_K"], rel=1e-6), name
        assert np.max(r.columns["T_rel"]) == pytest.approx(np.max(ref["T_rel"]), rel=1e-6), name
    assert runs["oscillator"].delta_K == pytest.approx(runs["oscillator"].delta_E, rel=0.02)
    assert math.isfinite(runs["pendulum"].delta_K) and 0 < runs["pendulum"].delta_K < 1e-4


# -- slow: the full table and the study ----------------------------------------------------------
H_ALL = (0.0025, 0.005, 0.01, 0.02, 0.03)


@pytest.fixture(scope="module")
def rk4_all(rk4):
    runs = dict(rk4)
    for h in H_ALL:
        for ex, aw in (("A", False), ("B", False), ("B", True)):
            if (ex, h, aw) not in runs:
                runs[(ex, h, aw)] = run("excavator", RK4(), h=h, params={"example": ex},
                                        breakpoint_aware=aw)
    return runs


@pytest.mark.slow
@pytest.mark.parametrize("h", H_ALL)
def test_rk4_delta_E_table_full(h, rk4_all, tight):
    check_rk4_row(h, rk4_all, tight)


@pytest.mark.slow
def test_datum_table(rk4):
    """Plain RK4, h = 0.005, datum at the mass-centre height 0.733 m and 10 m below ground.

    A matches the spec (1.5e-10, 1.6e-11; C is the same).  B does not: the spec's 3.1e-4 and 2.8e-5
    assume C independent of the datum, which holds for the exact solution and for the aware run,
    but not for plain RK4 across the jumps of m': the last stage of the step ending at 3.5 s (4.5 s)
    takes the new piece, so the Z quadrature picks up h/6 m' g d from the datum term
    ``-dV/dt = -m' g (z5 - d)``; the C steps there change by -+h/6 * 1400 g d (theory, checked to
    1e-6 relative), and the measured delta_E are 2.7e-4 and 7.5e-5.
    """
    spec_A = {0.733: 1.5e-10, -10.0: 1.6e-11}
    measured_B = {0.733: 2.7e-4, -10.0: 7.5e-5}
    ground = {ex: rk4[(ex, 0.005, False)] for ex in "AB"}
    h = 0.005
    for d in (0.733, -10.0):
        a = run("excavator", RK4(), h=h, params={"example": "A", "datum": d})
        assert sig(a.delta_E, 2) == spec_A[d] and a.datum == d
        assert np.max(np.abs(a.step_C - ground["A"].step_C)) < 1e-7
        b = run("excavator", RK4(), h=h, params={"example": "B", "datum": d})
        assert sig(b.delta_E, 2) == measured_B[d]
        dj = c_jumps(b, h) - c_jumps(ground["B"], h)
        theory = h / 6 * 1400 * G * d
        assert dj[2] == pytest.approx(-theory, rel=1e-6) and dj[3] == pytest.approx(theory, rel=1e-6)
        assert np.max(np.abs(dj[[0, 1, 4]])) < 1e-6
        aw = run("excavator", RK4(), h=h, params={"example": "B", "datum": d}, breakpoint_aware=True)
        assert np.max(np.abs(aw.step_C - rk4[("B", 0.005, True)].step_C)) < 1e-6


@pytest.mark.slow
def test_C_jumps_first_order(rk4_all):
    j = {h: c_jumps(rk4_all[("B", h, False)], h) for h in (0.0025, 0.005, 0.01)}
    assert np.all(np.abs(j[0.005] / j[0.0025] - 2.0) < 0.1)
    assert np.all(np.abs(j[0.01] / j[0.005] - 2.0) < 0.1)


def study_rows(runs, tight):
    """The normalisation study: every candidate measure for every run of the table."""
    rows = []
    for (ex, h, aw), r in sorted(runs.items()):
        c = r.columns
        C = np.max(np.abs(r.step_C))
        rng = np.ptp(c["V_s"])
        amp = amplitude_ratio(r, tight[ex], AMPLITUDE_WINDOWS[ex])
        rows.append(dict(run=f"{ex} {'aware' if aw else 'plain'}", h=h, delta_E=r.delta_E,
                         delta_P=r.delta_P, C_over_T_plus_Vs=C / (np.max(c["T_rel"]) + rng),
                         C_over_Vs_range=C / rng, delta_K=r.delta_K, max_C=C,
                         sup_T_rel=np.max(c["T_rel"]), range_V_s=rng, amp=amp))
    return rows


@pytest.mark.slow
def test_normalisation_study(rk4_all, tight, capsys):
    rows = study_rows({k: v for k, v in rk4_all.items() if k[1] in H_ALL}, tight)
    with capsys.disabled():
        keys = list(rows[0])
        print("\n" + " | ".join(keys))
        for row in rows:
            print(" | ".join(f"{row[k]:.3g}" if isinstance(row[k], float) else str(row[k]) for k in keys))
    by = {(r["run"], r["h"]): r for r in rows}
    for name in ("A plain", "B aware"):
        assert by[(name, 0.005)]["delta_K"] < EPS / 10 < EPS * 3 < by[(name, 0.03)]["delta_K"]
        assert by[(name, 0.03)]["delta_E"] < 1e-5 and by[(name, 0.03)]["C_over_T_plus_Vs"] < 1e-2


def test_gated_spring_in_V_that_opens_is_warned_about():
    """A shear spring kept in V (the spec's form) whose pad opens makes C jump: the run says so."""
    from harness.simulate import run

    lift = {"example": "B", "boom_scale": 4, "t_end": 1.5}
    bad = run("excavator", "DOP853:rtol=1e-10:atol=1e-12", params={**lift, "shear": "V"})
    good = run("excavator", "DOP853:rtol=1e-10:atol=1e-12", params={**lift, "shear": "f"})
    assert any(e["kind"] == "opening" for e in bad.events)
    assert bad.warnings and "pad_rear_y" in bad.warnings[0] and "WARNING" in bad.summary_line()
    assert good.warnings == [] and good.max_abs_C < 1e-6 < bad.max_abs_C
