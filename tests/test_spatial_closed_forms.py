"""Closed forms and invariants of spatial rigid bodies against the harness's runs and equations.

The reference mechanics is written by hand in :mod:`spatial_models` (numpy, z-x-z Euler angles):

1. a torque-free axisymmetric rotor whose inertia shrinks: under ``paper`` the ground angular
   momentum ``L = R I w`` is constant; under ``comoving`` the axial rate ``w_3`` and the transverse
   rate are, ``|L|`` follows ``sqrt(I1^2 w_perp^2 + I3^2 w3^2)`` and the transverse rate turns in
   body axes at ``w3 (I3/I1 - 1)``.  Each law breaks the other's invariant by a measured amount;
   the seeded spatial errors (``derive(spatial_error=...)``) break the invariants while the
   checking function ``C``, to which they are power-free, stays at round-off;
2. a heavy symmetric top: ``E``, ``L_z`` and ``L_3`` conserved, and steady precession at the
   closed-form rate keeps ``theta`` constant; twins: gravity's sign flipped (``E``), the gyroscopic
   torque dropped (``L_z``, steady precession), a power-free skew term coupling precession and spin
   (``L_3``), a precession rate 1e-3 off (steady precession);
3. Euler's equations ``I w' + w x I w (+ I' w) = M`` with a full time-varying inertia tensor, a
   torque and an off-centre force, mapped to Euler-angle rates, against the harness's
   accelerations at random states, both laws, to 1e-12 relative; twins: the seeded spatial
   errors and the other mass-flow law.

Runs are DOP853 at ``rtol = atol = 1e-12`` on the interpreted backend (a second or less each).
"""
from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest
import sympy as sp

from harness import nielsen
from harness.problem import Problem, compile_model
from harness.simulate import run
from harness.spatial import rot_x, rot_y, rot_z
from spatial_models import (TIGHT, AxisymmetricRotor, HeavyTop, body_rates, free_body_accelerations,
                            free_body_model, ground_momentum, seeded_setup)

ROTOR, TOP = AxisymmetricRotor(), HeavyTop()
#: output grid of the runs [s]
DT = 0.01
#: largest relative drift of a conserved quantity on the tight runs (measured: 1e-13 .. 2e-12)
INVARIANT_TOL = 1e-9


def _run(case, params, setup=None):
    r = run(case, TIGHT, params=params, output_dt=DT, setup=setup, backend="python")
    assert r.status == "ok", r.message
    # away from gimbal lock all along (z-x-z angles are singular at sin(theta) = 0)
    assert np.all(np.abs(np.sin(r.q[:, 1])) > 0.3)
    return r


def _drift(x) -> float:
    """``max_t |x(t) - x(0)| / |x(0)|`` (rows of vectors: Euclidean norms)."""
    x = np.asarray(x, float)
    if x.ndim == 1:
        return float(np.max(np.abs(x - x[0])) / abs(x[0]))
    return float(np.max(np.linalg.norm(x - x[0], axis=1)) / np.linalg.norm(x[0]))


def _wrong_equations(setup, r_change):
    """``setup`` with the equations' right-hand side changed by ``r_change(eq) -> new r`` (the
    oracle's rates left correct) compiled anew."""
    model = setup.problem.model
    eq = nielsen.derive(model)
    wrong = Problem.from_equations(model, dataclasses.replace(eq, r=r_change(eq)))
    return dataclasses.replace(setup, problem=wrong)


# -- the kinematics the tests evaluate by hand -------------------------------------------------------
def _harness_body_rates(R_expr, q, qd):
    """``w_B`` of the harness (``nielsen.angular_velocity``) for a rotation expression in the z-x-z
    symbols, at numbers ``q``, ``q'``."""
    from harness.model import Model

    m = Model("kinematics")
    syms = m.coordinates("psi theta phi")
    S = nielsen.make_symbols(m)
    w = nielsen.angular_velocity(R_expr(*syms), S)
    subs = dict(zip(S.q + S.qd, [*q, *qd]))
    return np.array([float(sp.sympify(c).xreplace(subs)) for c in w])


def test_hand_body_rates_are_the_harness_angular_velocity_and_a_wrong_sequence_is_not():
    rng = np.random.default_rng(3)
    zxz = lambda a, b, c: rot_z(a) * rot_x(b) * rot_z(c)  # noqa: E731
    zyz = lambda a, b, c: rot_z(a) * rot_y(b) * rot_z(c)  # noqa: E731
    worst, wrong = 0.0, math.inf
    for _ in range(5):
        q = [rng.uniform(-3, 3), rng.uniform(0.3, 2.8), rng.uniform(-3, 3)]
        qd = rng.normal(0, 1, 3)
        hand = body_rates(q, qd)[0]
        worst = max(worst, float(np.max(np.abs(_harness_body_rates(zxz, q, qd) - hand))))
        wrong = min(wrong, float(np.max(np.abs(_harness_body_rates(zyz, q, qd) - hand))))
    assert worst < 1e-14 and wrong > 1e-2, (worst, wrong)


# -- 1. the torque-free axisymmetric rotor ---------------------------------------------------------
def _rotor_figures(params, setup=None) -> dict:
    p = ROTOR.resolve(params)
    r = _run(ROTOR, params, setup)
    L = ground_momentum(r.q, r.qd, ROTOR.inertia(p, r.t))
    w = body_rates(r.q, r.qd)
    cf = ROTOR.closed_forms(p, r.t, w[0])
    w_perp = np.hypot(w[:, 0], w[:, 1])
    L_abs = np.linalg.norm(L, axis=1)
    out = {"run": r, "L": _drift(L), "w3": _drift(w[:, 2]),
           "w3_closed": float(np.max(np.abs(w[:, 2] - cf["w3"])) / abs(w[0, 2])),
           "w_perp_closed": float(np.max(np.abs(w_perp - cf["w_perp"])) / w_perp[0]),
           "L_abs_closed": float(np.max(np.abs(L_abs - cf["L_abs"])) / L_abs[0]),
           "L_abs_ratio": float(L_abs[-1] / L_abs[0]), "w3_ratio": float(w[-1, 2] / w[0, 2]),
           "L_turn": float(np.arccos(np.clip(L[-1] @ L[0] / (L_abs[-1] * L_abs[0]), -1, 1)))}
    if "alpha" in cf:
        alpha = np.unwrap(np.arctan2(w[:, 1], w[:, 0]))
        out["alpha_closed"] = float(np.max(np.abs(alpha - cf["alpha"])))
        out["alpha_turn"] = float(cf["alpha"][-1] - cf["alpha"][0])
    return out


def test_paper_rotor_keeps_its_ground_angular_momentum_and_its_axial_rate_grows():
    f = _rotor_figures({"mass_flow": "paper"})
    p = ROTOR.resolve({})
    assert f["L"] < INVARIANT_TOL, f                       # measured 1.9e-12
    # I3 w3 and I1 w_perp constant: w3 doubles as I3 halves (3 -> 1.5 kg m^2 in 3 s)
    assert f["w3_closed"] < INVARIANT_TOL and f["w_perp_closed"] < INVARIANT_TOL, f  # 7e-13, 5e-13
    i3_ratio = p["j3_0"] / (p["j3_0"] + p["j3_rate"] * p["t_end"])
    assert abs(f["w3_ratio"] - i3_ratio) < INVARIANT_TOL and f["w3"] > 0.9, f  # comoving's invariant broken
    assert f["run"].delta_E < 1e-11


def test_comoving_rotor_keeps_its_axial_rate_and_its_angular_momentum_shrinks_as_closed_form():
    f = _rotor_figures({"mass_flow": "comoving"})
    assert f["w3"] < INVARIANT_TOL and f["w_perp_closed"] < INVARIANT_TOL, f   # measured 1e-12
    assert f["L_abs_closed"] < INVARIANT_TOL, f
    assert f["alpha_closed"] < INVARIANT_TOL, f            # the transverse rate's turn in body axes
    # paper's invariant broken: |L| falls to 0.530 of its start (and turns by 4.9e-3 rad)
    assert 0.52 < f["L_abs_ratio"] < 0.54 and f["L"] > 0.4, f
    assert f["run"].delta_E < 1e-11


@pytest.mark.parametrize("error", nielsen.SPATIAL_ERRORS)
@pytest.mark.parametrize("flow", ["paper", "comoving"])
def test_seeded_spatial_errors_break_the_rotor_invariant_that_C_cannot_see(flow, error):
    """The gyroscopic torque dropped (or doubled) is power-free, ``w . (w x I w) = 0``: ``C`` stays
    at round-off (delta_E <= 5e-14), while paper's ``L`` (moved by 0.28-0.37 of its size) and
    comoving's body-axes turn of the transverse rate (4.0 rad off) show the error."""
    params = {"mass_flow": flow}
    f = _rotor_figures(params, seeded_setup(ROTOR, params, error))
    assert f["run"].delta_E < 1e-11, f       # C is blind to it ...
    if flow == "paper":
        assert f["L"] > 0.1, f               # ... the invariant is not
    else:
        assert f["alpha_closed"] > 1.0, f
        assert f["w3"] < INVARIANT_TOL, f    # (with I1 = I2 no gyroscopic term acts on w3)


# -- 2. the heavy symmetric top --------------------------------------------------------------------
NUTATING = {"rate_factor": 0.5, "theta_dot0": 0.5}


def _top_figures(params, setup=None) -> dict:
    p = TOP.resolve(params)
    r = _run(TOP, params, setup)
    inv = TOP.invariants(p, r.q, r.qd)
    E_run = r.columns["E"]
    return {"run": r, "E": _drift(inv["E"]), "E_run": _drift(E_run), "L_z": _drift(inv["L_z"]),
            "L_3": _drift(inv["L_3"]),
            "E_hand_vs_run": float(np.max(np.abs(inv["E"] - E_run)) / np.max(np.abs(E_run))),
            "theta": float(np.max(np.abs(r.q[:, 1] - p["theta0"]))),
            "theta_range": float(np.ptp(r.q[:, 1]))}


def test_heavy_top_conserves_energy_and_both_angular_momenta():
    f = _top_figures(NUTATING)
    assert f["theta_range"] > 0.1, f                      # it nutates (0.59 .. 0.74 rad)
    assert f["E_hand_vs_run"] < 1e-12, f                  # the hand E is the run's T + V
    assert max(f["E"], f["E_run"], f["L_z"], f["L_3"]) < INVARIANT_TOL, f   # measured <= 7e-13
    assert f["run"].delta_E < 1e-11 and f["run"].max_abs_C < 1e-11


def _gravity_flipped(eq):
    dVg = nielsen.gradient(eq.en.V_g, eq.S.q)
    return [ri + 2 * d for ri, d in zip(eq.r, dVg)]


def _spin_precession_skew(eq, g=1e-4):
    """A power-free term ``G q'`` [N m] with ``G = [[0, 0, g], [0, 0, 0], [-g, 0, 0]]`` (psi, phi)."""
    psi_d, _, phi_d = eq.S.qd
    return [eq.r[0] - g * phi_d, eq.r[1], eq.r[2] + g * psi_d]


@pytest.mark.parametrize("seeded,broken,kept", [
    ("gravity_sign", "E", ("L_z", "L_3")),
    ("drop_gyroscopic", "L_z", ("E", "L_3")),
    ("skew", "L_3", ("E",)),
])
def test_seeded_errors_break_the_top_invariant_they_should(seeded, broken, kept):
    """Measured: gravity's sign flipped moves E by 2.3e-2; the gyroscopic torque dropped moves L_z
    by 0.22 (E and L_3 untouched: power-free, no axial component for I1 = I2); the skew term
    (1e-4 N m s) moves L_3 by 2.5e-3 and L_z by 3.7e-2, E untouched."""
    if seeded == "drop_gyroscopic":
        setup = seeded_setup(TOP, NUTATING, seeded)
    else:
        change = {"gravity_sign": _gravity_flipped, "skew": _spin_precession_skew}[seeded]
        setup = _wrong_equations(TOP.setup(NUTATING), change)
    f = _top_figures(NUTATING, setup)
    assert f[broken] > 1e-3, f
    for name in kept:
        assert f[name] < INVARIANT_TOL, f


def test_steady_precession_at_the_closed_form_rate_keeps_theta():
    p = TOP.resolve({})
    Omega = TOP.steady_precession_rate(p)
    setup = TOP.setup({})
    y0 = [*setup.q0, *setup.qd0, 0.0, 0.0]
    qdd = setup.problem.accel(0.0, y0, setup.problem.law_values(0.0), [])[0]
    assert np.max(np.abs(qdd)) < 1e-10 * Omega ** 2     # a uniform motion: no acceleration
    f = _top_figures({})
    assert f["theta"] < 1e-8, f                           # measured 3.3e-13 rad over 2 s
    assert float(np.max(np.abs(f["run"].qd[:, 0] - Omega))) < 1e-8 * Omega


@pytest.mark.parametrize("how", ["rate_off_by_1e-3", "drop_gyroscopic"])
def test_steady_precession_twins_move_theta(how):
    """Measured: precession 1e-3 above the steady rate nutates by 2.8e-4 rad; the gyroscopic
    torque dropped lets the top fall by 0.58 rad."""
    if how == "drop_gyroscopic":
        f = _top_figures({}, seeded_setup(TOP, {}, "drop_gyroscopic"))
    else:
        f = _top_figures({"rate_factor": 1.001})
    assert f["theta"] > 1e-5, f


# -- 3. Euler's equations as an independent formulation ------------------------------------------------
def _free_states(rng, k=25):
    """``k`` random ``(t, q, q')``: t in [0, 2] s, position N(0, 1) m, angles away from gimbal lock
    (theta in [0.3, pi - 0.3]), rates N(0, 1.5)."""
    out = []
    for _ in range(k):
        q = np.concatenate([rng.normal(0, 1, 3),
                            [rng.uniform(-3, 3), rng.uniform(0.3, math.pi - 0.3), rng.uniform(-3, 3)]])
        out.append((float(rng.uniform(0.0, 2.0)), q, rng.normal(0, 1.5, 6)))
    return out


def euler_mismatch(problem, states, flow) -> float:
    """``max |q''_harness - q''_Euler| / max |q''_Euler|`` over ``states``."""
    worst = 0.0
    for t_s, q, qd in states:
        a_h = np.asarray(problem.accel(t_s, [*q, *qd, 0.0, 0.0], problem.law_values(t_s), [])[0])
        a_e = free_body_accelerations(t_s, q, qd, flow)
        worst = max(worst, float(np.max(np.abs(a_h - a_e)) / np.max(np.abs(a_e))))
    return worst


@pytest.fixture(scope="module")
def free_bodies():
    return {flow: free_body_model(flow) for flow in ("paper", "comoving")}


@pytest.mark.parametrize("flow", ["paper", "comoving"])
def test_euler_equations_give_the_harness_accelerations(free_bodies, flow):
    problem = compile_model(free_bodies[flow])
    states = _free_states(np.random.default_rng(11))
    assert euler_mismatch(problem, states, flow) < 1e-12   # measured 1.1e-15 / 8.7e-16


@pytest.mark.parametrize("flow", ["paper", "comoving"])
@pytest.mark.parametrize("twin", [*nielsen.SPATIAL_ERRORS, "other_law"])
def test_euler_comparison_fails_on_seeded_errors(free_bodies, flow, twin):
    """Measured: the seeded spatial errors are 0.37 (paper) and 0.36 (comoving) off, relative;
    the other law's Euler equations 0.053 (the ``m' v`` and ``I' w`` terms)."""
    model = free_bodies[flow]
    states = _free_states(np.random.default_rng(11))
    if twin == "other_law":
        other = "comoving" if flow == "paper" else "paper"
        assert euler_mismatch(compile_model(model), states, other) > 1e-3
    else:
        wrong = Problem.from_equations(model, nielsen.derive(model, spatial_error=twin))
        assert euler_mismatch(wrong, states, flow) > 1e-3
