"""Case ``crane3d``: the mobile crane of ``crane`` in space, slewing, on four outrigger pads.

The specification is ``docs/cases/crane3d.md``; this module describes the machine, the equations
come from :mod:`harness.nielsen`.

Conventions (spec sections 1, 3): ground axes ``x`` (across the unslewed jib), ``y`` (along it, the
planar crane's horizontal), ``z`` up; the ground plane ``z = 0`` is the contact plane and the
potential-energy datum.  ``q = [x, y, z, phi, theta, chi, gamma, delta]``: ``x, y, z`` [m]
displacement of the chassis mass centre C1 from ``(0, 0, d)``; the chassis turned by
``R1 = rot_z(chi) rot_y(theta) rot_x(phi)`` [rad] (``phi`` the planar crane's pitch, ``theta`` the
roll, ``chi`` the yaw); the superstructure slews by the prescribed ``psi(t)`` about the chassis' ``z``
axis through C1, the jib luffs by the prescribed ``beta(t)`` about its hinge's ``x`` axis; the load, a
particle on a cord of length ``h_cord`` from the jib tip B, hangs along
``e_r = rot_z(psi) (sin delta, sin gamma cos delta, -cos gamma cos delta)``: ``gamma`` the cord angle
in the vertical plane of the jib (the planar crane's), ``delta`` out of it (``delta > 0`` towards
``+x`` before slewing: the side a counter-clockwise slew leaves behind).

Pads ``L1 L2 R1 R2`` at chassis ``(-+b_x, b_L | b_R, -d)``; each: a unilateral vertical spring
``c_v`` with the damper ``d_v`` gated by it, and horizontal spring-dampers ``c_h, d_h`` in ``x`` and
``y`` as non-conservative forces gated by the vertical contact (their work enters ``Z``, so ``C``
stays continuous at a lift-off).  Each planar pad of ``crane`` is a pair here with half its
stiffness and damping: the defaults are half the planar ones.

Reduction: with ``psi_law=0`` (and ``delta0_deg = 0``) the machine is symmetric about the plane
``x = 0``, ``x = theta = chi = delta = 0`` stay zero and ``y, z, phi, gamma`` are the planar crane's.

Initial state (spec section 5): the cord angles ``gamma0, delta0``, all velocities zero, the chassis'
six coordinates the static equilibrium on its four pads under the held cord's force
``S0 = m4(0) g cos(gamma0) cos(delta0)`` at B along ``e_r`` (Newton, residual < 1e-6 N).
"""
from __future__ import annotations

import math

import numpy as np
import sympy as sp

from harness.case import Case, InputError, SweepDefaults, register_case
from harness.damping import DampingSpec
from harness.laws import Turn
from harness.model import Model
from harness.nielsen import make_symbols, total_derivative
from harness.spatial import GROUND, rot_x, rot_y, rot_z

from .crane import PHI_TIP, Crane, angle_law, held_static_equilibrium

#: the pads: name, chassis x sign, the planar pad they halve
PADS = (("L1", -1, "L"), ("L2", +1, "L"), ("R1", -1, "R"), ("R2", +1, "R"))
#: chassis coordinates, in the order of q
CHASSIS = ("x", "y", "z", "phi", "theta", "chi")


def _vec(a, b, s=1):
    return tuple(ai + s * bi for ai, bi in zip(a, b))


def frames(q, psi, beta, p):
    """The chassis, superstructure and jib frames and the points of spec section 3 (sympy).

    Returns a dict: frames ``chassis, upper, jib``; points ``r1 r2 r3 rA rB r4`` and ``P_<pad>``;
    the cord direction ``e_r``; per pad the compression ``u_<pad>`` and the horizontal
    displacements ``wx_<pad>, wy_<pad>`` [m].
    """
    x, y, z, phi, theta, chi, gamma, delta = q
    chassis = GROUND.frame(rot_z(chi) * rot_y(theta) * rot_x(phi), (x, y, p["d"] + z))
    upper = chassis.frame(rot_z(psi))
    jib = upper.frame(rot_x(beta), (0, p["a_y"], p["a_z"]))
    rB = jib.point((0, p["e"], 0))
    e_r = tuple(GROUND.frame(rot_z(psi)).vector(
        (sp.sin(delta), sp.sin(gamma) * sp.cos(delta), -sp.cos(gamma) * sp.cos(delta))))
    out = dict(chassis=chassis, upper=upper, jib=jib, r1=chassis.origin,
               r2=upper.point((0, 0, p["c2_z"])), rA=jib.origin, r3=jib.point((0, p["s3"], 0)),
               rB=rB, e_r=e_r, r4=_vec(rB, tuple(p["h_cord"] * c for c in e_r)))
    for pad, sx, side in PADS:
        b = p["b_" + side]
        P = chassis.point((sx * p["b_x"], b, -p["d"]))
        out["P_" + pad] = P
        out["u_" + pad] = -P[2]
        out["wx_" + pad] = P[0] - sx * p["b_x"]
        out["wy_" + pad] = P[1] - b
    return out


def slew_law(p):
    """The prescribed slewing angle ``psi(t)`` [rad]: ``psi_law`` (deg, an expression in t), else the
    trapezoidal turn of ``psi_deg`` starting at ``slew_start``, ramps of ``slew_ramp``, lasting
    ``slew_time`` [s] (the slewing rate's corners are law breakpoints)."""
    return (angle_law(p, "psi_law", "crane3d", "slewing angle", "30*t")
            or Turn(math.radians(p["psi_deg"]), p["slew_start"], p["slew_ramp"], p["slew_time"]))


_SPATIAL_INFO = {
    "psi_law": ("deg", "slewing angle psi(t) of the superstructure about the chassis z axis as a "
                       "sympy expression in t [s] (counter-clockwise from above), e.g. 0 or 30*t; "
                       "empty: the trapezoidal manoeuvre psi_deg / slew_start / slew_ramp / slew_time"),
    "psi_deg": ("deg", "angle slewed by the default manoeuvre (psi_law empty)"),
    "slew_start": ("s", "start of the default slewing manoeuvre"),
    "slew_ramp": ("s", "duration of each of its constant-acceleration ramps"),
    "slew_time": ("s", "its duration, start to stop (trapezoidal rate: ramp up, coast, ramp down)"),
    "delta0_deg": ("deg", "initial cord angle out of the jib's vertical plane (> 0: towards +x)"),
    "j1_y": ("kg m^2", "chassis central moment of inertia about its y axis (roll)"),
    "j1_z": ("kg m^2", "chassis central moment of inertia about its z axis (yaw)"),
    "j2_y": ("kg m^2", "superstructure central moment about its y axis"),
    "j2_z": ("kg m^2", "superstructure central moment about its z axis (the slewing axis)"),
    "j3_y": ("kg m^2", "jib central moment about its own axis"),
    "j3_z": ("kg m^2", "jib central moment about its z axis (square to the jib, in its plane of "
                       "slewing)"),
    "b_x": ("m", "chassis |x| of the pads (pads at x = -b_x: L1, R1; +b_x: L2, R2)"),
    "c_v": ("N/m", "vertical stiffness of each of the four pads (unilateral: only in compression)"),
    "d_v": ("N s/m", "vertical damping coefficient of each pad (acts while it is in contact)"),
    "c_h": ("N/m", "horizontal stiffness of each pad in x and in y (acts while it is in contact)"),
    "d_h": ("N s/m", "horizontal damping coefficient of each pad in x and y (while in contact)"),
}


@register_case
class Crane3D(Case):
    name = "crane3d"
    description = ("the mobile crane in space: slewing superstructure, four outrigger pads, a "
                   "spherical-pendulum load of decreasing mass (psi_law=0 reduces it to crane)")
    params = {**Crane.params, "psi_law": "", "psi_deg": 90.0, "slew_start": 0.5, "slew_ramp": 1.0,
              "slew_time": 6.0, "delta0_deg": 0.0,
              "j1_y": 8.0e3, "j1_z": 6.0e4, "j2_y": 8.0e3, "j2_z": 1.2e4, "j3_y": 500.0,
              "j3_z": 3.3e4, "b_x": 2.6,
              "c_v": 1.0e7, "d_v": 1.0e4, "c_h": 5.0e6, "d_h": 1.0e4}
    choices = Crane.choices
    param_info = {**Crane.param_info,
                  "j1": ("kg m^2", "chassis central moment of inertia about its x axis (pitch)"),
                  "j2": ("kg m^2", "superstructure central moment about its x axis"),
                  "j3": ("kg m^2", "jib central moment about its x axis (the luffing axis)"),
                  "gamma0_deg": ("deg", "initial cord angle in the jib's vertical plane from the "
                                        "downward vertical (< 0: load towards the crane)"),
                  "b_L": ("m", "chassis y of the pads L1, L2 (< 0, away from the unslewed load)"),
                  "b_R": ("m", "chassis y of the pads R1, R2 (> 0, the unslewed load's side)"),
                  "c2_z": ("m", "chassis z of the superstructure mass centre C2, on the slewing "
                                "axis"),
                  "a_y": ("m", "superstructure y of the jib hinge A (turns with psi)"),
                  "a_z": ("m", "superstructure z of the jib hinge A"),
                  **_SPATIAL_INFO}
    state_params = ("gamma0_deg", "delta0_deg", "t_end")
    order = 31
    sweep = SweepDefaults(
        solvers=("rk4", "newmark-avg", "hht", "DOP853"),
        hs=(0.02, 0.01, 0.005, 0.0025),
        tols=(1e-6, 1e-8, 1e-10),
        damping=DampingSpec("y", window=(0.0, 0.5), detrend=2, method="peak"))
    report = dict(
        title="Mobile crane in space: slewing a draining load on four outrigger pads",
        params={"load": "variable"}, h_good=0.005, h_bad=0.02,
        units={"x": "m", "y": "m", "z": "m", "phi": "rad", "theta": "rad", "chi": "rad",
               "gamma": "rad", "delta": "rad"},
        points=("rB", "P_L1", "P_L2", "P_R1", "P_R2"), pads=("P_L1", "P_L2", "P_R1", "P_R2"),
        response_window=(0.6, 1.6),
        response_what="the base vibration and the swing as the slew starts (0.5 s) and pads L1, "
                      "L2 lift off (1.09 s, 1.30 s)",
        chains=[["P_L1", "chassis", "P_R1"], ["P_L2", "chassis", "P_R2"],
                ["chassis", "superstructure", "jib", "rB", "load"]],
        zoom=dict(params={"load": "variable"}, h=0.005, window=(0.9, 1.5), events=True,
                  what="the slew's first ramp and the lift-offs of pads L1 (1.089 s) and L2 "
                       "(1.296 s)"),
        sections=[("Crane3d: plan view, swing, pad forces, tip-over",
                   "cases.crane3d_report:crane3d_blocks")],
        # orders where the run is smooth (the slew's start, split at its breakpoint 0.5 s, before
        # the first lift-off at 1.09 s), then across the lift-offs (the blind spot's warnings)
        sweeps=[dict(params={"load": "variable", "t_end": 1.0}, breakpoint_aware=True),
                dict(params={"load": "variable", "t_end": 2.5}, solvers=("rk4", "DOP853"),
                     hs=(0.01, 0.005, 0.0025), tols=(1e-8, 1e-10), show=("convergence",))],
        variants=[("variable m4, paper", {"load": "variable"}, "tab:blue"),
                  ("variable m4, comoving", {"load": "variable", "mass_flow": "comoving"},
                   "tab:purple"),
                  ("constant m4 = 3500 kg", {"load": "constant"}, "tab:red")],
    )
    t_end = 8.0
    h = 0.005

    def check_params(self, p):
        Crane.check_params(self, p)
        for key in ("j1_y", "j1_z", "j2_y", "j2_z", "j3_y", "j3_z", "b_x", "slew_ramp"):
            if p[key] <= 0:
                raise InputError(f"crane3d: {key}={p[key]:g} {self.param_unit(key)} must be > 0")
        if p["slew_time"] < 2 * p["slew_ramp"]:
            raise InputError(f"crane3d: slew_time={p['slew_time']:g} s must be at least twice "
                             f"slew_ramp={p['slew_ramp']:g} s")
        angle_law(p, "psi_law", "crane3d", "slewing angle", "30*t")
        if abs(p["delta0_deg"]) >= 80:
            raise InputError(f"crane3d: delta0_deg={p['delta0_deg']:g} deg: the cord angles are "
                             f"singular at delta = +-90 deg; start with |delta0| < 80 deg")

    # -- model ---------------------------------------------------------------------------------
    def build_model(self, p):
        m = Model("crane3d", mass_flow=p["mass_flow"])
        q = m.coordinates(" ".join(CHASSIS) + " gamma delta")
        phi, theta = q[3], q[4]
        beta = m.prescribed("beta", Crane.beta_law(self, p))
        psi = m.prescribed("psi", slew_law(p))
        k = frames(q, psi, beta, p)
        m.add_body("chassis", p["m1"], k["r1"], inertia=(p["j1"], p["j1_y"], p["j1_z"]),
                   rotation=k["chassis"].R)
        m.add_body("superstructure", p["m2"], k["r2"], inertia=(p["j2"], p["j2_y"], p["j2_z"]),
                   rotation=k["upper"].R)
        m.add_body("jib", p["m3"], k["r3"], inertia=(p["j3"], p["j3_y"], p["j3_z"]),
                   rotation=k["jib"].R)
        m.add_body("load", Crane.mass_law(self, p), k["r4"])
        for pad, _, _ in PADS:
            m.add_spring(pad, k["u_" + pad], p["c_v"], unilateral=True)
            m.add_damper("dv_" + pad, k["u_" + pad], p["d_v"], gate=pad)
            m.add_force_element("hx_" + pad, k["wx_" + pad], p["c_h"], p["d_h"], gate=pad)
            m.add_force_element("hy_" + pad, k["wy_" + pad], p["c_h"], p["d_h"], gate=pad)
        # the chassis turning 0.3 rad about a pad line's direction: it tips over that line
        m.stop_when("tip_over_L", phi - PHI_TIP, "tipped")
        m.stop_when("tip_over_R", -phi - PHI_TIP, "tipped")
        m.stop_when("tip_over_1", -theta - PHI_TIP, "tipped")
        m.stop_when("tip_over_2", theta - PHI_TIP, "tipped")
        self._add_outputs(m, k, p)
        return m

    def _add_outputs(self, m, k, p):
        """Spec section 7 outputs, from the kinematics (not from the equations)."""
        S = make_symbols(m)
        J = dict(zip((c.name for c in m.contacts), S.J))
        i4 = [ls.name for ls in m.laws].index("m_load")
        m4, m4_dot = S.law[i4], S.law_d[i4]
        e_r = k["e_r"]
        v4 = [total_derivative(c, S) for c in k["r4"]]
        a4 = [total_derivative(c, S) for c in v4]
        dot = lambda a, b: sum(ai * bi for ai, bi in zip(a, b))   # noqa: E731
        # the load's radial balance: m4 a4 (+ m4' v4 under paper) = m4 g_vec - S e_r
        S_cord = -m4 * (dot(a4, e_r) + m.g * e_r[2])
        if p["mass_flow"] == "paper":
            S_cord -= m4_dot * dot(v4, e_r)
        m.add_output("S", S_cord)
        m.add_output("S_g", -m4 * m.g * e_r[2])
        for pad, _, _ in PADS:
            u = k["u_" + pad]
            m.add_output("R_" + pad, J[pad] * (p["c_v"] * u + p["d_v"] * total_derivative(u, S)))
            for ax in "xy":
                w = k[f"w{ax}_" + pad]
                m.add_output(f"H{ax}_" + pad,
                             -J[pad] * (p["c_h"] * w + p["d_h"] * total_derivative(w, S)))
            m.add_output("u_" + pad, u)
        m.add_output("m4", m4)
        m.add_output("m4_dot", m4_dot)
        for pt in ("r1", "r2", "rA", "r3", "rB", "r4") + tuple("P_" + pad for pad, _, _ in PADS):
            for ax, c in zip("xyz", k[pt]):
                m.add_output(f"{pt}_{ax}", c)
        m.add_output("psi", S.law[[ls.name for ls in m.laws].index("psi")])
        for ax, c in zip("xyz", v4):
            m.add_output("v4_" + ax, c)
        # total linear momentum [N s] (for the momentum-balance check)
        for i, ax in enumerate("xyz"):
            m.add_output("P_" + ax, sum((b.mass * total_derivative(b.position[i], S)
                                         for b in m.bodies), sp.S.Zero))

    # -- initial state -------------------------------------------------------------------------
    def initial_state(self, problem, p):
        g0, d0 = math.radians(p["gamma0_deg"]), math.radians(p["delta0_deg"])
        m4_0 = next(ls for ls in problem.model.laws if ls.name == "m_load").law.value(0.0)
        psi0 = slew_law(p).value(0.0)
        e_r = np.array([[math.cos(psi0), -math.sin(psi0), 0], [math.sin(psi0), math.cos(psi0), 0],
                        [0, 0, 1]]) @ [math.sin(d0), math.sin(g0) * math.cos(d0),
                                       -math.cos(g0) * math.cos(d0)]
        S0 = m4_0 * problem.model.g * math.cos(g0) * math.cos(d0)
        q0 = held_static_equilibrium(problem, range(6), (6, 7), [g0, d0], tuple(S0 * e_r),
                                     who="crane3d")
        return q0, np.zeros(8)

    def default_t_end(self, p):
        return float(p["t_end"])
