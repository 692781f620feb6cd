"""Case ``random-spatial-tree``: random spatial body trees with time-varying mass, from a seed.

A tree has 1 to 10 bodies (a seed alone draws 1 to 4; ``n_bodies`` asks for up to 10).  Body ``k``
hangs on its parent (an earlier body or the ground) by a joint whose frame is the parent's body
frame turned by a constant **mount** rotation ``R0_k = rot_z(a) rot_x(b) rot_z(c)`` (z-x-z angles
``mount``) and placed at ``anchor`` (parent body axes).  Joints (``R_k`` the body's rotation, body
axes -> ground axes, ``R_p`` the parent's, ``O`` the joint origin):

* ``revolute``: ``R_k = R_p R0 rot_axis(n, q)`` about a unit axis ``n`` of the mount frame;
* ``universal``: ``R_k = R_p R0 rot_x(q1) rot_y(q2)`` (two angles, no singularity);
* ``euler_zxz``: ``R_k = R_p R0 rot_z(q1) rot_x(q2) rot_z(q3)``, ``q2`` started in
  ``0.6..1.3 rad`` (either sign) away from the singularity ``sin q2 = 0``;
* ``euler_xyz``: ``R_k = R_p R0 rot_x(q1) rot_y(q2) rot_z(q3)``, ``|q2| <= 0.7 rad`` away from
  ``cos q2 = 0``; an Euler joint's middle angle always has a spring (rest at its start value,
  50-200 N m/rad), and a run stops with status ``near_singular`` (a finished run) should it still
  come within ``GIMBAL_MARGIN`` of the singularity (``|sin q2|`` or ``|cos q2|`` below it);
* ``prismatic``: ``R_k = R_p R0``, ``O = O_p + R_p (anchor + s R0 n)``: a slide along ``n``;

a revolute or prismatic joint may instead be **prescribed**: its angle or slide is a smooth time
law (``Model.prescribed``, ``p_<body>``).  Unit axes are exact rationals, ``n = (2u, 2v, 1 - u^2 -
v^2) / (1 + u^2 + v^2)`` with ``u, v`` multiples of 1/8 (an inverse stereographic projection), so
that the harness's ``rot_axis`` and any other builder use the same exact direction.

Each body (mass centre ``G = O + R_k (c0 + c(t) d)``, offset ``c0`` [m] in body axes, moving along
the unit body direction ``d`` by a law ``c_<body>`` [m] on some bodies: a telescoping arm) has a
mass [kg] and a full inertia tensor about ``G`` in body axes [kg m^2] (products of inertia
included), each entry constant or a smooth law (constant, linear or ``x0 + amp (sin(w t + ph) -
sin(ph))``), designed to stay positive (the tensor diagonally dominant, hence positive definite) on
``[0, 2 T_DESIGN]``; some bodies on revolute and prismatic joints are particles.  Loads: gravity
(``-z``, 9.81 m/s^2), a spring (and sometimes a damper) on a joint coordinate, sometimes a force
``A cos(w t)`` [N] at ``G`` and a torque ``A sin(w t)`` [N m] on the body (ground axes), and on some
bodies one or two contact **pads**: a point fixed in the body, a unilateral spring on
``u = floor - z_pad`` (acting while ``u > 0``, contact state ``J_pad_<body>_<i>``) with a damper
gated by that contact; the floor is set a little below (sometimes above) the pad's start height.

Mass flow (``mass_flow``): ``paper`` (``d(m v)/dt = F``, ``d(I w)/dt + w x I w = M`` in body
axes), ``comoving`` (``m a = F``, ``I w' + w x I w = M``) or ``mixed`` (each body's drawn from a
stream of its own, ``default_rng([seed, 13])``: the tree is otherwise the same).

Everything is drawn from ``numpy.random.default_rng([seed, 27])``, so
``python -m harness run random-spatial-tree --set seed=5 --set n_bodies=3`` rebuilds tree 5 with 3
bodies anywhere.  ``pads=none`` leaves the pads out (same tree otherwise).  ``inertia_frame``
(``ground``/``transposed``) builds *wrong* models for mutation tests: each body's tensor given in
ground axes at the start pose, ``R(0) I R(0)^T``, or rotated the wrong way, ``R(0)^T I R(0)``.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from fractions import Fraction

import numpy as np
import sympy as sp

from cases.random_tree import LawSpec
from harness.case import Case, InputError, register_case
from harness.model import Model, t
from harness.spatial import GROUND, rot_axis, rot_x, rot_y, rot_z

#: the interval the laws are designed for [s]; masses and tensors stay positive on twice that
T_DESIGN = 2.0
#: the largest tree the case builds; a seed alone draws 1..DRAWN_MAX bodies
MAX_BODIES = 10
DRAWN_MAX = 4
MASS_FLOWS = ("paper", "comoving", "mixed")
#: the joint kinds and how many coordinates each has
JOINT_DOF = {"revolute": 1, "universal": 2, "euler_zxz": 3, "euler_xyz": 3, "prismatic": 1}
JOINTS = tuple(JOINT_DOF)
#: the denominator of the stereographic parameters of the unit axes
AXIS_DEN = 8
#: inertia frames: the correct one and two wrong ones (mutation tests)
INERTIA_FRAMES = ("body", "ground", "transposed")
#: a run stops (status ``near_singular``, a finished run) when an Euler joint's middle angle comes
#: this close to its singularity: ``|sin q2|`` (z-x-z) or ``|cos q2|`` (x-y-z) below it
GIMBAL_MARGIN = 0.15
#: the order of a tensor's six entries in :attr:`BodySpec.inertia`
INERTIA_ENTRIES = ("xx", "yy", "zz", "xy", "xz", "yz")


def unit_axis(uv) -> tuple:
    """The exact unit vector ``(2u, 2v, 1 - u^2 - v^2) / (1 + u^2 + v^2)`` (``Fraction`` s) of the
    stereographic parameters ``uv = (i, j)``, ``u = i / AXIS_DEN``, ``v = j / AXIS_DEN``."""
    u, v = Fraction(int(uv[0]), AXIS_DEN), Fraction(int(uv[1]), AXIS_DEN)
    d = 1 + u * u + v * v
    return (2 * u / d, 2 * v / d, (1 - u * u - v * v) / d)


# ---------------------------------------------------------------------------------------------
# the tree description: plain numbers, all drawn from the seed
@dataclass
class PadSpec:
    """A contact pad: the point ``point`` [m] in body axes, pressed into the floor at height
    ``floor`` [m] (ground ``z``) by ``u = floor - z_pad`` while ``u > 0``; stiffness [N/m], damping
    [N s/m] of the gated damper (0: none)."""

    name: str
    point: tuple
    stiffness: float
    damping: float
    floor: float = 0.0


@dataclass
class BodySpec:
    """One body and the joint to its parent (``parent = -1``: the ground).

    Angles in rad, lengths in m; ``q0``/``qd0`` one value per joint coordinate (free joints);
    ``inertia``: six :class:`LawSpec` in the order of :data:`INERTIA_ENTRIES` (None: a particle);
    ``spring``/``damper``: ``(coordinate index in the joint, stiffness [N m/rad or N/m], rest)`` /
    ``(index, damping [N m s/rad or N s/m])``; ``force``/``torque``: ``(amplitude (3,), omega)``.
    """

    name: str
    parent: int
    joint: str
    free: bool
    anchor: tuple
    mount: tuple
    axis_uv: tuple
    motion: LawSpec | None
    q0: tuple
    qd0: tuple
    mass: LawSpec
    inertia: tuple | None
    offset: tuple
    offset_dir_uv: tuple
    offset_motion: LawSpec | None
    pads: list = field(default_factory=list)
    spring: tuple | None = None
    damper: tuple | None = None
    force: tuple | None = None
    torque: tuple | None = None
    mass_flow: str = "paper"

    @property
    def axis(self) -> tuple:
        """The joint's unit axis (revolute) or slide direction (prismatic) in the mount frame."""
        return unit_axis(self.axis_uv)

    @property
    def offset_dir(self) -> tuple:
        """The unit direction (body axes) along which the mass centre moves by ``c_<body>``."""
        return unit_axis(self.offset_dir_uv)

    @property
    def n_dof(self) -> int:
        return JOINT_DOF[self.joint] if self.free else 0

    def coordinate_names(self) -> list:
        """The free joint's coordinate names: ``th_<body>`` (revolute), ``s_<body>`` (prismatic),
        ``th_<body>_1..3`` (universal and Euler joints); none for a prescribed joint."""
        if not self.free:
            return []
        if self.joint == "prismatic":
            return [f"s_{self.name}"]
        if self.joint == "revolute":
            return [f"th_{self.name}"]
        return [f"th_{self.name}_{i + 1}" for i in range(JOINT_DOF[self.joint])]


@dataclass
class SpatialTreeSpec:
    """A whole spatial tree; ``repr`` names the seed and the command that rebuilds it."""

    seed: int
    bodies: list
    options: dict = field(default_factory=dict)

    @property
    def n_bodies(self) -> int:
        return len(self.bodies)

    @property
    def pads(self) -> list:
        return [p for b in self.bodies for p in b.pads]

    @property
    def mass_flows(self) -> set:
        return {b.mass_flow for b in self.bodies}

    def params(self) -> dict:
        """The case parameters that rebuild this tree."""
        return {"seed": self.seed, **self.options}

    def __repr__(self):
        opts = " ".join(f"--set {k}={v}" for k, v in self.options.items())
        kinds = ",".join(("" if b.free else "P") + b.joint for b in self.bodies)
        return (f"SpatialTreeSpec(seed={self.seed}, bodies={self.n_bodies}, pads={len(self.pads)}, "
                f"joints=[{kinds}]; rebuild: python -m harness run random-spatial-tree --set "
                f"seed={self.seed}{' ' + opts if opts else ''})")


def _smooth_or_linear(rng, x0, rel_amp, rel_rate, p_const):
    """A law starting at ``x0``: constant (probability ``p_const``), linear (rate ``<= rel_rate x0 /
    T_DESIGN``) or smooth (``amp <= rel_amp |x0|``)."""
    kind = rng.choice(["constant", "linear", "smooth"], p=[p_const, (1 - p_const) / 2, (1 - p_const) / 2])
    if kind == "constant":
        return LawSpec("constant", x0)
    if kind == "linear":
        return LawSpec("linear", x0, rate=float(rng.uniform(-rel_rate, rel_rate)) * x0 / T_DESIGN)
    return LawSpec("smooth", x0, amp=float(rng.uniform(0.25, 1.0)) * rel_amp * abs(x0),
                   omega=float(rng.uniform(0.5, 4.0)), phase=float(rng.uniform(-math.pi, math.pi)))


def _uv(rng) -> tuple:
    return tuple(int(v) for v in rng.integers(-2 * AXIS_DEN, 2 * AXIS_DEN + 1, 2))


def _joint_start(rng, joint) -> tuple:
    """Initial coordinates of a free joint [rad or m], away from the Euler angles' singularities."""
    if joint == "revolute":
        return (float(rng.uniform(-1.0, 1.0)),)
    if joint == "prismatic":
        return (float(rng.uniform(-0.15, 0.15)),)
    if joint == "universal":
        return tuple(float(v) for v in rng.uniform(-0.8, 0.8, 2))
    if joint == "euler_zxz":
        mid = float(rng.choice([-1, 1]) * rng.uniform(0.6, 1.3))
    else:
        mid = float(rng.uniform(-0.7, 0.7))
    a, c = (float(v) for v in rng.uniform(-1.0, 1.0, 2))
    return (a, mid, c)


def random_spec(seed: int, n_bodies: int = 0, mass_flow: str = "paper", pads: str = "random") -> SpatialTreeSpec:
    """The spatial tree drawn from ``seed``.

    ``n_bodies``: 1..MAX_BODIES, 0 draws it (1..DRAWN_MAX); ``mass_flow``: ``paper``, ``comoving``
    (every body) or ``mixed`` (each body's drawn, 50 %); ``pads``: ``random`` or ``none`` (the pads
    are drawn and then left out: the tree is otherwise the same).
    """
    if mass_flow not in MASS_FLOWS:
        raise InputError(f"random-spatial-tree: mass_flow={mass_flow!r} is not one of {', '.join(MASS_FLOWS)}")
    rng = np.random.default_rng([int(seed), 27])
    n = int(n_bodies) if n_bodies else int(rng.integers(1, DRAWN_MAX + 1))
    specs = []
    for k in range(n):
        parent = int(rng.integers(-1, k)) if k else -1
        joint = str(rng.choice(JOINTS, p=[0.3, 0.2, 0.125, 0.125, 0.25]))
        free = joint not in ("revolute", "prismatic") or bool(rng.random() < 0.7)
        if parent >= 0:
            anchor = (float(rng.uniform(0.2, 0.8)), *(float(v) for v in rng.uniform(-0.2, 0.2, 2)))
        else:
            anchor = tuple(float(v) for v in rng.uniform(-0.3, 0.3, 3))
        mount = tuple(float(v) for v in rng.uniform(-math.pi, math.pi, 3))
        axis_uv = _uv(rng)
        q0 = _joint_start(rng, joint)
        scale = 0.3 if joint == "prismatic" else 1.0
        qd0 = tuple(float(v) * scale for v in rng.uniform(-1.0, 1.0, JOINT_DOF[joint]))
        motion = None
        if not free:
            amp = 0.8 if joint == "revolute" else 0.15
            motion = LawSpec("smooth", q0[0], amp=float(rng.uniform(0.2, 1.0)) * amp,
                             omega=float(rng.uniform(0.5, 4.0)), phase=float(rng.uniform(-math.pi, math.pi)))
        m0 = float(rng.uniform(0.5, 5.0))
        mass = _smooth_or_linear(rng, m0, 0.2, 0.2, 0.4)
        inertia = None
        # a particle only on a one-coordinate joint: two or three angles cannot all move one point
        if rng.random() >= 0.15 or joint not in ("revolute", "prismatic"):
            diag = [float(m0 * rng.uniform(0.01, 0.15)) for _ in range(3)]
            dmin = min(diag)
            inertia = tuple([_smooth_or_linear(rng, d, 0.2, 0.2, 0.5) for d in diag] +
                            [LawSpec("constant", float(rng.uniform(-0.1, 0.1)) * dmin) if rng.random() < 0.7
                             else LawSpec("smooth", float(rng.uniform(-0.1, 0.1)) * dmin,
                                          amp=float(rng.uniform(0.01, 0.05)) * dmin,
                                          omega=float(rng.uniform(0.5, 4.0)),
                                          phase=float(rng.uniform(-math.pi, math.pi)))
                             for _ in range(3)])
        offset = (float(rng.uniform(0.1, 0.5)), *(float(v) for v in rng.uniform(-0.2, 0.2, 2)))
        offset_dir_uv = _uv(rng)
        offset_motion = None
        if rng.random() < 0.3:
            offset_motion = (LawSpec("linear", 0.0, rate=float(rng.uniform(-0.1, 0.1)))
                             if rng.random() < 0.5 else
                             LawSpec("smooth", 0.0, amp=float(rng.uniform(0.02, 0.1)),
                                     omega=float(rng.uniform(0.5, 4.0)),
                                     phase=float(rng.uniform(-math.pi, math.pi))))
        pad_list = []
        if rng.random() < 0.35:
            for i in range(int(rng.integers(1, 3))):
                pad_list.append(PadSpec(
                    name=f"pad_b{k}_{i}", point=tuple(float(v) for v in rng.uniform(-0.4, 0.4, 3)),
                    stiffness=float(rng.uniform(2e3, 1e4)),
                    damping=float(rng.uniform(5.0, 50.0)) if rng.random() < 0.7 else 0.0,
                    floor=-float(rng.uniform(-0.01, 0.08))))  # the gap below the start, set below
        spring = damper = None
        if free:
            idx = int(rng.integers(0, JOINT_DOF[joint]))
            if joint == "prismatic":
                spring = (0, float(rng.uniform(200.0, 1500.0)), 0.0)
            elif joint.startswith("euler"):  # holds the middle angle near its start, away from gimbal lock
                spring = (1, float(rng.uniform(50.0, 200.0)), q0[1])
            elif rng.random() < 0.6:
                spring = (idx, float(rng.uniform(2.0, 40.0)), float(rng.uniform(-0.5, 0.5)))
            if rng.random() < 0.3:
                damper = (idx, float(rng.uniform(1.0, 10.0)) if joint == "prismatic"
                          else float(rng.uniform(0.05, 1.0)))
        force = torque = None
        if rng.random() < 0.25:
            force = (tuple(float(v) for v in rng.uniform(-10.0, 10.0, 3)), float(rng.uniform(0.5, 5.0)))
        if inertia is not None and rng.random() < 0.25:
            torque = (tuple(float(v) for v in rng.uniform(-2.0, 2.0, 3)), float(rng.uniform(0.5, 5.0)))
        specs.append(BodySpec(
            name=f"b{k}", parent=parent, joint=joint, free=free, anchor=anchor, mount=mount,
            axis_uv=axis_uv, motion=motion, q0=q0 if free else (), qd0=qd0 if free else (),
            mass=mass, inertia=inertia, offset=offset, offset_dir_uv=offset_dir_uv,
            offset_motion=offset_motion, pads=pad_list, spring=spring, damper=damper, force=force,
            torque=torque))
    if not any(b.free for b in specs):
        b = specs[0]  # a revolute or prismatic joint: it starts where its law did
        b.free, b.q0, b.qd0, b.motion = True, (b.motion.x0,), (0.0,), None
        if b.joint == "prismatic" and b.spring is None:
            b.spring = (0, 500.0, 0.0)
    frng = np.random.default_rng([int(seed), 13])
    for b in specs:
        b.mass_flow = ("comoving" if frng.random() < 0.5 else "paper") if mass_flow == "mixed" else mass_flow
    spec = SpatialTreeSpec(int(seed), specs)
    # the floors: the drawn gap below each pad's start height (ground z at q0, t = 0)
    start = start_poses(spec)
    for k, b in enumerate(specs):
        R, o = start[k]
        for p in b.pads:
            p.floor = float((o + R @ np.asarray(p.point))[2]) + p.floor
    if pads == "none":
        for b in specs:
            b.pads = []
    opts = {}
    if n_bodies:
        opts["n_bodies"] = int(n_bodies)
    if mass_flow != "paper":
        opts["mass_flow"] = mass_flow
    if pads != "random":
        opts["pads"] = pads
    spec.options = opts
    return spec


# ---------------------------------------------------------------------------------------------
def coordinate_names(spec: SpatialTreeSpec) -> list:
    """The generalized coordinates in generation order (body by body, joint coordinates in order)."""
    return [nm for b in spec.bodies for nm in b.coordinate_names()]


def initial_state(spec: SpatialTreeSpec) -> dict:
    """``name -> (q0, q'0)`` of every generalized coordinate [rad or m, rad/s or m/s]."""
    return {nm: (x, v) for b in spec.bodies for nm, x, v in zip(b.coordinate_names(), b.q0, b.qd0)}


def mount_rotation(b: BodySpec):
    """The constant mount rotation ``rot_z(a) rot_x(b) rot_z(c)`` (floats)."""
    a, bb, c = b.mount
    return rot_z(a) * rot_x(bb) * rot_z(c)


def joint_rotation(b: BodySpec, x: list):
    """The joint's rotation in the mount frame for its coordinates ``x`` (symbols or numbers)."""
    if b.joint == "revolute":
        return rot_axis([sp.Rational(c.numerator, c.denominator) for c in b.axis], x[0])
    if b.joint == "universal":
        return rot_x(x[0]) * rot_y(x[1])
    if b.joint == "euler_zxz":
        return rot_z(x[0]) * rot_x(x[1]) * rot_z(x[2])
    if b.joint == "euler_xyz":
        return rot_x(x[0]) * rot_y(x[1]) * rot_z(x[2])
    return sp.eye(3)


def _exact(v) -> list:
    return [sp.Rational(c.numerator, c.denominator) for c in v]


def kinematics(spec: SpatialTreeSpec, coords: dict, laws: dict) -> list:
    """Per body ``(frame, G)``: the body frame (:class:`harness.spatial.Frame`, origin at the joint)
    and the mass centre [m], ground axes, for joint coordinates ``coords`` (name -> symbol or
    number; a prescribed joint's ``p_<body>``) and law values ``laws`` (``c_<body>``)."""
    frames = {-1: GROUND}
    out = []
    for k, b in enumerate(spec.bodies):
        P = frames[b.parent]
        R0 = mount_rotation(b)
        x = [coords[nm] for nm in b.coordinate_names()] if b.free else [coords[f"p_{b.name}"]]
        if b.joint == "prismatic":
            e = R0 * sp.Matrix(_exact(b.axis))
            F = P.frame(R0, [a + x[0] * c for a, c in zip(b.anchor, e)])
        else:
            F = P.frame(R0 * joint_rotation(b, x), b.anchor)
        c = list(b.offset)
        if b.offset_motion is not None:
            c = [ci + laws[f"c_{b.name}"] * di for ci, di in zip(c, _exact(b.offset_dir))]
        frames[k] = F
        out.append((F, F.point(c)))
    return out


def start_poses(spec: SpatialTreeSpec) -> list:
    """``(R, origin)`` of every body frame at ``q0``, ``t = 0`` as numpy arrays (the pads' floors)."""
    coords = {nm: x for nm, (x, _) in initial_state(spec).items()}
    coords.update({f"p_{b.name}": b.motion.x0 for b in spec.bodies if not b.free})
    laws = {f"c_{b.name}": b.offset_motion.x0 for b in spec.bodies if b.offset_motion is not None}
    return [(np.array(F.R.evalf(), float), np.array([float(sp.N(c)) for c in F.origin]))
            for F, _ in kinematics(spec, coords, laws)]


def _law_entry(ls: LawSpec):
    return ls.x0 if ls.kind == "constant" else ls.law()


def build_model(spec: SpatialTreeSpec, inertia_frame: str = "body") -> Model:
    """The :class:`harness.model.Model` of ``spec``.

    ``inertia_frame``: ``body`` (correct); ``ground`` (each tensor replaced by ``R(0) I R(0)^T``,
    its components in ground axes at the start pose) or ``transposed`` (``R(0)^T I R(0)``):
    deliberately wrong models (time laws of the tensor then enter at their start values).
    """
    if inertia_frame not in INERTIA_FRAMES:
        raise InputError(f"random-spatial-tree: inertia_frame={inertia_frame!r} is not one of "
                         f"{', '.join(INERTIA_FRAMES)}")
    m = Model(f"random-spatial-tree-{spec.seed}")
    names = coordinate_names(spec)
    coords = dict(zip(names, m.coordinates(names)))
    for b in spec.bodies:
        if not b.free:
            coords[f"p_{b.name}"] = m.prescribed(f"p_{b.name}", b.motion.law())
    laws = {f"c_{b.name}": m.law(f"c_{b.name}", b.offset_motion.law())
            for b in spec.bodies if b.offset_motion is not None}
    start = start_poses(spec) if inertia_frame != "body" else None
    for k, (b, (F, G)) in enumerate(zip(spec.bodies, kinematics(spec, coords, laws))):
        flow = b.mass_flow if b.mass_flow != "paper" else None
        mass = b.mass.x0 if b.mass.kind == "constant" else b.mass.law()
        if b.inertia is None:
            inertia = 0
        else:
            e = dict(zip(INERTIA_ENTRIES, b.inertia))
            if inertia_frame == "body":
                xx, yy, zz, xy, xz, yz = (_law_entry(e[k_]) for k_ in INERTIA_ENTRIES)
                inertia = [[xx, xy, xz], [xy, yy, yz], [xz, yz, zz]]
            else:
                I0 = np.array([[e["xx"].x0, e["xy"].x0, e["xz"].x0], [e["xy"].x0, e["yy"].x0, e["yz"].x0],
                               [e["xz"].x0, e["yz"].x0, e["zz"].x0]])
                R = start[k][0]
                Iw = R @ I0 @ R.T if inertia_frame == "ground" else R.T @ I0 @ R
                Iw = 0.5 * (Iw + Iw.T)
                inertia = [[float(Iw[i, j]) for j in range(3)] for i in range(3)]
        m.add_body(b.name, mass, G, inertia=inertia, rotation=F.R, mass_flow=flow)
        x = [coords[nm] for nm in b.coordinate_names()]
        if b.spring is not None:
            i, kk, rest = b.spring
            m.add_spring(f"k_{b.name}", x[i] - rest, kk)
        if b.damper is not None:
            i, c = b.damper
            m.add_damper(f"d_{b.name}", x[i], c)
        if b.force is not None:
            A, w = b.force
            m.add_point_force(f"F_{b.name}", G, tuple(a * sp.cos(w * t) for a in A))
        if b.torque is not None:
            A, w = b.torque
            m.add_torque(f"M_{b.name}", b.name, tuple(a * sp.sin(w * t) for a in A))
        if b.free and b.joint.startswith("euler"):
            f = sp.sin if b.joint == "euler_zxz" else sp.cos
            m.stop_when(f"gimbal_{b.name}", GIMBAL_MARGIN ** 2 - f(x[1]) ** 2, status="near_singular")
        for p in b.pads:
            u = p.floor - F.point(p.point)[2]
            m.add_spring(p.name, u, p.stiffness, unilateral=True)
            if p.damping:
                m.add_damper(f"{p.name}_damper", u, p.damping, gate=p.name)
    return m


# ---------------------------------------------------------------------------------------------
@register_case
class RandomSpatialTree(Case):
    name = "random-spatial-tree"
    order = 91
    in_report = False  # a generator of models, for the tests
    description = (f"random spatial body tree from a seed: 1-{MAX_BODIES} bodies on revolute, universal, "
                   "Euler-angle and prismatic joints (free or prescribed), full inertia tensors, varying "
                   "masses and tensors, moving mass centres, contact pads")
    params = {"seed": 0, "n_bodies": 0, "mass_flow": "paper", "pads": "random", "inertia_frame": "body",
              "t_end": T_DESIGN}
    choices = {"mass_flow": MASS_FLOWS, "pads": ("random", "none"), "inertia_frame": INERTIA_FRAMES}
    param_info = {
        "seed": ("", "seed of the tree: every body, joint, law, pad and initial value is drawn from it"),
        "n_bodies": ("", f"number of bodies, 1..{MAX_BODIES}; 0: drawn from the seed (1..{DRAWN_MAX})"),
        "mass_flow": ("", "paper | comoving | mixed: the shed mass leaves at rest (d(m v)/dt = F, "
                          "d(I w)/dt + w x I w = M), with the body (m a = F), or each body's law drawn"),
        "pads": ("", "random | none: the drawn contact pads, or none (the tree otherwise the same)"),
        "inertia_frame": ("", "body | ground | transposed: the tensors in body axes (correct), or "
                              "deliberately wrong: R(0) I R(0)^T or R(0)^T I R(0) (mutation tests)"),
        "t_end": ("s", f"end time of the run (<= {2 * T_DESIGN:g} s, the laws' design range)"),
    }
    state_params = ("t_end",)
    t_end = T_DESIGN
    h = 0.001

    def check_params(self, p):
        if p["seed"] < 0:
            raise InputError(f"random-spatial-tree: seed={p['seed']} must be a non-negative integer")
        if not (0 <= p["n_bodies"] <= MAX_BODIES):
            raise InputError(f"random-spatial-tree: n_bodies={p['n_bodies']} must be 1..{MAX_BODIES} "
                             f"(0: drawn from the seed)")
        if not (0 < p["t_end"] <= 2 * T_DESIGN):
            raise InputError(f"random-spatial-tree: t_end={p['t_end']:g} s is outside (0, {2 * T_DESIGN:g}] s, "
                             f"the laws' design range")

    def spec(self, p) -> SpatialTreeSpec:
        return random_spec(p["seed"], p["n_bodies"], p["mass_flow"], p["pads"])

    def build_model(self, p):
        return build_model(self.spec(p), inertia_frame=p["inertia_frame"])

    def initial_state(self, problem, p):
        st = initial_state(self.spec(p))
        return [st[nm][0] for nm in problem.names], [st[nm][1] for nm in problem.names]


def spatial_tree_specs(max_bodies: int = DRAWN_MAX, min_bodies: int = 1, mass_flow=MASS_FLOWS,
                       pads: str = "random"):
    """A hypothesis strategy of :class:`SpatialTreeSpec` (a seed, a body count, a mass-flow law), so
    that a failing example prints the seed and the command that rebuilds the tree."""
    from hypothesis import strategies as st

    flows = (mass_flow,) if isinstance(mass_flow, str) else tuple(mass_flow)
    return st.builds(random_spec, seed=st.integers(0, 2**31 - 1),
                     n_bodies=st.integers(min_bodies, max_bodies),
                     mass_flow=st.sampled_from(flows), pads=st.just(pads))
