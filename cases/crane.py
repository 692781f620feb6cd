"""Case ``crane``: planar mobile crane on two unilateral outrigger pads, load of decreasing mass.

The specification is ``docs/cases/crane.md``; this module only *describes* the machine
(bodies, pads, prescribed jib angle, load law), the equations come from :mod:`harness.nielsen`.

Conventions (spec sections 1, 3): ground frame ``y`` right, ``z`` up, ground plane ``z = 0`` is the
potential-energy datum; ``q = [y, z, phi, gamma]``: ``y, z`` [m] displacement of the chassis mass
centre C1 from ``(0, d)``, ``phi`` [rad] chassis rotation (counter-clockwise), ``gamma`` [rad] the
absolute cord angle from the downward vertical (``gamma > 0`` swings the load to +y, away from the
crane).  The jib angle ``beta(t)`` [rad] is prescribed relative to the chassis.  Pad ``L`` sits at
body-1 ``y = b_L < 0`` (away from the load), pad ``R`` at ``b_R > 0``.

Pads: a vertical unilateral spring ``c_v`` on the compression ``u_i`` (in ``V``) with a damper
``d_v`` gated by it, and the horizontal spring-damper ``c_h, d_h`` on ``w_i`` as a non-conservative
force gated by the *vertical* contact (its stored energy would jump at a lift-off, so it is in ``f``
and its work enters ``Z``).

Parameters (``--set KEY=VALUE``): ``load`` = ``variable`` (``m4 = m4_0 - m4_rate t``, run V) or
``constant`` (run C); ``mass_flow`` = ``paper`` (``d(m v)/dt = F``) or ``comoving`` (``m dv/dt = F``);
``beta_deg`` (constant jib angle) or ``beta_law`` (a sympy expression in ``t`` giving the jib angle in
degrees, e.g. ``40+5*sin(2*t)``; empty = constant ``beta_deg``); ``gamma0_deg``; ``t_end``; the
physical data of spec section 2 (the cord length is ``h_cord``, so it does not collide with the step
size ``--h``).

Initial state (spec section 5): ``gamma(0) = gamma0``, all velocities zero, and ``(y0, z0, phi0)`` the
static equilibrium of bodies 1-3 on both pads under the held load's cord force
``S0 = m4(0) g cos gamma0`` at the jib tip, by Newton on the generalized residual.
"""
from __future__ import annotations

import math

import numpy as np
import sympy as sp

from harness.case import Case, InputError, SweepDefaults, register_case
from harness.damping import DampingSpec
from harness.derived import cached_function, source_tag
from harness.laws import Constant, Linear, Smooth
from harness.model import Model, t
from harness.nielsen import make_symbols, total_derivative

#: tip-over threshold of the chassis rotation [rad] (spec section 6)
PHI_TIP = 0.3
#: residual bound of the static equilibrium [N] (spec section 5)
STATIC_TOL = 1e-6


def _rot(a, Y, Z):
    """``R(a) (Y, Z)`` in the ground frame."""
    return (sp.cos(a) * Y - sp.sin(a) * Z, sp.sin(a) * Y + sp.cos(a) * Z)


def angle_law(p, key, who, what, example):
    """The parameter ``p[key]``, an angle in degrees as a sympy expression in ``t`` [s], as a
    :class:`Smooth` law in rad; None if it is empty.  Anything else than an expression in ``t``
    is refused (InputError naming ``who``, the angle ``what`` and an ``example``)."""
    text = p[key]
    if not text:
        return None
    try:
        expr = sp.sympify(text, locals={"t": t})
    except (sp.SympifyError, SyntaxError, TypeError):
        raise InputError(f"{who}: {key}={text!r} is not a sympy expression in t ({what} in deg, "
                         f"e.g. {example!r})") from None
    if expr.free_symbols - {t}:
        raise InputError(f"{who}: {key}={text!r} may only use the time t, not "
                         f"{sorted(map(str, expr.free_symbols - {t}))}")
    return Smooth(expr * sp.pi / 180, t, label=f"{key.split('_')[0]} = {text} deg")


def kinematics(q, beta, p):
    """Ground-frame points of spec section 3 as sympy pairs, for ``q = (y, z, phi, gamma)``.

    Returns a dict with ``r1, r2, rA, r3, rB, r4, e_r`` and the pads ``P_L, P_R``, and the pad
    compressions ``u_L, u_R`` and horizontal displacements ``w_L, w_R`` [m].
    """
    y, z, phi, gamma = q
    d = p["d"]
    r1 = (y, d + z)

    def body1(Y, Z):
        dy, dz = _rot(phi, Y, Z)
        return (r1[0] + dy, r1[1] + dz)

    r2 = body1(0, p["c2_z"])
    rA = body1(p["a_y"], p["a_z"])
    e3 = (sp.cos(phi + beta), sp.sin(phi + beta))
    r3 = (rA[0] + p["s3"] * e3[0], rA[1] + p["s3"] * e3[1])
    rB = (rA[0] + p["e"] * e3[0], rA[1] + p["e"] * e3[1])
    e_r = (sp.sin(gamma), -sp.cos(gamma))
    r4 = (rB[0] + p["h_cord"] * e_r[0], rB[1] + p["h_cord"] * e_r[1])
    out = dict(r1=r1, r2=r2, rA=rA, r3=r3, rB=rB, r4=r4, e_r=e_r)
    for pad, b in (("L", p["b_L"]), ("R", p["b_R"])):
        P = body1(b, -d)
        out["P_" + pad] = P
        out["u_" + pad] = -P[1]
        out["w_" + pad] = P[0] - b
    return out


@register_case
class Crane(Case):
    name = "crane"
    description = ("mobile crane on unilateral outrigger pads, prescribed jib angle, load of mass "
                   "3500 - 350 t on a cord (load=variable|constant, mass_flow=paper|comoving)")
    params = {
        "load": "variable", "mass_flow": "paper", "beta_deg": 40.0, "beta_law": "",
        "gamma0_deg": -20.0, "t_end": 8.0,
        "m1": 10000.0, "j1": 5.5e4, "m2": 6000.0, "j2": 1.0e4, "m3": 2000.0, "j3": 3.3e4,
        "m4_0": 3500.0, "m4_rate": 350.0,
        "d": 1.2, "b_L": -2.6, "b_R": 2.6, "c2_z": 1.0, "a_y": 1.0, "a_z": 1.5,
        "s3": 6.0, "e": 14.0, "h_cord": 7.0,
        "c_v": 2.0e7, "d_v": 2.0e4, "c_h": 1.0e7, "d_h": 2.0e4,
    }
    choices = {"load": ("variable", "constant"), "mass_flow": ("paper", "comoving")}
    param_info = {
        "load": ("", "variable | constant: the load's mass law (variable: m4 = m4_0 - m4_rate t, "
                     "run V; constant: m4 = m4_0, run C)"),
        "mass_flow": ("", "paper | comoving: the load's mass-flow law (paper: d(m4 v4)/dt = F, the "
                          "shed mass leaves at rest; comoving: m4 dv4/dt = F)"),
        "beta_deg": ("deg", "constant jib angle beta from the chassis y axis, counter-clockwise "
                            "(used when beta_law is empty)"),
        "beta_law": ("deg", "jib angle beta(t) as a sympy expression in t [s], e.g. 40+5*sin(2*t); "
                            "empty: constant beta_deg"),
        "gamma0_deg": ("deg", "initial cord angle from the downward vertical, counter-clockwise "
                              "(< 0: load towards the crane)"),
        "t_end": ("s", "end time of the run"),
        "m1": ("kg", "chassis mass (body 1)"),
        "j1": ("kg m^2", "chassis central moment of inertia"),
        "m2": ("kg", "superstructure mass (body 2, rigid on the chassis)"),
        "j2": ("kg m^2", "superstructure central moment of inertia"),
        "m3": ("kg", "jib mass (body 3)"),
        "j3": ("kg m^2", "jib central moment of inertia"),
        "m4_0": ("kg", "load mass at t = 0 (load=constant: throughout)"),
        "m4_rate": ("kg/s", "load mass loss rate, m4' = -m4_rate (load=variable only)"),
        "d": ("m", "height of the chassis mass centre C1 above ground at q = 0 (pads at body-1 z = -d)"),
        "b_L": ("m", "body-1 y of the left pad L (< 0, away from the load)"),
        "b_R": ("m", "body-1 y of the right pad R (> 0, load side)"),
        "c2_z": ("m", "body-1 z of the superstructure mass centre C2 (C2 = (0, c2_z))"),
        "a_y": ("m", "body-1 y of the jib hinge A"),
        "a_z": ("m", "body-1 z of the jib hinge A"),
        "s3": ("m", "distance of the jib mass centre C3 from the hinge A along the jib"),
        "e": ("m", "jib length, hinge A to tip B"),
        "h_cord": ("m", "cord length, jib tip B to the load"),
        "c_v": ("N/m", "vertical stiffness of each outrigger pad (unilateral: acts only in compression)"),
        "d_v": ("N s/m", "vertical damping coefficient of each pad (acts while the pad is in contact)"),
        "c_h": ("N/m", "horizontal stiffness of each pad (acts while the pad is in vertical contact)"),
        "d_h": ("N s/m", "horizontal damping coefficient of each pad (acts while the pad is in "
                         "vertical contact)"),
    }
    state_params = ("gamma0_deg", "t_end")
    order = 30
    sweep = SweepDefaults(
        solvers=("rk4", "newmark-avg", "hht", "DOP853", "cvode-bdf", "ida"),
        hs=(0.03, 0.02, 0.01, 0.005, 0.0025),
        tols=(1e-6, 1e-8, 1e-10),
        damping=DampingSpec("y", window=(0.0, 0.5), detrend=2, method="peak"))
    report = dict(
        title="Mobile crane on unilateral outrigger pads, load of decreasing mass",
        params={"load": "variable"}, h_good=0.005, h_bad=0.03,
        units={"y": "m", "z": "m", "phi": "rad", "gamma": "rad"},
        points=("rB", "P_L", "P_R"), pads=("P_L", "P_R"),
        response_window=(1.6, 3.0),
        response_what="the base vibration excited by the lift-off cluster of pad L (base modes "
                      "3.6-8.0 Hz)",
        chains=[["P_L", "chassis", "P_R"], ["chassis", "superstructure", "jib", "rB", "load"]],
        zoom=dict(params={"load": "variable"}, h=0.005, window=(1.6, 2.2), events=True,
                  what="the contact switches of pad L (lift-off cluster, spec: 1.70-2.09 s)"),
        # the crane's own figures (cases/crane_report.py) and the tight runs they compare
        sections=[("Crane: forces, lift-off, trajectories, mass contrast",
                   "cases.crane_report:crane_blocks")],
        variants=[("variable m4, paper (d(m v)/dt = F)", {"load": "variable"}, "tab:blue"),
                  ("variable m4, comoving (m dv/dt = F)", {"load": "variable", "mass_flow": "comoving"},
                   "tab:purple"),
                  ("constant m4 = 3500 kg", {"load": "constant"}, "tab:red")],
        switch_timing=True,
    )
    t_end = 8.0
    h = 0.01

    def check_params(self, p):
        for key in ("m1", "j1", "m2", "j2", "m3", "j3", "m4_0", "d", "e", "h_cord", "c_v", "c_h"):
            if p[key] <= 0:
                raise InputError(f"crane: {key}={p[key]:g} {self.param_unit(key)} must be > 0")
        for key in ("d_v", "d_h", "s3"):
            if p[key] < 0:
                raise InputError(f"crane: {key}={p[key]:g} {self.param_unit(key)} must be >= 0")
        if not p["b_L"] < 0 < p["b_R"]:
            raise InputError(f"crane: pads need b_L < 0 < b_R, got b_L={p['b_L']:g}, "
                             f"b_R={p['b_R']:g} m")
        angle_law(p, "beta_law", "crane", "jib angle", "40+5*sin(2*t)")

    # -- model ---------------------------------------------------------------------------------
    def beta_law(self, p):
        """The prescribed jib angle ``beta(t)`` [rad] as a time law."""
        return (angle_law(p, "beta_law", "crane", "jib angle", "40+5*sin(2*t)")
                or Constant(math.radians(p["beta_deg"])))

    def mass_law(self, p):
        """The load mass ``m4(t)`` [kg]."""
        if p["load"] == "constant":
            return Constant(p["m4_0"])
        return Linear(p["m4_0"], -p["m4_rate"])

    def build_model(self, p):
        m = Model("crane", mass_flow=p["mass_flow"])
        y, z, phi, gamma = q = m.coordinates("y z phi gamma")
        beta = m.prescribed("beta", self.beta_law(p))
        k = kinematics(q, beta, p)
        m.add_body("chassis", p["m1"], k["r1"], inertia=p["j1"], angle=phi)
        m.add_body("superstructure", p["m2"], k["r2"], inertia=p["j2"], angle=phi)
        m.add_body("jib", p["m3"], k["r3"], inertia=p["j3"], angle=phi + beta)
        m.add_body("load", self.mass_law(p), k["r4"])
        for pad in ("L", "R"):
            m.add_spring(pad, k["u_" + pad], p["c_v"], unilateral=True)
            m.add_damper("dv_" + pad, k["u_" + pad], p["d_v"], gate=pad)
            m.add_force_element("h_" + pad, k["w_" + pad], p["c_h"], p["d_h"], gate=pad)
        m.stop_when("tip_ccw", phi - PHI_TIP, "tipped")
        m.stop_when("tip_cw", -phi - PHI_TIP, "tipped")
        self._add_outputs(m, k, p)
        return m

    def _add_outputs(self, m, k, p):
        """Spec section 7 outputs, written from the kinematics (not from the equations)."""
        S = make_symbols(m)
        J = dict(zip((c.name for c in m.contacts), S.J))
        g = m.g
        i4 = [ls.name for ls in m.laws].index("m_load")
        m4, m4_dot = S.law[i4], S.law_d[i4]
        gamma, gamma_dot = S.q[3], S.qd[3]
        e_r = k["e_r"]
        vB = [total_derivative(c, S) for c in k["rB"]]
        aB = [total_derivative(c, S) for c in vB]
        dot = lambda a, b: a[0] * b[0] + a[1] * b[1]   # noqa: E731
        S_cord = m4 * (g * sp.cos(gamma) + p["h_cord"] * gamma_dot**2 - dot(aB, e_r))
        if p["mass_flow"] == "paper":
            S_cord -= m4_dot * dot(vB, e_r)           # d(m4 v4)/dt = F: the shed mass leaves at rest
        m.add_output("S", S_cord)
        m.add_output("S_g", m4 * g * sp.cos(gamma))
        Q = 0
        for pad in ("L", "R"):
            u, w = k["u_" + pad], k["w_" + pad]
            R = J[pad] * (p["c_v"] * u + p["d_v"] * total_derivative(u, S))
            H = -J[pad] * (p["c_h"] * w + p["d_h"] * total_derivative(w, S))
            m.add_output("R_" + pad, R)
            m.add_output("H_" + pad, H)
            Q += H
        m.add_output("Q", Q)
        m.add_output("m4", m4)
        m.add_output("m4_dot", m4_dot)
        for pad in ("L", "R"):
            m.add_output("u_" + pad, k["u_" + pad])
        for pt in ("r1", "r2", "r3", "rB", "r4", "P_L", "P_R"):
            m.add_output(pt + "_y", k[pt][0])
            m.add_output(pt + "_z", k[pt][1])
        # total linear momentum of the four bodies [N s] (for the momentum-balance check)
        Py = Pz = 0
        for b in m.bodies:
            Py += b.mass * total_derivative(b.position[0], S)
            Pz += b.mass * total_derivative(b.position[1], S)
        m.add_output("P_y", Py)
        m.add_output("P_z", Pz)
        m.add_output("v4_y", total_derivative(k["r4"][0], S))
        m.add_output("v4_z", total_derivative(k["r4"][1], S))

    # -- initial state -------------------------------------------------------------------------
    def initial_state(self, problem, p):
        q0 = static_equilibrium(problem, p)
        return q0, np.zeros(4)

    def default_t_end(self, p):
        return float(p["t_end"])


def cord_static_functions(problem, free, held, load="load"):
    """Compiled ``(residual, jacobian)`` of the chassis' static balance under a held cord, cached.

    ``residual(q_free, q_held, F, laws, t)`` for each free coordinate ``k`` (indices ``free``):
    ``-d(V_g + V_s)/dq_k + f_k(q, 0) + F . d r_load/dq_k`` with every pad closed, ``V_g`` without
    the load and ``F`` [N] the held cord's force on the machine at the jib tip (ground axes).  The
    coordinates ``held`` (the cord angles, indices) are fixed; ``d r_load/dq_k = d r_B/dq_k`` for the
    chassis coordinates because the cord's direction depends on its own angles only.  Planar
    (``crane``) and spatial (``crane3d``) cranes share it.
    """
    key = ("crane_static", tuple(free), tuple(held))
    cached = problem.memo.get(key)
    if cached is not None:
        return cached
    model, eq = problem.model, problem.eq
    S = eq.S
    qf = [S.q[k] for k in free]
    qh = [S.q[k] for k in held]
    F = sp.symbols(f"F0:{model.dimension}", real=True)

    def build():
        vert = model.dimension - 1
        Vg = sum((b.mass * model.g * (b.position[vert] - model.datum)
                  for b in model.bodies if b.name != load), sp.S.Zero)
        V = Vg + eq.en.V_s
        rest = {v: 0 for v in S.qd}
        rest.update({J: 1 for J in S.J})
        body = next(b for b in model.bodies if b.name == load)
        res = []
        for k, qk in zip(free, qf):
            cord = sum((Fj * sp.diff(rj, qk) for Fj, rj in zip(F, body.position)), sp.S.Zero)
            res.append(sp.sympify(-sp.diff(V, qk) + eq.en.f[k] + cord).xreplace(rest))
        return [res, [[sp.diff(r, x) for x in qf] for r in res]]

    # generated once per machine: the derivatives took 0.4 s a parameter set, each report
    both = cached_function(problem, f"crane static {key} {load} {source_tag(cord_static_functions)}",
                           (qf, qh, F, S.laws_all, S.t), build)

    def fr(*args):
        return both(*args)[0]

    def fj(*args):
        return both(*args)[1]

    problem.memo[key] = (fr, fj)
    return fr, fj


def held_static_equilibrium(problem, free, held, q_held, F, tol=STATIC_TOL, max_iter=50,
                            who="crane"):
    """The free coordinates ``free`` of the static balance under the held cord force ``F`` [N], by
    Newton from 0 to a residual below ``tol`` [N]; refused (InputError) if it does not converge or
    a pad is open.  Returns the full ``q`` with ``q_held`` at ``held``."""
    fr, fj = cord_static_functions(problem, free, held)
    lv = problem.law_values(0.0)
    x = np.zeros(len(free))
    for _ in range(max_iter):
        r = np.array(fr(x, q_held, F, lv, 0.0), float)
        if np.max(np.abs(r)) < tol:
            break
        x = x - np.linalg.solve(np.array(fj(x, q_held, F, lv, 0.0), float), r)
    else:
        raise InputError(f"{who}: static equilibrium not found (residual {np.max(np.abs(r)):.3g} N "
                         f"after {max_iter} Newton steps); check the pad stiffnesses and the load")
    q = np.zeros(problem.n)
    q[list(free)] = x
    q[list(held)] = q_held
    u = problem.gaps(0.0, list(q) + [0.0] * (problem.n + 2))
    if min(u) <= 0:
        pads = ", ".join(f"{c} {v:.3g} m" for c, v in zip(problem.contact_names, u))
        raise InputError(f"{who}: the static state lifts a pad (compressions {pads}): the load "
                         f"moment is too large for the pads' spacing")
    return q


def static_equilibrium(problem, p, tol=STATIC_TOL, max_iter=50):
    """``(y0, z0, phi0, gamma0)`` of spec section 5 by Newton from ``q = 0``; residual < ``tol`` N."""
    gamma0 = math.radians(p["gamma0_deg"])
    m4_0 = next(ls for ls in problem.model.laws if ls.name == "m_load").law.value(0.0)
    S0 = m4_0 * problem.model.g * math.cos(gamma0)
    F = (S0 * math.sin(gamma0), -S0 * math.cos(gamma0))
    return held_static_equilibrium(problem, (0, 1, 2), (3,), [gamma0], F, tol, max_iter)


def linearised_frequencies(problem, q0, t0=0.0, with_dM=False):
    """Natural frequencies [Hz] of the EOM linearised at ``(q0, q' = 0)``, both pads closed.

    Spec section 9: ``K = -dr/dq`` (``r`` the right-hand side of ``M q'' = r``), frequencies
    ``sqrt(eig(M^-1 K))/(2 pi)``, sorted.  ``with_dM=True`` also keeps the term ``d(M a)/dq`` of the
    state's acceleration (``a`` is not zero: ``gamma'' = 0.479 rad/s^2``), i.e. ``K = -(dr/dq -
    d(M a)/dq)``, the full linearisation of ``M^-1 r``; it moves the pendulum and first base mode in
    the 4th digit (0.1822 and 3.613 Hz instead of 0.1823 and 3.612 Hz).
    """
    n = problem.n
    y = np.concatenate([q0, np.zeros(n), [0.0, 0.0]])
    lv = problem.law_values(t0)
    J = [1.0] * len(problem.contact_names)
    a, _, _ = problem.accel(t0, y, lv, J)
    M, dr_dq, _, dMa_dq = problem.second_order_jacobians(t0, q0, np.zeros(n), a, lv, J)
    K = -(dr_dq - dMa_dq) if with_dM else -dr_dq
    lam = np.linalg.eigvals(np.linalg.solve(M, K))
    return np.sort(np.sqrt(np.abs(lam.real)) / (2 * math.pi))
