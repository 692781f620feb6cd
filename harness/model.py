"""Model description: bodies with time-varying mass, prescribed motions, springs, dampers.

Conventions (method.md): planar models live in the ground plane ``y`` horizontal (right), ``z``
vertical (up), angles about ``x``; spatial models (bodies with 3-component positions) in the ground
frame ``x, y`` horizontal, ``z`` up, of which the plane is ``x = 0``.  Gravity ``g = 9.81 m/s^2``
along ``-z``; potential-energy datum ``z = datum`` (default 0, ground level); SI units, angles in
rad, counter-clockwise positive.

A model is declarative: expressions are sympy expressions in

* the generalized coordinates ``q`` (``Model.coordinates``) and, for forces only, their velocities
  ``q'`` (``Model.velocities``);
* time-law symbols (``Model.law``): prescribed coordinates ``p(t)`` and any other law (mass, inertia,
  a mass-centre offset), each backed by a :class:`harness.laws.TimeLaw`;
* the time ``t`` (``harness.model.t``) for explicit time dependence.

The equation generator (:mod:`harness.nielsen`) turns it into ``M(q,t) q'' = r(q,q',t)`` and the
rates of the checking function.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Sequence

import sympy as sp
from sympy.core.function import AppliedUndef

from .errors import ModelError  # noqa: F401 (harness.model.ModelError)
from .laws import TimeLaw, as_law
from .mass_flow import MASS_FLOW_LAWS, Ejection, MassFlow, as_mass_flow  # noqa: F401 (harness.model.Ejection)

#: the time symbol usable in every expression [s]
t = sp.Symbol("t", real=True)
#: gravitational acceleration along -z [m/s^2]
G_ACC = 9.81




@dataclass
class Body:
    """A rigid body (or a particle with ``inertia = 0``), planar or spatial.

    ``mass`` [kg] is a number or an expression in law symbols (and ``t``).  ``position`` is the mass
    centre [m], an expression in ``q``, law symbols and ``t``: ``(y, z)`` for a planar body,
    ``(x, y, z)`` for a spatial one.

    * planar: ``inertia`` [kg m^2] central, about the out-of-plane axis; ``angle`` the absolute
      angle [rad]; ``rotation`` None;
    * spatial: ``inertia`` the symmetric 3x3 inertia tensor about the mass centre in body axes
      (``sympy.ImmutableMatrix``; rotational energy ``1/2 w_B^T I w_B``), ``rotation`` the 3x3 matrix
      ``R`` body axes -> ground axes, ``angle`` 0.

    ``mass_flow``: ``paper`` (``d(m v)/dt = F`` and ``d(I w)/dt = M``: the shed mass leaves at rest;
    the default), ``comoving`` (the shed mass leaves with the body's velocity: ``m dv/dt = F``), an
    :class:`Ejection` (it leaves with a velocity relative to the body: :mod:`harness.mass_flow`), or
    None to use the model's setting.
    """

    name: str
    mass: object
    position: Sequence
    inertia: object = 0
    angle: object = 0
    mass_flow: str | MassFlow | None = None
    rotation: object = None

    @property
    def spatial(self) -> bool:
        return len(self.position) == 3

    @property
    def is_particle(self) -> bool:
        if self.spatial:
            return all(e == 0 for e in self.inertia)
        return self.inertia == 0


@dataclass
class Spring:
    """A conservative spring ``V = 1/2 k J u^2`` with deformation ``u(q, p, t)`` [m or rad].

    ``unilateral=True`` makes it a bilinear unilateral (contact) spring: its state ``J`` is 1 while
    ``u > 0`` (compressed), else 0, and its zero crossings are contact events.  ``gate`` names a
    unilateral spring whose state multiplies this one (e.g. a pad's shear spring, active only while
    the pad is in contact); a gated spring stays in ``V`` only if the gate cannot open while it is
    deformed, otherwise model it as a :class:`ForceElement` (method.md).
    """

    name: str
    deformation: object
    stiffness: float
    unilateral: bool = False
    gate: str | None = None


@dataclass
class ForceElement:
    """A non-conservative spring-damper on a deformation ``u``: generalized force
    ``f = -G (k u + c u') (du/dq)^T``, ``G`` the state of the gating contact (1 if ``gate`` is None).

    ``stiffness`` k [N/m], ``damping`` c [N s/m].  Its work enters ``Z`` (so ``C`` stays continuous when
    the gate opens on a deformed spring).
    """

    name: str
    deformation: object
    stiffness: float = 0.0
    damping: float = 0.0
    gate: str | None = None


@dataclass
class PointForce:
    """An applied force ``F = (F_y, F_z)`` [N] at the point ``point = (y, z)``; ``f = (dP/dq)^T F``.

    ``force`` components may depend on ``q``, ``q'``, law symbols and ``t``.
    """

    name: str
    point: Sequence
    force: Sequence
    gate: str | None = None


@dataclass
class Torque:
    """An applied torque [N m] on ``body``: planar, a scalar about ``x``; spatial, ``(M_x, M_y, M_z)``
    in ground axes.  ``f_i = (partial angular velocity of the body w.r.t. q'_i) . torque``; the
    components may depend on ``q``, ``q'``, law symbols and ``t``."""

    name: str
    body: str
    torque: Sequence
    gate: str | None = None


@dataclass
class StopCondition:
    """A terminal event: the run stops when ``expr(q, p, t)`` reaches 0 from below; status ``status``.

    ``finished``: the stop is an end the case intends (the crane tips: ``tipped``), so the run counts
    as finished (exit 0, judged by the gate and the sweep); False: the stop is a failure of the run.
    """

    name: str
    expr: object
    status: str = "stopped"
    finished: bool = True


@dataclass
class LawSymbol:
    name: str
    law: TimeLaw
    symbol: sp.Symbol
    kind: str  # "prescribed" or "parameter"


class Model:
    """A multibody model of the class of method.md, planar or spatial (all bodies one or the other).

    Build it with :meth:`coordinates`, :meth:`law`, :meth:`add_body`, :meth:`add_spring`,
    :meth:`add_force`, ...; hand it to :func:`harness.problem.compile_model`.
    """

    def __init__(self, name: str, g: float = G_ACC, datum: float = 0.0,
                 mass_flow: str | MassFlow = "paper"):
        as_mass_flow(mass_flow)  # refuses anything else
        self.name = name
        self.g = float(g)
        self.datum = float(datum)
        self.mass_flow = mass_flow
        self.q: list[sp.Symbol] = []
        self.qd: list[sp.Symbol] = []
        self.laws: list[LawSymbol] = []
        self.bodies: list[Body] = []
        self.springs: list[Spring] = []
        self.force_elements: list[ForceElement] = []
        self.point_forces: list[PointForce] = []
        #: what the model's author says it leaves out (each run's summary repeats it as a warning)
        self.notes: list[str] = []
        self.torques: list[Torque] = []
        self.generalized_forces: list[list] = []
        self.potentials: list = []
        self.stops: list[StopCondition] = []
        self.outputs: dict[str, object] = {}
        self.parameters: dict[str, object] = {}

    # -- symbols -------------------------------------------------------------------------------
    def coordinates(self, names: str | Sequence[str]) -> list[sp.Symbol]:
        """Declare the generalized coordinates; returns their symbols (velocities: ``self.qd``)."""
        if isinstance(names, str):
            names = names.replace(",", " ").split()
        for nm in names:
            if nm in self._names():
                raise ModelError(f"name {nm!r} used twice")
            self.q.append(sp.Symbol(nm, real=True))
            self.qd.append(sp.Symbol(nm + "_dot", real=True))
        return list(self.q[-len(names):])

    @property
    def velocities(self) -> list[sp.Symbol]:
        return list(self.qd)

    def law(self, name: str, law, kind: str = "parameter") -> sp.Symbol:
        """Declare a time law; returns the symbol that stands for its value in expressions.

        ``kind='prescribed'`` for a prescribed (rheonomic) coordinate ``p(t)``, ``'parameter'`` for a
        mass, inertia or offset law.  Its derivatives enter the equations automatically.
        """
        if name in self._names():
            raise ModelError(f"name {name!r} used twice")
        sym = sp.Symbol(name, real=True)
        self.laws.append(LawSymbol(name, as_law(law), sym, kind))
        return sym

    def prescribed(self, name: str, law) -> sp.Symbol:
        return self.law(name, law, kind="prescribed")

    def _names(self):
        return {s.name for s in self.q} | {ls.name for ls in self.laws}

    def _expr(self, e, where: str):
        """``e`` as a sympy expression in the model's own symbols.

        A symbol that has the name of a coordinate, a velocity, a law or ``t`` but other assumptions
        (``sp.Symbol("th1")`` without ``real=True``, sympy's ``dynamicsymbols._t``) is replaced by the
        model's; an undefined function (``sp.Function("m2")(t)``) is refused with the fix.
        """
        e = sp.sympify(e)
        undef = sorted(map(str, e.atoms(AppliedUndef)))
        if undef:
            raise ModelError(f"{where}: {undef[0]} is an undefined function of time; declare a "
                             f"coordinate with Model.coordinates and a mass or excitation as a law "
                             f"(harness.laws, e.g. add_body(..., mass=Linear(2.0, -0.1)) or "
                             f"Model.law(name, law))")
        canon = {s.name: s for s in [*self.q, *self.qd, *(ls.symbol for ls in self.laws), t]}
        subs = {s: canon[s.name] for s in e.free_symbols
                if s.name in canon and s != canon[s.name]}
        return e.xreplace(subs) if subs else e

    # -- elements ------------------------------------------------------------------------------
    def add_body(self, name, mass, position, inertia=0, angle=0, mass_flow=None, rotation=None) -> Body:
        """Add a body; a :class:`TimeLaw` given as mass or inertia becomes a law ``m_<name>``/``j_<name>``.

        A ``position`` with 3 components makes the body spatial: then ``rotation`` is its 3x3 matrix
        body -> ground (default the identity) and ``inertia`` a symmetric 3x3 matrix in body axes,
        or 3 principal moments, or 0 (a particle); entries given as a :class:`TimeLaw` become laws
        ``j_<name>_xx``, ``j_<name>_xy``, ...
        """
        w = f"body {name!r}"
        if len(position) not in (2, 3):
            raise ModelError(f"{w}: position must be (y, z) for a planar or (x, y, z) for a spatial "
                             f"body, got {len(position)} components")
        spatial = len(position) == 3
        dim = self.dimension
        if dim is not None and dim != len(position):
            kinds = {2: "planar", 3: "spatial"}
            raise ModelError(f"{w} is {kinds[len(position)]} but the model's bodies are "
                             f"{kinds[dim]}: give every body {'(x, y, z)' if dim == 3 else '(y, z)'}")
        if mass_flow is not None:
            try:
                as_mass_flow(mass_flow)
            except ModelError as exc:
                raise ModelError(f"{w}: {exc}") from None
            if isinstance(mass_flow, Ejection):
                mass_flow = self._ejection(mass_flow, len(position), w)
        if isinstance(mass, TimeLaw):
            mass = self.law(f"m_{name}", mass)
        if spatial:
            if angle != 0:
                raise ModelError(f"{w}: a spatial body turns by rotation=R (harness.spatial.rot_x, "
                                 f"...), not by angle")
            inertia = self._inertia_tensor(name, inertia)
            R = sp.eye(3) if rotation is None else rotation
            try:
                R = sp.ImmutableMatrix(R)
            except (TypeError, ValueError):
                R = None
            if R is None or R.shape != (3, 3):
                raise ModelError(f"{w}: rotation must be a 3x3 matrix (body axes -> ground axes)")
            rotation = R.applyfunc(lambda e: self._expr(e, w))
            angle = 0
        else:
            if rotation is not None:
                raise ModelError(f"{w}: rotation is for spatial bodies (3-component position); a "
                                 f"planar body turns by angle")
            if isinstance(inertia, TimeLaw):
                inertia = self.law(f"j_{name}", inertia)
            elif not isinstance(inertia, (sp.Basic, int, float)):
                raise ModelError(f"{w}: a planar body's inertia is one number or expression (about "
                                 f"the out-of-plane axis); a tensor needs a spatial body")
            inertia = self._expr(inertia, w)
        body = Body(name, self._expr(mass, w), tuple(self._expr(c, w) for c in position),
                    inertia, self._expr(angle, w), mass_flow, rotation)
        self.bodies.append(body)
        return body

    def _inertia_tensor(self, name, inertia) -> sp.ImmutableMatrix:
        """A spatial body's inertia as a symmetric 3x3 matrix in body axes (see :meth:`add_body`)."""
        w = f"body {name!r}"
        axes = "xyz"
        if isinstance(inertia, (int, float)) and inertia == 0:
            return sp.ImmutableMatrix(sp.zeros(3, 3))
        if isinstance(inertia, (sp.MatrixBase, list, tuple)):
            rows = inertia.tolist() if isinstance(inertia, sp.MatrixBase) else list(inertia)
            if len(rows) == 3 and all(not isinstance(r, (list, tuple)) for r in rows):
                rows = [[rows[i] if i == j else 0 for j in range(3)] for i in range(3)]
            if len(rows) == 3 and all(isinstance(r, (list, tuple)) and len(r) == 3 for r in rows):
                laws = {}

                def entry(i, j):
                    e = rows[i][j]
                    if isinstance(e, TimeLaw):
                        key = tuple(sorted((i, j)))
                        if key not in laws:
                            laws[key] = self.law(f"j_{name}_{axes[key[0]]}{axes[key[1]]}", e)
                        return laws[key]
                    return self._expr(e, w)
                I = sp.ImmutableMatrix(3, 3, lambda i, j: entry(i, j))
                for i in range(3):
                    for j in range(i + 1, 3):
                        if sp.expand(I[i, j] - I[j, i]) != 0:
                            raise ModelError(f"{w}: the inertia tensor is not symmetric (I_{axes[i]}"
                                             f"{axes[j]} = {I[i, j]} but I_{axes[j]}{axes[i]} = "
                                             f"{I[j, i]})")
                return I
        raise ModelError(f"{w}: a spatial body's inertia is a symmetric 3x3 matrix in body axes, 3 "
                         f"principal moments (I_x, I_y, I_z) or 0, got {inertia!r}")

    def _ejection(self, law: Ejection, dim: int, where: str) -> Ejection:
        """``law`` with its components in the model's symbols, checked against the body's
        dimension."""
        if len(law.velocity) != dim:
            raise ModelError(f"{where}: Ejection velocity and point need {dim} components "
                             f"({'(x, y, z)' if dim == 3 else '(y, z)'}, body axes), got "
                             f"{len(law.velocity)}")
        return law.with_expressions(lambda e: self._expr(e, where))

    def body_mass_flow(self, body: Body) -> MassFlow:
        """The :class:`MassFlow` that applies to ``body`` (its own, else the model's)."""
        law = body.mass_flow if body.mass_flow is not None else self.mass_flow
        if isinstance(law, Ejection) and body.mass_flow is None:
            law = self._ejection(law, len(body.position), f"model {self.name!r}: mass_flow")
        return as_mass_flow(law)

    @property
    def dimension(self) -> int | None:
        """2 for a planar model, 3 for a spatial one, None before its first body."""
        return len(self.bodies[0].position) if self.bodies else None

    def add_spring(self, name, deformation, stiffness, unilateral=False, gate=None) -> Spring:
        s = Spring(name, self._expr(deformation, f"spring {name!r}"), float(stiffness), unilateral,
                   gate)
        self.springs.append(s)
        return s

    def add_force_element(self, name, deformation, stiffness=0.0, damping=0.0, gate=None):
        e = ForceElement(name, self._expr(deformation, f"force element {name!r}"), float(stiffness),
                         float(damping), gate)
        self.force_elements.append(e)
        return e

    def add_damper(self, name, deformation, damping, gate=None):
        """A viscous damper ``f = -G c u' (du/dq)^T`` on deformation ``u``."""
        return self.add_force_element(name, deformation, 0.0, damping, gate)

    def add_point_force(self, name, point, force, gate=None):
        """A force ``force`` [N] applied at ``point`` [m], both in ground axes (2 components in a
        planar model, 3 in a spatial one)."""
        w = f"point force {name!r}"
        pf = PointForce(name, tuple(self._expr(c, w) for c in point),
                        tuple(self._expr(c, w) for c in force), gate)
        self.point_forces.append(pf)
        return pf

    def add_torque(self, name, body, torque, gate=None):
        """A torque [N m] on the body named ``body``: a scalar about ``x`` in a planar model,
        ``(M_x, M_y, M_z)`` in ground axes in a spatial one."""
        w = f"torque {name!r}"
        comps = torque if isinstance(torque, (list, tuple, sp.MatrixBase)) else [torque]
        tq = Torque(name, str(body), tuple(self._expr(c, w) for c in comps), gate)
        self.torques.append(tq)
        return tq

    def add_generalized_force(self, f: Sequence):
        """An applied generalized force vector (one entry per coordinate) in ``q, q', laws, t``."""
        if len(f) != len(self.q):
            raise ModelError(f"a generalized force needs {len(self.q)} components, got {len(f)}")
        self.generalized_forces.append([self._expr(c, "generalized force") for c in f])

    def add_potential(self, expr):
        """An extra potential-energy term ``V += expr`` [J]."""
        self.potentials.append(self._expr(expr, "potential"))

    def stop_when(self, name, expr, status="stopped", finished=True):
        """Stop the run when ``expr`` (in ``q``, laws, ``t``) crosses 0 upwards, with ``status``;
        ``finished=False`` if that stop means the run failed (see :class:`StopCondition`)."""
        if status in ("ok", "diverged", "failed", "error"):
            raise ModelError(f"stop condition {name!r}: status {status!r} is reserved; name the "
                             f"stop (e.g. 'capsized')")
        self.stops.append(StopCondition(name, self._expr(expr, f"stop condition {name!r}"), status,
                                        bool(finished)))

    def add_output(self, name, expr):
        """An extra trajectory column, an expression in ``q, q', q''``, laws, law rates, contacts, t."""
        self.outputs[name] = self._expr(expr, f"output {name!r}")

    # -- derived views -------------------------------------------------------------------------
    @property
    def contacts(self) -> list[Spring]:
        return [s for s in self.springs if s.unilateral]

    def validate(self):
        """Check the description for consistency; raise :class:`ModelError` naming the problem."""
        if not self.q:
            raise ModelError(f"model {self.name!r} has no generalized coordinate")
        if not self.bodies:
            raise ModelError(f"model {self.name!r} has no body")
        known = set(self.q) | {ls.symbol for ls in self.laws} | {t}
        contact_names = {c.name for c in self.contacts}
        dim = self.dimension
        for b in self.bodies:
            exprs = [b.mass, b.angle, *b.position]
            if b.spatial:
                exprs += [*b.inertia, *b.rotation]
            else:
                exprs.append(b.inertia)
            for e in exprs:
                extra = sp.sympify(e).free_symbols - known
                if extra:
                    raise ModelError(f"body {b.name!r} uses unknown symbols "
                                     f"{sorted(map(str, extra))}")
            if len(b.position) != dim:
                raise ModelError(f"body {b.name!r}: position must have {dim} components like the "
                                 f"model's other bodies")
            if b.spatial:
                _check_rotation(b, known)
            flow = self.body_mass_flow(b)
            if isinstance(flow, Ejection) and len(flow.velocity) != dim:
                raise ModelError(f"body {b.name!r}: Ejection velocity and point need {dim} "
                                 f"components like the body's position, got {len(flow.velocity)}")
            if isinstance(flow, Ejection):
                extra = set().union(*(sp.sympify(c).free_symbols
                                      for c in flow.velocity + flow.offset)) - known
                if extra:
                    raise ModelError(f"body {b.name!r}: Ejection uses unknown symbols "
                                     f"{sorted(map(str, extra))}")
        body_names = {b.name for b in self.bodies}
        for pf in self.point_forces:
            if len(pf.point) != dim or len(pf.force) != dim:
                raise ModelError(f"point force {pf.name!r}: point and force need {dim} components "
                                 f"each in a {'spatial' if dim == 3 else 'planar'} model")
        for tq in self.torques:
            if tq.body not in body_names:
                raise ModelError(f"torque {tq.name!r} acts on {tq.body!r}, which is not a body "
                                 f"(known: {sorted(body_names)})")
            want = 3 if dim == 3 else 1
            if len(tq.torque) != want:
                raise ModelError(f"torque {tq.name!r}: {want} component(s) in a "
                                 f"{'spatial' if dim == 3 else 'planar'} model, got {len(tq.torque)}")
        for el in [*self.springs, *self.force_elements, *self.point_forces, *self.torques]:
            if el.gate is not None and el.gate not in contact_names:
                raise ModelError(f"{el.name!r} is gated by {el.gate!r}, which is not a unilateral "
                                 f"spring (known: {sorted(contact_names) or 'none'})")
        names = [b.name for b in self.bodies]
        if len(set(names)) != len(names):
            raise ModelError("body names must be unique")

    def breakpoints(self, t0: float, t1: float) -> list[float]:
        """All law breakpoints strictly inside ``(t0, t1)``, sorted, merged within 1e-12 s."""
        return law_breakpoints(self.laws, t0, t1)


def law_breakpoints(laws, t0: float, t1: float) -> list[float]:
    """The breakpoints of the :class:`LawSymbol` list ``laws`` strictly inside ``(t0, t1)``,
    sorted, merged within 1e-12 s."""
    pts = sorted({b for ls in laws for b in ls.law.breakpoints(t0, t1)})
    merged: list[float] = []
    for b in pts:
        if not merged or b - merged[-1] > 1e-12:
            merged.append(b)
    return merged


def _check_rotation(b: Body, known) -> None:
    """Refuse a rotation that is not orthonormal and right-handed at a sample point (a typo in a
    hand-written matrix): ``|R^T R - 1| <= 1e-9`` and ``det R > 0``."""
    import random

    rng = random.Random(20261221)
    R = b.rotation
    syms = sorted(set().union(*(e.free_symbols for e in R)) & known, key=str)
    if not syms:
        if all(e.is_number for e in R) and R == sp.eye(3):
            return
    subs = {s: sp.Float(rng.uniform(-1.3, 1.3)) for s in syms}
    try:
        Rn = sp.Matrix(R.xreplace(subs)).evalf()
        E = (Rn.T * Rn - sp.eye(3)).applyfunc(abs)
        err, det = float(max(E)), float(Rn.det())
    except (TypeError, ValueError):
        return  # not evaluable as numbers: the generated code will say so
    if err > 1e-9 or det <= 0:
        what = (f"not orthonormal (|R^T R - 1| = {err:.2g})" if err > 1e-9
                else "a reflection (det R < 0)")
        raise ModelError(f"body {b.name!r}: rotation is {what} at a sample point; build it from "
                         f"harness.spatial.rot_x/rot_y/rot_z/rot_axis")


def coordinate_units(model) -> dict:
    """``{coordinate: "rad" | "m"}``: a coordinate is an angle when it occurs in a body's absolute
    angle, in a rotation matrix or inside a trigonometric function of a mass-centre position, else a
    length (a joint tree, :class:`harness.tree.Tree`, knows them from its joints)."""
    if hasattr(model, "coordinate_units"):
        return model.coordinate_units()
    angles = set()
    for b in model.bodies:
        angles |= sp.sympify(b.angle).free_symbols
        comps = list(b.position) + (list(b.rotation) if b.spatial else [])
        for comp in comps:
            for f in sp.sympify(comp).atoms(sp.sin, sp.cos, sp.tan):
                angles |= f.free_symbols
    return {str(q): ("rad" if q in angles else "m") for q in model.q}
