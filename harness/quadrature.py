"""Cumulative quadrature of sampled rates on a non-uniform grid, split at known kinks and jumps.

A trajectory computed elsewhere gives the rates ``Z_T'`` and ``Z'`` only at its samples.  Between two
split points (law breakpoints, contact switches) the rates are smooth; across one they have a kink
or a jump.  :func:`cumulative` integrates each smooth segment with a composite *interpolatory* rule:
the integral over a sample interval ``[t_k, t_k+1]`` is that of the polynomial through the ``order``
nearest samples of the *same* segment (centred where the segment allows, one-sided at its ends), so
the rule has order ``order`` on any grid; the partial intervals between a split point and the first
(last) sample of a segment are integrated with that segment's end polynomial (a one-sided
extrapolation), so that a kink never sits inside an interpolant.

:func:`error_estimate` compares the result with the same rule on every other sample: for a rule of
order ``p`` the error grows by ``2^p`` when the spacing doubles, so ``|Q_h - Q_2h| / (2^p - 1)``
estimates the error of ``Q_h``; ``p`` is the order observed on every fourth sample, so that samples
too coarse for the rule's nominal order give a larger, honest estimate.  A segment that holds fewer
than ``order`` samples (a contact shorter than the stencil) is integrated mostly on points
interpolated between its samples and extrapolated from them to its split points, which the rule's
comparison cannot see; :func:`short_segment_error` bounds it from the mismatch of the rates at the
segment's ends, and :func:`error_estimate` adds it.

Units: whatever the rates carry times seconds (J for the checking function's rates).
"""
from __future__ import annotations

import numpy as np

#: default order of the interpolatory rule (number of stencil points)
ORDER = 6


def _weights(nodes: np.ndarray, lo: np.ndarray, hi: np.ndarray) -> np.ndarray:
    """Weights ``w`` (n, m) with ``sum_j w_j f(nodes_j) = integral_lo^hi p(t) dt``, ``p`` the
    interpolating polynomial of the ``m`` nodes of each row (exact for degree ``m - 1``)."""
    n, m = nodes.shape
    c = nodes.mean(axis=1)
    H = np.ptp(nodes, axis=1)
    H = np.where(H > 0, H, 1.0)
    s = (nodes - c[:, None]) / H[:, None]
    a = ((lo - c) / H)[:, None]
    b = ((hi - c) / H)[:, None]
    k = np.arange(1, m + 1)
    moments = H[:, None] * (b ** k - a ** k) / k  # integral of s^(k-1) dt
    V = s[:, :, None] ** np.arange(m)[None, None, :]  # V[i, j, k] = s_j^k
    return np.linalg.solve(np.transpose(V, (0, 2, 1)), moments[:, :, None])[:, :, 0]


def _stencils(i0: int, i1: int, left: np.ndarray, m: int) -> np.ndarray:
    """Index stencils of ``m`` consecutive samples in ``[i0, i1)`` centred on the intervals
    ``[left, left + 1]`` (one-sided near the segment's ends)."""
    m = min(m, i1 - i0)
    start = np.clip(left - (m - 1) // 2, i0, i1 - m)
    return start[:, None] + np.arange(m)[None, :]


def segment_ids(t: np.ndarray, splits, tol: float = 1e-9) -> np.ndarray:
    """Segment index of every sample: samples within ``tol`` of a split point take the later segment
    (right-continuous, as the laws are)."""
    return np.searchsorted(np.asarray(sorted(splits), float), np.asarray(t, float) + tol, side="right")


def cumulative(t, f, splits=(), order: int = ORDER, tol: float = 1e-9) -> np.ndarray:
    """``F(t_k) = integral_{t_0}^{t_k} f dt`` at every sample (``F(t_0) = 0``).

    Parameters
    ----------
    t : sample times [s], strictly increasing.
    f : rates at the samples, shape (N,) or (N, n_rates).
    splits : times in ``(t_0, t_N)`` where ``f`` has a kink or a jump (law breakpoints, contact
        switches); each segment between them is integrated on its own samples.
    order : points of the interpolatory stencil (the rule's order on a smooth segment).
    tol : a sample within ``tol`` [s] of a split point belongs to the later segment.
    """
    t = np.asarray(t, float)
    f = np.asarray(f, float)
    vec = f.ndim == 1
    F = f[:, None] if vec else f
    sp = sorted(s for s in splits if t[0] + tol < s < t[-1] - tol)
    seg = segment_ids(t, sp, tol)
    inc = np.zeros((len(t),) + F.shape[1:])  # integral over (t_{k-1}, t_k], assigned to k
    bounds = np.concatenate(([0], np.flatnonzero(np.diff(seg)) + 1, [len(t)]))
    edges = [t[0]] + sp + [t[-1]]
    for i0, i1 in zip(bounds[:-1], bounds[1:]):
        # a segment without samples (two splits inside one sample interval) is left to its left
        # neighbour's polynomial: b is the start of the next segment that holds samples
        a = edges[seg[i0]]
        b = edges[seg[i1]] if i1 < len(t) else t[-1]
        if i1 - i0 >= 2:  # full intervals inside the segment
            left = np.arange(i0, i1 - 1)
            st = _stencils(i0, i1, left, order)
            w = _weights(t[st], t[left], t[left + 1])
            inc[left + 1] += np.einsum("ij,ijk->ik", w, F[st])
        end_st = _stencils(i0, i1, np.array([i0, i1 - 1]), order)
        if t[i0] > a + tol and i0 > 0:  # from the split point a to the segment's first sample
            w = _weights(t[end_st[:1]], np.array([a]), np.array([t[i0]]))
            inc[i0] += w[0] @ F[end_st[0]]
        if i1 < len(t) and b > t[i1 - 1]:  # from the last sample to the split point b
            w = _weights(t[end_st[1:]], np.array([t[i1 - 1]]), np.array([b]))
            inc[i1] += w[0] @ F[end_st[1]]
    out = np.cumsum(inc, axis=0)
    return out[:, 0] if vec else out


def _end_value(t, f, idx, x0) -> float:
    """Value at ``x0`` of the polynomial through the points ``idx`` of ``(t, f)`` (an extrapolation
    when ``x0`` lies outside them, as :func:`cumulative` extrapolates to a split point)."""
    nodes = t[idx]
    c = nodes.mean()
    H = np.ptp(nodes) if len(idx) > 1 else 1.0
    k = np.arange(len(idx))
    V = ((nodes - c) / H)[None, :] ** k[:, None]  # V[k, j] = s_j^k
    w = np.linalg.solve(V, ((x0 - c) / H) ** k)
    return float(w @ f[idx])


def short_segment_error(t, f, splits=(), order: int = ORDER, tol: float = 1e-9, samples=None,
                        jumps=None) -> float:
    """A bound on the error of :func:`cumulative` over the segments that hold fewer than ``order``
    samples [units of ``f`` times s].

    Such a segment (a contact or a lift-off a few samples long) is integrated on its own few
    samples, or on rates at states interpolated between them and extrapolated from them over the
    stretch ``reach`` between its outermost sample and each of its split points;
    :func:`error_estimate`'s comparison on every other point cannot see the error of those (the
    interpolated points are the same at every level), and it is largest at the split points, the
    farthest from a sample.  There the end polynomials of the two sides (each from its own points,
    as :func:`cumulative` extrapolates them) differ by the rates' own jump plus their errors; the
    neighbour's is taken as the true one (it holds the samples to resolve its end), so the
    mismatch ``|f_right(s) - f_left(s) - jump(s)|`` is the short side's error at ``s``.  That error
    grows from about zero at the nearest sample to the mismatch at ``s``: the bound is the sum of
    ``mismatch * reach`` over the split ends of the short segments.

    ``t, f, splits, order, tol`` as for :func:`cumulative`; ``samples``: the sample times [s] when
    ``t`` also holds interpolated points between them (default: all of ``t`` are samples);
    ``jumps``: the rates' own jump across each split, right minus left, in the order of ``splits``
    (a damper gated by a contact switching there, a law breakpoint's rate; default 0, continuous
    rates, as those of a contact spring alone: its force is zero where it closes or opens).  A jump
    left out is counted as error: conservative, by ``jump * reach`` per end (``reach`` is at most
    one sample interval).
    """
    t = np.asarray(t, float)
    f = np.asarray(f, float)
    samples = t if samples is None else np.asarray(samples, float)
    jumps = np.zeros(len(splits)) if jumps is None else np.asarray(jumps, float)
    inside = sorted((s, j) for s, j in zip(splits, jumps) if t[0] + tol < s < t[-1] - tol)
    sp = [s for s, _ in inside]
    seg, seg_s = segment_ids(t, sp, tol), segment_ids(samples, sp, tol)
    n_samples = np.bincount(seg_s, minlength=len(sp) + 1)
    total = 0.0
    for sid in np.flatnonzero((n_samples > 0) & (n_samples < order)):
        ts = samples[seg_s == sid]
        # (split index, reach): its left end, then its right end
        ends = ([(sid - 1, ts[0] - sp[sid - 1])] if sid > 0 else []) + \
               ([(sid, sp[sid] - ts[-1])] if sid < len(sp) else [])
        for e, reach in ends:
            left, right = np.flatnonzero(seg == e)[-order:], np.flatnonzero(seg == e + 1)[:order]
            if len(left) and len(right):
                s, jump = inside[e]
                total += abs(_end_value(t, f, right, s) - _end_value(t, f, left, s) - jump) * reach
    return total


def error_estimate(t, f, splits=(), order: int = ORDER, tol: float = 1e-9, samples=None,
                   jumps=None) -> tuple[float, float]:
    """``(error, observed order)`` of :func:`cumulative` on the points ``t``: the largest difference
    over time of the cumulative integral to the same rule on every other point, ``|Q_h - Q_2h|``,
    divided by ``2^p - 1``, with ``p`` the order observed from ``Q_2h - Q_4h`` (every fourth point),
    clipped to ``[1, order]``: the nominal order where the samples resolve the rates, less (a larger
    estimate) where they do not.  With fewer than ``4 order`` points ``p = order``.  Added to it:
    :func:`short_segment_error` (zero when every segment holds ``order`` samples or more);
    ``samples`` and ``jumps`` as there.  ``p`` is the rule's."""
    t = np.asarray(t, float)
    f = np.asarray(f, float)
    q1 = cumulative(t, f, splits, order, tol)
    q2 = cumulative(t[::2], f[::2], splits, order, tol)
    d12 = float(np.max(np.abs(q1[::2] - q2)))
    p = float(order)
    if len(t) >= 4 * order:
        q4 = cumulative(t[::4], f[::4], splits, order, tol)
        d24 = float(np.max(np.abs(q2[::2] - q4)))
        if d12 > 0 and d24 > 0:
            p = float(np.clip(np.log2(d24 / d12), 1.0, order))
        elif d12 > 0:
            p = 1.0
    short = short_segment_error(t, f, splits, order, tol, samples, jumps)
    return d12 / (2.0 ** p - 1.0) + short, p
