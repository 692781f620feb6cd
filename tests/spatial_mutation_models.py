"""Spatial models for the mutation tests of the oracle (``tests/test_spatial_mutation.py``).

Three cases, chosen so that the spatial coding errors of :data:`harness.mutation.SPATIAL_CATALOGUE`
fall on both sides of ``C' = q'^T e``:

* :class:`FixedPointBody` (``spatial-fixed-point-body``): one heavy rigid body hanging from a
  spherical joint and spinning, three Tait-Bryan angles, a full (non-diagonal) inertia tensor.
  Scleronomic: the rotation depends on ``q`` only, so the gyroscopic torque ``w x (I w)`` does no
  power along ``q'`` (``w . (w x I w) = 0``); ``inertia="varying"`` scales mass and tensor by a law
  ``s(t)`` (still scleronomic: a changing inertia alone does not make the gyroscopic term do
  power).
* :class:`TurretArm` (``spatial-turret-arm``): a turret slewing about ``z``, a luffing arm hinged on
  it, a load hanging from the arm tip on a universal joint (three bodies).  ``slew="prescribed"``:
  the slew angle is a law ``psi(t)``, the arm's and the load's angular velocities have a part
  ``w_drive`` that no ``q'`` carries, and the gyroscopic error does the power
  ``-w_drive . (w x I w) != 0``; the arm's inertia and the load's mass and tensor change with time.
  ``slew="free"``: ``psi`` is a coordinate driven by a motor *torque* ``M(t)``: forced, but
  scleronomic, so the gyroscopic error is power-free again.
* :class:`DoublePendulum` (``planar-double-pendulum``): a planar double pendulum of two rigid links,
  as a planar model (the spatial errors are not applicable: said so in the output) or written
  spatially by :func:`harness.spatial.as_spatial` (isotropic inertia ``j 1``, rotations about
  ``x``): there ``w x (j w) = 0`` and ``R^T (j 1) R = j 1``, and the spatial errors are inert.

Conventions (``harness.spatial``): ground ``x, y`` horizontal, ``z`` up, gravity ``-z``; ``R`` maps
body axes to ground axes; SI units, angles in rad.
"""
from __future__ import annotations

import sympy as sp

from harness.case import Case, InputError
from harness.laws import Linear, Smooth
from harness.model import Model, t
from harness.spatial import GROUND, as_spatial, rot_x, rot_y, rot_z


class FixedPointBody(Case):
    """A heavy rigid body turning about a fixed point (a spherical joint at the origin).

    ``R = rot_x(phi) rot_y(theta) rot_z(psi)``: swing angles ``phi``, ``theta`` and the spin
    ``psi`` about the body ``z`` axis; the mass centre at ``R c`` with ``c`` in body axes [m] (below
    the joint); the inertia tensor about the mass centre, in body axes, with products of inertia
    [kg m^2].  No force but gravity: ``E = T + V`` is constant, ``C`` too.  The angles are singular at
    ``theta = +-pi/2``: a run stops (``gimbal_lock``, a failure) at ``|theta| = 1.2``, which the
    correct motion never nears (its energy cannot lift the body that far) but a wrong EOM that
    feeds energy in does, instead of creeping at tiny steps towards the singularity.
    """

    name = "spatial-fixed-point-body"
    description = "heavy rigid body on a spherical joint, full inertia tensor, 3 Euler angles"
    params = {"m": 4.0, "Ixx": 0.25, "Iyy": 0.4, "Izz": 0.6, "Ixy": 0.05, "Ixz": -0.03,
              "Iyz": 0.02, "cx": 0.1, "cy": 0.05, "cz": -0.6, "spin": 5.0, "inertia": "constant",
              "rate": 0.15, "t_end": 2.0}
    choices = {"inertia": ("constant", "varying")}
    param_info = {
        "m": ("kg", "mass at t = 0"),
        "Ixx": ("kg m^2", "moment of inertia about the body x axis (mass centre)"),
        "Iyy": ("kg m^2", "moment of inertia about the body y axis (mass centre)"),
        "Izz": ("kg m^2", "moment of inertia about the body z axis (mass centre)"),
        "Ixy": ("kg m^2", "product of inertia I_xy, body axes"),
        "Ixz": ("kg m^2", "product of inertia I_xz, body axes"),
        "Iyz": ("kg m^2", "product of inertia I_yz, body axes"),
        "cx": ("m", "mass centre from the fixed point, body x"),
        "cy": ("m", "mass centre from the fixed point, body y"),
        "cz": ("m", "mass centre from the fixed point, body z"),
        "spin": ("rad/s", "initial spin rate psi'(0) about the body z axis"),
        "inertia": ("", "constant | varying: mass and tensor constant, or both scaled by s = 1 - rate t"),
        "rate": ("1/s", "relative loss rate of the varying inertia: s(t) = 1 - rate t"),
        "t_end": ("s", "end time of the run"),
    }
    state_params = ("spin", "t_end")
    t_end, h = 2.0, 0.002
    in_report = False

    def check_params(self, p):
        if p["m"] <= 0:
            raise InputError(f"{self.name}: m={p['m']:g} kg must be > 0")
        if p["inertia"] == "varying" and p["rate"] * p["t_end"] >= 0.9:
            raise InputError(f"{self.name}: rate * t_end = {p['rate'] * p['t_end']:g} must be < 0.9 "
                             f"(the mass must stay positive)")

    def build_model(self, p):
        m = Model(self.name)
        ph, th, psi = m.coordinates("phi theta psi")
        R = rot_x(ph) * rot_y(th) * rot_z(psi)
        s = m.law("s", Linear(1.0, -p["rate"])) if p["inertia"] == "varying" else 1
        I = [[p["Ixx"], p["Ixy"], p["Ixz"]], [p["Ixy"], p["Iyy"], p["Iyz"]],
             [p["Ixz"], p["Iyz"], p["Izz"]]]
        m.add_body("body", p["m"] * s, GROUND.frame(R).point((p["cx"], p["cy"], p["cz"])),
                   inertia=[[s * e for e in row] for row in I], rotation=R)
        m.stop_when("gimbal_lock", th ** 2 - 1.2 ** 2, status="gimbal_lock", finished=False)
        return m

    def initial_state(self, problem, p):
        return [0.2, 0.1, 0.0], [0.5, -1.0, p["spin"]]


class TurretArm(Case):
    """A turret, a luffing arm and a hanging load (three spatial bodies).

    Turret: slew angle ``psi`` about ground ``z`` (a law ``psi(t) = Omega t + a sin(nu t)`` when
    ``slew="prescribed"``, a coordinate with a motor torque ``M0 sin(nu t)`` and a slew damper when
    ``"free"``), mass centre on the axis at ``h/2``.  Arm: hinged at ``(0, 0, h)`` about the
    turret's ``y`` axis, luff angle ``beta`` (positive raises the arm), ``R_arm = rot_z(psi)
    rot_y(-beta)``, length ``L`` along its body ``x`` axis, held by a luff spring (stiffness ``k``
    about ``beta_ref``) and a luff damper applied as a torque on the arm (ground axes); its mass
    and tensor shrink by ``s_arm(t)``.  Load: hung from the arm tip by a universal joint,
    ``R_load = rot_z(psi) rot_x(alpha) rot_y(gamma)``, mass centre ``l_r`` below the joint along
    ``-z_load``; mass and full tensor scaled by ``s_load(t)`` (a bucket that drains).
    """

    name = "spatial-turret-arm"
    description = "slewing turret, luffing arm, hanging load on a universal joint; inertias varying"
    params = {"slew": "prescribed", "Omega": 0.6, "a": 0.3, "nu": 2.0, "M0": 800.0, "c_slew": 50.0,
              "h": 1.0, "L": 3.0, "l_r": 1.2, "m_arm": 40.0, "m_load": 100.0, "k": 2.0e4,
              "c_luff": 300.0, "beta_ref": 0.6, "arm_rate": 0.05, "load_rate": 0.1, "t_end": 2.0}
    choices = {"slew": ("prescribed", "free")}
    param_info = {
        "slew": ("", "prescribed | free: slew angle a law psi(t), or a coordinate driven by a motor torque"),
        "Omega": ("rad/s", "mean slew rate of the prescribed law psi = Omega t + a sin(nu t)"),
        "a": ("rad", "amplitude of the prescribed slew oscillation"),
        "nu": ("rad/s", "circular frequency of the slew oscillation and of the motor torque"),
        "M0": ("N m", "amplitude of the slew motor torque M0 sin(nu t) (free slew)"),
        "c_slew": ("N m s", "slew damper (free slew)"),
        "h": ("m", "height of the luff hinge above ground"),
        "L": ("m", "arm length, hinge to tip"),
        "l_r": ("m", "distance from the arm tip to the load's mass centre"),
        "m_arm": ("kg", "arm mass at t = 0"),
        "m_load": ("kg", "load mass at t = 0"),
        "k": ("N m", "luff spring stiffness, per rad"),
        "c_luff": ("N m s", "luff damper, applied as a torque on the arm"),
        "beta_ref": ("rad", "luff angle at which the luff spring is relaxed"),
        "arm_rate": ("1/s", "relative loss rate of the arm's mass and tensor: s_arm = 1 - arm_rate t"),
        "load_rate": ("1/s", "relative loss rate of the load's mass and tensor: s_load = 1 - load_rate t"),
        "t_end": ("s", "end time of the run"),
    }
    state_params = ("t_end",)
    t_end, h = 2.0, 0.002
    in_report = False

    def check_params(self, p):
        for key in ("h", "L", "l_r", "m_arm", "m_load"):
            if p[key] <= 0:
                raise InputError(f"{self.name}: {key}={p[key]:g} {self.param_unit(key)} must be > 0")
        for key in ("arm_rate", "load_rate"):
            if p[key] * p["t_end"] >= 0.9:
                raise InputError(f"{self.name}: {key} * t_end must be < 0.9 (the mass must stay positive)")

    def build_model(self, p):
        m = Model(self.name)
        free = p["slew"] == "free"
        if free:
            psi, beta, alpha, gamma = m.coordinates("psi beta alpha gamma")
        else:
            beta, alpha, gamma = m.coordinates("beta alpha gamma")
            psi = m.prescribed("psi", Smooth(p["Omega"] * t + p["a"] * sp.sin(p["nu"] * t), t,
                                             label=f"{p['Omega']:g} t + {p['a']:g} sin({p['nu']:g} t) rad"))
        s_arm = m.law("s_arm", Linear(1.0, -p["arm_rate"]))
        s_load = m.law("s_load", Linear(1.0, -p["load_rate"]))
        turret = GROUND.frame(rot_z(psi))
        m.add_body("turret", 300.0, turret.point((0, 0, p["h"] / 2)), inertia=(60.0, 60.0, 90.0),
                   rotation=turret.R)
        arm = turret.frame(rot_y(-beta), (0, 0, p["h"]))
        L = p["L"]
        I_arm = [[0.6, 0.0, 1.2], [0.0, 30.0, 0.0], [1.2, 0.0, 30.0]]
        m.add_body("arm", p["m_arm"] * s_arm, arm.point((L / 2, 0, 0)),
                   inertia=[[s_arm * e for e in row] for row in I_arm], rotation=arm.R)
        load = GROUND.frame(rot_z(psi) * rot_x(alpha) * rot_y(gamma), arm.point((L, 0, 0)))
        I_load = [[8.0, 0.5, 0.0], [0.5, 6.0, 0.3], [0.0, 0.3, 5.0]]
        m.add_body("load", p["m_load"] * s_load, load.point((0, 0, -p["l_r"])),
                   inertia=[[s_load * e for e in row] for row in I_load], rotation=load.R)
        m.add_spring("luff", beta - p["beta_ref"], p["k"])
        # the luff damper: -c beta' about the luff axis (the turret's -y, ground axes) on the arm
        beta_d = m.qd[list(m.q).index(beta)]
        axis = turret.vector((0, -1, 0))
        m.add_torque("luff_damper", "arm", [-p["c_luff"] * beta_d * c for c in axis])
        if free:
            psi_d = m.qd[0]
            m.add_torque("slew_motor", "turret",
                         (0, 0, p["M0"] * sp.sin(p["nu"] * t) - p["c_slew"] * psi_d))
        return m

    def initial_state(self, problem, p):
        q = {"psi": 0.0, "beta": 0.45, "alpha": 0.15, "gamma": -0.1}
        qd = {"psi": p["Omega"], "beta": 0.0, "alpha": 0.0, "gamma": 0.3}
        return [q[n] for n in problem.names], [qd[n] for n in problem.names]


class DoublePendulum(Case):
    """Two rigid links (length ``l``, mass ``m``, central inertia ``m l^2 / 12``) hinged at the
    origin and end to end; absolute angles ``th1``, ``th2`` from the downward vertical.
    ``dimension="spatial"``: the same model through :func:`harness.spatial.as_spatial`."""

    name = "planar-double-pendulum"
    description = "double pendulum of two rigid links, planar or written as a spatial model"
    params = {"dimension": "planar", "m": 2.0, "l": 1.0, "t_end": 1.0}
    choices = {"dimension": ("planar", "spatial")}
    param_info = {
        "dimension": ("", "planar | spatial: the planar model, or as_spatial of it"),
        "m": ("kg", "mass of each link"),
        "l": ("m", "length of each link"),
        "t_end": ("s", "end time of the run"),
    }
    state_params = ("t_end",)
    t_end, h = 1.0, 0.002
    in_report = False

    def build_model(self, p):
        m = Model(self.name)
        th1, th2 = m.coordinates("th1 th2")
        l, j = p["l"], p["m"] * p["l"] ** 2 / 12
        m.add_body("link1", p["m"], (l / 2 * sp.sin(th1), -l / 2 * sp.cos(th1)), inertia=j, angle=th1)
        m.add_body("link2", p["m"], (l * sp.sin(th1) + l / 2 * sp.sin(th2),
                                     -l * sp.cos(th1) - l / 2 * sp.cos(th2)), inertia=j, angle=th2)
        return as_spatial(m) if p["dimension"] == "spatial" else m

    def initial_state(self, problem, p):
        return [0.8, -0.3], [0.0, 1.0]
