"""``check``: the oracle ``C(t)``, ``delta_E`` and ``delta_K`` on a trajectory computed by any simulator.

``python -m harness check TRAJECTORY --case CASE [--set KEY=VALUE ...] [--max-delta-E X]
[--max-delta-K X] [--differentiate] [--out DIR]`` or, from Python, :func:`check`.

At every sample the compiled problem of the case gives ``T``, ``V``, the mass matrix and the rates
``Z_T'`` and ``Z'`` (paper eqs. 3, 4) at the sampled ``(q, q', q'')``; the accelerations are the table's
``_ddot`` columns when it has them, else the model's own ``M(q, t)^-1 r(q, q', t)`` at the sampled
state.  ``Z_T`` and ``Z`` are the integrals of the rates over the samples
(:mod:`harness.quadrature`: sixth order on any grid, split at the law breakpoints and at the contact
switches found from the sign changes of the sampled gaps), and
``C = E - E(t_0) + Z_T + Z`` is judged with :mod:`harness.checking`.  The trajectory may start
anywhere: ``t_0`` is its first sample and its first state is the one judged from.

The verdict includes the quadrature's own error (estimated by the same rule on every other sample):
when it is at least :data:`LIMIT_FRACTION` of ``max|C|`` the sampling, not the simulator, limits the
verdict, and the summary names the sample spacing that would bring it below that fraction.

Exit codes of the command: 0 checked (and within the bounds given), 1 a ``--max-*`` bound exceeded,
2 bad input (one line, nothing written).
"""
from __future__ import annotations

import math
import sys
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from . import checking, quadrature
from .case import Case, get_case
from .errors import InputError
from .trajectory_io import samples_for

#: the quadrature limits the verdict when its error estimate is at least this fraction of max|C|
LIMIT_FRACTION = 0.1
#: marker of the summary.json files this command writes (it replaces no other summary.json)
KIND = "harness check"


@dataclass(frozen=True)
class CheckResult:
    """The verdict on one trajectory.

    Arrays on the samples: ``t`` [s], ``T``, ``V``, ``E``, ``Z_T``, ``Z``, ``C``, ``T_rel`` [J].
    ``accelerations`` is ``"columns"`` (the table's ``_ddot``) or ``"model"`` (from the equations at
    the sampled states).  ``quadrature_error`` [J] estimates the quadrature's share of ``max|C|``;
    ``quadrature_limited`` says it is at least :data:`LIMIT_FRACTION` of it, and then
    ``spacing_needed`` [s] is the largest sample spacing that would bring it below.
    ``differentiation_error`` [J] (with ``differentiate``) estimates what the spline's velocity error
    contributes to ``E``.
    """

    case: str
    params: dict
    source: str
    t: np.ndarray
    T: np.ndarray
    V: np.ndarray
    E: np.ndarray
    Z_T: np.ndarray
    Z: np.ndarray
    C: np.ndarray
    T_rel: np.ndarray
    delta_E: float
    delta_K: float
    delta_P: float
    max_abs_C: float
    max_scale: float
    t_peak_C: float
    datum: float
    accelerations: str
    quadrature_order: int
    quadrature_observed_order: float
    quadrature_error: float
    quadrature_limited: bool
    spacing_needed: float | None
    differentiated: bool
    differentiation_error: float | None
    breakpoints: list
    switches: list
    bounds: dict = field(default_factory=dict)
    warnings: list = field(default_factory=list)

    @property
    def exceeded(self) -> list:
        """``[(measure, value, bound)]`` of every bound the trajectory exceeds."""
        vals = {"delta_E": self.delta_E, "delta_K": self.delta_K}
        return [(k, vals[k], b) for k, b in self.bounds.items()
                if b is not None and not vals[k] <= b]

    @property
    def passed(self) -> bool:
        return not self.exceeded

    def to_dataframe(self):
        """``checking.csv``'s columns: ``t, T, V, E, Z_T, Z, C``."""
        import pandas as pd

        return pd.DataFrame({"t": self.t, "T": self.T, "V": self.V, "E": self.E, "Z_T": self.Z_T,
                             "Z": self.Z, "C": self.C})

    def summary(self) -> dict:
        from .version import versions

        dt = np.diff(self.t)
        return {
            "kind": KIND, "case": self.case, "params": self.params, "trajectory": self.source,
            "n_samples": int(len(self.t)), "t_start": float(self.t[0]), "t_end": float(self.t[-1]),
            "h_min": float(dt.min()), "h_max": float(dt.max()),
            "accelerations": self.accelerations,
            "delta_E": self.delta_E, "delta_K": self.delta_K, "delta_P": self.delta_P,
            "max_abs_C": self.max_abs_C, "max_scale": self.max_scale, "t_peak_C": self.t_peak_C,
            "datum_m": self.datum,
            "quadrature": {"order": self.quadrature_order,
                           "observed_order": self.quadrature_observed_order, "error_J": self.quadrature_error,
                           "error_delta_E": self.quadrature_error / max(self.max_scale, 1e-300),
                           "limited": self.quadrature_limited,
                           "spacing_needed_s": self.spacing_needed},
            "differentiated": self.differentiated,
            "differentiation_error_J": self.differentiation_error,
            "breakpoints": list(self.breakpoints), "n_switches": len(self.switches),
            "switches": list(self.switches),
            "bounds": {k: v for k, v in self.bounds.items() if v is not None},
            "exceeded": [k for k, _, _ in self.exceeded], "passed": self.passed,
            "warnings": list(self.warnings), "versions": versions(),
        }

    def summary_line(self) -> str:
        s = (f"{self.case} check of {self.source}: {len(self.t)} samples t=[{self.t[0]:.6g}, "
             f"{self.t[-1]:.6g}]s delta_E={self.delta_E:.3e} delta_K={self.delta_K:.3e} "
             f"max|C|={self.max_abs_C:.3e}J quadrature={self.quadrature_error:.1e}J "
             f"(order {self.quadrature_order}) accelerations={self.accelerations} "
             f"switches={len(self.switches)}")
        if self.quadrature_limited:
            s += (f" LIMITED BY SAMPLING: the quadrature error is >= {LIMIT_FRACTION:g} max|C|; "
                  f"sample at spacing <= {self.spacing_needed:.2g} s")
        if self.differentiated:
            s += (f" DIFFERENTIATED: velocities from a smoothing spline, the verdict includes their "
                  f"error (~{self.differentiation_error:.1e} J in E)")
        for k, v, b in self.exceeded:
            s += f" FAIL: {k}={v:.3e} > {b:g}"
        for w in self.warnings:
            s += f" WARNING: {w}"
        return s


def _resolve_case(case) -> Case:
    if isinstance(case, Case):
        return case
    return get_case(case)


def _check_bound(name, value):
    if value is None:
        return None
    if not (isinstance(value, (int, float)) and math.isfinite(value) and value > 0):
        raise InputError(f"{name} must be a finite number > 0, got {value!r}")
    return float(value)


def noise_level(x) -> float:
    """Standard deviation of the noise in samples ``x`` of a smooth signal (rounding of an export,
    measurement noise), from the sixth differences, which remove a smooth signal's trend and scale
    white noise by ``sqrt(924)``."""
    d = np.diff(np.asarray(x, float), 6)
    return float(np.sqrt(np.mean(d * d) / 924.0)) if d.size else 0.0


def _spline_derivative(t, x):
    """``x'`` at ``t`` from a quintic smoothing spline whose residual matches the noise level
    (FITPACK's ``splrep`` with ``s = N sigma^2``; the interpolating quintic for noise-free samples)."""
    from scipy.interpolate import make_interp_spline, splev, splrep

    sigma = noise_level(x)
    if sigma <= 1e-11 * max(float(np.max(np.abs(x))), 1e-300):  # noise-free to 11 digits
        return make_interp_spline(t, x, k=5).derivative()(t)
    return splev(t, splrep(t, x, k=5, s=len(t) * sigma * sigma), der=1)


def spline_velocities(t, q):
    """``(q', error)``: velocities from a quintic smoothing spline per coordinate (smoothing set by
    the noise level of the samples, :func:`noise_level`; interpolating for noise-free samples) and
    an estimate of their error at every other sample, ``|q'_h - q'_2h|`` (the same spline fitted to
    every other sample)."""
    qd = np.empty_like(q)
    err = np.zeros((len(t[::2]), q.shape[1]))
    for i in range(q.shape[1]):
        qd[:, i] = _spline_derivative(t, q[:, i])
        err[:, i] = np.abs(qd[::2, i] - _spline_derivative(t[::2], q[::2, i]))
    return qd, err


@dataclass(frozen=True)
class _Balance:
    """The model evaluated at sampled states: ``T, V, T_rel`` [J], the momenta ``M q'`` of the
    generalized velocities, the rates ``[Z_T', Z']`` [W], the gaps [m] and the accelerations used."""

    T: np.ndarray
    V: np.ndarray
    T_rel: np.ndarray
    momenta: np.ndarray
    rates: np.ndarray
    gaps: np.ndarray
    qdd: np.ndarray


def _balance(problem, t, q, qd, qdd=None, J_fixed=None) -> _Balance:
    """Evaluate the model at the states ``(t, q, q')``; accelerations ``qdd`` or, if None, from the
    equations; contact states from the gaps or ``J_fixed`` (one list per sample).  One evaluation
    of the equations and one of the energies per sample; the solves for ``q''`` are batched."""
    n, N = problem.n, len(t)
    T, V = np.empty(N), np.empty(N)
    Ms, rs, zt0, coef, zr = np.empty((N, n * n)), np.empty((N, n)), np.empty(N), np.empty((N, n)), np.empty(N)
    gaps = np.empty((N, len(problem.contact_names)))
    tl, ql, vl = np.asarray(t, float).tolist(), q.tolist(), qd.tolist()
    zero = [0.0] * n
    for k in range(N):
        tk = tl[k]
        y = ql[k] + vl[k]
        lv = problem.law_values(tk)
        u = problem.gaps(tk, y, lv)
        J = [1.0 if x > 0.0 else 0.0 for x in u] if J_fixed is None else J_fixed[k]
        gaps[k] = u
        Ms[k], rs[k], zt0[k], coef[k], zr[k] = problem.balance_terms(tk, y, lv, J)
        # T and V do not depend on q'' (post's outputs may, and are not used here)
        T[k], V[k] = problem.post(tk, y, zero, lv, J)[:2]
    M = Ms.reshape(N, n, n)
    v = np.asarray(qd, float)
    try:
        np.linalg.cholesky(M)
    except np.linalg.LinAlgError:
        k = next(k for k in range(N) if np.any(np.linalg.eigvalsh(M[k]) <= 0))
        y = list(q[k]) + list(v[k])
        raise InputError(f"the mass matrix of {problem.model.name!r} is not positive definite at "
                         f"t = {tl[k]:.9g} s ({problem.describe_state(y)}): "
                         f"the trajectory is not one of this model") from None
    acc = np.linalg.solve(M, rs[:, :, None])[:, :, 0] if qdd is None else np.asarray(qdd, float)
    momenta = np.einsum("kij,kj->ki", M, v)
    rates = np.column_stack([zt0 + np.sum(coef * acc, axis=1), zr])
    return _Balance(T, V, 0.5 * np.sum(momenta * v, axis=1), momenta, rates, gaps, acc)


def _quintic_hermite(t0, t1, y0, y1, ts):
    """``(q, q', q'')`` at times ``ts`` of the quintic through ``(q, q', q'')`` at ``t0`` and ``t1``
    (``y0``, ``y1``: arrays (3, n)); ``ts`` may lie outside ``[t0, t1]`` (extrapolation)."""
    h = t1 - t0
    q0, v0, a0 = y0[0], h * y0[1], h * h * y0[2]
    q1, v1, a1 = y1[0], h * y1[1], h * h * y1[2]
    r0 = q1 - q0 - v0 - 0.5 * a0
    r1 = v1 - v0 - a0
    r2 = a1 - a0
    c3 = 10 * r0 - 4 * r1 + 0.5 * r2
    c4 = -15 * r0 + 7 * r1 - r2
    c5 = 6 * r0 - 3 * r1 + 0.5 * r2
    s = ((np.asarray(ts, float) - t0) / h)[:, None]
    q = q0 + v0 * s + 0.5 * a0 * s**2 + c3 * s**3 + c4 * s**4 + c5 * s**5
    v = v0 + a0 * s + 3 * c3 * s**2 + 4 * c4 * s**3 + 5 * c5 * s**4
    a = a0 + 6 * c3 * s + 12 * c4 * s**2 + 20 * c5 * s**3
    return q, v / h, a / (h * h)


def _refine_segments(problem, t, q, qd, bal: _Balance, splits, order, model_acc):
    """Extra states where the rate polynomials of the samples alone are weakest: the two sample
    intervals at each end of a segment between split points (whose end pieces are otherwise
    extrapolated by a one-sided polynomial), and all of a segment that holds fewer than ``order``
    samples (a short contact or lift-off between two switches).

    The states come from the quintic Hermite interpolant of ``(q, q', q'')`` between two samples of
    the segment (extrapolated to its split points; a one-sample segment from its Taylor polynomial),
    with the segment's contact states; the accelerations there are the model's when
    ``model_acc``, else the interpolant's.  Returns ``(t_extra, rates_extra)``, possibly empty.
    """
    seg = quadrature.segment_ids(t, splits)
    edges = [t[0]] + list(splits) + [t[-1]]
    tx, qx, vx, ax, Jx = [], [], [], [], []
    for sid in np.unique(seg):
        idx = np.flatnonzero(seg == sid)
        a, b = max(edges[sid], t[0]), min(edges[sid + 1], t[-1])
        if len(idx) >= order:
            knots = [np.array([a, t[idx[0]], t[idx[1]]]), np.array([t[idx[-2]], t[idx[-1]], b])]
        else:
            knots = [np.concatenate(([a], t[idx], [b]))]
        pts = np.concatenate([np.linspace(lo, hi, order, endpoint=False)[1:] for kn in knots
                              for lo, hi in zip(kn[:-1], kn[1:]) if hi > lo] or [np.empty(0)])
        if not len(pts):
            continue
        if len(idx) == 1:
            k = idx[0]
            dt = (pts - t[k])[:, None]
            qq = q[k] + qd[k] * dt + 0.5 * bal.qdd[k] * dt**2
            vv = qd[k] + bal.qdd[k] * dt
            aa = np.repeat(bal.qdd[k][None, :], len(pts), axis=0)
        else:
            which = np.clip(np.searchsorted(t[idx], pts) - 1, 0, len(idx) - 2)
            qq, vv, aa = (np.empty((len(pts), problem.n)) for _ in range(3))
            for j in np.unique(which):
                k0, k1 = idx[j], idx[j + 1]
                sel = which == j
                ya = np.stack([q[k0], qd[k0], bal.qdd[k0]])
                yb = np.stack([q[k1], qd[k1], bal.qdd[k1]])
                qq[sel], vv[sel], aa[sel] = _quintic_hermite(t[k0], t[k1], ya, yb, pts[sel])
        J = [1.0 if x > 0.0 else 0.0 for x in bal.gaps[idx[0]]]
        tx.append(pts), qx.append(qq), vx.append(vv), ax.append(aa), Jx.extend([J] * len(pts))
    if not tx:
        return np.empty(0), np.empty((0, 2))
    tx = np.concatenate(tx)
    extra = _balance(problem, tx, np.concatenate(qx), np.concatenate(vx),
                     None if model_acc else np.concatenate(ax), J_fixed=Jx)
    return tx, extra.rates


def _hermite_gap_root(problem, t, q, qd, qdd, k0, k1, i, lo, hi):
    """Zero of gap ``i`` in ``[lo, hi]`` on the quintic Hermite interpolant of samples ``k0, k1``
    (extrapolated beyond them), by bisection; None if it does not change sign there."""
    ya = np.stack([q[k0], qd[k0], qdd[k0]])
    yb = np.stack([q[k1], qd[k1], qdd[k1]])

    def gap(s):
        qq, vv, _ = _quintic_hermite(t[k0], t[k1], ya, yb, [s])
        return problem.gaps(s, list(qq[0]) + list(vv[0]) + [0.0, 0.0])[i]

    g_lo = gap(lo)
    if (g_lo > 0.0) == (gap(hi) > 0.0):
        return None
    for _ in range(100):
        mid = 0.5 * (lo + hi)
        if (gap(mid) > 0.0) == (g_lo > 0.0):
            lo = mid
        else:
            hi = mid
        if hi - lo < 1e-15 * max(1.0, abs(hi)):
            break
    return 0.5 * (lo + hi)


def _switches(problem, t, q, qd, bal: _Balance, breaks) -> list:
    """``{'t', 'contact', 'kind'}`` of every contact switch between two samples: a sign change of a
    sampled gap.  ``q`` is smooth on each side of a switch but not across it (``q''`` kinks or
    jumps there), so the switch is located on the quintic Hermite interpolant of the two samples
    before it, extrapolated over the interval (or of the two after it, when the samples before
    belong to another segment); linear interpolation of the gap is the last resort."""
    gaps = bal.gaps
    if not gaps.shape[1]:
        return []
    closed = gaps > 0.0
    ks, idx = np.nonzero(closed[1:] != closed[:-1])
    piece = quadrature.segment_ids(t, breaks)
    out = []
    for j, (k, i) in enumerate(zip(ks.tolist(), idx.tolist())):
        prev = ks[j - 1] + 1 if j else 0
        nxt = ks[j + 1] + 1 if j + 1 < len(ks) else len(t)
        ts = None
        if k - 1 >= prev and piece[k - 1] == piece[k]:
            ts = _hermite_gap_root(problem, t, q, qd, bal.qdd, k - 1, k, i, t[k], t[k + 1])
        if ts is None and k + 2 < nxt and piece[k + 2] == piece[k + 1]:
            ts = _hermite_gap_root(problem, t, q, qd, bal.qdd, k + 1, k + 2, i, t[k], t[k + 1])
        if ts is None:
            ts = t[k] + (t[k + 1] - t[k]) * gaps[k, i] / (gaps[k, i] - gaps[k + 1, i])
        out.append({"t": float(ts), "contact": problem.contact_names[i],
                    "kind": "opening" if closed[k, i] else "closing"})
    return out


def check(trajectory, case, params: dict | None = None, max_delta_E: float | None = None,
          max_delta_K: float | None = None, differentiate: bool = False,
          order: int = quadrature.ORDER) -> CheckResult:
    """Judge a trajectory computed elsewhere with the checking function of ``case``.

    Parameters
    ----------
    trajectory : a ``.csv``/``.npz``/``.parquet`` path, a DataFrame, a mapping of column arrays or a
        :class:`harness.simulate.Run`; columns ``t`` [s], the coordinates by name, ``<name>_dot``,
        optionally ``<name>_ddot`` (:mod:`harness.trajectory_io`).
    case : any case name :func:`harness.case.get_case` understands, or a :class:`Case` instance.
    params : case parameters (``--set``), e.g. ``{"mass_flow": "comoving"}``.
    max_delta_E, max_delta_K : bounds (dimensionless); :attr:`CheckResult.passed` is False when a
        measure exceeds its bound.
    differentiate : accept positions only; the velocities come from a smoothing spline
        (:func:`spline_velocities`) and the verdict then includes their error.
    order : stencil points of the quadrature (:func:`harness.quadrature.cumulative`).

    Returns
    -------
    CheckResult.  Bad input raises :class:`harness.case.InputError` (one line).
    """
    bounds = {"delta_E": _check_bound("max_delta_E", max_delta_E),
              "delta_K": _check_bound("max_delta_K", max_delta_K)}
    if not (isinstance(order, int) and 2 <= order <= 8):
        raise InputError(f"order must be an integer in [2, 8], got {order!r}")
    case_obj = _resolve_case(case)
    setup = case_obj.setup(params)
    problem = setup.problem
    s = samples_for(trajectory, problem.names, require_velocities=not differentiate,
                    min_samples=4 * order)
    t0, t1 = float(s.t[0]), float(s.t[-1])
    bad = problem.first_nonpositive_mass(t0, t1)
    if bad is not None:
        what, when = bad
        raise InputError(f"{case_obj.name}: the {what} reaches zero at t = {when:.6g} s, inside the "
                         f"trajectory's span [{t0:g}, {t1:g}] s; the model is valid only before it")
    diff_err = None
    if differentiate:
        qd, err_qd = spline_velocities(s.t, s.q)
    else:
        qd = s.qd
    bal = _balance(problem, s.t, s.q, qd, s.qdd)
    T, V, T_rel, rates = bal.T, bal.V, bal.T_rel, bal.rates
    if differentiate:
        # first-order effect of the velocity error on E: dT = (M q')^T dq'
        diff_err = float(np.max(np.abs(np.sum(bal.momenta[::2] * err_qd, axis=1))))
    breaks = problem.breakpoints(t0, t1)
    switches = _switches(problem, s.t, s.q, qd, bal, breaks)
    splits = sorted(set(breaks) | {e["t"] for e in switches})
    tx, rx = _refine_segments(problem, s.t, s.q, qd, bal, splits, order, s.qdd is None)
    # the quadrature runs on the samples and the extra states, merged
    tq = np.concatenate([s.t, tx])
    perm = np.argsort(tq, kind="stable")
    tq, rq = tq[perm], np.concatenate([rates, rx])[perm]
    at_samples = np.argsort(perm, kind="stable")[:len(s.t)]
    Zs = quadrature.cumulative(tq, rq, splits, order)[at_samples]
    ZT, Z = Zs[:, 0], Zs[:, 1]
    warnings = []
    empty = len(splits) + 1 - len(np.unique(quadrature.segment_ids(s.t, splits)))
    if empty:
        warnings.append(f"{empty} segment(s) between breakpoints/switches hold no sample (two of "
                        f"them inside one sample interval): sample finer there")
    E = checking.energy(T, V)
    C = checking.checking_function(E, ZT, Z)
    scale = checking.energy_scale(E, ZT, Z)
    max_C = float(np.max(np.abs(C)))
    # the rates' own jump across each split (a damper gated by a switching contact, a law's rate:
    # not quadrature error) at the state there, extrapolated from the two samples before it, with
    # the contact states of the samples on either side and the law pieces of either side (the
    # left one evaluated just before the split); k: the last sample of the segment before it
    jumps = None
    if splits:
        from .laws import BREAKPOINT_TOL

        k = np.clip(np.searchsorted(s.t, np.asarray(splits) - 1e-9) - 1, 1, len(s.t) - 2)
        ys = [_quintic_hermite(s.t[i - 1], s.t[i], np.stack([s.q[i - 1], qd[i - 1], bal.qdd[i - 1]]),
                               np.stack([s.q[i], qd[i], bal.qdd[i]]), [x])[:2]
              for i, x in zip(k, splits)]
        sides = _balance(problem, np.repeat(splits, 2) - np.tile([2 * BREAKPOINT_TOL, 0.0], len(k)),
                         np.repeat([y[0][0] for y in ys], 2, axis=0),
                         np.repeat([y[1][0] for y in ys], 2, axis=0),
                         J_fixed=[[1.0 if u > 0.0 else 0.0 for u in bal.gaps[i + j]]
                                  for i in k for j in (0, 1)])
        jumps = sides.rates[1::2].sum(axis=1) - sides.rates[::2].sum(axis=1)
    q_err, q_order = quadrature.error_estimate(tq, rq.sum(axis=1), splits, order, samples=s.t,
                                               jumps=jumps)
    limited = q_err >= LIMIT_FRACTION * max_C
    needed = None
    if limited:
        # the spacing at which the estimate falls to a tenth of what C would be without it (or of
        # the delta_E bound), scaled with the observed order
        h_max = float(np.max(np.diff(s.t)))
        target = LIMIT_FRACTION * max(max_C - q_err, 0.0)
        if bounds["delta_E"] is not None:
            target = max(target, LIMIT_FRACTION * bounds["delta_E"] * scale)
        target = target if target > 0 else LIMIT_FRACTION * max_C
        needed = h_max * min(1.0, target / max(q_err, 1e-300)) ** (1.0 / q_order)
    return CheckResult(
        case=case_obj.name, params=setup.params, source=s.source, t=s.t, T=T, V=V, E=E, Z_T=ZT, Z=Z,
        C=C, T_rel=T_rel, delta_E=checking.delta_E(C, E, ZT, Z),
        delta_K=checking.delta_K(C, T_rel), delta_P=checking.delta_P(C, E, ZT, Z),
        max_abs_C=max_C, max_scale=scale, t_peak_C=checking.peak_time(s.t, C),
        datum=problem.model.datum, accelerations="columns" if s.qdd is not None else "model",
        quadrature_order=order, quadrature_observed_order=q_order, quadrature_error=q_err, quadrature_limited=bool(limited),
        spacing_needed=needed, differentiated=bool(differentiate), differentiation_error=diff_err,
        breakpoints=breaks, switches=switches, bounds=bounds, warnings=warnings)


# -- command line ------------------------------------------------------------------------------
def add_arguments(p):
    from .argtypes import positive_float

    p.add_argument("trajectory", help="CSV/.npz/.parquet: t, coordinates by name, <name>_dot, "
                                      "optional <name>_ddot (docs/check.md)")
    p.add_argument("--case", required=True, help="the model the trajectory claims to solve")
    p.add_argument("--set", action="append", metavar="KEY=VALUE", help="case parameter")
    p.add_argument("--max-delta-E", type=positive_float("--max-delta-E"), dest="max_delta_E",
                   help="exit 1 when delta_E exceeds it")
    p.add_argument("--max-delta-K", type=positive_float("--max-delta-K"), dest="max_delta_K",
                   help="exit 1 when delta_K exceeds it")
    p.add_argument("--differentiate", action="store_true",
                   help="positions only: velocities from a smoothing spline (the verdict then "
                        "includes their error)")
    p.add_argument("--out", help="output folder (default checks/CASE)")


#: the files of a check's output set
CHECK_FILES = ("checking.csv", "summary.json")


def _writable(out: Path):
    """``--out`` checked before the work: a new or empty folder or a check's own output set, never
    another command's (a run's ``summary.json``) or foreign files (:mod:`harness.outputs`)."""
    from .outputs import check_target

    check_target(out, files=CHECK_FILES, kind="check")


def main(args) -> int:
    from .argtypes import parse_sets
    from .io import summary_json, write_files_atomically

    case = get_case(args.case)
    out = Path(args.out or f"checks/{case.name}")
    _writable(out)
    r = check(args.trajectory, case, params=parse_sets(args.set), max_delta_E=args.max_delta_E,
              max_delta_K=args.max_delta_K, differentiate=args.differentiate)
    write_files_atomically(out, {
        "checking.csv": r.to_dataframe().to_csv(index=False, float_format="%.12g"),
        "summary.json": summary_json(r.summary())}, "check")
    print(r.summary_line())
    print(f"wrote {out}/checking.csv, summary.json")
    sys.stdout.flush()
    return 0 if r.passed else 1
