"""Post-processing of a run: energies, ``C`` and the case's outputs at every sample.

One assembly (:func:`columns`) on a per-sample table ``[T, V, V_g, V_s, outputs..., stops...,
T_rel]`` (laws at ``t``, contacts from the state), filled by one of three: the compiled kernel
``post_all`` (:func:`compiled_table`), the generated one-call ``post_at`` (:func:`interpreted_table`)
or the reference on the problem's lv-taking functions (:func:`reference_table`, also used for a
sample where ``post_at`` raises: a singular mass matrix, an overflow).
"""
from __future__ import annotations

import math

import numpy as np

from .. import checking
from ..problem import SingularMassMatrix


def _width(problem) -> int:
    return 4 + len(problem.output_names) + len(problem.stop_names) + 1


def columns(problem, ts, ys, table) -> dict:
    """``T, V, E, Z_T, Z, C, V_g, V_s, T_rel`` [J] and the outputs, arrays over the samples."""
    n = problem.n
    ys = np.asarray(ys)
    out = table(problem, ts, ys)
    T, V = out[:, 0].copy(), out[:, 1].copy()
    E = checking.energy(T, V)
    ZT, Z = ys[:, 2 * n], ys[:, 2 * n + 1]
    C = checking.checking_function(E, ZT, Z)
    cols = {"T": T, "V": V, "E": E, "Z_T": ZT, "Z": Z, "C": C, "V_g": out[:, 2].copy(),
            "V_s": out[:, 3].copy(), "T_rel": out[:, -1].copy()}
    for j, nm in enumerate(problem.output_names):
        cols[nm] = out[:, 4 + j].copy()
    return cols


def reference_table(problem, ts, ys) -> np.ndarray:
    """The table from ``accel``, ``post`` and ``mass_matrix_and_rhs`` (stops left nan)."""
    n = problem.n
    no = len(problem.output_names)
    out = np.full((len(ts), _width(problem)), math.nan)
    for k in range(len(ts)):
        t, y = float(ts[k]), ys[k]
        lv = problem.law_values(t)
        J = problem.contact_state(t, y, lv)
        try:
            qdd, _, _ = problem.accel(t, y, lv, J)
        except (SingularMassMatrix, OverflowError, ValueError):
            qdd = [math.nan] * n
        try:
            vals = problem.post(t, y, qdd, lv, J)
            M, _ = problem.mass_matrix_and_rhs(t, y[:n], y[n:2 * n], lv, J)
        except (OverflowError, ValueError, ZeroDivisionError):
            vals = [math.nan] * (4 + no + len(problem.stop_names))
            M = np.full((n, n), math.nan)
        out[k, :4 + no] = vals[:4 + no]
        v = np.asarray(y[n:2 * n])
        out[k, -1] = 0.5 * v @ M @ v
    return out


def interpreted_table(problem, ts, ys) -> np.ndarray:
    """The table from the generated ``post_at`` (the reference where it raises or is missing)."""
    if problem.generated is None or "post_at" not in problem.generated:
        return reference_table(problem, ts, ys)
    fn = problem.generated["post_at"]
    out = np.empty((len(ts), _width(problem)))
    yl = np.asarray(ys, float).tolist()
    tl = np.asarray(ts, float).tolist()
    for k in range(len(ts)):
        try:
            out[k] = fn(tl[k], yl[k])
        except (ValueError, ZeroDivisionError, OverflowError):
            out[k] = reference_table(problem, np.asarray(ts[k:k + 1]), np.asarray(ys[k:k + 1]))[0]
    return out


def compiled_table(mod):
    """The table function of a compiled module (its ``post_all`` kernel)."""
    def table(problem, ts, ys):
        out = np.empty((len(ts), _width(problem)))
        if len(ts):
            mod.post_all(np.ascontiguousarray(ts, float), np.ascontiguousarray(ys, float), out)
        return out
    return table
