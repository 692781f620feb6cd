"""Which coordinates a (near-)singular mass matrix leaves undetermined.

A mass matrix ``M(q, t)`` is singular where the coordinates do not fix the motion: a coordinate
that moves no mass, a massless chain end, or a kinematic singularity of the user's angles (gimbal
lock of Euler angles: ``z-x-z`` angles at ``theta = 0``, where ``psi`` and ``phi`` turn about the
same axis).  The test is scale-free: ``M`` is scaled by its diagonal (``D^-1/2 M D^-1/2``, so metres
and radians, kilograms and kg m^2 compare) and its smallest eigenvalue compared with the largest.
"""
from __future__ import annotations

import warnings

import numpy as np

from .errors import ModelError

#: smallest eigenvalue / largest of the diagonally scaled M below which M counts as singular: the
#: coordinates' rates are then determined to fewer than ~4 digits in double precision
RCOND_SINGULAR = 1e-12
#: the same ratio on the states of a run that diverged, below which the divergence is put down to
#: the mass matrix (nearly singular there: the rates it gives grow like 1/ratio)
RCOND_NEAR = 1e-6
#: how many of a diverged run's last states are examined
STATES_EXAMINED = 200


def conditioning(M) -> tuple:
    """``(ratio, null vector)``: the smallest over the largest eigenvalue of ``M`` scaled by its
    diagonal (a zero diagonal entry gives 0 and that coordinate), and the eigenvector of the
    smallest one; ``(nan, None)`` for a non-finite ``M``."""
    M = np.asarray(M, float)
    if not np.all(np.isfinite(M)):
        return float("nan"), None
    d = np.abs(np.diag(M))
    zero = d <= 1e-300
    if zero.any():
        return 0.0, zero.astype(float)
    s = 1.0 / np.sqrt(d)
    Ms = M * s[:, None] * s[None, :]
    w, V = np.linalg.eigh(0.5 * (Ms + Ms.T))
    return float(w[0] / max(w[-1], 1e-300)), V[:, 0]


def undetermined(M, names, rcond: float = RCOND_SINGULAR) -> list | None:
    """The names of the coordinates spanning the near-null space of ``M``, or None if ``M`` is
    regular (a non-finite ``M`` is not judged: None)."""
    ratio, v = conditioning(M)
    if v is None or ratio > rcond:
        return None
    v = np.abs(v)
    return [nm for nm, k in zip(names, v > 0.2 * v.max()) if k]


def describe(names: list, t: float, near: bool = False) -> str:
    """One phrase for a run's message / an error line."""
    which = ", ".join(names)
    return (f"the mass matrix is {'nearly ' if near else ''}singular at t = {t:.6g} s: it does not determine the "
            f"coordinate{'s' if len(names) > 1 else ''} {which} (a coordinate that moves no mass, "
            f"or a kinematic singularity of the angles such as gimbal lock)")


def _mass_matrix(problem, t, y):
    n = problem.n
    y = np.asarray(y, float)
    if not np.all(np.isfinite(y[:2 * n])):
        return None
    try:
        with warnings.catch_warnings():  # interpreted code at an overflowing state
            warnings.simplefilter("ignore", RuntimeWarning)
            M, _ = problem.mass_matrix_and_rhs(t, y[:n], y[n:2 * n])
    except (ArithmeticError, ValueError):
        return None
    return M


def at_state(problem, t: float, y, rcond: float = RCOND_SINGULAR) -> list | None:
    """:func:`undetermined` at ``(t, y)`` (``y = (q, q')``); None where ``M`` cannot be evaluated."""
    M = _mass_matrix(problem, t, y)
    return None if M is None else undetermined(M, list(problem.names), rcond)


def diverged_message(problem, ts, ys, message: str) -> str:
    """A diverged run's message, told the coordinates a nearly singular mass matrix left
    undetermined on the way (the worst-conditioned of its last :data:`STATES_EXAMINED` states), if
    the run passed one."""
    worst = None
    for k in range(max(0, len(ts) - STATES_EXAMINED), len(ts)):
        M = _mass_matrix(problem, float(ts[k]), ys[k])
        if M is None:
            continue
        ratio, v = conditioning(M)
        if v is not None and ratio <= RCOND_NEAR and (worst is None or ratio < worst[0]):
            worst = (ratio, k, M)
    if worst is None:
        return message
    ratio, k, M = worst
    names = undetermined(M, list(problem.names), rcond=ratio)
    return (f"{message}; {describe(names, float(ts[k]), near=True)} (smallest/largest eigenvalue "
            f"of the scaled M {ratio:.2g})")


def check_initial(case_name: str, problem, q0, qd0, t0: float = 0.0) -> None:
    """Refuse an initial state at which ``M`` is singular: a :class:`ModelError` naming the
    coordinates (before anything runs or is written)."""
    bad = at_state(problem, t0, np.concatenate([q0, qd0]))
    if bad:
        raise ModelError(f"{case_name}: {describe(bad, t0)}; check the model's positions and "
                         f"angles, or start away from the singularity")
