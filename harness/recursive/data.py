"""A :class:`harness.tree.Tree` as the arrays the compiled recursion reads (:mod:`.kernels`).

Every number of the model is data here, so the kernels are the same machine code for every tree:
a law-valued entry is the index of its law in ``[L, L', L'']`` (-1: the constant beside it).
"""
from __future__ import annotations

import numpy as np

from ..tree import JOINT_CODES, Tree, flow_code


def pack(tree: Tree) -> tuple:
    """The data tuple ``(fb, ib, fc, cf, ci, sz, sc)`` of ``tree`` (columns: :mod:`.kernels`)."""
    nb, n = len(tree.bodies), len(tree.coordinates)
    laws = {ls.name: k for k, ls in enumerate(tree.laws)}
    coord = {c: k for k, c in enumerate(tree.coordinates)}

    def split(x):  # (constant, law index)
        return (0.0, laws[x]) if isinstance(x, str) else (float(x), -1)

    parent = np.array([b.parent for b in tree.bodies], np.int64)
    jtype = np.array([JOINT_CODES[b.joint.kind] for b in tree.bodies], np.int64)
    jq = np.array([coord[b.coordinates[0]] if b.coordinates else -1 for b in tree.bodies], np.int64)
    jlaw = np.array([laws[b.prescribed] if b.prescribed else -1 for b in tree.bodies], np.int64)
    axis = np.array([b.joint.axis for b in tree.bodies], float).reshape(nb, 3)
    anchor = np.array([b.joint.anchor for b in tree.bodies], float).reshape(nb, 3)
    R0 = np.array([b.R0 for b in tree.bodies], float).reshape(nb, 3, 3)
    r0 = np.array([b.r0 for b in tree.bodies], float).reshape(nb, 3)
    ref = np.array([b.joint.ref for b in tree.bodies], float)
    mass = np.array([split(b.mass)[0] for b in tree.bodies], float)
    mlaw = np.array([split(b.mass)[1] for b in tree.bodies], np.int64)
    com = np.array([[split(c)[0] for c in b.com] for b in tree.bodies], float).reshape(nb, 3)
    claw = np.array([[split(c)[1] for c in b.com] for b in tree.bodies], np.int64).reshape(nb, 3)
    iner = np.array([[[split(e)[0] for e in row] for row in b.inertia] for b in tree.bodies],
                    float).reshape(nb, 3, 3)
    ilaw = np.array([[[split(e)[1] for e in row] for row in b.inertia] for b in tree.bodies],
                    np.int64).reshape(nb, 3, 3)
    flows = [flow_code(tree.flow_of(b)) for b in tree.bodies]
    flow = np.array([f[0] for f in flows], np.int64)
    ej = np.array([f[1] for f in flows], float).reshape(nb, 6)
    ks, kref, cd, arm = np.zeros(n), np.zeros(n), np.zeros(n), np.zeros(n)
    for ld in tree.loads:
        j = coord[ld.coordinate]
        if ld.stiffness:
            ks[j], kref[j] = ld.stiffness, ld.ref
        cd[j] += ld.damping
        arm[j] += ld.armature
    cs = tree.joint_contacts
    cq = np.array([coord[c.coordinate] for c in cs], np.int64)
    ck = np.array([c.stiffness for c in cs], float)
    cat = np.array([c.at for c in cs], float)
    cside = np.array([c.side for c in cs], float)
    sizes = np.array([n, len(tree.laws)], np.int64)
    scal = np.array([tree.g, tree.datum], float)
    fb = np.hstack([axis, anchor, R0.reshape(nb, 9), r0, ref[:, None], mass[:, None], com,
                    iner.reshape(nb, 9), ej])
    ib = np.hstack([parent[:, None], jtype[:, None], jq[:, None], jlaw[:, None], mlaw[:, None], claw,
                    ilaw.reshape(nb, 9), flow[:, None]]).astype(np.int64)
    fc = np.stack([ks, kref, cd, arm], axis=1).reshape(n, 4)
    cf = np.stack([ck, cat, cside], axis=1).reshape(len(cs), 3)
    return (np.ascontiguousarray(fb), np.ascontiguousarray(ib), np.ascontiguousarray(fc),
            np.ascontiguousarray(cf), cq, sizes, scal)
