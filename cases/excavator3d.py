"""Case ``excavator3d``: the excavator of ``excavator`` in space, its upper carriage swinging.

The specification is ``docs/cases/excavator3d.md``; the geometry, masses and laws of the planar
case (``cases/excavator.py``, ``docs/cases/excavator.md``) are kept, and a dimension is added.

Ground axes: ``x`` across the machine (to its right), ``y`` forward (the planar case's horizontal),
``z`` up [m].  Free coordinates ``q = [x, y, z, phi, theta, chi]``: displacement of the
undercarriage's mass centre O1 from ``(0, 0, H1)`` and its rotation
``R1 = rot_z(chi) rot_y(theta) rot_x(phi)`` [rad] (``phi`` the planar pitch, ``theta`` the roll,
``chi`` the yaw).  Prescribed: the swing angle ``psi(t)`` of the upper carriage (superstructure,
boom, arm, bucket) about the undercarriage's ``z`` axis through O1, and the planar case's
``beta, gamma, eta`` (each a rotation about the ``x`` axis of its parent's frame); each body's own
axes: ``y`` along it (the planar case's body axis), ``x`` along its hinge, ``z = x * y``.

Supports: four track pads at undercarriage ``(-+b_x, -+PAD_A, -H1)`` (``rear_left, rear_right,
front_left, front_right``), each half of a planar pad: a vertical unilateral spring ``c_z``, shear
springs ``c_y`` (along y) and ``c_x`` (along x) and a vertical damper ``d_z``, all gated by the
vertical contact; ``shear=V`` puts the shear springs in ``V`` (the planar spec's form), ``shear=f``
makes them gated force elements.

Reduction: with ``swing_law=0`` the machine is symmetric about ``x = 0``; ``x = theta = chi = 0``
stay zero and ``y, z, phi`` are the planar case's (examples A and B).

Initial state: the static equilibrium ``dV/dq = 0`` at ``t = 0`` (all four pads closed, laws frozen
at ``t = 0``) by Newton from ``z = -0.01 m``; ``q'(0) = 0``.
"""
from __future__ import annotations

import math

import numpy as np
import sympy as sp

from harness.case import Case, InputError, SweepDefaults, register_case
from harness.damping import DampingSpec
from harness.laws import Constant, Turn
from harness.model import Ejection, Model
from harness.spatial import GROUND, Frame, rot_x, rot_y, rot_z

from . import excavator as planar
from .crane import angle_law
from .excavator import (A_HINGE, ETA0, GAMMA0, H1, J5_EMPTY, L_AB, L_BC, M5_EMPTY, PAD_A,
                        R2, R_GYR_LOAD, S3, S4, S5, Excavator, boom_law, load_law)

#: central moments [kg m^2] of bodies 1-4 about their (x, y, z) axes; x: the planar case's J
INERTIA = {1: (planar.J1, 9000.0, 20000.0), 2: (planar.J2, 12000.0, 20000.0),
           3: (planar.J3, 300.0, 5000.0), 4: (planar.J4, 60.0, 650.0)}
MASS = {1: planar.M1, 2: planar.M2, 3: planar.M3, 4: planar.M4}
#: the empty bucket's moment about its own axis (y); about x and z it is J5_EMPTY
J5_Y_EMPTY = 120.0
#: the pads: name, undercarriage x sign, y sign (rear -, front +)
PADS = (("rear_left", -1, -1), ("rear_right", +1, -1), ("front_left", -1, +1),
        ("front_right", +1, +1))


def swing_law(p):
    """The prescribed swing angle ``psi(t)`` [rad]: ``swing_law`` (deg, an expression in t), else
    the trapezoidal turn of ``swing_deg`` starting at ``swing_start``, ramps of ``swing_ramp``,
    lasting ``swing_time`` [s] (the rate's corners are law breakpoints)."""
    return (angle_law(p, "swing_law", "excavator3d", "swing angle", "20*t")
            or Turn(math.radians(p["swing_deg"]), p["swing_start"], p["swing_ramp"],
                    p["swing_time"]))


def frames(q, psi, beta, gamma, eta):
    """The frames of the undercarriage, upper carriage, boom, arm and bucket (sympy)."""
    x, y, z, phi, theta, chi = q
    under = GROUND.frame(rot_z(chi) * rot_y(theta) * rot_x(phi), (x, y, H1 + z))
    upper = under.frame(rot_z(psi))
    boom = upper.frame(rot_x(beta), (0, *A_HINGE))
    # rot_x(beta) rot_x(gamma) = rot_x(beta + gamma): one rotation per body keeps the expressions
    # (and the generated code, its Jacobians) short
    arm = Frame(upper.R * rot_x(beta + gamma), boom.point((0, L_AB, 0)))
    bucket = Frame(upper.R * rot_x(beta + gamma + eta), arm.point((0, L_BC, 0)))
    return dict(under=under, upper=upper, boom=boom, arm=arm, bucket=bucket)


@register_case
class Excavator3D(Case):
    name = "excavator3d"
    description = ("the 20 t excavator in space: upper carriage swinging by a prescribed angle, "
                   "undercarriage on four track pads (example=A|B; swing_law=0 reduces it to "
                   "excavator)")
    params = {**Excavator.params, "shear": "f", "c_z": 5.0e6, "c_y": 1.5e7, "c_x": 1.5e7, "d_z": 5.0e3,
              "b_x": 1.2, "swing_law": "", "swing_deg": 90.0, "swing_start": 0.5,
              "swing_ramp": 1.0, "swing_time": 5.0}
    choices = Excavator.choices
    param_info = {
        **Excavator.param_info,
        "c_z": ("N/m", "vertical stiffness of each of the four track pads (unilateral)"),
        "c_y": ("N/m", "shear stiffness of each pad along y (forward; acts while it is in contact)"),
        "c_x": ("N/m", "shear stiffness of each pad along x (across; acts while it is in contact)"),
        "d_z": ("N s/m", "vertical damping coefficient of each pad (acts while it is in contact)"),
        "b_x": ("m", "undercarriage |x| of the pads (half the track gauge)"),
        "swing_law": ("deg", "swing angle psi(t) of the upper carriage about the undercarriage's z "
                             "axis as a sympy expression in t [s] (counter-clockwise from above), "
                             "e.g. 0 or 20*t; empty: the trapezoidal swing swing_deg / swing_start "
                             "/ swing_ramp / swing_time"),
        "swing_deg": ("deg", "angle of the default swing (swing_law empty)"),
        "swing_start": ("s", "start of the default swing"),
        "swing_ramp": ("s", "duration of each of its constant-acceleration ramps"),
        "swing_time": ("s", "its duration, start to stop (trapezoidal rate)"),
        "exit_angle": ("deg", "discharge=ejection: direction of the leaving load in the bucket's "
                              "plane (its y-z axes), counter-clockwise about x from the bucket's "
                              "axis; -90: square to it, away from the arm's side"),
    }
    state_params = ("t_end",)
    order = 41
    sweep = SweepDefaults(
        solvers=("rk4", "newmark-avg", "hht", "DOP853"),
        hs=(0.02, 0.01, 0.005, 0.0025),
        tols=(1e-6, 1e-8, 1e-10),
        damping=lambda p: DampingSpec("y", window=(0.5, 1.5) if p["example"] == "A" else (5.0, 6.0),
                                      detrend=2, method="peak"))
    report = dict(
        title="Hydraulic excavator in space: swinging the loaded bucket on four track pads",
        params={"example": "B"}, h_good=0.005, h_bad=0.02,
        units={"x": "m", "y": "m", "z": "m", "phi": "rad", "theta": "rad", "chi": "rad"},
        points=("A", "B", "C", "P_rear_left", "P_rear_right", "P_front_left", "P_front_right"),
        pads=("P_rear_left", "P_rear_right", "P_front_left", "P_front_right"),
        response_window=(0.5, 1.5),
        response_what="the base's response to the swing's first ramp (0.5-1.5 s)",
        chains=[["undercarriage", "superstructure"], ["undercarriage", "A", "boom", "B", "arm",
                                                      "C", "bucket"],
                ["P_rear_left", "undercarriage", "P_front_right"],
                ["P_rear_right", "undercarriage", "P_front_left"]],
        # orders and damping through the swing's first ramp and coast (split at its corners),
        # then the whole of B plain: its on-grid breakpoints and the lift-offs
        # (explicit solvers only, the reference not cross-checked by LSODA: the Jacobians that
        # the implicit solvers need take 4 minutes per example to generate cold on this model;
        # `sweep excavator3d` runs them all)
        sweeps=[dict(params={"example": "A", "t_end": 2.5}, breakpoint_aware=True,
                     solvers=("rk4", "DOP853"), check=False),
                dict(params={"example": "B"}, solvers=("rk4", "DOP853"), hs=(0.01, 0.005, 0.0025),
                     tols=(1e-8, 1e-10), show=("convergence",), check=False)],
        zoom=dict(params={"example": "B"}, h=0.005, window=(0.3, 5.7), aware=True,
                  what="excavator3d B: the swing's corners 0.5, 1.5, 4.5, 5.5 s among the boom's "
                       "and the discharge's breakpoints"),
    )
    t_end = 6.0
    h = 0.005

    def check_params(self, p):
        Excavator.check_params(self, p)
        for key in ("c_x", "b_x", "swing_ramp"):
            if p[key] <= 0:
                raise InputError(f"excavator3d: {key}={p[key]:g} {self.param_unit(key)} must be > 0")
        if p["swing_time"] < 2 * p["swing_ramp"]:
            raise InputError(f"excavator3d: swing_time={p['swing_time']:g} s must be at least "
                             f"twice swing_ramp={p['swing_ramp']:g} s")
        angle_law(p, "swing_law", "excavator3d", "swing angle", "20*t")

    @staticmethod
    def discharge_law(p):
        """As the planar case's, the ejection velocity in the bucket's axes ``(0, along, square)``."""
        law = Excavator.discharge_law(p)
        if isinstance(law, Ejection):
            return Ejection((0.0, *law.velocity))
        return law

    # -- model ---------------------------------------------------------------------------------
    def build_model(self, p):
        m = Model(f"excavator3d-{p['example']}", datum=p["datum"])
        q = m.coordinates("x y z phi theta chi")
        psi = m.prescribed("psi", swing_law(p))
        beta = m.prescribed("beta", boom_law(p["example"], p["boom_scale"]))
        gamma = m.prescribed("gamma", Constant(GAMMA0))
        eta = m.prescribed("eta", Constant(ETA0))
        mL = m.law("mL", load_law(p["example"], p["mL"]))
        f = frames(q, psi, beta, gamma, eta)
        r = {1: f["under"].origin, 2: f["upper"].point((0, *R2)), 3: f["boom"].point((0, S3, 0)),
             4: f["arm"].point((0, S4, 0)), 5: f["bucket"].point((0, S5, 0))}
        pts = {"A": f["boom"].origin, "B": f["arm"].origin, "C": f["bucket"].origin}
        for k, (name, fr) in enumerate((("undercarriage", "under"), ("superstructure", "upper"),
                                        ("boom", "boom"), ("arm", "arm")), start=1):
            m.add_body(name, MASS[k], r[k], inertia=INERTIA[k], rotation=f[fr].R)
        m5 = M5_EMPTY + mL
        j_load = R_GYR_LOAD**2 * mL
        m.add_body("bucket", m5, r[5],
                   inertia=(J5_EMPTY + j_load, J5_Y_EMPTY + j_load, J5_EMPTY + j_load),
                   rotation=f["bucket"].R, mass_flow=self.discharge_law(p))
        S_J = {}
        for pad, sx, sy in PADS:
            P = f["under"].point((sx * p["b_x"], sy * PAD_A, -H1))
            uz, uy, ux = -P[2], P[1] - sy * PAD_A, P[0] - sx * p["b_x"]
            zname = f"pad_{pad}_z"
            m.add_spring(zname, uz, p["c_z"], unilateral=True)
            for ax, u, c in (("y", uy, p["c_y"]), ("x", ux, p["c_x"])):
                if p["shear"] == "V":
                    m.add_spring(f"pad_{pad}_{ax}", u, c, gate=zname)
                else:
                    m.add_force_element(f"pad_{pad}_{ax}", u, stiffness=c, gate=zname)
            m.add_damper(f"pad_{pad}_d", uz, p["d_z"], gate=zname)
            J = S_J[pad] = sp.Symbol("J_" + zname, real=True)
            uz_dot = sum(sp.diff(uz, qi) * qd for qi, qd in zip(m.q, m.qd))
            m.add_output(f"u_z_{pad}", uz)
            m.add_output(f"F_z_{pad}", J * p["c_z"] * uz)       # spring force on the machine [N]
            m.add_output(f"F_d_{pad}", J * p["d_z"] * uz_dot)   # damper force on the machine [N]
            m.add_output(f"F_y_{pad}", -J * p["c_y"] * uy)      # shear forces on the machine [N]
            m.add_output(f"F_x_{pad}", -J * p["c_x"] * ux)
            m.add_output(f"J_{pad}", J)
            pts["P_" + pad] = P
        for k, rk in r.items():
            pts[f"r{k}"] = rk
        for nm, pt in pts.items():
            for ax, c in zip("xyz", pt):
                m.add_output(f"{nm}_{ax}", c)
        masses = [MASS[1], MASS[2], MASS[3], MASS[4], m5]
        m.add_output("z_G", sum(mk * rk[2] for mk, rk in zip(masses, r.values())) / sum(masses))
        m.add_output("m5", m5)
        for nm, s in (("psi", psi), ("beta", beta), ("gamma", gamma), ("eta", eta)):
            m.add_output(nm, s)
        return m

    # -- initial state -------------------------------------------------------------------------
    def initial_state(self, problem, p):
        qs = planar.static_equilibrium(problem, q_start=(0.0, 0.0, -0.01, 0.0, 0.0, 0.0))
        return qs, np.zeros(6)
