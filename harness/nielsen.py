"""Equations of motion by Nielsen's equation, and the rates of the checking function.

From ``T``, ``V``, ``f`` of a :class:`harness.model.Model` this module builds, symbolically,

* Nielsen's equation (paper eq. 1) literally: ``Tdot = dT/dt`` with symbols for ``q''``, then
  ``dTdot/dq' - 2 dT/dq = f - dV/dq``, which is linear in ``q''``: ``M(q,t) q'' = r(q,q',t)``;
* the rates ``Z_T' = q'^T dTdot/dq' - Tdot`` (eq. 4) and
  ``Z' = -q'^T f - dV/dt|explicit - 2 q'^T dT/dq`` (eq. 3);
* Lagrange's form ``d/dt(dT/dq') - dT/dq = f - dV/dq`` as an independent second formulation.

No ``simplify`` anywhere: expressions are kept as derived and their common sub-expressions shared at
code generation (:mod:`harness.cse`).

The numbers are exact: :func:`derive` works on :func:`exact_numbers` of the model, in which every float
is the rational number equal to it (a binary fraction, so nothing moves).  Coefficients are then
combined exactly and rounded once, when the code is printed; and sympy's products of floats, each of
which asked its new coefficient for its assumptions, were half the time of a 16-link chain's
derivation.

Symbols: for a coordinate ``y`` the velocity is ``y_dot`` and the acceleration ``y_ddot``; for a law
``beta`` its rates are ``beta_dot``, ``beta_ddot``; the contact state of unilateral spring ``L`` is
``J_L`` (1 closed, 0 open).
"""
from __future__ import annotations

import copy
from dataclasses import dataclass, replace

import sympy as sp

from .errors import ModelError
from .mass_flow import Comoving, Ejection, Paper
from .model import Model, t
from .symdiff import Differentiator, Replacer

#: one memoised differentiator shared by the derivations of a process (variants of one case share
#: most sub-expressions); renewed when its memo grows past this many entries
_MEMO_LIMIT = 400_000
_D = Differentiator()


def _differentiator() -> Differentiator:
    global _D
    if len(_D._memo) > _MEMO_LIMIT:
        _D = Differentiator()
    return _D


@dataclass
class Symbols:
    """The symbols the generated expressions are written in."""

    q: list
    qd: list
    qdd: list
    law: list          # law values
    law_d: list        # first derivatives
    law_dd: list       # second derivatives
    J: list            # contact states of the unilateral springs
    t: sp.Symbol = t

    @property
    def state(self):
        return self.q + self.qd

    @property
    def laws_all(self):
        return self.law + self.law_d + self.law_dd


def make_symbols(model: Model) -> Symbols:
    return Symbols(
        q=list(model.q), qd=list(model.qd),
        qdd=[sp.Symbol(s.name + "_ddot", real=True) for s in model.q],
        law=[ls.symbol for ls in model.laws],
        law_d=[sp.Symbol(ls.name + "_dot", real=True) for ls in model.laws],
        law_dd=[sp.Symbol(ls.name + "_ddot", real=True) for ls in model.laws],
        J=[sp.Symbol("J_" + c.name, real=True) for c in model.contacts],
    )


def total_derivative(expr, S: Symbols):
    """``d expr / dt`` along the motion: chain rule through ``q, q'``, the laws and explicit ``t``."""
    D = _differentiator()
    expr = sp.sympify(expr)
    fs = D.free(expr)
    terms = [D.diff(expr, S.t)] if S.t in fs else []
    for x, xd in zip(S.q + S.qd + S.law + S.law_d, S.qd + S.qdd + S.law_d + S.law_dd):
        if x in fs:
            terms.append(D.diff(expr, x) * xd)
    return sp.Add(*terms)  # one Add: adding term by term re-sorts the growing sum every time


def _diff(expr, x):
    return _differentiator().diff(expr, x)


def gradient(expr, xs):
    D = _differentiator()
    return [D.diff(expr, x) for x in xs]


@dataclass
class Energies:
    """``T``, ``V`` (with ``V_g``, ``V_s``) and the generalized non-conservative force ``f``."""

    T: sp.Expr
    V: sp.Expr
    V_g: sp.Expr
    V_s: sp.Expr
    f: list


def _gate(model: Model, S: Symbols, el) -> sp.Expr:
    """The 0/1 factor switching an element: its own contact state, times its gate's."""
    Jof = {c.name: J for c, J in zip(model.contacts, S.J)}
    g = sp.S.One
    if getattr(el, "unilateral", False):
        g *= Jof[el.name]
    if el.gate is not None:
        g *= Jof[el.gate]
    return g


def energies(model: Model, S: Symbols, gate_dampers: bool = True) -> Energies:
    """Kinetic energy, potential energy and non-conservative forces of the model (method.md).

    ``gate_dampers=False`` lets the force elements act whatever their contact states (a seeded
    error of :mod:`harness.mutation`)."""
    T = sp.S.Zero
    Vg = sp.S.Zero
    f = [sp.S.Zero] * len(S.q)
    g = model.g
    for b in model.bodies:
        v, w = _body_velocity(b, S)
        T += sp.Rational(1, 2) * b.mass * sp.Add(*[c ** 2 for c in v])
        flow = model.body_mass_flow(b)
        Vg += b.mass * g * (b.position[-1] - model.datum)
        if b.spatial:
            rot = spatial_rotation(b, S)
            if rot is not None:
                T += sp.Rational(1, 2) * _dot(rot.w, rot.Iw)
        elif b.inertia != 0:
            T += sp.Rational(1, 2) * b.inertia * w ** 2
        if isinstance(flow, Ejection):
            _ejection_force(b, flow, S, v, f)
        elif isinstance(flow, Comoving):
            # shed mass leaves with the body's velocity: m dv/dt = F, i.e. d(m v)/dt = F + m' v, and
            # I w' + w x I w = M, i.e. the paper's rotation plus (dI/dt) w (body axes)
            md = total_derivative(b.mass, S)
            for i, qi in enumerate(S.q):
                f[i] += md * _dot([_diff(c, qi) for c in b.position], v)
            if b.spatial:
                if rot is not None and rot.Idw is not None:
                    for i, ui in enumerate(S.qd):
                        f[i] += _dot([_diff(c, ui) for c in rot.w], rot.Idw)
            elif b.inertia != 0:
                jd = total_derivative(b.inertia, S)
                for i, qi in enumerate(S.q):
                    f[i] += jd * _diff(b.angle, qi) * w
        elif not isinstance(flow, Paper):
            raise ModelError(f"body {b.name!r}: mass flow {flow!r} is not one the generator knows "
                             f"(paper, comoving, harness.model.Ejection)")
    Vs = sp.S.Zero
    for s in model.springs:
        Vs += sp.Rational(1, 2) * s.stiffness * _gate(model, S, s) * s.deformation ** 2
    V = Vg + Vs + sum(model.potentials, sp.S.Zero)
    for e in model.force_elements:
        u = e.deformation
        ud = total_derivative(u, S)
        gate = _gate(model, S, e) if gate_dampers else sp.S.One
        force = -gate * (e.stiffness * u + e.damping * ud)
        for i, qi in enumerate(S.q):
            f[i] += force * _diff(u, qi)
    for pf in model.point_forces:
        gate = _gate(model, S, pf)
        for i, qi in enumerate(S.q):
            f[i] += gate * _dot([_diff(c, qi) for c in pf.point], pf.force)
    bodies = {b.name: b for b in model.bodies}
    for tq in model.torques:
        gate = _gate(model, S, tq)
        b = bodies[tq.body]
        if b.spatial:
            w = angular_velocity(b.rotation, S)
            R = b.rotation
            tau_B = [sp.Add(*[R[k, c] * tq.torque[k] for k in range(3)]) for c in range(3)]
            for i, ui in enumerate(S.qd):
                f[i] += gate * _dot([_diff(c, ui) for c in w], tau_B)
        else:
            for i, qi in enumerate(S.q):
                f[i] += gate * _diff(b.angle, qi) * tq.torque[0]
    for gf in model.generalized_forces:
        f = [a + b for a, b in zip(f, gf)]
    return Energies(T, V, Vg, Vs, f)


@dataclass
class Equations:
    """``M q'' = r`` and the checking-function rates, symbolic.

    ``ZT_rate`` is linear in ``q''``; it is stored as ``ZT0 + ZT_coef . q''`` so that numeric code
    evaluates it after solving for ``q''``.
    """

    S: Symbols
    en: Energies
    M: sp.Matrix
    r: list
    ZT_rate: sp.Expr
    Z_rate: sp.Expr
    ZT0: sp.Expr
    ZT_coef: list
    dT_dq: list
    form: str = "nielsen"


@dataclass
class Kinetic:
    """Nielsen's kinetic terms of ``T``, as lists of body terms, split in ``q''`` by construction.

    For coordinate ``i``: ``dT/dq_i = sum(Y[i]) + sum(H[i])`` and ``dTdot/dq'_i = sum(P[i]) +
    2 sum(Y[i]) + sum(Hd[i]) + (M q'')_i``; ``Tdot = Tdot0 + Tdot_coef . q''`` (see
    :func:`kinetic_terms` for what each list holds).
    """

    P: list
    Y: list
    H: list
    Hd: list
    Tdot0: sp.Expr
    Tdot_coef: list
    M: list  # rows

    @property
    def dT_dq(self) -> list:
        return [sp.Add(*y, *h) for y, h in zip(self.Y, self.H)]

    def lhs0_terms(self) -> list:
        """Terms of Nielsen's ``dTdot/dq' - 2 dT/dq`` at ``q'' = 0``, per coordinate: the ``2 Y - 2 Y``
        pairs are left out instead of built and cancelled."""
        return [p + hd + [-2 * t for t in h] for p, h, hd in zip(self.P, self.H, self.Hd)]


def _dot(a, b):
    return sp.Add(*[x * y for x, y in zip(a, b) if x != 0 and y != 0])


def kinetic_terms(model: Model, S: Symbols, spatial_error: str | None = None) -> Kinetic:
    """``dT/dq``, ``Tdot`` and ``dTdot/dq'`` of ``T = sum_k T_k``, built body by body.

    Nielsen's operators are linear in ``T``, so each body's share ``T_k = 1/2 m_k |v_k|^2 +
    1/2 j_k w_k^2`` is taken alone (a planar rotation ``w_k`` is treated as a one-component velocity
    with "mass" ``j_k``; a spatial body's ``1/2 w_B^T I_B w_B`` is :func:`_rotation_terms`).  With ``r_k`` the mass centre, ``v_k = dr_k/dt = sum_i (dr_k/dq_i) q'_i +
    dr_k/dt|_q`` and ``a_k = dv_k/dt = a0_k + sum_j (dr_k/dq_j) q''_j`` (``a0_k``: ``q'' = 0``):

    * ``dT_k/dq_i = m_k v_k . dv_k/dq_i (+ 1/2 dm_k/dq_i |v_k|^2)``;
    * ``Tdot_k = 1/2 m_k' |v_k|^2 + m_k v_k . a_k`` (the product rule at the body level);
    * ``dTdot_k/dq'_i = m_k (dr_k/dq_i) . a_k + m_k' v_k . dr_k/dq_i + 2 m_k v_k . dv_k/dq_i
      (+ 1/2 dm_k'/dq'_i |v_k|^2)``, by the same product rule with ``dv_k/dq'_i = dr_k/dq_i`` and
      ``da_k/dq'_i = 2 dv_k/dq_i`` (positions depend on ``q``, the laws and ``t`` only, so ``v_k`` is
      linear in ``q'`` and ``da_k/dq'_i = dv_k/dq_i + d/dt(dr_k/dq_i)``).

    The ``q''`` parts are read off instead of differentiated out: ``M_ij = sum_k m_k (dr_k/dq_i) .
    (dr_k/dq_j)``, ``dTdot/dq''_j = sum_k m_k v_k . dr_k/dq_j``.  These are the functions that
    ``total_derivative(T)`` and its gradients are; written this way each body's velocity and
    acceleration are one shared sub-expression (not spread over ``sum_x dT/dx x'``), and the
    ``2 dT/dq`` of Nielsen's equation cancels the ``2 m_k v_k . dv_k/dq_i`` term by term, so the
    expressions grow like (coordinates) x (bodies) instead of the cube of a chain's length.
    """
    nq = len(S.q)
    P, Y, H, Hd = ([[] for _ in range(nq)] for _ in range(4))
    Mrows = [[[] for _ in range(nq)] for _ in range(nq)]
    coef = [[] for _ in range(nq)]
    Tdot0 = []
    half = sp.Rational(1, 2)
    D = _differentiator()
    zero_qdd = Replacer({a: 0 for a in S.qdd}, D.free)
    for b in model.bodies:
        v, w = _body_velocity(b, S)
        parts = [(b.mass, v)]
        if b.spatial:
            _rotation_terms(b, S, (P, Y, H, Hd, Mrows, coef, Tdot0), spatial_error)
        elif b.inertia != 0:
            parts.append((b.inertia, [w]))
        for mass, vel in parts:
            # scalar factors go onto the short factor of each product (a coefficient times a long
            # sum makes sympy re-examine the whole sum), and zero rates are skipped, not multiplied
            acc0 = [zero_qdd(total_derivative(c, S)) for c in vel]
            mvel = [mass * c for c in vel]
            mdot = total_derivative(mass, S)
            v2 = sp.Add(*[c ** 2 for c in vel]) if mdot != 0 else sp.S.Zero
            Tdot0.append(_dot(mvel, acc0))
            if mdot != 0:
                Tdot0.append(half * mdot * v2)
            fv = frozenset().union(*(D.free(c) for c in vel))
            fm = D.free(mass)
            Jac = {}
            for i, (qi, ui) in enumerate(zip(S.q, S.qd)):
                if qi not in fv and ui not in fv and qi not in fm:
                    continue
                G = [D.diff(c, qi) for c in vel]          # dv/dq_i
                Jc = [D.diff(c, ui) for c in vel]         # dv/dq'_i = dr/dq_i
                mJ = [mass * c for c in Jc]
                Y[i].append(_dot(mvel, G))
                P[i].append(_dot(mJ, acc0))
                if mdot != 0:
                    P[i].append(_dot(vel, [mdot * c for c in Jc]))
                if qi in fm:  # a mass or inertia that depends on q
                    v2 = sp.Add(*[c ** 2 for c in vel])
                    H[i].append(half * D.diff(mass, qi) * v2)
                    Hd[i].append(half * D.diff(mdot, ui) * v2)
                if any(c != 0 for c in Jc):
                    Jac[i] = (Jc, mJ)
                    coef[i].append(_dot(mvel, Jc))
            for i, (Ji, mJi) in Jac.items():
                for j, (Jj, _) in Jac.items():
                    if j >= i:
                        Mrows[i][j].append(_dot(mJi, Jj))
    M = [[None] * nq for _ in range(nq)]
    for i in range(nq):
        for j in range(i, nq):
            M[i][j] = M[j][i] = sp.Add(*Mrows[i][j])
    return Kinetic(P, Y, H, Hd, sp.Add(*Tdot0), [sp.Add(*t) for t in coef], M)


def _ejection_force(b, law, S, v, f) -> None:
    """Add the thrust of :class:`harness.mass_flow.Ejection` to the generalized force ``f``.

    Beyond the paper's law (``d(m v_c)/dt = F``, ``d(I w)/dt = M``): ``m' w`` at the mass centre,
    with ``w = v_c + R (u + w_B x p)`` the absolute velocity of the crossing mass, and the moment
    ``m' p x (u + w_B x p)`` about the mass centre (body axes); ``f_i += m' (dr_c/dq_i) . w +
    (dw_B/dq'_i) . (m' p x (u + w_B x p))``.  Planar: body axes turned by the body's angle about
    ``x``, ``w_B x p = theta' (-p_z, p_y)``.
    """
    md = total_derivative(b.mass, S)
    if md == 0:
        return
    u, p = law.velocity, law.offset
    if b.spatial:
        R = b.rotation
        wB = angular_velocity(R, S)
        rel = [a + c for a, c in zip(u, _cross(wB, p))]
        rel_g = [sp.Add(*[R[i, k] * rel[k] for k in range(3)]) for i in range(3)]
        moment = [md * c for c in _cross(p, rel)]
    else:
        th = b.angle
        wB = total_derivative(th, S)
        rel = [u[0] - wB * p[1], u[1] + wB * p[0]]
        c, s_ = sp.cos(th), sp.sin(th)
        rel_g = [c * rel[0] - s_ * rel[1], s_ * rel[0] + c * rel[1]]
        moment = md * (p[0] * rel[1] - p[1] * rel[0])
    w_abs = [a + c for a, c in zip(v, rel_g)]
    for i, (qi, ui) in enumerate(zip(S.q, S.qd)):
        f[i] += md * _dot([_diff(c, qi) for c in b.position], w_abs)
        if b.spatial:
            f[i] += _dot([_diff(c, ui) for c in wB], moment)
        elif moment != 0:
            f[i] += _diff(b.angle, qi) * moment


def _body_velocity(b, S):
    """``(v, w)``: the mass centre's velocity (ground axes) [m/s] and, for a planar body, the angular
    velocity [rad/s] (a spatial body's is :func:`angular_velocity`)."""
    return [total_derivative(c, S) for c in b.position], total_derivative(b.angle, S)


def angular_velocity(R, S) -> list:
    """``w_B = vee(R^T R')`` [rad/s], the angular velocity in body axes of the rotation ``R``
    (body -> ground); each component is one column of ``R`` dotted with the rate of another."""
    Rd = [[total_derivative(R[i, j], S) for j in range(3)] for i in range(3)]

    def col_dot(a, b):  # (R^T R')[a, b]
        return _dot([R[k, a] for k in range(3)], [Rd[k][b] for k in range(3)])
    return [col_dot(2, 1), col_dot(0, 2), col_dot(1, 0)]


@dataclass
class SpatialRotation:
    """A spatial body's rotational kinematics: ``w`` = w_B, ``I`` its inertia (rows), ``Iw = I w``,
    ``Idw = (dI/dt) w`` (None when the inertia is constant), all in body axes."""

    w: list
    I: list
    Iw: list
    Idw: list | None


def spatial_rotation(b, S) -> SpatialRotation | None:
    """The :class:`SpatialRotation` of spatial body ``b``; None for a particle."""
    if b.is_particle:
        return None
    w = angular_velocity(b.rotation, S)
    I = [[b.inertia[r, c] for c in range(3)] for r in range(3)]
    Id = [[total_derivative(e, S) for e in row] for row in I]
    Idw = [_dot(row, w) for row in Id] if any(e != 0 for row in Id for e in row) else None
    return SpatialRotation(w, I, [_dot(row, w) for row in I], Idw)


def _cross(a, b):
    return [a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]]


#: seeded spatial coding errors of Nielsen's rotational terms (:mod:`harness.mutation`): the
#: gyroscopic torque ``w x I w`` dropped, or the inertia rate taken in ground axes
#: (``R^T d(R I R^T)/dt R w = I' w + w x I w``: the gyroscopic torque counted twice)
SPATIAL_ERRORS = ("drop_gyroscopic", "rate_ground_axes")


def _rotation_terms(b, S, kin_lists, spatial_error: str | None = None):
    """Add a spatial body's rotational share ``T_r = 1/2 w^T I w`` (body axes) to Nielsen's terms.

    With ``om_i = dw/dq'_i``, ``G_i = dw/dq_i`` and ``a = dw/dt = a0 + sum_j om_j q''_j``:
    ``dT_r/dq_i = (I w) . G_i (+ 1/2 w . (dI/dq_i) w)``; ``Tdot_r = w . I a + 1/2 w . I' w``;
    ``dTdot_r/dq'_i = om_i . (I a + I' w) + w . I da/dq'_i (+ 1/2 w . (dI/dq_i) w)``, where
    ``da/dq'_i = G_i + d(om_i)/dt`` and, for a body-axes angular velocity, ``d(om_i)/dt - G_i =
    om_i x w``: the ``w . I (...)`` term is ``2 (I w) . G_i + om_i . (w x I w)`` (the gyroscopic
    torque).  So ``P_i = om_i . (I a0 + w x I w + I' w)``, ``M_ij += om_i . I om_j``.
    """
    P, Y, H, Hd, Mrows, coef, Tdot0 = kin_lists
    rot = spatial_rotation(b, S)
    if rot is None:
        return
    D = _differentiator()
    zero_qdd = Replacer({a: 0 for a in S.qdd}, D.free)
    w, I, Iw = rot.w, rot.I, rot.Iw
    acc0 = [zero_qdd(total_derivative(c, S)) for c in w]
    load = [_dot(row, acc0) for row in I]
    Tdot0.append(_dot(w, load))
    gyro = {None: 1, "drop_gyroscopic": 0, "rate_ground_axes": 2}[spatial_error]
    if gyro:
        load = [a + gyro * g for a, g in zip(load, _cross(w, Iw))]
    if rot.Idw is not None:
        load = [a + g for a, g in zip(load, rot.Idw)]
        Tdot0.append(sp.Rational(1, 2) * _dot(w, rot.Idw))
    fv = frozenset().union(*(D.free(c) for c in w))
    fI = frozenset().union(*(D.free(e) for row in I for e in row))
    Jac = {}
    for i, (qi, ui) in enumerate(zip(S.q, S.qd)):
        if qi not in fv and ui not in fv and qi not in fI:
            continue
        G = [D.diff(c, qi) for c in w]
        om = [D.diff(c, ui) for c in w]
        Y[i].append(_dot(Iw, G))
        P[i].append(_dot(om, load))
        if qi in fI:
            h = sp.Rational(1, 2) * _dot(w, [_dot([D.diff(e, qi) for e in row], w) for row in I])
            H[i].append(h)
            Hd[i].append(h)
        if any(c != 0 for c in om):
            Jac[i] = (om, [_dot(row, om) for row in I])
            coef[i].append(_dot(Iw, om))
    for i, (om_i, _) in Jac.items():
        for j, (_, Iom_j) in Jac.items():
            if j >= i:
                Mrows[i][j].append(_dot(om_i, Iom_j))


def _split_linear(exprs, xs):
    """``e = e0 + A x`` for expressions linear in ``xs``: returns ``(e0 list, A rows)``."""
    at_zero = Replacer({x: 0 for x in xs}, _differentiator().free)
    e0 = [at_zero(e) for e in exprs]
    A = [gradient(e, xs) for e in exprs]
    return e0, A


class _Exact:
    """``e`` with every float replaced by the equal Rational (memoised over the model's expressions)."""

    def __init__(self):
        self.memo: dict = {}

    def __call__(self, e):
        if isinstance(e, float):
            return sp.Rational(e)
        e = sp.sympify(e)
        floats = e.atoms(sp.Float)
        if not floats:
            return e
        for f in floats:
            if f not in self.memo:
                self.memo[f] = sp.Rational(f)
        return e.xreplace({f: self.memo[f] for f in floats})


def exact_numbers(model: Model) -> Model:
    """A copy of ``model`` for :func:`derive` whose numbers are exact Rationals (the same values):
    the bodies, springs, force elements, point forces, torques, generalized forces, potentials,
    ``g`` and the datum.  The contacts' gaps, outputs and stops are printed from the model itself."""
    ex = _Exact()
    m = copy.copy(model)
    m.g, m.datum = ex(model.g), ex(model.datum)
    def matrix(A):
        return None if A is None else A.applyfunc(ex)

    m.bodies = [replace(b, mass=ex(b.mass), position=type(b.position)(ex(c) for c in b.position),
                        inertia=matrix(b.inertia) if b.spatial else ex(b.inertia),
                        angle=ex(b.angle), rotation=matrix(b.rotation)) for b in model.bodies]
    m.torques = [replace(tq, torque=tuple(ex(c) for c in tq.torque)) for tq in model.torques]
    for b in m.bodies:
        if isinstance(b.mass_flow, Ejection):
            b.mass_flow = b.mass_flow.with_expressions(ex)
    if isinstance(model.mass_flow, Ejection):
        m.mass_flow = model.mass_flow.with_expressions(ex)
    m.springs = [replace(s, deformation=ex(s.deformation), stiffness=ex(s.stiffness)) for s in model.springs]
    m.force_elements = [replace(e, deformation=ex(e.deformation), stiffness=ex(e.stiffness),
                                damping=ex(e.damping)) for e in model.force_elements]
    m.point_forces = [replace(p, point=type(p.point)(ex(c) for c in p.point),
                              force=type(p.force)(ex(c) for c in p.force)) for p in model.point_forces]
    m.generalized_forces = [[ex(c) for c in gf] for gf in model.generalized_forces]
    m.potentials = [ex(v) for v in model.potentials]
    return m


def derive(model: Model, form: str = "nielsen", spatial_error: str | None = None) -> Equations:
    """Generate the equations of motion and checking-function rates of ``model``.

    ``form='nielsen'`` (paper eq. 1) or ``'lagrange'``.  Seeded coding errors for the oracle's
    tests are transforms of the result (:func:`harness.mutation.mutate_equations`); the spatial
    ones of :data:`SPATIAL_ERRORS` are made here (``spatial_error``, Nielsen's form only), and the
    whole result (``M``, ``r`` and the rates) then follows the wrong terms.
    """
    if spatial_error is not None and (spatial_error not in SPATIAL_ERRORS or form != "nielsen"):
        raise ValueError(f"spatial_error must be one of {SPATIAL_ERRORS} with form='nielsen'")
    model.validate()
    model = exact_numbers(model)
    S = make_symbols(model)
    en = energies(model, S)
    kin = kinetic_terms(model, S, spatial_error)
    dT_dq = kin.dT_dq

    dV_dq = gradient(en.V, S.q)
    if form == "nielsen":
        lhs0 = kin.lhs0_terms()
        M_rows = kin.M
    elif form == "lagrange":
        lhs = [total_derivative(sp.diff(en.T, v), S) - b for v, b in zip(S.qd, dT_dq)]
        lhs0, M_rows = _split_linear(lhs, S.qdd)
        lhs0 = [[e] for e in lhs0]
    else:
        raise ValueError(f"form must be 'nielsen' or 'lagrange', got {form!r}")
    M = sp.Matrix(M_rows)
    r = [sp.Add(fi, -dv, *[-t for t in l0]) for fi, dv, l0 in zip(en.f, dV_dq, lhs0)]
    n = len(S.q)

    # checking-function rates
    # Z_T' = q'^T dTdot/dq' - Tdot, linear in q'': ZT0 + ZT_coef . q''
    ZT0 = sp.Add(*[v * t for v, p, y, hd in zip(S.qd, kin.P, kin.Y, kin.Hd) for t in p + y + y + hd],
                 -kin.Tdot0)
    ZT_coef = [_dot(S.qd, [kin.M[i][j] for i in range(n)]) - kin.Tdot_coef[j] for j in range(n)]
    ZT_rate = ZT0 + _dot(ZT_coef, S.qdd)
    dV_dt = _diff(en.V, S.t) + sum((_diff(en.V, L) * Ld for L, Ld in zip(S.law, S.law_d)), sp.S.Zero)
    Z_rate = (-sum((v * fi for v, fi in zip(S.qd, en.f)), sp.S.Zero) - dV_dt
              - 2 * sum((v * d for v, d in zip(S.qd, dT_dq)), sp.S.Zero))
    return Equations(S, en, M, r, ZT_rate, Z_rate, ZT0, ZT_coef, dT_dq, form)
