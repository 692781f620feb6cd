"""Random joint trees (:class:`harness.tree.Tree`) for the recursive generator's tests and benchmark.

``random_joint_tree(seed, n_bodies, planar, flow)`` draws, from ``numpy.random.default_rng([seed,
31])``: a parent for each body (an earlier one or the ground), a joint (revolute, prismatic,
spherical, now and then fixed; in the planar profile revolute about ``x`` and prismatic in the
``y, z`` plane only), a joint frame (a rotation about a random axis, about ``x`` when planar, and
an offset), a mass (constant or a decreasing linear law), a mass centre (constant or, on some
bodies, sliding along a body direction by a smooth law: a telescoping arm), a full inertia tensor
(diagonally dominant, constant or with smooth laws on the diagonal), some prescribed joints (smooth
laws), springs, dampers and unilateral joint contacts.  ``flow``: ``paper``, ``comoving``,
``ejection`` (numbers), or ``mixed`` (each body its own).  ``chain(n)``: ``n`` equal links on
revolute joints about alternating axes (the benchmark's long chain).
"""
from __future__ import annotations

import math

import numpy as np
import sympy as sp

from harness.laws import Linear, Smooth
from harness.mass_flow import Ejection
from harness.tree import Fixed, Prismatic, Revolute, Spherical, Tree

t = sp.Symbol("t")


def _rotation(rng, planar) -> np.ndarray:
    if planar:
        a = rng.uniform(-1.0, 1.0)
        c, s = math.cos(a), math.sin(a)
        return np.array([[1, 0, 0], [0, c, -s], [0, s, c]])
    n = rng.normal(size=3)
    n /= np.linalg.norm(n)
    a = rng.uniform(-1.5, 1.5)
    K = np.array([[0, -n[2], n[1]], [n[2], 0, -n[0]], [-n[1], n[0], 0]])
    return np.eye(3) + math.sin(a) * K + (1 - math.cos(a)) * K @ K


def _vec(rng, planar, scale=0.5):
    v = rng.uniform(-scale, scale, 3)
    if planar:
        v[0] = 0.0
    return tuple(float(c) for c in v)


def _unit(rng, planar):
    v = np.array(_vec(rng, planar, 1.0)) + (np.array([0, 0.3, 0.2]) if planar else 0.0)
    return tuple(float(c) for c in v / np.linalg.norm(v))


def random_joint_tree(seed: int, n_bodies: int = 4, planar: bool = False, flow: str = "paper",
                      prescribed: bool = True, contacts: bool = True):
    """``(tree, q0, qd0)`` (module docstring)."""
    rng = np.random.default_rng([seed, 31])
    flows = ("paper", "comoving", "ejection")
    tree = Tree(f"joint-tree-{seed}", mass_flow="paper" if flow in ("mixed", "ejection") else flow)
    q0, qd0 = [], []
    for k in range(n_bodies):
        parent = None if k == 0 or rng.random() < 0.25 else f"b{rng.integers(0, k)}"
        r = rng.random()
        kinds = ("revolute", "prismatic") if planar else ("revolute", "prismatic", "spherical")
        kind = kinds[int(rng.integers(0, len(kinds)))]
        if r < 0.08 and k > 0:
            kind = "fixed"
        axis = (1.0 if rng.random() < 0.5 else -1.0, 0.0, 0.0) if planar else _unit(rng, False)
        joint = {"revolute": lambda: Revolute(axis, _vec(rng, planar, 0.3), float(rng.uniform(-0.2, 0.2))),
                 "prismatic": lambda: Prismatic(_unit(rng, planar), float(rng.uniform(-0.1, 0.1))),
                 "spherical": lambda: Spherical(_vec(rng, planar, 0.3)),
                 "fixed": lambda: Fixed()}[kind]()
        m0 = float(rng.uniform(0.5, 3.0))
        mass = Linear(m0, -0.1 * m0) if rng.random() < 0.5 else m0
        com = list(_vec(rng, planar, 0.4))
        if rng.random() < 0.3:
            d = _unit(rng, planar)
            amp = float(rng.uniform(0.05, 0.2))
            w = float(rng.uniform(0.5, 2.0))
            com = [Smooth(c + amp * dk * sp.sin(w * t), t) if dk != 0.0 else c for c, dk in zip(com, d)]
        diag = rng.uniform(0.05, 0.3, 3)
        off = rng.uniform(-0.01, 0.01, 3)
        I = [[float(diag[0]), float(off[0]), float(off[1])],
             [float(off[0]), float(diag[1]), float(off[2])],
             [float(off[1]), float(off[2]), float(diag[2])]]
        if rng.random() < 0.3:
            w = float(rng.uniform(0.5, 2.0))
            I[0][0] = Smooth(diag[0] * (1 + 0.2 * sp.sin(w * t)), t)
            I[2][2] = Linear(float(diag[2]), -0.01 * float(diag[2]))
        law = None
        if prescribed and kind in ("revolute", "prismatic") and rng.random() < 0.2:
            amp, w = float(rng.uniform(0.1, 0.5)), float(rng.uniform(0.5, 2.0))
            law = Smooth(amp * sp.sin(w * t), t)
        body_flow = None
        pick = flow if flow != "mixed" else flows[int(rng.integers(0, 3))]
        if pick == "ejection":
            body_flow = Ejection(_vec(rng, planar, 2.0), _vec(rng, planar, 0.2))
        elif flow == "mixed":
            body_flow = pick
        b = tree.add_body(f"b{k}", parent, joint, offset=_vec(rng, planar), rotation=_rotation(rng, planar),
                          mass=mass, com=com, inertia=I, prescribed=law, mass_flow=body_flow)
        for c in b.coordinates:
            x0 = float(rng.uniform(-0.6, 0.6))
            q0.append(x0)
            qd0.append(float(rng.uniform(-1.0, 1.0)))
            if rng.random() < 0.5:
                tree.add_joint_spring(c, float(rng.uniform(5.0, 50.0)), float(rng.uniform(-0.2, 0.2)),
                                      damping=float(rng.uniform(0.0, 1.0)) if rng.random() < 0.5 else 0.0)
            if contacts and rng.random() < 0.3:
                side = 1.0 if rng.random() < 0.5 else -1.0
                tree.add_joint_contact(f"stop_{c}", c, float(rng.uniform(100.0, 400.0)),
                                       at=x0 + side * float(rng.uniform(0.02, 0.1)), side=side)
    return tree, np.array(q0), np.array(qd0)


def chain(n: int, mass: float = 1.0, length: float = 0.5, flow: str = "paper", leak: float = 0.0):
    """``(tree, q0, qd0)``: ``n`` equal rods (mass [kg], length [m], inertia of a thin rod) on
    revolute joints about ``x`` and ``y`` in turn, hanging from the ground; ``leak`` [kg/s] drains
    every rod linearly."""
    tree = Tree(f"chain-{n}", mass_flow=flow)
    I = mass * length ** 2 / 12.0
    for k in range(n):
        axis = (1.0, 0.0, 0.0) if k % 2 == 0 else (0.0, 1.0, 0.0)
        m = Linear(mass, -leak) if leak else mass
        tree.add_body(f"link{k}", None if k == 0 else f"link{k - 1}", Revolute(axis),
                      offset=(0.0, 0.0, 0.0 if k == 0 else -length), mass=m,
                      com=(0.0, 0.0, -0.5 * length), inertia=(I, I, 1e-4 * mass))
    q0 = np.array([0.3 * math.sin(k + 1) for k in range(n)])
    return tree, q0, np.zeros(n)
