"""Observed and fitted orders of convergence (pure functions on arrays).

* :func:`observed_orders`: the log-log slope between neighbouring step sizes (or tolerances),
  ``p_i = ln(e_{i-1}/e_i) / ln(x_{i-1}/x_i)``, for *any* ratio of neighbours (never a fixed log2);
  a pair whose smaller error is within ``floor_factor`` of the round-off floor is flagged
  ``"round-off"`` and gets no order.
* :func:`fit_order`: least squares of ``ln e`` on ``ln x`` over the asymptotic range: starting from
  the smallest valid ``x`` (not at round-off), the range grows towards larger ``x`` while each new
  neighbour's slope stays within ``tol`` of the fit so far (beyond it the error is pre-asymptotic).
* :func:`fit_expansion_order`: the order from the first two terms of the asymptotic error expansion,
  ``e ~ |a x^p + b x^(p+1)|``, fitted over every valid sample.  Where the two terms are of opposite
  sign and comparable size (a superconvergent-looking range ending in a cancellation, or a slow
  approach from below) neighbouring slopes swing between ~2.5 and ~6 for several halvings and a
  straight-line fit over a short range misreads the order; the two-term fit does not.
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


@dataclass
class ExpansionFit:
    """``e ~ |a x^p + b x^(p+1)|`` with ``x`` scaled by ``x_max``, over ``n`` samples in ``x_min..x_max``.

    ``order`` is the exponent of the term that dominates at ``x_min`` (``p``, or ``p + 1`` if the
    ``x^p`` term is negligible there); ``rms`` is the relative rms residual of the fit;
    ``sign_change`` the number of samples (from ``x_max``) before the combination changes sign
    (``n``: no change).
    """

    order: float
    p: float
    a: float
    b: float
    rms: float
    n: int
    sign_change: int
    x_min: float = math.nan
    x_max: float = math.nan


def _expansion_fit(xs, es, p_grid):
    """Best ``(res, p, a, b, sign_change)`` for samples sorted by decreasing ``xs`` (scaled to 1)."""
    n = len(xs)
    signs = np.ones((n, n))
    for j in range(1, n):
        signs[j:, j - 1] = -1.0      # column j-1: the sign changes before sample j; last: none
    best = (math.inf, 0.0, 0.0, 0.0, n)
    lx = np.log(xs)
    for p in p_grid:
        A = np.column_stack([np.exp(p * lx) / es, np.exp((p + 1) * lx) / es])
        coef, *_ = np.linalg.lstsq(A, signs, rcond=None)
        res = np.sum((A @ coef - signs) ** 2, axis=0)
        j = int(np.argmin(res))
        if res[j] < best[0]:
            best = (float(res[j]), float(p), float(coef[0, j]), float(coef[1, j]), j + 1 if j < n - 1 else n)
    return best


def fit_expansion_order(x, err, floor=0.0, floor_factor: float = FLOOR_FACTOR,
                        p_range=(0.0, 8.0), p_step: float = 0.005) -> ExpansionFit:
    """Two-term expansion fit (module docstring) over the samples not at the floor.

    For each ``p`` on a grid over ``p_range`` and each position of one sign change of
    ``a x^p + b x^(p+1)``, ``(a, b)`` solve the linear least-squares problem in the relative residual
    ``(a x^p + b x^(p+1)) / e - s`` (``s = +-1``); the best ``(p, a, b)`` is returned.  Needs 4 valid
    samples (three parameters and one degree of freedom); else ``order`` is NaN.

    Measured on RK4's ``delta_E`` over 87 random trees (``rho h`` from 0.1 in steps of ``sqrt 2`` down
    to round-off): 3.66-5.06, median 4.0; dropping the coarsest samples while the residual is large
    (a tried refinement) made it worse (2.9 on one tree), as did a third term (3.1: over-fitted).
    """
    x = np.asarray(x, float)
    e = np.asarray(err, float)
    ok = ~at_floor(e, floor, floor_factor) & np.isfinite(x) & (x > 0)
    o = np.argsort(-x[ok])
    xs, es = x[ok][o], e[ok][o]
    n = len(xs)
    if n < 4:
        return ExpansionFit(math.nan, math.nan, math.nan, math.nan, math.nan, n, n)
    p_grid = np.arange(p_range[0], p_range[1] + 0.5 * p_step, p_step)
    res, p, a, b, flip = _expansion_fit(xs / xs[0], es, p_grid)
    xm = xs[-1] / xs[0]
    order = p if abs(a) * xm ** p >= abs(b) * xm ** (p + 1) else p + 1
    return ExpansionFit(float(order), p, a, b, math.sqrt(res / n), n, flip, float(xs[-1]), float(xs[0]))
