"""Case ``random-tree``: random planar body trees with time-varying mass, reproducible from a seed.

A tree has 1 to 20 bodies (a seed alone draws 1 to 6; ``bodies`` asks for up to 20).  Each body hangs on its parent (another body, the ground, or the floating
base) by a **revolute** or a **prismatic** joint that is either *free* (a generalized coordinate)
or *prescribed* by a time law (smooth ``mean + A sin(w t + ph)`` or a trapezoidal velocity profile).
Optionally the root is a **floating base** ``(y, z, phi)`` standing on two unilateral pad springs
(bilinear contact, with dampers gated by the contact) and tied horizontally by a spring.

Masses [kg] and central inertias [kg m^2] follow laws that are constant, linear, piecewise linear
or smooth, designed to stay above 40 % of their initial value on ``[0, T_DESIGN]``; a mass centre
may move along the body's own ``y`` axis (a law ``c_<body>``).  The shed mass leaves at rest
(``mass_flow=paper``, the default: ``d(m v)/dt = F``), with the body (``comoving``: ``m dv/dt = F``),
or each body's law is drawn (``mixed``, from a stream of its own: the tree is otherwise the same).
Joints may carry springs and dampers, bodies an applied force ``(F_y cos(w t), F_z sin(w t))`` at
the mass centre.

Kinematics (ground frame ``y`` right, ``z`` up; ``R(th)`` the counter-clockwise rotation):
``O_k = O_p + R(th_p) a_k`` (revolute) or ``O_p + R(th_p) (a_k + s_k e(alpha_k))`` (prismatic),
``th_k = th_p + gamma_k (+ q_k for a revolute joint)``, mass centre ``G_k = O_k + R(th_k) c_k``.

Everything is drawn from ``numpy.random.default_rng(seed)``, so
``python -m harness run random-tree --set seed=123`` rebuilds tree 123 anywhere.  The parameter
``order`` lists the bodies (and coordinates) in another order (a seeded permutation) without changing
the machine; ``offset_frame`` (``parent``/``transposed``) builds the *wrong* model used by the
model-level mutations of :mod:`harness.mutation`.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
import sympy as sp

from harness.case import Case, InputError, register_case
from harness.laws import Constant, Linear, PiecewiseLinear, Smooth, Trapezoidal
from harness.model import Model, t

#: the interval the laws are designed for [s] (masses stay >= 40 % of their start value on it)
T_DESIGN = 2.0
#: the largest tree the case builds (bodies including the base); a seed alone draws 1..DRAWN_MAX
MAX_BODIES = 20
DRAWN_MAX = 6
#: ``mass_flow`` of a tree: the model's law for every body, or ``mixed`` (drawn per body)
MASS_FLOWS = ("paper", "comoving", "mixed")
#: a tight adaptive solver under which a correct tree has delta_E far below 1e-7
TIGHT_SOLVER = "DOP853:rtol=1e-10:atol=1e-10"


# ---------------------------------------------------------------------------------------------
# the tree description: plain numbers, all drawn from the seed
@dataclass
class LawSpec:
    """A scalar time law: ``kind`` in constant | linear | piecewise | smooth | trapezoidal.

    ``x0`` is the start value; ``rate`` (linear), ``times``/``values`` (piecewise linear knots),
    ``amp``/``omega``/``phase`` (smooth: ``x0 + amp (sin(omega t + phase) - sin(phase))``),
    ``times``/``accels`` (trapezoidal: piecewise-constant second derivative).
    """

    kind: str
    x0: float
    rate: float = 0.0
    amp: float = 0.0
    omega: float = 1.0
    phase: float = 0.0
    times: tuple = ()
    values: tuple = ()
    accels: tuple = ()

    def law(self):
        if self.kind == "constant":
            return Constant(self.x0)
        if self.kind == "linear":
            return Linear(self.x0, self.rate)
        if self.kind == "piecewise":
            return PiecewiseLinear(self.times, self.values)
        if self.kind == "smooth":
            return Smooth(self.expr(), t, label=f"{self.x0:g} + {self.amp:g} (sin({self.omega:g} t + "
                                                f"{self.phase:g}) - sin({self.phase:g}))")
        if self.kind == "trapezoidal":
            return Trapezoidal(self.x0, self.times, self.accels)
        raise ValueError(self.kind)

    def expr(self):
        """The smooth law as a sympy expression in ``t``."""
        return self.x0 + self.amp * (sp.sin(self.omega * t + self.phase) - math.sin(self.phase))


@dataclass
class BodySpec:
    """One body of the tree and the joint to its parent (``parent = -1``: ground or base)."""

    name: str
    parent: int
    joint: str                 # revolute | prismatic
    free: bool
    anchor: tuple              # a_k in the parent frame [m]
    gamma: float               # fixed angle of the body frame relative to the joint [rad]
    axis: float                # prismatic: slide direction in the parent frame [rad]
    motion: LawSpec | None     # prescribed joints: the joint coordinate's law [rad or m]
    q0: float                  # free joints: initial coordinate [rad or m]
    qd0: float                 # and velocity
    mass: LawSpec
    inertia: LawSpec | None    # None: a particle
    offset: tuple              # c_k in the body frame at t = 0 [m]
    offset_motion: LawSpec | None  # law of the mass centre's shift along the body y axis [m]
    stiffness: float = 0.0     # joint spring [N m/rad or N/m]
    rest: float = 0.0          # its rest value
    damping: float = 0.0       # joint damper [N m s/rad or N s/m]
    force: tuple | None = None  # (F_y, F_z, omega): applied force at G [N], [rad/s]
    mass_flow: str = "paper"   # paper | comoving: where the shed mass goes


@dataclass
class BaseSpec:
    """The floating base: a rigid body ``(y, z, phi)`` on two unilateral pads at ``(+-w, -h)``."""

    mass: float
    inertia: float
    half_width: float
    height: float
    pad_stiffness: float
    pad_damping: float
    anchor_stiffness: float
    z0: float
    phi0: float
    qd0: tuple


@dataclass
class TreeSpec:
    """A whole tree; ``repr`` names the seed and the command that rebuilds it."""

    seed: int
    bodies: list
    base: BaseSpec | None = None
    options: dict = field(default_factory=dict)

    @property
    def n_bodies(self) -> int:
        return len(self.bodies) + (self.base is not None)

    @property
    def constant_mass(self) -> bool:
        return all(b.mass.kind == "constant" and (b.inertia is None or b.inertia.kind == "constant")
                   for b in self.bodies)

    @property
    def mass_flows(self) -> set:
        """The mass-flow laws of the bodies (the base's mass is constant: it has none)."""
        return {b.mass_flow for b in self.bodies}

    def params(self) -> dict:
        """The case parameters that rebuild this tree."""
        return {"seed": self.seed, **self.options}

    def __repr__(self):
        opts = " ".join(f"--set {k}={v}" for k, v in self.options.items())
        kinds = ",".join(("F" if b.free else "P") + b.joint[0] for b in self.bodies)
        return (f"TreeSpec(seed={self.seed}, bodies={self.n_bodies}, base={self.base is not None}, "
                f"joints=[{kinds}]; rebuild: python -m harness run random-tree --set seed={self.seed}"
                f"{' ' + opts if opts else ''})")


def _mass_law(rng, x0, allow_varying=True) -> LawSpec:
    """A positive law starting at ``x0``; stays within [0.4, 1.6] x0 on [0, T_DESIGN]."""
    kind = rng.choice(["constant", "linear", "piecewise", "smooth"], p=[0.4, 0.2, 0.2, 0.2]) \
        if allow_varying else "constant"
    if kind == "constant":
        return LawSpec("constant", x0)
    if kind == "linear":
        return LawSpec("linear", x0, rate=float(rng.uniform(-0.5, 0.5)) * x0 / T_DESIGN)
    if kind == "piecewise":
        nk = int(rng.integers(2, 4))
        times = np.sort(rng.uniform(0.05, T_DESIGN - 0.05, nk))
        times[0] = 0.0  # start the first ramp at t = 0 so that x(0) = x0
        values = x0 * rng.uniform(0.5, 1.5, nk)
        values[0] = x0
        # keep the knots apart (breakpoints at least 10 ms apart)
        times = np.maximum.accumulate(times + np.arange(nk) * 0.01)
        return LawSpec("piecewise", x0, times=tuple(map(float, times)), values=tuple(map(float, values)))
    return LawSpec("smooth", x0, amp=float(rng.uniform(0.05, 0.25)) * x0,
                   omega=float(rng.uniform(0.5, 4.0)), phase=float(rng.uniform(-math.pi, math.pi)))


def _motion_law(rng, joint, x0) -> LawSpec:
    """The law of a prescribed joint coordinate starting at ``x0`` [rad or m]."""
    scale = 0.8 if joint == "revolute" else 0.2
    if rng.random() < 0.6:
        return LawSpec("smooth", x0, amp=float(rng.uniform(0.2, 1.0)) * scale,
                       omega=float(rng.uniform(0.5, 4.0)), phase=float(rng.uniform(-math.pi, math.pi)))
    t1 = float(rng.uniform(0.05, 0.5))
    ta = float(rng.uniform(0.1, 0.4))
    tc = float(rng.uniform(0.0, 0.5))
    acc = float(rng.choice([-1, 1]) * rng.uniform(0.5, 2.0)) * scale
    times = (t1, t1 + ta, t1 + ta + tc + 1e-2, t1 + 2 * ta + tc + 1e-2)
    return LawSpec("trapezoidal", x0, times=times, accels=(acc, 0.0, -acc, 0.0))


def random_spec(seed: int, bodies: int = 0, base: str = "random", masses: str = "random",
                mass_flow: str = "paper") -> TreeSpec:
    """The tree drawn from ``seed``.

    Parameters
    ----------
    seed : any non-negative integer.
    bodies : number of bodies including the base (1..MAX_BODIES); 0 draws it (1..DRAWN_MAX).
    base : ``random`` (30 % of the trees), ``yes`` or ``no``: a floating base as the root.
    masses : ``random`` or ``constant`` (every mass and inertia constant; offsets may still move).
    mass_flow : ``paper``, ``comoving`` (every body) or ``mixed`` (each body's drawn, 50 %, from
        ``default_rng([seed, 13])``: the other numbers are those of the same seed under ``paper``).
    """
    if mass_flow not in MASS_FLOWS:
        raise InputError(f"random-tree: mass_flow={mass_flow!r} is not one of {', '.join(MASS_FLOWS)}")
    rng = np.random.default_rng([int(seed), 7])
    n = int(bodies) if bodies else int(rng.integers(1, DRAWN_MAX + 1))
    has_base = {"yes": True, "no": False}.get(base, bool(rng.random() < 0.3))
    if has_base and n < 2:
        n = 2
    n_tree = n - 1 if has_base else n
    varying = masses != "constant"
    specs = []
    for k in range(n_tree):
        parent = int(rng.integers(-1, k)) if k else -1
        joint = "revolute" if rng.random() < 0.65 else "prismatic"
        free = bool(rng.random() < 0.7)
        if parent >= 0:
            anchor = (float(rng.uniform(0.2, 1.0)), float(rng.uniform(-0.2, 0.2)))
        else:
            anchor = (float(rng.uniform(-0.5, 0.5)), float(rng.uniform(-0.3, 0.3)))
        gamma = float(rng.uniform(-math.pi, math.pi))
        axis = float(rng.uniform(-math.pi, math.pi))
        x0 = float(rng.uniform(-1.0, 1.0)) if joint == "revolute" else float(rng.uniform(-0.2, 0.2))
        qd0 = float(rng.uniform(-1.0, 1.0)) if joint == "revolute" else float(rng.uniform(-0.5, 0.5))
        m0 = float(rng.uniform(0.5, 5.0))
        particle = rng.random() < 0.15
        cy = float(rng.uniform(0.2, 0.8)) if particle else float(rng.uniform(-0.5, 0.8))
        if particle:
            cy = cy if rng.random() < 0.5 else -cy
        cz = float(rng.uniform(-0.2, 0.2))
        moving = rng.random() < 0.3
        if moving:
            room = max(abs(cy) - 0.1, 0.05) if particle else 0.3
            mv = LawSpec("linear", 0.0, rate=float(rng.uniform(-1, 1)) * room / T_DESIGN) if rng.random() < 0.5 \
                else LawSpec("smooth", 0.0, amp=float(rng.uniform(0.1, 0.5)) * room,
                             omega=float(rng.uniform(0.5, 4.0)), phase=float(rng.uniform(-math.pi, math.pi)))
        else:
            mv = None
        if joint == "revolute":
            stiff = float(rng.uniform(5.0, 100.0)) if rng.random() < 0.5 else 0.0
            damp = float(rng.uniform(0.1, 2.0)) if rng.random() < 0.4 else 0.0
        else:
            stiff = float(rng.uniform(200.0, 2000.0))
            damp = float(rng.uniform(1.0, 20.0)) if rng.random() < 0.4 else 0.0
        force = None
        if rng.random() < 0.25:
            force = (float(rng.uniform(-20, 20)), float(rng.uniform(-20, 20)), float(rng.uniform(0.5, 5.0)))
        specs.append(BodySpec(
            name=f"b{k}", parent=parent, joint=joint, free=free, anchor=anchor, gamma=gamma, axis=axis,
            motion=None if free else _motion_law(rng, joint, x0), q0=x0, qd0=qd0,
            mass=_mass_law(rng, m0, varying),
            inertia=None if particle else _mass_law(rng, m0 * float(rng.uniform(0.01, 0.3)), varying),
            offset=(cy, cz), offset_motion=mv, stiffness=stiff, rest=float(rng.uniform(-0.5, 0.5)),
            damping=damp, force=force))
    bs = None
    if has_base:
        mb = float(rng.uniform(20.0, 60.0))
        h = float(rng.uniform(0.1, 0.3))
        kp = float(rng.uniform(2e4, 1e5))
        weight = (mb + sum(b.mass.x0 for b in specs)) * 9.81
        bs = BaseSpec(mass=mb, inertia=mb * float(rng.uniform(0.05, 0.3)),
                      half_width=float(rng.uniform(0.3, 0.8)), height=h, pad_stiffness=kp,
                      pad_damping=float(rng.uniform(50.0, 500.0)) if rng.random() < 0.8 else 0.0,
                      anchor_stiffness=float(rng.uniform(100.0, 1000.0)),
                      z0=h - weight / (2 * kp) + float(rng.uniform(-0.003, 0.02)),
                      phi0=float(rng.uniform(-0.05, 0.05)),
                      qd0=tuple(float(v) for v in rng.uniform(-0.2, 0.2, 3)))
    if not has_base and not any(b.free for b in specs):
        specs[0].free, specs[0].motion = True, None
    frng = np.random.default_rng([int(seed), 13])
    for b in specs:
        b.mass_flow = (("comoving" if frng.random() < 0.5 else "paper") if mass_flow == "mixed"
                       else mass_flow)
    opts = {}
    if bodies:
        opts["bodies"] = int(bodies)
    if base != "random":
        opts["base"] = base
    if masses != "random":
        opts["masses"] = masses
    if mass_flow != "paper":
        opts["mass_flow"] = mass_flow
    return TreeSpec(int(seed), specs, bs, opts)


# ---------------------------------------------------------------------------------------------
def _rot(th, v):
    c, s = sp.cos(th), sp.sin(th)
    return (c * v[0] - s * v[1], s * v[0] + c * v[1])


def _add(a, b):
    return (a[0] + b[0], a[1] + b[1])


def coordinate_names(spec: TreeSpec) -> list:
    """Names of the generalized coordinates in generation order."""
    names = ["y", "z", "phi"] if spec.base is not None else []
    return names + [f"q_{b.name}" for b in spec.bodies if b.free]


def initial_state(spec: TreeSpec) -> dict:
    """``name -> (q0, q'0)`` of every generalized coordinate."""
    out = {}
    if spec.base is not None:
        b = spec.base
        out.update({"y": (0.0, b.qd0[0]), "z": (b.z0, b.qd0[1]), "phi": (b.phi0, b.qd0[2])})
    for b in spec.bodies:
        if b.free:
            out[f"q_{b.name}"] = (b.q0, b.qd0)
    return out


def build_model(spec: TreeSpec, order: int = 0, offset_frame: str = "body") -> Model:
    """The :class:`harness.model.Model` of ``spec``.

    ``order``: 0 lists bodies and coordinates as generated; another value lists them in the
    permutation drawn from it (same machine).  ``offset_frame``: ``body`` (correct), ``parent``
    (the mass-centre offset rotated with the parent's angle) or ``transposed`` (with ``R(th)^T``):
    wrong models for the mutation tests.
    """
    m = Model(f"random-tree-{spec.seed}")
    names = coordinate_names(spec)
    perm = list(range(len(names)))
    bperm = list(range(len(spec.bodies)))
    if order:
        prng = np.random.default_rng([int(order), 11])
        perm = list(prng.permutation(len(names)))
        bperm = list(prng.permutation(len(spec.bodies)))
    syms = dict(zip([names[i] for i in perm], m.coordinates([names[i] for i in perm])))
    frames = {}
    bodies_out = []  # (name, mass, position, inertia, angle) in generation order
    if spec.base is not None:
        b = spec.base
        y, z, phi = syms["y"], syms["z"], syms["phi"]
        frames[-1] = ((y, z), phi)
        bodies_out.append(("base", b.mass, (y, z), b.inertia, phi))
        for side, sgn in (("L", -1), ("R", 1)):
            pad = _add((y, z), _rot(phi, (sgn * b.half_width, -b.height)))
            u = -pad[1]
            m.add_spring(f"pad{side}", u, b.pad_stiffness, unilateral=True)
            if b.pad_damping:
                m.add_damper(f"pad{side}_damper", u, b.pad_damping, gate=f"pad{side}")
        m.add_spring("anchor", y, b.anchor_stiffness)
    else:
        frames[-1] = ((sp.S.Zero, sp.S.Zero), sp.S.Zero)
    # laws are declared in generation order (their order is internal, not part of the listing)
    for k, b in enumerate(spec.bodies):
        (op, thp) = frames[b.parent]
        if b.free:
            x = syms[f"q_{b.name}"]
        else:
            x = m.prescribed(f"p_{b.name}", b.motion.law())
        if b.joint == "revolute":
            o = _add(op, _rot(thp, b.anchor))
            th = thp + b.gamma + x
        else:
            e = (math.cos(b.axis), math.sin(b.axis))
            o = _add(op, _rot(thp, (b.anchor[0] + x * e[0], b.anchor[1] + x * e[1])))
            th = thp + b.gamma
        cy = b.offset[0]
        if b.offset_motion is not None:
            cy = cy + m.law(f"c_{b.name}", b.offset_motion.law())
        c = (cy, b.offset[1])
        if offset_frame == "body":
            G = _add(o, _rot(th, c))
        elif offset_frame == "parent":
            G = _add(o, _rot(thp, c))
        elif offset_frame == "transposed":
            G = _add(o, _rot(-th, c))
        else:
            raise InputError(f"random-tree: offset_frame={offset_frame!r} is not one of body, parent, transposed")
        frames[k] = (o, th)
        mass = b.mass.law() if b.mass.kind != "constant" else b.mass.x0
        inertia = 0 if b.inertia is None else (b.inertia.law() if b.inertia.kind != "constant" else b.inertia.x0)
        bodies_out.append((b.name, mass, G, inertia, th))
        if b.free and b.stiffness:
            m.add_spring(f"k_{b.name}", x - b.rest if b.joint == "revolute" else x, b.stiffness)
        if b.free and b.damping:
            m.add_damper(f"c_{b.name}", x, b.damping)
        if b.force is not None:
            Fy, Fz, w = b.force
            m.add_point_force(f"F_{b.name}", G, (Fy * sp.cos(w * t), Fz * sp.sin(w * t)))
    # comoving bodies say so; the others (and the base, of constant mass) keep the model's paper
    # law, so that a paper tree is the same model (and code-cache key) as before mass_flow existed
    flows = {b.name: b.mass_flow for b in spec.bodies if b.mass_flow != "paper"}
    order_b = ([0] if spec.base is not None else []) + [i + (spec.base is not None) for i in bperm]
    for i in order_b:
        name, mass, G, inertia, th = bodies_out[i]
        m.add_body(name, mass, G, inertia=inertia, angle=th, mass_flow=flows.get(name))
    return m


# ---------------------------------------------------------------------------------------------
@register_case
class RandomTree(Case):
    name = "random-tree"
    order = 90
    in_report = False  # a generator of models: the mutation matrix reports on its trees
    description = (f"random planar body tree from a seed: 1-{MAX_BODIES} bodies, revolute/prismatic joints free or "
                   "prescribed, varying masses, moving mass centres, optional floating base on pads")
    params = {"seed": 0, "bodies": 0, "base": "random", "masses": "random", "mass_flow": "paper",
              "order": 0, "offset_frame": "body", "t_end": T_DESIGN}
    choices = {"base": ("random", "yes", "no"), "masses": ("random", "constant"), "mass_flow": MASS_FLOWS,
               "offset_frame": ("body", "parent", "transposed")}
    param_info = {
        "seed": ("", "seed of the tree: every body, joint, law and initial value is drawn from it"),
        "bodies": ("", f"number of bodies including the floating base, 1..{MAX_BODIES}; 0: drawn from the "
                       f"seed (1..{DRAWN_MAX})"),
        "base": ("", "random | yes | no: a floating base on two pads as the root (random: 30 % of "
                     "the trees)"),
        "masses": ("", "random | constant: mass and inertia laws drawn, or all constant (mass "
                       "centres may still move)"),
        "mass_flow": ("", "paper | comoving | mixed: the shed mass leaves at rest (d(m v)/dt = F), "
                          "with the body (m dv/dt = F), or each body's law drawn"),
        "order": ("", "0: bodies and coordinates listed as generated; other: seed of a permutation "
                      "of the listing (same machine)"),
        "offset_frame": ("", "body | parent | transposed: frame of the mass-centre offset; parent and "
                             "transposed build deliberately wrong models (model-level mutations)"),
        "t_end": ("s", f"end time of the run (<= {5 * T_DESIGN:g} s; the laws are designed for "
                       f"[0, {T_DESIGN:g}] s)"),
    }
    state_params = ("t_end",)
    t_end = T_DESIGN
    h = 0.002

    def check_params(self, p):
        if p["seed"] < 0:
            raise InputError(f"random-tree: seed={p['seed']} must be a non-negative integer")
        if not (0 <= p["bodies"] <= MAX_BODIES):
            raise InputError(f"random-tree: bodies={p['bodies']} must be 1..{MAX_BODIES} (0: drawn from the seed)")
        if p["t_end"] > 5 * T_DESIGN:
            raise InputError(f"random-tree: t_end={p['t_end']:g} s is past the laws' design range "
                             f"(<= {5 * T_DESIGN:g} s)")

    def spec(self, p) -> TreeSpec:
        return random_spec(p["seed"], p["bodies"], p["base"], p["masses"], p["mass_flow"])

    def build_model(self, p):
        return build_model(self.spec(p), order=p["order"], offset_frame=p["offset_frame"])

    def initial_state(self, problem, p):
        st = initial_state(self.spec(p))
        return [st[nm][0] for nm in problem.names], [st[nm][1] for nm in problem.names]


def tree_specs(max_bodies: int = DRAWN_MAX, base: str = "random", masses: str = "random",
               min_bodies: int = 1, mass_flow=("paper", "comoving", "mixed")):
    """A hypothesis strategy of :class:`TreeSpec`: a body count in ``min_bodies..max_bodies``, a
    seed and a mass-flow law (one of ``mass_flow``), so that a failing example prints the seed and
    the command that rebuilds the tree."""
    from hypothesis import strategies as st

    flows = (mass_flow,) if isinstance(mass_flow, str) else tuple(mass_flow)
    return st.builds(random_spec, seed=st.integers(0, 2**31 - 1), bodies=st.integers(min_bodies, max_bodies),
                     base=st.just(base), masses=st.just(masses), mass_flow=st.sampled_from(flows))
