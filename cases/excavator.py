"""Case ``excavator``: a planar 20 t hydraulic excavator on two elastic track pads (the paper's Fig. 2).

The specification is ``docs/cases/excavator.md``; every number here comes from it.  Free coordinates
``q = [y, z, phi]``: displacement of the mass centre of the undercarriage (body 1) from ``(0, H1)``
[m] and its rotation [rad, counter-clockwise positive].  Prescribed coordinates ``beta`` (boom relative
to body 1), ``gamma`` (arm relative to boom), ``eta`` (bucket relative to arm) [rad].  The loaded
bucket's mass ``m5 = 600 + mL(t)`` [kg], ``j5 = 150 + 0.35^2 mL(t)`` [kg m^2]; its mass centre is
fixed in the bucket (the load sits at it), and the shed load leaves at rest (``d(m5 v5)/dt = F``).

Ground: rear pad ``P1`` and front pad ``P2`` on body 1, each a vertical unilateral spring
(``c_z``, compression ``u_z = -z_P`` positive), a shear spring (``c_y``, ``u_y = y_P - y_P0``) and a
vertical viscous damper (``d_z``); shear spring and damper act only while their pad is in contact.
With ``shear=V`` (the spec's form, used by the examples) the shear springs are in ``V``; with
``shear=f`` they are gated force elements whose work enters ``Z``, so that ``C`` stays continuous
when a deformed pad opens (method.md): use it for any variant in which a pad can lift off.

Variants: ``example=A`` (boom at constant rate 0.2 rad/s, constant load) and ``example=B`` (trapezoidal
boom-rate profile with ``beta''`` jumps at 0, 2, 3, 5 s, load discharged in ``[3.5, 4.5)`` s).
``boom_scale`` multiplies the boom's rate law (1 = the spec); a large value (e.g. ``example=B
boom_scale=8``) makes the rear pad lift off, the test of the contact events.  ``datum`` [m] is the
height of the potential-energy datum (the spec's ``delta_E`` values are for ``datum = 0``, ground).

Initial state: the static equilibrium ``dV/dq = 0`` at ``t = 0`` (both pads closed, prescribed
angles frozen at ``p(0)``), found by Newton from ``q = (0, -0.01, 0)``; ``q'(0) = 0``.
"""
from __future__ import annotations

import math

import numpy as np
import sympy as sp

from harness.case import Case, InputError, SweepDefaults, register_case
from harness.damping import DampingSpec
from harness.derived import cached_function, source_tag
from harness.laws import Constant, Linear, PiecewiseLinear, Trapezoidal
from harness.model import Ejection, Model

#: geometry [m] (spec table "Bodies and coordinates")
H1 = 0.50
A_HINGE = (0.50, 1.45)      # boom foot in the body-1 frame
R2 = (-0.70, 1.00)          # superstructure mass centre in the body-1 frame
L_AB, L_BC = 5.70, 2.90     # boom and arm lengths
S3, S4, S5 = 2.60, 1.10, 0.70   # mass-centre distances along the boom, arm, bucket axes
PAD_A = 1.80                # half distance of the pads
#: masses [kg] and central inertias [kg m^2] of bodies 1-4, the empty bucket, the load's radius of gyration
M1, J1, M2, J2, M3, J3, M4, J4 = 8000.0, 14000.0, 8000.0, 16000.0, 1800.0, 5000.0, 900.0, 650.0
M5_EMPTY, J5_EMPTY, R_GYR_LOAD = 600.0, 150.0, 0.35
#: initial prescribed angles [rad]
BETA0, GAMMA0, ETA0 = -0.10, -1.40, -1.00


def rot(a, v):
    """``R(a) v`` for a body-frame vector ``v = (u, w)`` (``u`` along the body axis)."""
    c, s = sp.cos(a), sp.sin(a)
    return (c * v[0] - s * v[1], s * v[0] + c * v[1])


def _add(p, d):
    return (p[0] + d[0], p[1] + d[1])


def boom_law(example: str, scale: float = 1.0):
    """The boom angle ``beta(t)`` [rad] of example A or B, its rate multiplied by ``scale``."""
    if example == "A":
        return Linear(BETA0, 0.2 * scale)
    a = scale * math.pi / 16
    return Trapezoidal(BETA0, [0.0, 2.0, 3.0, 5.0], [a, 0.0, -a, 0.0])


def load_law(example: str, mL: float):
    """The bucket load ``mL(t)`` [kg]: constant in A; discharged linearly in ``[3.5, 4.5)`` s in B."""
    if example == "A":
        return Constant(mL)
    return PiecewiseLinear([3.5, 4.5], [mL, 0.0])


@register_case
class Excavator(Case):
    name = "excavator"
    description = ("20 t excavator on two elastic track pads, boom/arm/bucket prescribed, loaded bucket "
                   "(example=A ramp, example=B trapezoid + discharge)")
    params = {"example": "A", "t_end": 6.0, "mL": 1400.0, "c_z": 1.0e7, "c_y": 3.0e7, "d_z": 1.0e4,
              "boom_scale": 1.0, "datum": 0.0, "shear": "V", "discharge": "paper",
              "exit_velocity": 0.0, "exit_angle": -90.0}
    choices = {"example": ("A", "B"), "shear": ("V", "f"), "discharge": ("paper", "comoving", "ejection")}
    param_info = {
        "example": ("", "A | B: the excitation (A: boom rate 0.2 rad/s, constant load; B: trapezoidal "
                        "boom-rate profile, load discharged in [3.5, 4.5) s)"),
        "t_end": ("s", "end time of the run"),
        "mL": ("kg", "load in the bucket at t = 0 (A: constant; B: discharged linearly to 0 over "
                     "[3.5, 4.5) s)"),
        "c_z": ("N/m", "vertical stiffness of each track pad (unilateral: acts only in compression)"),
        "c_y": ("N/m", "horizontal (shear) stiffness of each track pad (acts while the pad is in contact)"),
        "d_z": ("N s/m", "vertical damping coefficient of each track pad (acts while the pad is in contact)"),
        "boom_scale": ("", "factor on the boom's rate law (1 = the spec; e.g. 8 in B lifts the rear pad)"),
        "datum": ("m", "height of the potential-energy datum above ground (C does not depend on it, "
                       "delta_E does)"),
        "shear": ("", "V | f: the pads' shear springs in V (the spec's form) or as gated forces in f "
                      "(C continuous when a pad opens)"),
        "discharge": ("", "paper | comoving | ejection: the emptied load ends at rest (the spec), "
                          "leaves with the bucket's velocity, or is thrown out at exit_velocity"),
        "exit_velocity": ("m/s", "discharge=ejection: speed of the load leaving the bucket, relative "
                                 "to it, at its mass centre"),
        "exit_angle": ("deg", "discharge=ejection: direction of the leaving load in the bucket's "
                              "axes, counter-clockwise from the bucket's axis (C towards its mass "
                              "centre); -90: square to it, away from the arm's side"),
    }
    state_params = ("t_end",)
    order = 40
    sweep = SweepDefaults(
        solvers=("rk4", "newmark-avg", "hht", "genalpha", "DOP853", "cvode-bdf", "ida"),
        hs=(0.03, 0.02, 0.01, 0.005, 0.0025),
        tols=(1e-6, 1e-8, 1e-10),
        damping=lambda p: DampingSpec("y", window=(0.5, 1.5) if p["example"] == "A" else (5.0, 6.0),
                                      detrend=2, method="peak"))
    report = dict(
        title="Hydraulic excavator on elastic track pads",
        params={"example": "A"}, h_good=0.005, h_bad=0.03,
        units={"y": "m", "z": "m", "phi": "rad"},
        points=("P1", "P2", "A", "B", "C"), pads=("P1", "P2"),
        response_window=(0.5, 1.5),
        response_what="the base ripple excited by the moving front (spec: its 8.9 Hz horizontal "
                      "component decays by RK4's |R| = 0.89 per step at h = 0.03 s)",
        chains=[["undercarriage", "A", "boom", "B", "arm", "C", "bucket"],
                ["undercarriage", "superstructure"]],
        zoom=dict(params={"example": "B"}, h=0.005, window=(1.5, 5.5), aware=True,
                  what="excavator B: breakpoints 2, 3, 3.5, 4.5, 5 s (jumps of beta'' and m5')"),
    )
    t_end = 6.0
    h = 0.005

    def check_params(self, p):
        for key in ("c_z", "c_y"):
            if p[key] <= 0:
                raise InputError(f"excavator: {key}={p[key]:g} N/m must be > 0")
        if p["d_z"] < 0:
            raise InputError(f"excavator: d_z={p['d_z']:g} N s/m must be >= 0")
        if p["mL"] < 0:
            raise InputError(f"excavator: mL={p['mL']:g} kg must be >= 0")
        if p["exit_velocity"] < 0:
            raise InputError(f"excavator: exit_velocity={p['exit_velocity']:g} m/s must be >= 0 "
                             f"(its direction is exit_angle)")
        if p["exit_velocity"] != 0 and p["discharge"] != "ejection":
            raise InputError(f"excavator: exit_velocity={p['exit_velocity']:g} m/s applies to "
                             f"discharge=ejection, not discharge={p['discharge']}")

    # -- model ---------------------------------------------------------------------------------
    @staticmethod
    def discharge_law(p):
        """The bucket's mass-flow law: None (the model's, the spec's ``paper``), ``comoving``, or the
        load thrown out at ``exit_velocity`` in direction ``exit_angle`` (bucket axes)."""
        if p["discharge"] == "paper":
            return None
        if p["discharge"] == "comoving":
            return "comoving"
        a = math.radians(p["exit_angle"])
        v = p["exit_velocity"]
        return Ejection((v * math.cos(a), v * math.sin(a)))

    def build_model(self, p):
        m = Model(f"excavator-{p['example']}", datum=p["datum"])
        y, z, phi = m.coordinates("y z phi")
        beta = m.prescribed("beta", boom_law(p["example"], p["boom_scale"]))
        gamma = m.prescribed("gamma", Constant(GAMMA0))
        eta = m.prescribed("eta", Constant(ETA0))
        mL = m.law("mL", load_law(p["example"], p["mL"]))

        O1 = (y, H1 + z)
        th3 = phi + beta
        th4 = th3 + gamma
        th5 = th4 + eta
        A = _add(O1, rot(phi, A_HINGE))
        B = _add(A, rot(th3, (L_AB, 0)))
        C = _add(B, rot(th4, (L_BC, 0)))
        r = {1: O1, 2: _add(O1, rot(phi, R2)), 3: _add(A, rot(th3, (S3, 0))),
             4: _add(B, rot(th4, (S4, 0))), 5: _add(C, rot(th5, (S5, 0)))}
        m5 = M5_EMPTY + mL
        j5 = J5_EMPTY + R_GYR_LOAD**2 * mL
        m.add_body("undercarriage", M1, r[1], J1, phi)
        m.add_body("superstructure", M2, r[2], J2, phi)
        m.add_body("boom", M3, r[3], J3, th3)
        m.add_body("arm", M4, r[4], J4, th4)
        m.add_body("bucket", m5, r[5], j5, th5, mass_flow=self.discharge_law(p))

        for i, (pad, sgn) in enumerate((("rear", -1), ("front", +1)), start=1):
            P = _add(O1, rot(phi, (sgn * PAD_A, -H1)))
            uz = -P[1]
            uy = P[0] - sgn * PAD_A
            zname = f"pad_{pad}_z"
            m.add_spring(zname, uz, p["c_z"], unilateral=True)
            if p["shear"] == "V":
                m.add_spring(f"pad_{pad}_y", uy, p["c_y"], gate=zname)
            else:
                m.add_force_element(f"pad_{pad}_y", uy, stiffness=p["c_y"], gate=zname)
            m.add_damper(f"pad_{pad}_d", uz, p["d_z"], gate=zname)
            J = sp.Symbol("J_" + zname, real=True)
            uz_dot = sum(sp.diff(uz, qi) * qd for qi, qd in zip(m.q, m.qd))
            m.add_output(f"u_z_{pad}", uz)
            m.add_output(f"u_y_{pad}", uy)
            m.add_output(f"F_z_{pad}", J * p["c_z"] * uz)            # spring force on the machine [N]
            m.add_output(f"F_d_{pad}", J * p["d_z"] * uz_dot)        # damper force on the machine [N]
            m.add_output(f"F_y_{pad}", -J * p["c_y"] * uy)           # shear force on the machine [N]
            m.add_output(f"J_{pad}", J)
            m.add_output(f"P{i}_y", P[0])   # pad point [m] (the report's schematic draws it)
            m.add_output(f"P{i}_z", P[1])
        for nm, pt in (("A", A), ("B", B), ("C", C)):
            m.add_output(f"{nm}_y", pt[0])
            m.add_output(f"{nm}_z", pt[1])
        for k, rk in r.items():
            m.add_output(f"r{k}_y", rk[0])
            m.add_output(f"r{k}_z", rk[1])
        masses = [M1, M2, M3, M4, m5]
        mtot = sum(masses)
        m.add_output("z_G", sum(mk * rk[1] for mk, rk in zip(masses, r.values())) / mtot)
        m.add_output("m5", m5)
        m.add_output("j5", j5)
        m.add_output("beta", beta)
        m.add_output("gamma", gamma)
        m.add_output("eta", eta)
        m.add_output("beta_rate", sp.Symbol("beta_dot", real=True))
        m.add_output("beta_acc", sp.Symbol("beta_ddot", real=True))
        return m

    # -- initial state -------------------------------------------------------------------------
    def initial_state(self, problem, p):
        qs = static_equilibrium(problem)
        return qs, np.zeros(3)


def _static_functions(problem):
    """``(grad V, Hess V)(q, lv, J)`` of the static potential, compiled once per problem.

    The static potential is ``V`` plus ``1/2 k u^2`` of every (gated) force element: at rest the
    shear springs of ``shear=f`` load the pads exactly as they do in ``V`` with ``shear=V``.
    """
    fns = problem.memo.get("excavator_static")
    if fns is None:
        S = problem.eq.S

        def build():
            # the static load of the force elements' springs (shear=f) acts as a potential at rest
            Jof = {c.name: J for c, J in zip(problem.model.contacts, S.J)}
            V = problem.eq.en.V + sum((sp.Rational(1, 2) * e.stiffness * e.deformation**2
                                       * (Jof[e.gate] if e.gate else 1)
                                       for e in problem.model.force_elements), sp.S.Zero)
            grad = [sp.diff(V, qi) for qi in S.q]
            return [grad, [[sp.diff(gi, qj) for qj in S.q] for gi in grad]]

        # generated once per machine: the derivatives took seconds for excavator3d, each report
        both = cached_function(problem, f"excavator static {source_tag(_static_functions)}",
                               (S.q, S.laws_all, S.J), build)
        fns = (lambda q, lv, J: both(q, lv, J)[0], lambda q, lv, J: both(q, lv, J)[1])
        problem.memo["excavator_static"] = fns
    return fns


def static_equilibrium(problem, q_start=(0.0, -0.01, 0.0), t0: float = 0.0, tol: float = 1e-13):
    """Newton on ``dV/dq = 0`` at ``t0`` with both pads closed and the laws frozen at ``t0``.

    Returns ``q_s`` [m, m, rad].  Raises :class:`harness.case.InputError` if Newton does not converge
    or a pad is open at the result (no two-pad equilibrium for these parameters).
    """
    grad, hess = _static_functions(problem)
    lv = problem.law_values(t0)
    J = [1.0] * len(problem.contact_names)
    q = np.array(q_start, float)
    for _ in range(50):
        g = np.array(grad(q, lv, J), float)
        dq = np.linalg.solve(np.array(hess(q, lv, J), float), -g)
        q += dq
        if np.max(np.abs(dq)) < tol:
            break
    else:
        raise InputError("excavator: Newton for the static equilibrium did not converge; "
                         "check c_z, c_y and mL")
    u = problem.gaps(t0, list(q) + [0.0] * problem.n, lv)
    if min(u) <= 0:
        pads = ", ".join(f"{v:.3g}" for v in u)
        raise InputError(f"{problem.model.name.split('-')[0]}: a pad is open in the static "
                         f"equilibrium (u_z = {pads} m); reduce mL or the reach")
    return q


def linearized_modes(problem, q_s, t0: float = 0.0):
    """Undamped natural frequencies [Hz] and mode shapes of the base at ``q_s``.

    ``M = d2T/dq'2`` and ``K = d2V/dq2`` at ``q_s``, prescribed angles frozen at ``p(t0)``, both pads
    closed.  Returns ``(f, modes)``, frequencies ascending, modes as columns.
    """
    from scipy.linalg import eigh

    _, hess = _static_functions(problem)
    lv = problem.law_values(t0)
    J = [1.0] * len(problem.contact_names)
    K = np.array(hess(q_s, lv, J), float)
    Mm, _ = problem.mass_matrix_and_rhs(t0, q_s, np.zeros(3), lv, J)
    w2, modes = eigh(K, Mm)
    return np.sqrt(w2) / (2 * math.pi), modes


#: the spec's windows of the y-amplitude ratio [s]
AMPLITUDE_WINDOWS = {"A": (0.5, 1.5), "B": (5.0, 6.0)}


def ripple_amplitude(t, y, window):
    """``max |y - quadratic least-squares fit|`` of the samples with ``t`` in ``window`` (closed) [m].

    The quadratic removes the slow quasi-static drift of the base; what is left is the vibration
    ripple whose algorithmic damping the spec's amplitude ratio measures.
    """
    t = np.asarray(t, float)
    y = np.asarray(y, float)
    sel = (t >= window[0] - 1e-9) & (t <= window[1] + 1e-9)
    ts, ys = t[sel], y[sel]
    coef = np.polyfit(ts - ts.mean(), ys, 2)
    return float(np.max(np.abs(ys - np.polyval(coef, ts - ts.mean()))))


def amplitude_ratio(run, reference, window):
    """Ripple amplitude of ``run``'s ``y`` over that of ``reference`` on ``run``'s grid points.

    ``reference`` is a ``Run`` whose output grid contains ``run``'s grid (a tight adaptive run with a
    fine ``output_dt``); its samples are taken at the nearest times.
    """
    t = np.asarray(run.t)
    sel = (t >= window[0] - 1e-9) & (t <= window[1] + 1e-9)
    idx = np.searchsorted(reference.t, t[sel] - 1e-9)
    if np.max(np.abs(reference.t[idx] - t[sel])) > 1e-9:
        raise ValueError("the reference grid does not contain the run's grid")
    a_run = ripple_amplitude(t[sel], run.q[sel, 0], window)
    a_ref = ripple_amplitude(reference.t[idx], reference.q[idx, 0], window)
    return a_run / a_ref
