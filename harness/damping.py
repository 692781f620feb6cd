"""Algorithmic damping and period error measured on a response (pure functions on sampled signals).

Two estimators, chosen per case in its sweep defaults (``SweepDefaults.damping``):

* ``fit`` (free vibration of one dominant mode, e.g. the linear oscillator): inside the window the
  samples ``x_n`` on a uniform grid of step ``h`` are fitted by the two-term linear recurrence
  ``x_{n+1} = p x_n + q x_{n-1}`` (Prony's method for one complex pair).  Its root
  ``lambda = r exp(i theta)`` is the per-step factor of the mode: for a linear scheme it *is* the
  principal eigenvalue of the scheme's amplification matrix, so the measurement is exact up to
  round-off where the theory applies.  A second linear least-squares fit gives the mode's complex
  amplitude ``c`` (``x_n = Re(c lambda^n)``), hence its amplitude ``|c| r^n`` at any step and its
  period ``2 pi h / theta`` [s].
* ``peak`` (the machine cases, excavator spec): ``max |s - polynomial least-squares trend|`` over the
  window on the run's own grid.  The period comes from a least-squares sinusoid fit of the detrended
  window (searched around the largest periodogram peak of the reference); where several modes share
  the window it is the period of the one that dominates it.

Amplitudes are in the signal's unit (m or rad), periods in s.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class Mode:
    """One fitted free-vibration mode on a uniform grid ``t_n = t0 + n h``.

    ``lam``: per-step factor (complex, ``Im > 0``); ``c``: complex amplitude at ``t0``
    (``x_n = Re(c lam^n)``); ``h`` [s]; ``t0`` [s]; ``residual``: rms of the fit residual.
    """

    lam: complex
    c: complex
    h: float
    t0: float
    residual: float

    @property
    def period(self) -> float:
        """Damped period ``2 pi h / arg(lam)`` [s]."""
        th = math.atan2(self.lam.imag, self.lam.real)
        return 2.0 * math.pi * self.h / th if th > 0 else math.nan

    def amplitude(self, t: float) -> float:
        """Amplitude ``|c| |lam|^((t - t0)/h)`` of the mode at time ``t`` [s]."""
        return abs(self.c) * abs(self.lam) ** ((t - self.t0) / self.h)


def window_mask(t, window) -> np.ndarray:
    """Boolean mask of the samples with ``window[0] <= t <= window[1]`` (1e-9 s tolerance)."""
    t = np.asarray(t, float)
    return (t >= window[0] - 1e-9) & (t <= window[1] + 1e-9)


def detrend(t, x, degree: int | None):
    """``x`` minus its least-squares polynomial of ``degree`` in ``t`` (``None``: unchanged)."""
    x = np.asarray(x, float)
    if degree is None or degree < 0:
        return x.copy()
    t = np.asarray(t, float)
    tc = t - t.mean()
    coef = np.polyfit(tc, x, degree)
    return x - np.polyval(coef, tc)


def fit_mode(t, x) -> Mode | None:
    """Prony fit of one complex-conjugate mode to samples ``x`` on the uniform grid ``t``.

    Returns None when the samples are too few (< 6), not uniform, or show no oscillation (real roots).
    """
    t = np.asarray(t, float)
    x = np.asarray(x, float)
    if len(x) < 6 or not np.all(np.isfinite(x)):
        return None
    h = (t[-1] - t[0]) / (len(t) - 1)
    if np.max(np.abs(np.diff(t) - h)) > 1e-6 * h:
        return None
    A = np.column_stack([x[1:-1], x[:-2]])
    (p, q), *_ = np.linalg.lstsq(A, x[2:], rcond=None)
    roots = np.roots([1.0, -p, -q])
    if np.all(np.abs(roots.imag) < 1e-14):
        return None
    lam = complex(roots[np.argmax(roots.imag)])
    n = np.arange(len(x))
    z = lam ** n
    B = np.column_stack([z.real, -z.imag])  # Re(c z) = cr Re z - ci Im z
    (cr, ci), *_ = np.linalg.lstsq(B, x, rcond=None)
    res = x - B @ np.array([cr, ci])
    return Mode(lam, complex(cr, ci), h, float(t[0]), float(np.sqrt(np.mean(res**2))))


def dominant_frequency(t, x) -> float:
    """Frequency [Hz] of the largest periodogram peak of a (detrended) uniform sample, zero excluded."""
    t = np.asarray(t, float)
    x = np.asarray(x, float)
    n = len(x)
    if n < 4:
        return math.nan
    h = (t[-1] - t[0]) / (n - 1)
    pad = 8 * n
    spec = np.abs(np.fft.rfft(x * np.hanning(n), pad))
    f = np.fft.rfftfreq(pad, h)
    spec[0] = 0.0
    return float(f[int(np.argmax(spec))])


def sinusoid_period(t, x, f_start: float, span: float = 0.2) -> float:
    """Period [s] of the least-squares sinusoid ``a cos(2 pi f t) + b sin(2 pi f t) + d`` fitted to
    ``x``: variable projection (``a, b, d`` linear), ``f`` [Hz] searched within ``f_start (1 +- span)``
    (a grid, then a bounded scalar minimisation to 1e-12 relative)."""
    from scipy.optimize import minimize_scalar

    t = np.asarray(t, float)
    x = np.asarray(x, float)
    if not (math.isfinite(f_start) and f_start > 0) or len(x) < 5:
        return math.nan
    tc = t - t[0]

    def cost(f):
        B = np.column_stack([np.cos(2 * math.pi * f * tc), np.sin(2 * math.pi * f * tc),
                             np.ones_like(tc)])
        coef, *_ = np.linalg.lstsq(B, x, rcond=None)
        return float(np.sum((B @ coef - x) ** 2))

    lo, hi = f_start * (1 - span), f_start * (1 + span)
    grid = np.linspace(lo, hi, 81)
    k = int(np.argmin([cost(f) for f in grid]))
    a, b = grid[max(k - 1, 0)], grid[min(k + 1, len(grid) - 1)]
    res = minimize_scalar(cost, bounds=(a, b), method="bounded",
                          options={"xatol": 1e-12 * f_start, "maxiter": 500})
    f = float(res.x)
    return 1.0 / f if f > 0 else math.nan


@dataclass
class DampingSpec:
    """How a case's damping is measured: the coordinate, the window and the estimator.

    ``window``: ``(t_a, t_b)`` [s], or ``("last", fraction)`` = the last fraction of the common interval;
    ``detrend``: polynomial degree removed inside the window (None: nothing);
    ``method``: ``"fit"`` or ``"peak"`` (module docstring).
    """

    coordinate: str
    window: tuple = ("last", 0.3)
    detrend: int | None = None
    method: str = "fit"

    def resolve_window(self, t_end: float) -> tuple:
        if self.window and self.window[0] == "last":
            return ((1.0 - float(self.window[1])) * t_end, t_end)
        return (float(self.window[0]), min(float(self.window[1]), t_end))


def measure(spec: DampingSpec, t, x_run, x_ref, t_last: float) -> dict:
    """``amp_ratio``, ``amp_decay`` and ``period_err`` of a run against its reference on one grid.

    Parameters
    ----------
    spec : the case's :class:`DampingSpec`.
    t : common sample times [s] (the run's grid); ``x_run``, ``x_ref``: the coordinate there.
    t_last : end of the common interval [s].

    Returns
    -------
    dict with ``amp_ratio`` (run amplitude over reference amplitude at the window's end: 1 = no
    algorithmic damping), ``amp_decay`` (``fit`` only: the run mode's amplitude at the window's end
    over its amplitude extrapolated back to ``t = 0``, divided by the same ratio of the reference: the
    decay the scheme adds, free of the start-up amplitude of its first step), ``period_err``
    (``T_run / T_ref - 1``), and ``rho_meas`` (``fit`` only: the run's ``|lambda|`` per step).
    """
    nan = math.nan
    out = {"amp_ratio": nan, "amp_decay": nan, "period_err": nan, "rho_meas": nan}
    t = np.asarray(t, float)
    win = spec.resolve_window(t_last)
    m = window_mask(t, win)
    if m.sum() < 6:
        return out
    tw = t[m]
    xr = detrend(tw, np.asarray(x_run, float)[m], spec.detrend)
    xe = detrend(tw, np.asarray(x_ref, float)[m], spec.detrend)
    if not (np.all(np.isfinite(xr)) and np.all(np.isfinite(xe))):
        return out
    if spec.method == "fit":
        mr, me = fit_mode(tw, xr), fit_mode(tw, xe)
        if mr is None or me is None:
            return out
        te = tw[-1]
        out["amp_ratio"] = mr.amplitude(te) / me.amplitude(te)
        out["amp_decay"] = (mr.amplitude(te) / mr.amplitude(0.0)) / (me.amplitude(te) / me.amplitude(0.0))
        out["period_err"] = mr.period / me.period - 1.0
        out["rho_meas"] = abs(mr.lam)
        return out
    if spec.method == "peak":
        ar = float(np.max(np.abs(xr)))
        ae = float(np.max(np.abs(xe)))
        out["amp_ratio"] = ar / ae if ae > 0 else nan
        f0 = dominant_frequency(tw, xe)
        Te = sinusoid_period(tw, xe, f0)
        Tr = sinusoid_period(tw, xr, 1.0 / Te if Te == Te else f0)
        out["period_err"] = Tr / Te - 1.0
        return out
    raise ValueError(f"unknown damping method {spec.method!r} (valid: fit, peak)")
