"""Rotations and frames for spatial models (docs/method.md, "Spatial bodies").

Conventions: ground frame ``x, y`` horizontal, ``z`` up, gravity along ``-z``.  A rotation matrix
``R`` maps body axes to ground axes (``r_ground = R r_body``); the elementary rotations are
right-handed, counter-clockwise positive when the axis points at the viewer.  The planar models are
the spatial ones restricted to ``x = 0`` with rotations about ``x`` (:func:`as_spatial`).

A :class:`Frame` composes rotations and offsets down a chain of bodies::

    base = GROUND.frame(rot_z(psi), (0, 0, h))       # a turret slewing by psi at height h
    jib = base.frame(rot_y(-beta), (a, 0, 0))         # luffing about the turret's y axis
    tip = jib.point((L, 0, 0))                        # a point fixed in the jib, ground coordinates
    model.add_body("jib", m, jib.point((L / 2, 0, 0)), inertia=(j1, j2, j3), rotation=jib.R)

Everything here is symbolic (sympy) and exact; nothing is simplified.
"""
from __future__ import annotations

from typing import Sequence

import sympy as sp

__all__ = ["rot_x", "rot_y", "rot_z", "rot_axis", "skew", "vee", "Frame", "GROUND", "as_spatial"]


def rot_x(a) -> sp.ImmutableMatrix:
    """Rotation by ``a`` [rad] about ``x`` (body -> ground)."""
    c, s = sp.cos(a), sp.sin(a)
    return sp.ImmutableMatrix([[1, 0, 0], [0, c, -s], [0, s, c]])


def rot_y(a) -> sp.ImmutableMatrix:
    """Rotation by ``a`` [rad] about ``y`` (body -> ground)."""
    c, s = sp.cos(a), sp.sin(a)
    return sp.ImmutableMatrix([[c, 0, s], [0, 1, 0], [-s, 0, c]])


def rot_z(a) -> sp.ImmutableMatrix:
    """Rotation by ``a`` [rad] about ``z`` (body -> ground)."""
    c, s = sp.cos(a), sp.sin(a)
    return sp.ImmutableMatrix([[c, -s, 0], [s, c, 0], [0, 0, 1]])


def rot_axis(axis: Sequence, a) -> sp.ImmutableMatrix:
    """Rotation by ``a`` [rad] about ``axis`` (3 numbers, any non-zero length; normalised here),
    by Rodrigues' formula ``R = 1 + sin(a) [n]x + (1 - cos(a)) [n]x^2``."""
    n = [sp.nsimplify(c) if isinstance(c, float) else sp.sympify(c) for c in axis]
    if len(n) != 3:
        raise ValueError(f"rot_axis: the axis needs 3 components, got {len(n)}")
    norm = sp.sqrt(sum(c ** 2 for c in n))
    if norm == 0:
        raise ValueError("rot_axis: the axis is the zero vector; give a direction such as (0, 0, 1)")
    n = [c / norm for c in n]
    K = skew(n)
    return sp.ImmutableMatrix(sp.eye(3) + sp.sin(a) * K + (1 - sp.cos(a)) * K * K)


def skew(v: Sequence) -> sp.ImmutableMatrix:
    """The cross-product matrix ``[v]x`` with ``[v]x u = v x u``."""
    x, y, z = v
    return sp.ImmutableMatrix([[0, -z, y], [z, 0, -x], [-y, x, 0]])


def vee(A) -> list:
    """The vector of a skew-symmetric matrix, ``vee([v]x) = v`` (read from the lower triangle)."""
    return [A[2, 1], A[0, 2], A[1, 0]]


class Frame:
    """A frame: its orientation ``R`` (frame axes -> ground axes) and its origin in ground coordinates.

    ``frame(rotation, offset)`` is a child frame turned by ``rotation`` (in this frame's axes) with
    its origin at ``offset`` (in this frame's axes); ``point(p)`` and ``vector(v)`` give ground
    coordinates of a point / a direction given in this frame's axes.
    """

    def __init__(self, R=None, origin: Sequence = (0, 0, 0)):
        self.R = sp.ImmutableMatrix(sp.eye(3) if R is None else R)
        if self.R.shape != (3, 3):
            raise ValueError(f"a frame's rotation must be 3x3, got {self.R.shape}")
        self.origin = tuple(sp.sympify(c) for c in origin)
        if len(self.origin) != 3:
            raise ValueError(f"a frame's origin needs 3 components, got {len(self.origin)}")

    def frame(self, rotation=None, offset: Sequence = (0, 0, 0)) -> "Frame":
        R = self.R if rotation is None else sp.ImmutableMatrix(self.R * sp.ImmutableMatrix(rotation))
        return Frame(R, self.point(offset))

    def point(self, p: Sequence) -> tuple:
        v = self.vector(p)
        return tuple(o + c for o, c in zip(self.origin, v))

    def vector(self, v: Sequence) -> tuple:
        v = [sp.sympify(c) for c in v]
        if len(v) != 3:
            raise ValueError(f"a point or vector in a frame needs 3 components, got {len(v)}")
        return tuple(sp.Add(*[self.R[i, k] * v[k] for k in range(3) if v[k] != 0])
                     for i in range(3))


#: the ground frame
GROUND = Frame()


def as_spatial(model):
    """A spatial copy of the planar ``model``: each body at ``(0, y, z)`` turned by ``rot_x(angle)``
    with the isotropic inertia ``diag(j, j, j)`` (only ``w_x = angle'`` is non-zero, so ``T`` is the
    planar one), point forces ``(0, F_y, F_z)`` at ``(0, y, z)``, torques about ``x``, ejection
    velocities and points ``(0, y, z)``; laws, springs,
    force elements, contacts, stops and outputs are shared.  Its equations equal the planar ones."""
    import copy
    from dataclasses import replace

    from .mass_flow import Ejection

    if model.dimension != 2:
        raise ValueError(f"model {model.name!r} is not planar")
    m = copy.copy(model)
    zero = sp.S.Zero

    def flow(law):  # an Ejection's (y, z) components become (0, y, z)
        if not isinstance(law, Ejection):
            return law
        return Ejection((zero, *law.velocity), None if law.point is None else (zero, *law.point))

    m.mass_flow = flow(model.mass_flow)
    m.bodies = [replace(b, position=(zero, *b.position), angle=zero,
                        inertia=sp.ImmutableMatrix(sp.eye(3) * b.inertia), rotation=rot_x(b.angle),
                        mass_flow=flow(b.mass_flow))
                for b in model.bodies]
    m.point_forces = [replace(p, point=(zero, *p.point), force=(zero, *p.force))
                      for p in model.point_forces]
    m.torques = [replace(tq, torque=(tq.torque[0], zero, zero)) for tq in model.torques]
    return m
