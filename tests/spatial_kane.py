"""An independent derivation of a random spatial tree's accelerations with ``sympy.physics.mechanics``.

Built from the :class:`cases.random_spatial_tree.SpatialTreeSpec` numbers alone (reference frames by
``orientnew`` / ``orient_axis``, points with ``v2pt_theory`` / ``v1pt_theory``, ``RigidBody`` with
the inertia dyadic in body axes, ``Particle``, ``KanesMethod``), not from the harness's model, its
kinematics (``harness.spatial``) or its generator: it checks the tree-to-model construction, the
rotations and the Nielsen generator together.  Only the time laws are shared: their values and
rates at ``t`` come from the spec's :class:`cases.random_tree.LawSpec` (``harness.laws``), input data
of both derivations.

Conventions read off the spec (and the case's docstring): the mount frame is the parent's turned by
body-fixed z-x-z angles (``orientnew(..., "Body", mount, "ZXZ")``); a revolute joint turns about
the exact unit axis of the mount frame (``orient_axis``); universal ``x`` then the new ``y``;
Euler joints body-fixed ``ZXZ`` / ``XYZ``; a prismatic joint slides along its axis in the mount
frame.  Inertia entries are the tensor's matrix entries in body axes (``inertia(B, xx, yy, zz, xy,
yz, zx)``).

Mass flow.  sympy's ``KanesMethod`` (sympy >= 1.13, ``kane.py``, ``_form_frstar``) forms a rigid
body's inertia force as ``-(m' v + m a) = -d(m v)/dt`` and its inertia torque as
``-(I'|_B . w + I . alpha + w x I . w)`` with ``I'|_B`` the rate of the body-axes components
(``Dyadic.dt(body frame)``): with the mass and tensor entries given as functions of time this is
the paper's law (:func:`check_kane_forms_paper_law` asserts it on sympy's own code path).  The
comoving law (``m a = F``, ``I w' + w x I w = M``) is the paper's plus two applied loads: the force
``m' v`` at the mass centre and the torque ``I'|_B . w`` on the body.

Loads: gravity ``-m g z`` at each mass centre; the applied force at ``G`` and torque on the body
(ground axes); a pad's force ``J (k u - c u_z') z`` with ``u = floor - z_pad`` at the pad point
(the contact state ``J`` an input, as in the harness); a joint spring ``V = 1/2 k (x - rest)^2`` and
damper ``-c x'`` on a joint coordinate ``x`` enter as their generalized forces ``-k (x - rest)``,
``-c x'`` (the definition of a force on one coordinate) added to Kane's forcing.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import sympy as sp
import sympy.physics.mechanics as me

from cases.random_spatial_tree import INERTIA_ENTRIES, SpatialTreeSpec, coordinate_names, initial_state

TT = me.dynamicsymbols._t
G_ACC = 9.81


@dataclass
class KaneTree:
    """``M(t, q, u, L, J) u' = F(...)`` of a tree, ``u = q'``, evaluated numerically.

    ``names``: coordinates (the spec's names); ``contact_names``: pads; ``laws``: ``name -> LawSpec``
    of every function of time (masses, tensor entries, offsets, prescribed joints); ``build_s``:
    the CPU seconds of the derivation.
    """

    spec: SpatialTreeSpec
    names: list
    contact_names: list
    laws: dict
    fM: object
    fF: object
    build_s: float = 0.0
    mass_flow_loads: bool = True

    def __post_init__(self):
        self._law_objs = [ls.law() for ls in self.laws.values()]

    def law_values(self, t: float) -> list:
        """``[L..., L'..., L''...]`` in :attr:`laws` order at ``t``, from the spec's laws."""
        vals = [law.evaluate(t) for law in self._law_objs]
        return [v[0] for v in vals] + [v[1] for v in vals] + [v[2] for v in vals]

    def mass_matrix_and_forcing(self, t, q, u, J=None):
        J = [0.0] * len(self.contact_names) if J is None else list(J)
        args = [float(t), *map(float, q), *map(float, u), *self.law_values(t), *map(float, J)]
        return np.array(self.fM(*args), float), np.array(self.fF(*args), float).ravel()

    def accel(self, t, q, u, J=None) -> np.ndarray:
        """``q''`` [rad/s^2, m/s^2] at ``(t, q, q')`` and contact states ``J`` (pad order)."""
        M, F = self.mass_matrix_and_forcing(t, q, u, J)
        return np.linalg.solve(M, F)

    def rhs(self, t, y, J=None):
        n = len(self.names)
        return np.concatenate([y[n:], self.accel(t, y[:n], y[n:], J)])

    def x0(self) -> np.ndarray:
        st = initial_state(self.spec)
        return np.array([st[nm][0] for nm in self.names] + [st[nm][1] for nm in self.names], float)


def _rat(c):
    return sp.Rational(c.numerator, c.denominator)


def _vec(frame, v):
    return sum((sp.sympify(c) * e for c, e in zip(v, (frame.x, frame.y, frame.z))), me.Vector(0))


def _fn(name, ls, laws):
    """A constant as its number, a time law as a function of time (kept in ``laws``)."""
    if ls.kind == "constant":
        return sp.Float(ls.x0)
    laws[name] = ls
    return me.dynamicsymbols(name)


def kane_tree(spec: SpatialTreeSpec, mass_flow_loads: bool = True, g: float = G_ACC) -> KaneTree:
    """The :class:`KaneTree` of ``spec``.  ``mass_flow_loads=False`` leaves the comoving law's extra
    loads out (every body then follows the paper's law): a wrong reference for the twins."""
    import time

    t0 = time.process_time()
    N = me.ReferenceFrame("N")
    O = me.Point("O")
    O.set_vel(N, 0)
    names = coordinate_names(spec)
    qs = {nm: me.dynamicsymbols(nm) for nm in names}
    us = {nm: me.dynamicsymbols(nm + "_u") for nm in names}
    laws: dict = {}
    bodies, loads = [], []
    gen = {nm: sp.S.Zero for nm in names}        # generalized forces of joint springs and dampers
    frames = {-1: (O, N)}
    contacts = []
    for k, b in enumerate(spec.bodies):
        Op, P = frames[b.parent]
        Mf = P.orientnew(f"M{k}", "Body", [sp.Float(a) for a in b.mount], "ZXZ")
        if b.free:
            x = [qs[nm] for nm in b.coordinate_names()]
        else:
            x = [me.dynamicsymbols(f"p_{b.name}")]
            laws[f"p_{b.name}"] = b.motion
        if b.joint == "revolute":
            B = me.ReferenceFrame(f"B{k}")
            B.orient_axis(Mf, _vec(Mf, [_rat(c) for c in b.axis]), x[0])
        elif b.joint == "universal":
            I1 = Mf.orientnew(f"U{k}", "Axis", [x[0], Mf.x])
            B = I1.orientnew(f"B{k}", "Axis", [x[1], I1.y])
        elif b.joint == "euler_zxz":
            B = Mf.orientnew(f"B{k}", "Body", x, "ZXZ")
        elif b.joint == "euler_xyz":
            B = Mf.orientnew(f"B{k}", "Body", x, "XYZ")
        elif b.joint == "prismatic":
            B = Mf
        else:
            raise ValueError(b.joint)
        if b.joint == "prismatic":
            slide = x[0] * _vec(Mf, [_rat(c) for c in b.axis])
            Ok = Op.locatenew(f"O{k}", _vec(P, b.anchor) + slide)
            Ok.set_vel(P, slide.dt(P))
            Ok.v1pt_theory(Op, N, P)   # Ok slides in the parent frame
        else:
            Ok = Op.locatenew(f"O{k}", _vec(P, b.anchor))
            Ok.v2pt_theory(Op, N, P)   # Ok fixed in the parent frame
        off = _vec(B, b.offset)
        if b.offset_motion is not None:
            off = off + _fn(f"c_{b.name}", b.offset_motion, laws) * _vec(B, [_rat(c) for c in b.offset_dir])
            G = Ok.locatenew(f"G{k}", off)
            G.set_vel(B, off.dt(B))
            G.v1pt_theory(Ok, N, B)
        else:
            G = Ok.locatenew(f"G{k}", off)
            G.v2pt_theory(Ok, N, B)
        m = _fn(f"m_{b.name}", b.mass, laws)
        if b.inertia is None:
            body = me.Particle(b.name, G, m)
            I = None
        else:
            e = {nm: _fn(f"j_{b.name}_{nm}", ls, laws) for nm, ls in zip(INERTIA_ENTRIES, b.inertia)}
            I = me.inertia(B, e["xx"], e["yy"], e["zz"], e["xy"], e["yz"], e["xz"])
            body = me.RigidBody(b.name, G, B, m, (I, G))
        bodies.append(body)
        loads.append((G, -m * g * N.z))
        if b.mass_flow == "comoving" and mass_flow_loads:
            loads.append((G, sp.diff(m, TT) * G.vel(N)))
            if I is not None:
                loads.append((B, I.dt(B) & B.ang_vel_in(N)))
        if b.force is not None:
            A, w = b.force
            loads.append((G, sp.cos(w * TT) * _vec(N, A)))
        if b.torque is not None:
            A, w = b.torque
            loads.append((B, sp.sin(w * TT) * _vec(N, A)))
        for p in b.pads:
            Pp = Ok.locatenew(p.name, _vec(B, p.point))
            Pp.v2pt_theory(Ok, N, B)
            J = sp.Symbol("J_" + p.name)
            contacts.append((p.name, J))
            u = p.floor - (Pp.pos_from(O) & N.z)
            loads.append((Pp, J * (p.stiffness * u - p.damping * (Pp.vel(N) & N.z)) * N.z))
        cn = b.coordinate_names()
        if b.spring is not None:
            i, kk, rest = b.spring
            gen[cn[i]] += -kk * (qs[cn[i]] - rest)
        if b.damper is not None:
            i, c = b.damper
            gen[cn[i]] += -c * sp.diff(qs[cn[i]], TT)
        frames[k] = (Ok, B)
    q_list = [qs[nm] for nm in names]
    u_list = [us[nm] for nm in names]
    km = me.KanesMethod(N, q_ind=q_list, u_ind=u_list,
                        kd_eqs=[q.diff(TT) - u for q, u in zip(q_list, u_list)])
    km.kanes_equations(bodies, loads)
    Mk = km.mass_matrix
    Fk = km.forcing + sp.Matrix([gen[nm] for nm in names])
    # plain symbols for lambdify: rates first (the derivatives of the functions of time)
    qsym = [sp.Symbol(f"q{i}") for i in range(len(names))]
    usym = [sp.Symbol(f"u{i}") for i in range(len(names))]
    L = [sp.Symbol(f"L{i}") for i in range(len(laws))]
    Ld = [sp.Symbol(f"Ld{i}") for i in range(len(laws))]
    Ldd = [sp.Symbol(f"Ldd{i}") for i in range(len(laws))]
    Js = [J for _, J in contacts]
    ts = sp.Symbol("t_")
    funcs = [me.dynamicsymbols(nm) for nm in laws]
    d2 = {f.diff(TT, 2): s for f, s in zip(funcs, Ldd)}
    d1 = {f.diff(TT): s for f, s in zip(funcs, Ld)}
    d1.update({q.diff(TT): u for q, u in zip(q_list, usym)})
    d0 = {f: s for f, s in zip(funcs, L)}
    d0.update(dict(zip(q_list, qsym)))
    d0.update(dict(zip(u_list, usym)))

    def conv(e):
        e = me.msubs(e, d2, d1, d0)
        return e.xreplace({TT: ts})

    Mk, Fk = Mk.applyfunc(conv), Fk.applyfunc(conv)
    left = (Mk.free_symbols | Fk.free_symbols) - set(qsym + usym + L + Ld + Ldd + Js + [ts])
    if left or Mk.atoms(sp.Derivative) or Fk.atoms(sp.Derivative):
        raise AssertionError(f"Kane's equations keep unconverted symbols {left}")
    args = [ts, *qsym, *usym, *L, *Ld, *Ldd, *Js]
    fM = sp.lambdify(args, Mk, "numpy", cse=True)
    fF = sp.lambdify(args, Fk, "numpy", cse=True)
    return KaneTree(spec, names, [nm for nm, _ in contacts], dict(laws), fM, fF,
                    build_s=time.process_time() - t0, mass_flow_loads=mass_flow_loads)


def check_kane_forms_paper_law(expect: str = "paper") -> float:
    """sympy's KanesMethod, on one free rigid body with ``m(t)`` and ``I(t) = diag(a(t), b(t), c(t))``
    in body axes, forms ``d(m v)/dt`` and ``d(I w)/dt|_B + w x I w`` (the paper's law): its forcing
    at ``u' = 0`` is ``-(m' v + m a0)`` and ``-(I' w + I alpha0 + w x I w)`` in the generalized
    speeds ``v`` (ground axes) and ``w`` (body axes).  Returns the largest mismatch at a random
    state against the ``expect`` ed law: 0 up to round-off for ``paper``; ``comoving`` (``-w x I w``
    alone, no mass or inertia rate) is the twin that must mismatch."""
    N = me.ReferenceFrame("N")
    q = me.dynamicsymbols("x y z a b c")
    u = me.dynamicsymbols("vx vy vz wx wy wz")
    B = N.orientnew("B", "Body", q[3:], "ZXZ")
    # the kinematic equations of the Euler angles: w_B(a, b, c, a', b', c') = (wx, wy, wz)
    wq = B.ang_vel_in(N).to_matrix(B)
    kd = [q[i].diff(TT) - u[i] for i in range(3)] + [wq[i] - u[3 + i] for i in range(3)]
    B.set_ang_vel(N, u[3] * B.x + u[4] * B.y + u[5] * B.z)
    O = me.Point("O")
    O.set_vel(N, 0)
    G = O.locatenew("G", q[0] * N.x + q[1] * N.y + q[2] * N.z)
    G.set_vel(N, u[0] * N.x + u[1] * N.y + u[2] * N.z)
    m, ia, ib, ic = me.dynamicsymbols("m ia ib ic")
    body = me.RigidBody("body", G, B, m, (me.inertia(B, ia, ib, ic), G))
    km = me.KanesMethod(N, q_ind=q, u_ind=u, kd_eqs=kd)
    km.kanes_equations([body], [])
    F = km.forcing
    rng = np.random.default_rng(5)
    vals = {s: float(v) for s, v in zip(q + u, rng.uniform(-1, 1, 12))}
    rates = {}
    for f in (m, ia, ib, ic):
        rates[f.diff(TT)] = float(rng.uniform(-1, 1))
        vals[f] = float(rng.uniform(1, 2))
    w = np.array([vals[s] for s in u[3:]])
    Ib = np.diag([vals[ia], vals[ib], vals[ic]])
    Idot = np.diag([rates[ia.diff(TT)], rates[ib.diff(TT)], rates[ic.diff(TT)]])
    rate = 1.0 if expect == "paper" else 0.0
    want = np.concatenate([-rate * rates[m.diff(TT)] * np.array([vals[s] for s in u[:3]]),
                           -(rate * Idot @ w + np.cross(w, Ib @ w))])
    got = np.array([float(me.msubs(f, rates, vals)) for f in F])
    return float(np.max(np.abs(got - want)))


def trajectory(kt: KaneTree, t_eval, rtol: float = 1e-12, atol: float = 1e-12, J=None):
    """``(q, q')`` arrays of shape ``(len(t_eval), n)``: Kane's equations from the spec's initial
    state, integrated by scipy's DOP853 over ``[0, t_eval[-1]]`` with the contact states held at
    ``J`` (default every pad open: a tree without contacts)."""
    from scipy.integrate import solve_ivp

    n = len(kt.names)
    t_eval = np.asarray(t_eval, float)
    sol = solve_ivp(lambda t, y: kt.rhs(t, y, J), (0.0, float(t_eval[-1])), kt.x0(), method="DOP853",
                    t_eval=t_eval, rtol=rtol, atol=atol)
    if not sol.success:
        raise RuntimeError(f"solve_ivp: {sol.message}")
    return sol.y[:n].T, sol.y[n:].T
