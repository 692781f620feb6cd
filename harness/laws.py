"""Time laws: scalar functions of time that know their own breakpoints.

A law gives its value and its first and second time derivatives (SI units of the quantity it
describes: kg for a mass, rad for an angle, ...).  A law is made of pieces on half-open intervals
``[t_a, t_b)``: at a breakpoint the new piece applies (right-continuous).  Solvers treat the
breakpoints as events, because there ``m'`` (mass laws) or ``p''`` (prescribed coordinates) jump.

Every law can be evaluated *one-sided*: ``evaluate(t, select=s)`` takes the piece that contains
``s`` and evaluates its formula at ``t`` (extrapolating it if ``t`` is outside).  A solver that splits
its steps at the breakpoints selects the piece with the midpoint of the (sub)step, so every stage of
the step sees one smooth law.
"""
from __future__ import annotations

import bisect
import math
from dataclasses import dataclass
from typing import Callable, Sequence

import numpy as np

#: a stage time within this distance of a breakpoint counts as on it (takes the new piece) [s]
BREAKPOINT_TOL = 1e-9


@dataclass(frozen=True)
class LawForm:
    """The public description of a law, from which code is generated and cache keys are made.

    ``kind``: ``constant`` (the value ``c``), ``piecewise`` (interior ``breaks`` [s]; piece ``k``
    is ``sum_j coeffs[k][j] (t - origins[k])^j``, ascending powers) or ``expression`` (a sympy
    ``expr`` in ``t_symbol``, no breakpoints).  The generated code reproduces
    :meth:`TimeLaw.evaluate` with the same comparisons (``piecewise``: bit for bit).
    """

    kind: str
    c: float = 0.0
    breaks: tuple = ()
    coeffs: tuple = ()
    origins: tuple = ()
    expr: object = None
    t_symbol: object = None

    @property
    def degree(self) -> int:
        """The highest polynomial degree of a ``piecewise`` law (0 for a constant)."""
        return max(len(cs) for cs in self.coeffs) - 1 if self.kind == "piecewise" else 0

    def key_text(self) -> str:
        """A canonical text of the numbers (part of the code cache's key)."""
        if self.kind == "constant":
            return f"Constant({float(self.c)!r})"
        if self.kind == "piecewise":
            return f"PP({list(self.breaks)!r},{list(self.coeffs)!r},{[float(o) for o in self.origins]!r})"
        import sympy as sp

        return f"Smooth({sp.srepr(self.expr)},{sp.srepr(self.t_symbol)})"


class TimeLaw:
    """Base class: a piecewise smooth law ``x(t)``.

    Subclasses provide ``_breaks`` (sorted interior breakpoints, s) and ``_piece(k, t)`` returning
    ``(x, x', x'')`` of piece ``k`` at time ``t``; piece ``k`` covers ``[_breaks[k-1], _breaks[k])``.
    A subclass with a :meth:`form` gets generated (fused and compiled) code; without one the
    problem evaluates it through :meth:`evaluate`.
    """

    _breaks: tuple = ()

    def form(self) -> LawForm | None:
        """The law's :class:`LawForm`, or None if it has no generated form."""
        return None

    def breakpoints(self, t0: float = -math.inf, t1: float = math.inf) -> list[float]:
        """Breakpoints strictly inside ``(t0, t1)``, in s."""
        return [b for b in self._breaks if t0 < b < t1]

    def piece_index(self, s: float) -> int:
        """Index of the piece that applies at time ``s`` (right-continuous, with BREAKPOINT_TOL)."""
        return bisect.bisect_right(self._breaks, s + BREAKPOINT_TOL)

    def evaluate(self, t: float, select: float | None = None) -> tuple[float, float, float]:
        """``(x, x', x'')`` at ``t``, from the piece containing ``select`` (default ``t``)."""
        k = self.piece_index(t if select is None else select)
        return self._piece(k, t)

    def value(self, t: float) -> float:
        return self.evaluate(t)[0]

    def _piece(self, k: int, t: float) -> tuple[float, float, float]:  # pragma: no cover
        raise NotImplementedError

    def first_nonpositive(self, t0: float, t1: float, samples: int = 400) -> float | None:
        """The first time in ``[t0, t1]`` at which the law is ``<= 0``, or None.

        Exact for polynomial pieces of degree <= 2 up to root refinement; smooth pieces are
        sampled (``samples`` points per piece) and the crossing refined by bisection.
        """
        edges = [t0] + self.breakpoints(t0, t1) + [t1]
        for a, b in zip(edges[:-1], edges[1:]):
            k = self.piece_index(0.5 * (a + b))
            ts = np.linspace(a, b, samples + 1)
            xs = np.array([self._piece(k, s)[0] for s in ts])
            bad = np.nonzero(xs <= 0.0)[0]
            if bad.size == 0:
                continue
            i = bad[0]
            if i == 0:
                return float(a)
            lo, hi = ts[i - 1], ts[i]
            for _ in range(200):
                mid = 0.5 * (lo + hi)
                if self._piece(k, mid)[0] <= 0.0:
                    hi = mid
                else:
                    lo = mid
                if hi - lo < 1e-13 * max(1.0, abs(hi)):
                    break
            return float(hi)
        return None

    def describe(self) -> str:
        return type(self).__name__


@dataclass(frozen=True)
class Constant(TimeLaw):
    """``x(t) = c``."""

    c: float

    def _piece(self, k, t):
        return (float(self.c), 0.0, 0.0)

    def form(self):
        return LawForm("constant", c=float(self.c))

    def describe(self):
        return f"constant {self.c:g}"


class PiecewisePolynomial(TimeLaw):
    """Pieces ``x(t) = sum_j a_kj (t - t_k)^j`` with ``t_k`` the start of piece ``k``.

    Parameters
    ----------
    breaks : interior breakpoints (s), increasing.
    coeffs : one coefficient list (ascending powers) per piece, ``len(breaks) + 1`` pieces.
    origins : the expansion point ``t_k`` of each piece (default: its start, 0 for the first).
    """

    def __init__(self, breaks: Sequence[float], coeffs: Sequence[Sequence[float]],
                 origins: Sequence[float] | None = None, label: str = "piecewise polynomial"):
        self._breaks = tuple(float(b) for b in breaks)
        if any(b2 <= b1 for b1, b2 in zip(self._breaks, self._breaks[1:])):
            raise ValueError("breakpoints must be strictly increasing")
        if len(coeffs) != len(self._breaks) + 1:
            raise ValueError("need one coefficient list per piece (len(breaks) + 1)")
        self._coeffs = [tuple(float(c) for c in cs) for cs in coeffs]
        self._origins = tuple(origins) if origins is not None else (0.0,) + self._breaks
        self._label = label

    def form(self):
        return LawForm("piecewise", breaks=self._breaks, coeffs=tuple(self._coeffs),
                       origins=tuple(self._origins))

    def _piece(self, k, t):
        cs = self._coeffs[k]
        s = t - self._origins[k]
        x = d1 = d2 = 0.0
        for j, c in enumerate(cs):
            x += c * s**j
            if j >= 1:
                d1 += j * c * s ** (j - 1)
            if j >= 2:
                d2 += j * (j - 1) * c * s ** (j - 2)
        return (x, d1, d2)

    def describe(self):
        return self._label


def Linear(x0: float, rate: float) -> PiecewisePolynomial:
    """``x(t) = x0 + rate t`` (one piece, no breakpoint)."""
    return PiecewisePolynomial([], [[x0, rate]], label=f"linear {x0:g} {rate:+g} t")


def PiecewiseLinear(times: Sequence[float], values: Sequence[float]) -> PiecewisePolynomial:
    """Linear interpolation through ``(times[i], values[i])``, constant before and after.

    The slope jumps at every interior knot: those are the breakpoints.
    """
    times = [float(s) for s in times]
    values = [float(v) for v in values]
    if len(times) != len(values) or len(times) < 2:
        raise ValueError("PiecewiseLinear needs at least two (time, value) knots")
    coeffs = [[values[0]]]
    for i in range(len(times) - 1):
        slope = (values[i + 1] - values[i]) / (times[i + 1] - times[i])
        coeffs.append([values[i], slope])
    coeffs.append([values[-1]])
    return PiecewisePolynomial(times, coeffs, origins=[times[0]] + times,
                               label="piecewise linear through " +
                               ", ".join(f"({a:g}, {b:g})" for a, b in zip(times, values)))


def Trapezoidal(x0: float, times: Sequence[float], accels: Sequence[float], v0: float = 0.0,
                t_start: float = 0.0) -> PiecewisePolynomial:
    """Piecewise-constant acceleration: ``x'' = accels[k]`` on ``[times[k], times[k+1])``.

    ``times[0]`` is the first breakpoint; before it ``x'' = 0`` starting from ``x0, v0`` at
    ``t_start``; after ``times[-1]`` the last acceleration applies.  A trapezoidal velocity profile is
    ``accels = [a, 0, -a, 0]``.  Position and velocity are continuous; ``x''`` jumps at each time.
    """
    times = [float(s) for s in times]
    if len(accels) != len(times):
        raise ValueError("Trapezoidal needs one acceleration per breakpoint time")
    coeffs = [[x0 - v0 * t_start, v0]]
    origins = [0.0]
    x, v, acc, t_prev = x0 + v0 * (times[0] - t_start), v0, 0.0, times[0]
    for k, tk in enumerate(times):
        if k > 0:
            dt = tk - t_prev
            x, v = x + v * dt + 0.5 * acc * dt**2, v + acc * dt
        acc = float(accels[k])
        coeffs.append([x, v, 0.5 * acc])
        origins.append(tk)
        t_prev = tk
    return PiecewisePolynomial(times, coeffs, origins=origins,
                               label="trapezoidal velocity profile, x'' = " +
                               ", ".join(f"{a:g}" for a in accels) + " from t = " +
                               ", ".join(f"{s:g}" for s in times))


def Turn(angle: float, start: float, ramp: float, duration: float) -> PiecewisePolynomial:
    """A turn by ``angle`` from 0 with a trapezoidal rate: ``x'' = a`` on ``[start, start + ramp)``,
    0 until ``start + duration - ramp``, ``-a`` until ``start + duration``, then at rest at
    ``angle``; ``a = angle / (ramp (duration - ramp))`` (units of ``angle`` per s^2).  The four
    corners are breakpoints.  Needs ``0 < ramp <= duration / 2``."""
    if not 0 < ramp <= duration / 2:
        raise ValueError(f"a turn needs 0 < ramp <= duration / 2, got ramp={ramp:g}, "
                         f"duration={duration:g}")
    a = angle / (ramp * (duration - ramp))
    return Trapezoidal(0.0, [start, start + ramp, start + duration - ramp, start + duration],
                       [a, 0.0, -a, 0.0])


class Smooth(TimeLaw):
    """A smooth law from a sympy expression in ``t`` (no breakpoints), e.g. ``a*sin(Omega*t)``."""

    def __init__(self, expr, t_symbol=None, label: str | None = None):
        import sympy as sp

        ts = t_symbol if t_symbol is not None else sp.Symbol("t")
        expr = sp.sympify(expr)
        #: the law and its time symbol, kept for code generation (harness.fast)
        self.expr, self.t_symbol = expr, ts
        self._fns: list[Callable] = [sp.lambdify(ts, e, "math")
                                     for e in (expr, sp.diff(expr, ts), sp.diff(expr, ts, 2))]
        self._label = label or f"smooth {expr}"

    def _piece(self, k, t):
        return tuple(float(f(t)) for f in self._fns)

    def form(self):
        if getattr(self, "expr", None) is None:
            return None
        return LawForm("expression", expr=self.expr, t_symbol=self.t_symbol)

    def describe(self):
        return self._label


def as_law(x) -> TimeLaw:
    """Coerce a number to a Constant law; laws pass through."""
    if isinstance(x, TimeLaw):
        return x
    return Constant(float(x))
