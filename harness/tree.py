"""A joint tree: bodies hung on their parents by joints, the description both generators read.

A :class:`Tree` is a list of bodies in topological order (a parent before its children).  Body
``k`` hangs on its parent (an earlier body, or the ground) by one joint:

* its **joint frame** is the parent's body frame turned by the constant ``rotation`` ``R0`` (3x3
  numbers, joint-frame axes -> parent axes) with its origin at ``offset`` ``r0`` (parent axes) [m];
* the joint moves the body frame in the joint frame, by ``s = q - ref`` for a 1-dof joint:

  - :class:`Revolute` ``(axis, anchor)``: a turn by ``s`` [rad] about the unit ``axis`` through
    the point ``anchor`` (joint-frame axes; at ``s = 0`` the body frame is the joint frame), so the
    body's rotation is ``R_p R0 rot_axis(axis, s)`` and its origin ``O_p + R_p (r0 + R0 (a - R a))``;
  - :class:`Prismatic` ``(axis)``: a slide by ``s`` [m] along the unit ``axis``;
  - :class:`Spherical` ``(anchor)``: three angles ``NAME_rz, NAME_ry, NAME_rx`` [rad],
    ``R = rot_z rot_y rot_x`` about ``anchor`` (the MuJoCo importer's ball joint; singular at
    ``NAME_ry = +-90 deg``);
  - :class:`Fixed`: no motion (a welded body, or a frame of a body with several joints);

* a 1-dof joint is either free (a generalized coordinate named ``coordinate``, default the body's
  name) or **prescribed** by a time law (``prescribed=law``; its value, rate and acceleration come
  from the law, named like the coordinate).

Each body has a mass [kg], a mass centre ``com`` (body axes, from the body frame's origin) [m] and
an inertia tensor about the mass centre in body axes [kg m^2] (3x3, 3 principal moments or 0);
each of them, entry by entry, a number or a :class:`harness.laws.TimeLaw` (laws ``m_<body>``,
``c_<body>_x|y|z``, ``j_<body>_xx|xy|...``).  A body of mass 0 and inertia 0 is a massless frame.
Loads: gravity along ``-z`` (``g``), and per coordinate a spring, a damper, an armature (a rotor
inertia, ``T += 1/2 a q'^2``) or a unilateral contact spring ``u = side (q - at)`` (compressed while
``u > 0``).  The mass-flow laws are the
harness's (``paper``, ``comoving``, ``Ejection`` with constant numbers), for the tree or per body.

Two generators read it: :meth:`Tree.to_model` expands it into a :class:`harness.model.Model`
(positions and rotations as expressions, for Nielsen's equations) and
:mod:`harness.recursive` runs it as arrays (Newton-Euler and the articulated-body algorithm,
compiled once for every tree).  Units SI, angles in rad.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Sequence

import numpy as np
import sympy as sp

from .errors import ModelError
from .laws import TimeLaw, as_law
from .mass_flow import Comoving, Ejection, Paper, as_mass_flow
from .model import G_ACC, LawSymbol, law_breakpoints

__all__ = ["Revolute", "Prismatic", "Spherical", "Fixed", "Tree", "TreeBody", "JointLoad",
           "JointContact"]

_AXES = "xyz"


def _unit(v, what) -> tuple:
    v = tuple(float(c) for c in v)
    if len(v) != 3:
        raise ModelError(f"{what} needs 3 components, got {len(v)}")
    n = math.sqrt(sum(c * c for c in v))
    if n == 0.0:
        raise ModelError(f"{what} is the zero vector; give a direction such as (1, 0, 0)")
    return tuple(c / n for c in v)


def _vec3(v, what) -> tuple:
    v = tuple(float(c) for c in v)
    if len(v) != 3:
        raise ModelError(f"{what} needs 3 components, got {len(v)}")
    return v


@dataclass(frozen=True)
class Revolute:
    """A hinge: a turn by ``q - ref`` [rad] about the unit ``axis`` through ``anchor`` (joint frame)."""

    axis: Sequence = (1.0, 0.0, 0.0)
    anchor: Sequence = (0.0, 0.0, 0.0)
    ref: float = 0.0
    kind = "revolute"
    dof = 1


@dataclass(frozen=True)
class Prismatic:
    """A slide by ``q - ref`` [m] along the unit ``axis`` (joint frame)."""

    axis: Sequence = (0.0, 0.0, 1.0)
    ref: float = 0.0
    kind = "prismatic"
    dof = 1
    anchor = (0.0, 0.0, 0.0)


@dataclass(frozen=True)
class Spherical:
    """A ball joint about ``anchor`` (joint frame): three angles, ``R = rot_z rot_y rot_x``."""

    anchor: Sequence = (0.0, 0.0, 0.0)
    kind = "spherical"
    dof = 3
    axis = (0.0, 0.0, 0.0)
    ref = 0.0


@dataclass(frozen=True)
class Fixed:
    """No motion: the body frame is the joint frame."""

    kind = "fixed"
    dof = 0
    axis = (0.0, 0.0, 0.0)
    anchor = (0.0, 0.0, 0.0)
    ref = 0.0


#: joint kind -> the code of the compiled recursion (:mod:`harness.recursive.kernels`)
JOINT_CODES = {"fixed": 0, "revolute": 1, "prismatic": 2, "spherical": 3}


@dataclass
class TreeBody:
    """One body of a :class:`Tree` (see the module docstring): numbers, or law indices."""

    name: str
    parent: int                 #: index of the parent body, -1 for the ground
    joint: object
    R0: np.ndarray              #: joint frame axes -> parent body axes
    r0: np.ndarray              #: joint frame origin, parent body axes [m]
    coordinates: list           #: names of its generalized coordinates (0, 1 or 3)
    prescribed: str | None      #: the law naming a prescribed joint's motion
    mass: object                #: a number or a law name
    com: list                   #: 3 numbers or law names
    inertia: list               #: 3x3 numbers or law names (symmetric)
    mass_flow: object = None    #: None: the tree's


@dataclass
class JointLoad:
    """A spring ``-k (q - ref)`` and a damper ``-c q'`` on one coordinate [N or N m]."""

    coordinate: str
    stiffness: float = 0.0
    ref: float = 0.0
    damping: float = 0.0
    name: str = ""
    armature: float = 0.0


@dataclass
class JointContact:
    """A unilateral spring on ``u = side (q - at)``: ``V = 1/2 k J u^2``, ``J = 1`` while ``u > 0``."""

    name: str
    coordinate: str
    stiffness: float
    at: float = 0.0
    side: float = 1.0


class Tree:
    """A joint tree (module docstring).  Build it with :meth:`add_body` and the load methods."""

    def __init__(self, name: str, g: float = G_ACC, datum: float = 0.0, mass_flow="paper"):
        as_mass_flow(mass_flow)
        self.name = name
        self.g = float(g)
        self.datum = float(datum)
        self.mass_flow = mass_flow
        self.bodies: list[TreeBody] = []
        self.coordinates: list[str] = []
        self.laws: list[LawSymbol] = []
        self.loads: list[JointLoad] = []
        self.joint_contacts: list[JointContact] = []
        self.notes: list[str] = []
        #: what the protocol's ``model`` carries for the driver (a tree has no stops or outputs)
        self.stops: list = []
        self.outputs: dict = {}

    # -- building -------------------------------------------------------------------------------
    def _names(self) -> set:
        return set(self.coordinates) | {ls.name for ls in self.laws}

    def _law(self, name: str, law, kind="parameter") -> str:
        if name in self._names():
            raise ModelError(f"name {name!r} used twice")
        self.laws.append(LawSymbol(name, as_law(law), sp.Symbol(name, real=True), kind))
        return name

    def _entry(self, value, name: str, what: str):
        if isinstance(value, TimeLaw):
            return self._law(name, value)
        try:
            v = float(value)
        except (TypeError, ValueError):
            raise ModelError(f"{what}: {value!r} is not a number or a TimeLaw") from None
        if not math.isfinite(v):
            raise ModelError(f"{what}: {value!r} is not finite")
        return v

    def index(self, name) -> int:
        """The index of the body named ``name`` (-1 for None: the ground)."""
        if name is None:
            return -1
        for k, b in enumerate(self.bodies):
            if b.name == name:
                return k
        raise ModelError(f"no body {name!r} in tree {self.name!r} (known: "
                         f"{', '.join(b.name for b in self.bodies) or 'none'})")

    def add_body(self, name: str, parent: str | None = None, joint=None, offset=(0, 0, 0),
                 rotation=None, mass=0.0, com=(0, 0, 0), inertia=0.0, coordinate: str | None = None,
                 prescribed=None, mass_flow=None) -> TreeBody:
        """Add body ``name`` on ``parent`` (a body's name, None: the ground) by ``joint``
        (default :class:`Revolute` about ``x``); see the module docstring for the rest."""
        w = f"body {name!r}"
        if any(b.name == name for b in self.bodies):
            raise ModelError(f"{w}: name used twice")
        joint = Revolute() if joint is None else joint
        if not isinstance(joint, (Revolute, Prismatic, Spherical, Fixed)):
            raise ModelError(f"{w}: joint must be Revolute, Prismatic, Spherical or Fixed "
                             f"(harness.tree), got {joint!r}")
        if joint.kind in ("revolute", "prismatic"):
            joint = type(joint)(**{**joint.__dict__, "axis": _unit(joint.axis, f"{w}: the axis")})
        if joint.kind in ("revolute", "spherical"):
            joint = type(joint)(**{**joint.__dict__, "anchor": _vec3(joint.anchor, f"{w}: the anchor")})
        R0 = np.eye(3) if rotation is None else np.asarray(rotation, float)
        if R0.shape != (3, 3) or np.abs(R0.T @ R0 - np.eye(3)).max() > 1e-9 or np.linalg.det(R0) <= 0:
            raise ModelError(f"{w}: rotation must be a 3x3 rotation matrix (joint axes -> parent "
                             f"axes), orthonormal with det +1")
        coords, law = [], None
        stem = coordinate or name
        if prescribed is not None:
            if joint.dof != 1:
                raise ModelError(f"{w}: only a revolute or prismatic joint can be prescribed")
            law = self._law(stem, prescribed, kind="prescribed")
        elif joint.dof == 1:
            coords = [stem]
        elif joint.dof == 3:
            coords = [f"{stem}_r{a}" for a in "zyx"]
        for c in coords:
            if c in self._names():
                raise ModelError(f"{w}: name {c!r} used twice")
        if mass_flow is not None:
            as_mass_flow(mass_flow)
        body = TreeBody(name, self.index(parent), joint, R0, np.array(_vec3(offset, f"{w}: offset")),
                        coords, law, None, [], [], mass_flow)
        self.coordinates += coords
        body.mass = self._entry(mass, f"m_{name}", f"{w}: mass")
        body.com = [self._entry(c, f"c_{name}_{a}", f"{w}: com") for c, a in zip(_vec3_any(com, w), _AXES)]
        body.inertia = self._tensor(name, inertia)
        _check_constant_mass(body)
        self._check_flow(body)
        self.bodies.append(body)
        return body

    def _tensor(self, name, inertia) -> list:
        w = f"body {name!r}"
        if not isinstance(inertia, (list, tuple, np.ndarray)):
            if isinstance(inertia, TimeLaw) or float(inertia) != 0.0:
                raise ModelError(f"{w}: inertia is a 3x3 tensor, 3 principal moments or 0")
            inertia = (0.0, 0.0, 0.0)
        rows = [list(r) if isinstance(r, (list, tuple, np.ndarray)) else r for r in inertia]
        if len(rows) == 3 and not any(isinstance(r, list) for r in rows):
            rows = [[rows[i] if i == j else 0.0 for j in range(3)] for i in range(3)]
        if len(rows) != 3 or any(not isinstance(r, list) or len(r) != 3 for r in rows):
            raise ModelError(f"{w}: inertia is a 3x3 tensor, 3 principal moments or 0")
        out = [[None] * 3 for _ in range(3)]
        for i in range(3):
            for j in range(i, 3):
                a, b = rows[i][j], rows[j][i]
                # two laws: the upper triangle's is taken (as Model.add_body does)
                if isinstance(a, TimeLaw) != isinstance(b, TimeLaw) \
                        or not isinstance(a, TimeLaw) and float(a) != float(b):
                    raise ModelError(f"{w}: the inertia tensor is not symmetric (I_{_AXES[i]}"
                                     f"{_AXES[j]} != I_{_AXES[j]}{_AXES[i]})")
                out[i][j] = out[j][i] = self._entry(a, f"j_{name}_{_AXES[i]}{_AXES[j]}",
                                                    f"{w}: inertia")
        return out

    def _check_flow(self, body):
        law = self.flow_of(body)
        if isinstance(law, Ejection):
            if len(law.velocity) != 3:
                raise ModelError(f"body {body.name!r}: Ejection velocity and point need 3 "
                                 f"components (body axes) in a tree")
            try:
                [float(c) for c in (*law.velocity, *law.offset)]
            except TypeError:
                raise ModelError(f"body {body.name!r}: a tree's Ejection takes numbers (velocity "
                                 f"and point); use a Model for expressions") from None

    def flow_of(self, body) -> object:
        return as_mass_flow(body.mass_flow if body.mass_flow is not None else self.mass_flow)

    def _coordinate(self, name, what) -> str:
        if name not in self.coordinates:
            raise ModelError(f"{what}: {name!r} is not a coordinate of tree {self.name!r} (known: "
                             f"{', '.join(self.coordinates) or 'none'})")
        return name

    def add_joint_spring(self, coordinate: str, stiffness: float, ref: float = 0.0, damping: float = 0.0):
        """A spring ``-k (q - ref)`` [N/m or N m/rad] (and a damper ``-c q'``) on a coordinate."""
        c = self._coordinate(coordinate, "joint spring")
        for ld in self.loads:
            if ld.coordinate == c and (ld.stiffness and stiffness or ld.damping and damping):
                raise ModelError(f"coordinate {c!r} has a {'spring' if stiffness else 'damper'} "
                                 f"already; give one spring and one damper per coordinate")
        self.loads.append(JointLoad(c, float(stiffness), float(ref), float(damping),
                                    f"spring_{c}" if stiffness else f"damper_{c}"))

    def add_armature(self, coordinate: str, armature: float):
        """A rotor inertia on a 1-dof joint: ``T += 1/2 a q'^2`` [kg m^2 or kg] (MuJoCo's armature)."""
        c = self._coordinate(coordinate, "armature")
        if any(ld.coordinate == c and ld.armature for ld in self.loads):
            raise ModelError(f"coordinate {c!r} has an armature already")
        self.loads.append(JointLoad(c, name=f"armature_{c}", armature=float(armature)))

    def add_joint_damper(self, coordinate: str, damping: float):
        """A viscous damper ``-c q'`` [N s/m or N m s/rad] on a coordinate."""
        self.add_joint_spring(coordinate, 0.0, 0.0, damping)

    def add_joint_contact(self, name: str, coordinate: str, stiffness: float, at: float = 0.0,
                          side: float = 1.0):
        """A unilateral spring (a bumper) on ``u = side (q - at)``, pushing back while ``u > 0``."""
        c = self._coordinate(coordinate, f"contact {name!r}")
        if side not in (1, -1, 1.0, -1.0):
            raise ModelError(f"contact {name!r}: side is +1 (stop above at) or -1 (below), got {side}")
        if name in {k.name for k in self.joint_contacts}:
            raise ModelError(f"contact {name!r}: name used twice")
        self.joint_contacts.append(JointContact(name, c, float(stiffness), float(at), float(side)))

    # -- what the protocol's model carries ----------------------------------------------------
    @property
    def contacts(self) -> list:
        return self.joint_contacts

    def breakpoints(self, t0: float, t1: float) -> list[float]:
        return law_breakpoints(self.laws, t0, t1)

    def coordinate_units(self) -> dict:
        """``{coordinate: "rad" | "m"}`` from the joints (a slide's coordinate is a length)."""
        return {c: ("m" if b.joint.kind == "prismatic" else "rad")
                for b in self.bodies for c in b.coordinates}

    # what a listing reads of a model (harness cases): the coordinates, dimension, bodies with mass
    @property
    def q(self) -> list:
        return [sp.Symbol(c, real=True) for c in self.coordinates]

    dimension = 3

    @property
    def moving_bodies(self) -> list:
        return [b for b in self.bodies if not _massless(b)]

    @property
    def depth(self) -> int:
        """The most bodies on one path from the ground (massless frames included)."""
        level = []
        for b in self.bodies:
            level.append(1 + (level[b.parent] if b.parent >= 0 else 0))
        return max(level, default=0)

    @property
    def n_moving(self) -> int:
        """Bodies with mass (the size ``--generator auto`` looks at)."""
        return len(self.moving_bodies)

    def validate(self):
        if not self.coordinates:
            raise ModelError(f"tree {self.name!r} has no generalized coordinate")
        if not any(not _massless(b) for b in self.bodies):
            raise ModelError(f"tree {self.name!r} has no body with mass")

    # -- Nielsen's generator -------------------------------------------------------------------
    def to_model(self, planar: bool = False):
        """The :class:`harness.model.Model` of this tree for Nielsen's generator: each body with
        mass at ``frame.point(com)`` with ``rotation = frame.R`` (spatial), or, with ``planar=True``,
        at ``(y, z)`` turned by its angle about ``x`` (every joint must then move in the plane
        ``x = 0``: revolute about ``+-x``, prismatic and offsets in ``y, z``, rotations about ``x``)."""
        from .model import Model
        from .spatial import Frame, rot_axis, rot_x, rot_y, rot_z

        self.validate()
        model = Model(self.name, g=self.g, datum=self.datum, mass_flow=self.mass_flow)
        model.notes = list(self.notes)
        sym = {}
        qsyms = model.coordinates(self.coordinates) if self.coordinates else []
        sym.update({s.name: s for s in qsyms})
        for ls in self.laws:
            sym[ls.name] = model.law(ls.name, ls.law, kind=ls.kind)

        def val(x):
            return sym[x] if isinstance(x, str) else _num(x)

        frames, angles = {}, {}
        for k, b in enumerate(self.bodies):
            parent = frames.get(b.parent, Frame()) if b.parent >= 0 else Frame()
            angle = angles.get(b.parent, sp.S.Zero) if b.parent >= 0 else sp.S.Zero
            if planar:
                _check_planar(b)
                angle += math.atan2(b.R0[2, 1], b.R0[1, 1]) if b.R0[1, 1] != 1.0 else 0
            jf = parent.frame(sp.ImmutableMatrix(3, 3, [_num(c) for c in b.R0.ravel()]),
                              tuple(_num(c) for c in b.r0))
            j = b.joint
            s = (val(b.prescribed) if b.prescribed else sym[b.coordinates[0]]) if j.dof == 1 else None
            if j.dof == 1:
                s = s - _num(j.ref)
            if j.kind == "revolute":
                rot = rot_axis(tuple(_num(c) for c in j.axis), s)
                if planar:
                    angle += s * (1 if j.axis[0] > 0 else -1)
            elif j.kind == "spherical":
                a, bb, c = (sym[n] for n in b.coordinates)
                rot = rot_z(a) * rot_y(bb) * rot_x(c)
            else:
                rot = None
            if j.kind == "prismatic":
                f = Frame(jf.R, jf.point(tuple(_num(c) * s for c in j.axis)))
            elif rot is not None:
                anchor = tuple(_num(c) for c in j.anchor)
                R = sp.ImmutableMatrix(jf.R * rot)
                off = Frame(R).vector(anchor)
                f = Frame(R, tuple(p - o for p, o in zip(jf.point(anchor), off)))
            else:
                f = jf
            frames[k], angles[k] = f, angle
            if _massless(b):
                continue
            com = f.point(tuple(val(c) for c in b.com))
            mass = val(b.mass)
            flow = b.mass_flow
            if planar:
                model.add_body(b.name, mass, com[1:], inertia=val(b.inertia[0][0]), angle=angle,
                               mass_flow=_planar_flow(flow))
            else:
                I = sp.ImmutableMatrix(3, 3, lambda i, jj: val(b.inertia[i][jj]))
                model.add_body(b.name, mass, com, inertia=I, rotation=f.R, mass_flow=flow)
        if planar:
            model.mass_flow = _planar_flow(model.mass_flow)
        for ld in self.loads:
            q = sym[ld.coordinate]
            if ld.stiffness:
                model.add_spring(f"spring_{ld.coordinate}", q - _num(ld.ref), ld.stiffness)
            if ld.damping:
                model.add_damper(f"damper_{ld.coordinate}", q, ld.damping)
            if ld.armature:  # a point "mass" a moving along x by q at height 0: no weight
                model.add_body(f"armature_{ld.coordinate}", ld.armature,
                               (q, 0) if planar else (q, 0, 0))
        for c in self.joint_contacts:
            model.add_spring(c.name, _num(c.side) * (sym[c.coordinate] - _num(c.at)), c.stiffness,
                             unilateral=True)
        return model


def _check_constant_mass(b: TreeBody):
    """Refuse a negative constant mass and a constant tensor that is not positive definite (or
    zero: a particle); law-valued ones are checked over the run's interval."""
    if not isinstance(b.mass, str) and b.mass < 0.0:
        raise ModelError(f"body {b.name!r}: mass {b.mass} kg is negative")
    if any(isinstance(e, str) for r in b.inertia for e in r):
        return
    I = np.array(b.inertia, float)
    if np.any(I != 0.0) and (np.linalg.eigvalsh(I).min() <= 0.0):
        raise ModelError(f"body {b.name!r}: the inertia tensor {I.tolist()} is not positive "
                         f"definite (a physical tensor has positive principal moments)")


def _vec3_any(v, w) -> list:
    v = list(v)
    if len(v) != 3:
        raise ModelError(f"{w}: com needs 3 components (body axes), got {len(v)}")
    return v


def _num(v):
    """A float as a sympy number; exact zeros and ones stay exact (shorter expressions)."""
    v = float(v)
    if v == 0.0:
        return sp.S.Zero
    if v in (1.0, -1.0):
        return sp.Integer(int(v))
    return sp.Float(v)


def _massless(b: TreeBody) -> bool:
    return b.mass == 0.0 and all(e == 0.0 for row in b.inertia for e in row)


def _check_planar(b: TreeBody):
    w = f"body {b.name!r}"
    j = b.joint
    bad = None
    if j.kind == "spherical":
        bad = "a spherical joint"
    elif j.kind == "revolute" and (abs(abs(j.axis[0]) - 1.0) > 1e-15):
        bad = f"a revolute axis {j.axis} not along x"
    elif j.kind == "prismatic" and j.axis[0] != 0.0:
        bad = f"a prismatic axis {j.axis} out of the plane"
    elif b.r0[0] != 0.0 or j.anchor[0] != 0.0 or (not isinstance(b.com[0], str) and b.com[0] != 0.0):
        bad = "an offset, anchor or mass centre off the plane x = 0"
    elif abs(b.R0[0, 0] - 1.0) > 1e-15:
        bad = "a joint rotation not about x"
    if bad:
        raise ModelError(f"{w}: a planar expansion needs every joint in the plane x = 0; it has {bad}")


def _planar_flow(flow):
    if isinstance(flow, Ejection):
        return Ejection(tuple(flow.velocity)[1:], None if flow.point is None else tuple(flow.point)[1:])
    return flow


def flow_code(law) -> tuple[int, tuple]:
    """``(code, (u, p))`` of a mass-flow law for the compiled recursion: 0 paper, 1 comoving,
    2 Ejection with its relative velocity ``u`` and point ``p`` (body axes)."""
    law = as_mass_flow(law)
    if isinstance(law, Ejection):
        return 2, tuple(float(c) for c in (*law.velocity, *law.offset))
    if isinstance(law, Comoving):
        return 1, (0.0,) * 6
    if isinstance(law, Paper):
        return 0, (0.0,) * 6
    raise ModelError(f"mass flow {law!r} is not one the recursive generator knows")
