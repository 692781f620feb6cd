"""Spatial test models and their hand-written rigid-body mechanics (numpy), for the closed-form tests.

Conventions (docs/method.md, harness/spatial.py): ground ``x, y`` horizontal, ``z`` up, gravity
``-z``; ``R`` maps body axes to ground axes; angular velocity in body axes ``w_B = vee(R^T R')``.
Every rotation here is the z-x-z Euler sequence ``R = rot_z(psi) rot_x(theta) rot_z(phi)``
(precession ``psi``, nutation ``theta`` from the ground vertical, spin ``phi``), singular at
``sin(theta) = 0`` (gimbal lock): the models start away from it and the tests check they stay away.

Nothing in the numpy half uses the harness: the kinematics (``R``, ``w_B = K(theta, phi) [psi',
theta', phi']``, ``K'``), the momenta and energies and Euler's equations are written out here from
textbook rigid-body mechanics.  The Case/Model half builds the same bodies with the harness's API:

* :class:`AxisymmetricRotor`: a torque-free body ``I1 = I2 != I3`` whose inertias (and mass) shrink
  linearly in time, its mass centre fixed at the origin (gravity does no work);
* :class:`HeavyTop`: a symmetric top on a fixed point at the origin, its mass centre at ``L`` on the
  symmetry axis, constant inertia;
* :func:`free_body_model`: a free rigid body (3 translations + z-x-z angles) with a full,
  time-varying inertia tensor (products of inertia), a torque and an off-centre point force, with
  :func:`free_body_accelerations`, the same body by Euler's equations.

Units SI: kg, m, s, rad, kg m^2, N, N m.
"""
from __future__ import annotations

import dataclasses
import math

import numpy as np
import sympy as sp

from harness.case import Case
from harness.laws import Linear
from harness.model import G_ACC, Model, t
from harness.nielsen import derive
from harness.problem import Problem
from harness.spatial import GROUND, rot_x, rot_z

TIGHT = "DOP853:rtol=1e-12:atol=1e-12"


# -- z-x-z kinematics, numpy --------------------------------------------------------------------
def rotation_zxz(psi, theta, phi) -> np.ndarray:
    """``R = Rz(psi) Rx(theta) Rz(phi)`` (body -> ground); arrays broadcast to (..., 3, 3)."""
    psi, theta, phi = np.broadcast_arrays(*(np.asarray(a, float) for a in (psi, theta, phi)))

    def rz(a):
        c, s, o, i = np.cos(a), np.sin(a), np.zeros_like(a), np.ones_like(a)
        return np.stack([np.stack([c, -s, o], -1), np.stack([s, c, o], -1),
                         np.stack([o, o, i], -1)], -2)

    def rx(a):
        c, s, o, i = np.cos(a), np.sin(a), np.zeros_like(a), np.ones_like(a)
        return np.stack([np.stack([i, o, o], -1), np.stack([o, c, -s], -1),
                         np.stack([o, s, c], -1)], -2)
    return rz(psi) @ rx(theta) @ rz(phi)


def rate_matrix(theta, phi) -> np.ndarray:
    """``K`` with ``w_B = K [psi', theta', phi']`` for the z-x-z angles:
    ``w_B = (psi' s_th s_ph + theta' c_ph, psi' s_th c_ph - theta' s_ph, psi' c_th + phi')``."""
    st, ct, sp_, cp = math.sin(theta), math.cos(theta), math.sin(phi), math.cos(phi)
    return np.array([[st * sp_, cp, 0.0], [st * cp, -sp_, 0.0], [ct, 0.0, 1.0]])


def rate_matrix_rate(theta, phi, theta_d, phi_d) -> np.ndarray:
    """``K' = dK/dtheta theta' + dK/dphi phi'``."""
    st, ct, sp_, cp = math.sin(theta), math.cos(theta), math.sin(phi), math.cos(phi)
    dK_dth = np.array([[ct * sp_, 0.0, 0.0], [ct * cp, 0.0, 0.0], [-st, 0.0, 0.0]])
    dK_dph = np.array([[st * cp, -sp_, 0.0], [-st * sp_, -cp, 0.0], [0.0, 0.0, 0.0]])
    return dK_dth * theta_d + dK_dph * phi_d


def body_rates(angles, rates) -> np.ndarray:
    """``w_B`` [rad/s], shape (N, 3), from z-x-z angles and their rates, each of shape (N, 3)."""
    angles, rates = np.atleast_2d(angles), np.atleast_2d(rates)
    th, ph = angles[:, 1], angles[:, 2]
    psid, thd, phd = rates[:, 0], rates[:, 1], rates[:, 2]
    return np.stack([psid * np.sin(th) * np.sin(ph) + thd * np.cos(ph),
                     psid * np.sin(th) * np.cos(ph) - thd * np.sin(ph),
                     psid * np.cos(th) + phd], -1)


def ground_momentum(angles, rates, inertia_B) -> np.ndarray:
    """``L = R I_B w_B`` [kg m^2/s] in ground axes, shape (N, 3); ``inertia_B`` (N, 3, 3) or (3, 3)."""
    R = rotation_zxz(*np.atleast_2d(angles).T)
    w = body_rates(angles, rates)
    return np.einsum("nij,njk,nk->ni", R, np.broadcast_to(inertia_B, R.shape), w)


def rates_for_body_rate(theta, phi, w_B) -> np.ndarray:
    """The z-x-z rates ``[psi', theta', phi']`` that give body angular velocity ``w_B``."""
    return np.linalg.solve(rate_matrix(theta, phi), np.asarray(w_B, float))


def seeded_setup(case: Case, params: dict | None = None, spatial_error: str | None = None):
    """``case.setup(params)`` with its problem compiled from
    ``harness.nielsen.derive(model, spatial_error=...)`` (a seeded error in Nielsen's rotational
    terms, whose checking-function rates follow the wrong terms) instead of the clean equations."""
    setup = case.setup(params)
    model = setup.problem.model
    wrong = Problem.from_equations(model, derive(model, spatial_error=spatial_error))
    return dataclasses.replace(setup, problem=wrong)


# -- 1. the torque-free axisymmetric rotor with shrinking inertia -----------------------------------
class AxisymmetricRotor(Case):
    """A torque-free rotor ``I1 = I2 = j1(t) = j1_0 + j1_rate t``, ``I3 = j3_0 + j3_rate t`` [kg m^2]
    (one law for both transverse moments, so the symmetry is exact), ``m = m0 + m_rate t`` [kg], its
    mass centre fixed at the origin (gravity and the mass law do no work).

    Initial state: z-x-z angles ``(psi0, theta0, phi0)`` [rad]; the ground angular momentum points
    at ``tilt`` [rad] from the vertical, in the ground x-z plane, and gives the axial rate ``w3_0``
    [rad/s] (so the symmetry axis cones about a nearly vertical ``L`` at about ``theta0``, away from
    gimbal lock).  Closed forms: :meth:`closed_forms`.
    """

    name = "spatial-axisymmetric-rotor"
    params = {"mass_flow": "paper", "j1_0": 2.0, "j1_rate": -0.3, "j3_0": 3.0, "j3_rate": -0.5,
              "m0": 5.0, "m_rate": -0.5, "psi0": 0.2, "theta0": 0.9, "phi0": 0.4, "tilt": 0.2,
              "w3_0": 3.0, "t_end": 3.0}
    choices = {"mass_flow": ("paper", "comoving")}
    param_info = {
        "mass_flow": ("", "paper | comoving: the mass-flow law"),
        "j1_0": ("kg m^2", "transverse moment I1 = I2 at t = 0"),
        "j1_rate": ("kg m^2/s", "rate of I1 = I2"),
        "j3_0": ("kg m^2", "axial moment I3 at t = 0"), "j3_rate": ("kg m^2/s", "rate of I3"),
        "m0": ("kg", "mass at t = 0"), "m_rate": ("kg/s", "rate of the mass"),
        "psi0": ("rad", "initial precession angle"), "theta0": ("rad", "initial nutation angle"),
        "phi0": ("rad", "initial spin angle"),
        "tilt": ("rad", "angle of the initial ground angular momentum from the vertical"),
        "w3_0": ("rad/s", "initial axial rate w_3"), "t_end": ("s", "end time of the run"),
    }
    state_params = ("psi0", "theta0", "phi0", "tilt", "w3_0", "t_end")
    t_end, h = 3.0, 0.005

    def build_model(self, p):
        m = Model(self.name, mass_flow=p["mass_flow"])
        psi, th, ph = m.coordinates("psi theta phi")
        j1 = m.law("j1", Linear(p["j1_0"], p["j1_rate"]))
        j3 = m.law("j3", Linear(p["j3_0"], p["j3_rate"]))
        R = rot_z(psi) * rot_x(th) * rot_z(ph)
        m.add_body("rotor", Linear(p["m0"], p["m_rate"]), (0, 0, 0), inertia=(j1, j1, j3), rotation=R)
        return m

    def initial_state(self, problem, p):
        ang = np.array([p["psi0"], p["theta0"], p["phi0"]])
        R = rotation_zxz(*ang)
        n_B = R.T @ np.array([math.sin(p["tilt"]), 0.0, math.cos(p["tilt"])])  # L's direction, body
        lam = p["j3_0"] * p["w3_0"] / n_B[2]
        w_B = lam * n_B / np.array([p["j1_0"], p["j1_0"], p["j3_0"]])
        return ang, rates_for_body_rate(ang[1], ang[2], w_B)

    @staticmethod
    def inertia(p, t_s) -> np.ndarray:
        """``I_B(t)`` [kg m^2], shape (N, 3, 3)."""
        t_s = np.atleast_1d(np.asarray(t_s, float))
        j1 = p["j1_0"] + p["j1_rate"] * t_s
        j3 = p["j3_0"] + p["j3_rate"] * t_s
        out = np.zeros((len(t_s), 3, 3))
        out[:, 0, 0] = out[:, 1, 1] = j1
        out[:, 2, 2] = j3
        return out

    @staticmethod
    def closed_forms(p, t_s, w0) -> dict:
        """The torque-free solution's closed forms from the body rate ``w0`` at ``t = 0``.

        With ``I1 = I2`` Euler's third equation has no gyroscopic term, and the transverse rate
        ``w_perp = |(w1, w2)|`` obeys ``d/dt(w_perp^2) = 0`` (comoving) or ``d/dt(I1 w_perp) = 0``
        (paper):

        * paper (``d(I w)/dt + w x I w = 0``): ``L = R I w`` constant in ground axes,
          ``I3 w3 = const``, ``I1 w_perp = const``;
        * comoving (``I w' + w x I w = 0``): ``w3 = const``, ``w_perp = const``, so
          ``|L|^2 = I1(t)^2 w_perp^2 + I3(t)^2 w3^2``; the transverse rate turns in body axes at
          ``lambda = w3 (I3/I1 - 1)``, so its angle is ``alpha0 + w3 (int_0^t I3/I1 dt - t)`` with
          ``int I3/I1 = (b/d) t + (a - b c/d)/d ln(I1(t)/I1(0))`` for ``I3 = a + b t``,
          ``I1 = c + d t``.

        Returns ``w3``, ``w_perp``, ``L_abs`` and (comoving) ``alpha`` on ``t_s``.
        """
        t_s = np.asarray(t_s, float)
        c, d = p["j1_0"], p["j1_rate"]
        a, b = p["j3_0"], p["j3_rate"]
        j1, j3 = c + d * t_s, a + b * t_s
        w3_0, wp_0 = w0[2], math.hypot(w0[0], w0[1])
        if p["mass_flow"] == "paper":
            w3, wp = a * w3_0 / j3, c * wp_0 / j1
            return {"w3": w3, "w_perp": wp, "L_abs": np.hypot(j1 * wp, j3 * w3)}
        integral = (b / d) * t_s + (a - b * c / d) / d * np.log(j1 / c)
        alpha = math.atan2(w0[1], w0[0]) + w3_0 * (integral - t_s)
        return {"w3": np.full_like(t_s, w3_0), "w_perp": np.full_like(t_s, wp_0),
                "L_abs": np.hypot(j1 * wp_0, j3 * w3_0), "alpha": alpha}


# -- 2. the heavy symmetric top -------------------------------------------------------------------
class HeavyTop(Case):
    """A symmetric top on a fixed point at the origin: mass ``m`` [kg], mass centre at ``L`` [m] on
    the symmetry axis (body z), central moments ``(I1, I1, I3)`` [kg m^2], constant.

    Initial state: ``theta0`` [rad] from the vertical, axial rate ``w3`` [rad/s], precession rate
    ``rate_factor`` times the slow steady-precession rate of :meth:`steady_precession_rate`,
    nutation rate ``theta_dot0`` [rad/s].
    """

    name = "spatial-heavy-top"
    params = {"m": 1.0, "L": 0.1, "I1": 0.004, "I3": 0.006, "theta0": 0.6, "w3": 50.0,
              "rate_factor": 1.0, "theta_dot0": 0.0, "t_end": 2.0}
    param_info = {
        "m": ("kg", "mass"), "L": ("m", "fixed point to mass centre, along the symmetry axis"),
        "I1": ("kg m^2", "central transverse moment"), "I3": ("kg m^2", "axial moment"),
        "theta0": ("rad", "initial nutation angle from the vertical"),
        "w3": ("rad/s", "axial rate w_3 = psi' cos(theta) + phi'"),
        "rate_factor": ("", "initial precession rate / the slow steady-precession rate"),
        "theta_dot0": ("rad/s", "initial nutation rate"), "t_end": ("s", "end time of the run"),
    }
    state_params = ("theta0", "w3", "rate_factor", "theta_dot0", "t_end")
    t_end, h = 2.0, 0.001

    def build_model(self, p):
        m = Model(self.name)
        psi, th, ph = m.coordinates("psi theta phi")
        R = rot_z(psi) * rot_x(th) * rot_z(ph)
        m.add_body("top", p["m"], GROUND.frame(R).point((0, 0, p["L"])),
                   inertia=(p["I1"], p["I1"], p["I3"]), rotation=R)
        return m

    @staticmethod
    def steady_precession_rate(p) -> float:
        """The slow steady-precession rate ``Omega`` [rad/s] at ``theta0`` and ``w3``: the root of
        ``A cos(theta) Omega^2 - I3 w3 Omega + m g L = 0`` (``theta'' = 0`` in Lagrange's theta
        equation ``A theta'' = A psi'^2 s c - I3 w3 psi' s + m g L s``), ``A = I1 + m L^2`` the
        transverse moment about the fixed point."""
        A = p["I1"] + p["m"] * p["L"] ** 2
        c = math.cos(p["theta0"])
        b, mgl = p["I3"] * p["w3"], p["m"] * G_ACC * p["L"]
        disc = b * b - 4 * A * c * mgl
        if disc < 0:
            raise ValueError("no steady precession at this spin: spin faster")
        return (b - math.sqrt(disc)) / (2 * A * c)

    def initial_state(self, problem, p):
        psid = p["rate_factor"] * self.steady_precession_rate(p)
        phid = p["w3"] - psid * math.cos(p["theta0"])
        return [0.0, p["theta0"], 0.0], [psid, p["theta_dot0"], phid]

    @staticmethod
    def invariants(p, q, qd) -> dict:
        """Energy ``E = 1/2 w^T I_O w + m g L cos(theta)`` [J], ground vertical angular momentum
        ``L_z = e_z . R I_O w`` and axial ``L_3 = I3 w3`` [kg m^2/s] about the fixed point
        (``I_O = diag(I1 + m L^2, I1 + m L^2, I3)`` by the parallel-axis theorem)."""
        A = p["I1"] + p["m"] * p["L"] ** 2
        I_O = np.diag([A, A, p["I3"]])
        w = body_rates(q, qd)
        E = 0.5 * np.einsum("ni,ij,nj->n", w, I_O, w) + p["m"] * G_ACC * p["L"] * np.cos(q[:, 1])
        Lg = ground_momentum(q, qd, I_O)
        return {"E": E, "L_z": Lg[:, 2], "L_3": p["I3"] * w[:, 2]}


# -- 3. a free rigid body with a full time-varying inertia tensor -----------------------------------
#: the free body's data: mass law [kg], inertia entries (value, rate) as functions of t [kg m^2],
#: the point of the applied force in body axes [m]
FREE_MASS = (6.0, -0.8)
FREE_POINT = (0.2, 0.1, -0.15)


def _free_inertia_entries():
    """Entries of the free body's inertia tensor in body axes: a law, an expression in ``t``, a
    number; each as ``(harness entry, value(t), rate(t))``."""
    return {
        (0, 0): (Linear(4.0, -0.4), lambda s: 4.0 - 0.4 * s, lambda s: -0.4),
        (1, 1): (3.0 + sp.Rational(1, 5) * sp.sin(sp.Rational(13, 10) * t),
                 lambda s: 3.0 + 0.2 * math.sin(1.3 * s), lambda s: 0.26 * math.cos(1.3 * s)),
        (2, 2): (Linear(5.0, -0.3), lambda s: 5.0 - 0.3 * s, lambda s: -0.3),
        (0, 1): (Linear(0.4, -0.1), lambda s: 0.4 - 0.1 * s, lambda s: -0.1),
        (0, 2): (sp.Rational(3, 10) * sp.cos(sp.Rational(7, 10) * t),
                 lambda s: 0.3 * math.cos(0.7 * s), lambda s: -0.21 * math.sin(0.7 * s)),
        (1, 2): (-0.25, lambda s: -0.25, lambda s: 0.0),
    }


def free_inertia(t_s: float):
    """``(I_B, dI_B/dt)`` of the free body at ``t_s`` [s] (body-axes components)."""
    I, Id = np.zeros((3, 3)), np.zeros((3, 3))
    for (i, j), (_, val, rate) in _free_inertia_entries().items():
        I[i, j] = I[j, i] = val(t_s)
        Id[i, j] = Id[j, i] = rate(t_s)
    return I, Id


def free_body_model(mass_flow: str) -> Model:
    """The free body: coordinates ``x y z`` (mass centre, ground) and z-x-z angles ``psi theta
    phi``; gravity; a torque ``tau = (0.3 sin 2t, -0.2 cos(theta), 0.15 phi')`` [N m] (ground axes)
    and a force ``F = (0.5 sin t, -0.4 y', 2 cos(psi))`` [N] (ground axes) at the body point
    :data:`FREE_POINT`."""
    m = Model("spatial-free-body", mass_flow=mass_flow)
    x, y, z, psi, th, ph = m.coordinates("x y z psi theta phi")
    R = rot_z(psi) * rot_x(th) * rot_z(ph)
    entries = _free_inertia_entries()
    I = [[None] * 3 for _ in range(3)]
    for (i, j), (e, _, _) in entries.items():
        I[i][j] = I[j][i] = e
    body = GROUND.frame(R, (x, y, z))
    m.add_body("body", Linear(*FREE_MASS), (x, y, z), inertia=I, rotation=R)
    qd = dict(zip(("x", "y", "z", "psi", "theta", "phi"), m.velocities))
    m.add_torque("tau", "body", (sp.Rational(3, 10) * sp.sin(2 * t), -sp.Rational(1, 5) * sp.cos(th),
                                 sp.Rational(3, 20) * qd["phi"]))
    m.add_point_force("F", body.point(FREE_POINT),
                      (sp.sin(t) / 2, -sp.Rational(2, 5) * qd["y"], 2 * sp.cos(psi)))
    return m


def free_body_accelerations(t_s: float, q, qd, mass_flow: str) -> np.ndarray:
    """``q''`` of the free body by Newton's and Euler's equations, written by hand.

    Translation: ``m a = F_total - m' v`` (paper: ``d(m v)/dt = F``) or ``m a = F_total``
    (comoving), ``F_total = m g (0, 0, -1) + F``.  Rotation in body axes: ``I w' + w x I w + I' w = M``
    (paper) or ``I w' + w x I w = M`` (comoving) with ``M = R^T tau + b x (R^T F)``, ``b`` the force's
    point in body axes.  Angles: ``w = K(theta, phi) u``, ``u = [psi', theta', phi']``, so
    ``u' = K^{-1} (w' - K' u)``.
    """
    q, qd = np.asarray(q, float), np.asarray(qd, float)
    psi, th, ph = q[3:]
    v, u = qd[:3], qd[3:]
    m, md = FREE_MASS[0] + FREE_MASS[1] * t_s, FREE_MASS[1]
    R = rotation_zxz(psi, th, ph)
    F = np.array([0.5 * math.sin(t_s), -0.4 * v[1], 2.0 * math.cos(psi)])
    tau = np.array([0.3 * math.sin(2 * t_s), -0.2 * math.cos(th), 0.15 * u[2]])
    F_total = F + m * np.array([0.0, 0.0, -G_ACC])
    a = (F_total - (md * v if mass_flow == "paper" else 0.0)) / m
    I, Id = free_inertia(t_s)
    K = rate_matrix(th, ph)
    w = K @ u
    M_B = R.T @ tau + np.cross(np.array(FREE_POINT), R.T @ F)
    rhs = M_B - np.cross(w, I @ w) - (Id @ w if mass_flow == "paper" else 0.0)
    wd = np.linalg.solve(I, rhs)
    ud = np.linalg.solve(K, wd - rate_matrix_rate(th, ph, u[1], u[2]) @ u)
    return np.concatenate([a, ud])


# -- 4. a planar model with a point force and a torque (as_spatial's force lifting) ---------------
class PlanarForced(Case):
    """A planar cart (``x`` [m]) with a rod (angle ``theta`` [rad] from the downward vertical) whose
    bob drains; a point force ``(F_y, F_z) = (3 cos 2t, -2 x')`` [N] at the bob and a torque
    ``0.8 sin(t) - 0.5 theta'`` [N m] on the rod, the rod's inertia a law, the bob ``comoving``
    (the rest ``paper``).  No built-in case has point forces or torques: this one exercises their
    lifting by :func:`harness.spatial.as_spatial`."""

    name = "planar-forced"
    params = {"t_end": 3.0}
    param_info = {"t_end": ("s", "end time of the run")}
    t_end, h = 3.0, 0.005

    def build_model(self, p):
        m = Model(self.name)
        x, th = m.coordinates("x theta")
        xd, thd = m.velocities
        l = 1.2
        rod_c = (x + l / 2 * sp.sin(th), -l / 2 * sp.cos(th))
        bob = (x + l * sp.sin(th), -l * sp.cos(th))
        m.add_body("cart", 4.0, (x, 0))
        m.add_body("rod", Linear(2.0, -0.2), rod_c, inertia=Linear(0.24, -0.02), angle=th)
        m.add_body("bob", Linear(3.0, -0.4), bob, mass_flow="comoving")
        m.add_spring("rail", x, 50.0)
        m.add_point_force("push", bob, (3 * sp.cos(2 * t), -2 * xd))
        m.add_torque("motor", "rod", sp.Rational(4, 5) * sp.sin(t) - thd / 2)
        return m

    def initial_state(self, problem, p):
        return [0.1, 0.5], [0.0, -0.3]
