"""Observed and fitted orders of convergence (pure functions on arrays).

* :func:`observed_orders`: the log-log slope between neighbouring step sizes (or tolerances),
  ``p_i = ln(e_{i-1}/e_i) / ln(x_{i-1}/x_i)``, for *any* ratio of neighbours (never a fixed log2);
  a pair whose smaller error is within ``floor_factor`` of the round-off floor is flagged
  ``"round-off"`` and gets no order.
* :func:`fit_order`: least squares of ``ln e`` on ``ln x`` over the asymptotic range: starting from
  the smallest valid ``x`` (not at round-off), the range grows towards larger ``x`` while each new
  neighbour's slope stays within ``tol`` of the fit so far (beyond it the error is pre-asymptotic).
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

#: a pair whose smaller error is below floor_factor * floor is "at round-off"
FLOOR_FACTOR = 10.0


def at_floor(err, floor, floor_factor: float = FLOOR_FACTOR) -> np.ndarray:
    """True where the error is not a usable convergence sample (non-finite, <= 0 or near the floor)."""
    e = np.asarray(err, float)
    fl = np.broadcast_to(np.asarray(floor, float), e.shape)
    with np.errstate(invalid="ignore"):
        return ~np.isfinite(e) | (e <= 0) | (e < floor_factor * fl)


def observed_orders(x, err, floor=0.0, floor_factor: float = FLOOR_FACTOR):
    """Slopes between neighbours sorted by decreasing ``x``.

    Parameters
    ----------
    x : step sizes [s] or tolerances, any order (returned values follow the input order).
    err : errors (same length).
    floor : round-off floor of each error (scalar or array).

    Returns
    -------
    (orders, notes): ``orders[i]`` is the slope between sample ``i`` and its next larger ``x``
    (NaN for the largest ``x`` and for flagged pairs); ``notes[i]`` is ``""``, ``"round-off"``,
    ``"failed"`` (a non-finite error) or ``"coarsest"``.
    """
    x = np.asarray(x, float)
    e = np.asarray(err, float)
    bad = at_floor(e, floor, floor_factor)
    orders = np.full(len(x), math.nan)
    notes = [""] * len(x)
    idx = np.argsort(-x, kind="stable")
    for k, i in enumerate(idx):
        if k == 0:
            notes[i] = "coarsest"
            continue
        j = idx[k - 1]
        if not (np.isfinite(e[i]) and np.isfinite(e[j])):
            notes[i] = "failed"
        elif bad[i] or bad[j]:
            notes[i] = "round-off"
        elif x[i] == x[j]:
            notes[i] = "duplicate"
        else:
            orders[i] = math.log(e[j] / e[i]) / math.log(x[j] / x[i])
    return orders, notes


@dataclass
class OrderFit:
    """A fitted order: slope ``order`` of ``ln e`` on ``ln x`` over ``x_min..x_max`` (``n`` points)."""

    order: float
    n: int
    x_min: float
    x_max: float
    constant: float = math.nan   # e ~ constant * x^order


def _lsq_slope(lx, le):
    A = np.column_stack([lx, np.ones_like(lx)])
    (p, c), *_ = np.linalg.lstsq(A, le, rcond=None)
    return float(p), float(c)


def fit_order(x, err, floor=0.0, tol: float = 0.3, min_points: int = 3,
              floor_factor: float = FLOOR_FACTOR) -> OrderFit:
    """Least-squares order over the asymptotic range (module docstring); NaN if < 2 valid points."""
    x = np.asarray(x, float)
    e = np.asarray(err, float)
    ok = ~at_floor(e, floor, floor_factor) & np.isfinite(x) & (x > 0)
    xs, es = x[ok], e[ok]
    o = np.argsort(xs)
    xs, es = xs[o], es[o]
    if len(xs) < 2:
        return OrderFit(math.nan, int(len(xs)), math.nan, math.nan)
    lx, le = np.log(xs), np.log(es)
    k = min(min_points, len(xs))
    p, c = _lsq_slope(lx[:k], le[:k])
    while k < len(xs):
        local = (le[k] - le[k - 1]) / (lx[k] - lx[k - 1])
        if abs(local - p) > tol:
            break
        k += 1
        p, c = _lsq_slope(lx[:k], le[:k])
    return OrderFit(p, k, float(xs[0]), float(xs[k - 1]), float(math.exp(c)))
