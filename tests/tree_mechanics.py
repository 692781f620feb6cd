"""An independent derivation of a random tree's ``M q'' = r`` with ``sympy.physics.mechanics``.

Built from the :class:`cases.random_tree.TreeSpec` numbers alone (frames, points, rigid bodies,
``LagrangesMethod``), not from the harness's model or kinematics: it checks the tree-to-model
construction and the Nielsen generator together.  Constant masses and inertias only (the mechanics
bodies have constant mass); prescribed joints and moving mass centres enter as functions of time.
"""
from __future__ import annotations

import math

import numpy as np
import sympy as sp
import sympy.physics.mechanics as me

from cases.random_tree import TreeSpec
from harness.model import t as t_h


def mechanics_equations(spec: TreeSpec, g: float = 9.81):
    """``(coordinate names, M, forcing, subs)`` with M, forcing in the harness's symbols.

    Symbols of the result: coordinates by name, velocities ``<name>_dot``, law values
    ``p_<body>``/``c_<body>`` with ``_dot``/``_ddot`` rates, contact states ``J_pad<L|R>``, ``t``.
    """
    if not spec.constant_mass:
        raise ValueError("mechanics_equations needs a constant-mass tree")
    tt = me.dynamicsymbols._t
    N = me.ReferenceFrame("N")           # N.x out of plane, N.y horizontal, N.z up
    O = me.Point("O")
    O.set_vel(N, 0)
    qs, names, laws = [], [], {}
    forces, bodies = [], []
    V = sp.S.Zero

    def coord(name):
        s = me.dynamicsymbols(name)
        qs.append(s)
        names.append(name)
        return s

    def law(name):
        s = me.dynamicsymbols(name)
        laws[name] = s
        return s

    def vel(P):
        P.set_vel(N, P.pos_from(O).dt(N))
        return P

    frames = {}
    if spec.base is not None:
        b = spec.base
        y, z, phi = coord("y"), coord("z"), coord("phi")
        B = N.orientnew("B", "Axis", [phi, N.x])
        Ob = vel(O.locatenew("Ob", y * N.y + z * N.z))
        bodies.append(me.RigidBody("base", Ob, B, b.mass, (me.inertia(B, b.inertia, 0, 0), Ob)))
        V += b.mass * g * (Ob.pos_from(O) & N.z)
        for side, sgn in (("L", -1), ("R", 1)):
            P = vel(Ob.locatenew("pad" + side, sgn * b.half_width * B.y - b.height * B.z))
            u = -(P.pos_from(O) & N.z)
            J = sp.Symbol("J_pad" + side, real=True)
            V += sp.Rational(1, 2) * b.pad_stiffness * J * u**2
            if b.pad_damping:
                forces.append((P, -J * b.pad_damping * (P.vel(N) & N.z) * N.z))
        V += sp.Rational(1, 2) * b.anchor_stiffness * y**2
        frames[-1] = (Ob, B)
    else:
        frames[-1] = (O, N)
    for k, b in enumerate(spec.bodies):
        Op, Fp = frames[b.parent]
        x = coord(f"q_{b.name}") if b.free else law(f"p_{b.name}")
        if b.joint == "revolute":
            Ok = vel(Op.locatenew(f"O{k}", b.anchor[0] * Fp.y + b.anchor[1] * Fp.z))
            Fk = Fp.orientnew(f"F{k}", "Axis", [b.gamma + x, Fp.x])
        else:
            e = math.cos(b.axis) * Fp.y + math.sin(b.axis) * Fp.z
            rel = b.anchor[0] * Fp.y + b.anchor[1] * Fp.z + x * e
            Ok = vel(Op.locatenew(f"O{k}", rel))
            Fk = Fp.orientnew(f"F{k}", "Axis", [b.gamma, Fp.x])
        cy = b.offset[0] + (law(f"c_{b.name}") if b.offset_motion is not None else 0)
        G = vel(Ok.locatenew(f"G{k}", cy * Fk.y + b.offset[1] * Fk.z))
        m = b.mass.x0
        if b.inertia is None:
            bodies.append(me.Particle(b.name, G, m))
        else:
            bodies.append(me.RigidBody(b.name, G, Fk, m, (me.inertia(Fk, b.inertia.x0, 0, 0), G)))
        V += m * g * (G.pos_from(O) & N.z)
        if b.free and b.stiffness:
            V += sp.Rational(1, 2) * b.stiffness * ((x - b.rest) if b.joint == "revolute" else x) ** 2
        if b.free and b.damping:
            xd = x.diff(tt)
            if b.joint == "revolute":
                forces.append((Fk, -b.damping * xd * N.x))
                if b.parent >= 0 or spec.base is not None:
                    forces.append((Fp, b.damping * xd * N.x))
            else:
                forces.append((Ok, -b.damping * xd * e))
                if b.parent >= 0 or spec.base is not None:
                    Pp = Op.locatenew(f"P{k}", rel)
                    Pp.v2pt_theory(Op, N, Fp)
                    forces.append((Pp, b.damping * xd * e))
        if b.force is not None:
            Fy, Fz, w = b.force
            forces.append((G, Fy * sp.cos(w * tt) * N.y + Fz * sp.sin(w * tt) * N.z))
        frames[k] = (Ok, Fk)
    L = sum((bd.kinetic_energy(N) for bd in bodies), sp.S.Zero) - V
    LM = me.LagrangesMethod(L, qs, forcelist=forces or None, frame=N)
    LM.form_lagranges_equations()
    subs = {}
    for s, nm in zip(qs, names):
        subs[s.diff(tt, 2)] = sp.Symbol(nm + "_ddot", real=True)
        subs[s.diff(tt)] = sp.Symbol(nm + "_dot", real=True)
    for nm, s in laws.items():
        subs[s.diff(tt, 2)] = sp.Symbol(nm + "_ddot", real=True)
        subs[s.diff(tt)] = sp.Symbol(nm + "_dot", real=True)
    fsubs = {s: sp.Symbol(nm, real=True) for s, nm in zip(qs, names)}
    fsubs.update({s: sp.Symbol(nm, real=True) for nm, s in laws.items()})

    def conv(e):
        return me.msubs(e, subs, fsubs).xreplace({tt: t_h})

    M = LM.mass_matrix.applyfunc(conv)
    r = LM.forcing.applyfunc(conv)
    return names, M, r


def compare_with_problem(spec: TreeSpec, problem, n_states: int = 6, seed: int = 0) -> float:
    """Largest relative difference of ``M`` and ``r`` between mechanics and ``problem`` at random
    states (coordinates matched by name)."""
    names, M, r = mechanics_equations(spec)
    S = problem.eq.S
    idx = [problem.names.index(nm) for nm in names]
    args = [S.t] + S.q + S.qd + S.laws_all + S.J
    fM = sp.lambdify(args, M.tolist(), "math")
    fr = sp.lambdify(args, list(r), "math")
    rng = np.random.default_rng(seed)
    worst = 0.0
    n = problem.n
    for _ in range(n_states):
        tv = float(rng.uniform(0, 2))
        q = rng.normal(0, 0.5, n)
        v = rng.normal(0, 1.0, n)
        lv = problem.law_values(tv)
        J = [float(rng.integers(0, 2)) for _ in problem.contact_names]
        Mh, rh = problem.mass_matrix_and_rhs(tv, q, v, lv, J)
        vals = [tv] + list(q) + list(v) + list(lv) + J
        Mm = np.array(fM(*vals), float)
        rm = np.array(fr(*vals), float).ravel()
        Mh = Mh[np.ix_(idx, idx)]
        rh = rh[idx]
        worst = max(worst, float(np.max(np.abs(Mm - Mh)) / np.max(np.abs(Mh))),
                    float(np.max(np.abs(rm - rh)) / max(np.max(np.abs(rh)), 1e-9)))
    return worst
