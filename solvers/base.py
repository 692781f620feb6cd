"""The solver interface and the registry.

The contract, written once (as scipy's ``OdeSolver`` does):

1. A solver is a small object made from validated settings: ``SolverClass(**settings)``.  Its class
   declares ``name``, ``order`` (of the coordinates, on smooth problems), ``adaptive``, ``implicit``,
   ``second_order`` and ``params`` (setting name -> :class:`Param`).  ``solvers.registry`` maps the
   name a user types to the class; ``make_solver("hht:alpha=-0.1")`` parses a spec string.
2. A solver never sees contact states or law pieces: it calls an *evaluator* (built by
   :mod:`harness.simulate`) that applies the current segment's mode and counts evaluations:
   ``ev.F(t, y)``, ``ev.jac(t, y)``, ``ev.mass_matrix_and_rhs(t, q, v)``,
   ``ev.second_order_jacobians(t, q, v, a)``, ``ev.rates(t, q, v, a)``, ``ev.n``.
3. A fixed-step solver implements ``start(ev, t0, y0) -> state`` and
   ``step(ev, t, state, h) -> state``; ``state.y`` is ``[q, q', Z_T, Z]`` at the step's end.  Any
   algorithmic state (e.g. the Newmark family's acceleration) lives in the state object and is
   carried, never re-derived.  The driver owns the time grid, breakpoints, events and guards.
4. An adaptive solver implements ``integrate(ev, t0, y0, t1, events) -> SegmentResult``: it
   integrates one smooth segment, stops at the first terminal event, and returns its accepted steps,
   a dense output and its counts.
5. Every solver's work is counted by the evaluator (RHS and Jacobian evaluations) and by the driver
   (steps, rejected steps, wall time).
6. Bad settings raise :class:`SettingsError` whose message names the setting, the value and the
   valid range; the CLI prints it as one line and exits 2.
"""
from __future__ import annotations

import math
import re
from dataclasses import dataclass, field
from typing import Any, Callable, ClassVar

import numpy as np


class SettingsError(ValueError):
    """A bad solver name or setting (the message names it and what would be right)."""


class ConvergenceError(ArithmeticError):
    """An implicit solver's iteration did not converge on a step; ``t`` [s] is the step's start.

    The fixed-step driver turns it into status ``failed`` with the time (not a traceback).
    """

    def __init__(self, t: float, message: str):
        super().__init__(message)
        self.t = float(t)


@dataclass(frozen=True)
class Param:
    """A solver setting: default, a check returning an error text (or None), a docstring."""

    default: Any
    check: Callable[[Any], str | None] | None = None
    doc: str = ""
    kind: type = float


def in_range(lo, hi, lo_open=False, hi_open=False):
    def check(v):
        ok_lo = v > lo if lo_open else v >= lo
        ok_hi = v < hi if hi_open else v <= hi
        if not (ok_lo and ok_hi):
            lb = "(" if lo_open else "["
            rb = ")" if hi_open else "]"
            return f"must be in {lb}{lo:g}, {hi:g}{rb}"
        return None
    return check


def positive(v):
    return None if v > 0 else "must be > 0"


class Solver:
    """Base class of all solvers (see the module docstring for the contract)."""

    name: ClassVar[str] = ""
    order: ClassVar[int] = 0
    adaptive: ClassVar[bool] = False
    implicit: ClassVar[bool] = False
    second_order: ClassVar[bool] = False
    params: ClassVar[dict] = {}
    description: ClassVar[str] = ""

    def __init__(self, **settings):
        unknown = set(settings) - set(self.params)
        if unknown:
            valid = ", ".join(sorted(self.params)) or "none"
            raise SettingsError(f"solver {self.name!r} has no setting {sorted(unknown)[0]!r} "
                                f"(valid: {valid})")
        self.settings = {}
        for key, par in self.params.items():
            val = settings.get(key, par.default)
            if val is not None and par.kind in (float, int):
                if par.kind is int and isinstance(val, float) and val != int(val):
                    raise SettingsError(f"{self.name}: setting {key}={val:g} must be an integer")
                try:
                    val = par.kind(parse_number(val) if isinstance(val, str) else val)
                except (TypeError, ValueError, OverflowError):
                    raise SettingsError(f"{self.name}: setting {key}={val!r} is not a number") from None
                if isinstance(val, float) and not math.isfinite(val) and val != par.default:
                    raise SettingsError(f"{self.name}: setting {key}={val!r} must be finite")
            if val is not None and par.check is not None:
                msg = par.check(val)
                if msg:
                    raise SettingsError(f"{self.name}: setting {key}={val:g} {msg}"
                                        if isinstance(val, (int, float)) else
                                        f"{self.name}: setting {key}={val!r} {msg}")
            self.settings[key] = val
        self._validate()

    def _validate(self):
        """Cross-setting checks of a subclass (raise SettingsError)."""

    @property
    def spec(self) -> str:
        """The spec string that recreates this solver, e.g. ``hht:alpha=-0.1``."""
        diffs = [f"{k}={v:g}" if isinstance(v, float) else f"{k}={v}"
                 for k, v in self.settings.items() if v != self.params[k].default]
        return ":".join([self.name] + diffs)

    def __repr__(self):
        return f"<solver {self.spec}>"


@dataclass
class StepState:
    """The state a fixed-step solver carries: ``y = [q, q', Z_T, Z]`` and any algorithmic extras."""

    y: np.ndarray
    extra: dict = field(default_factory=dict)


class FixedStepSolver(Solver):
    """A one-step method with a step size chosen by the driver."""

    def start(self, ev, t0: float, y0: np.ndarray) -> StepState:
        return StepState(np.array(y0, dtype=float))

    def step(self, ev, t: float, state: StepState, h: float) -> StepState:  # pragma: no cover
        raise NotImplementedError


@dataclass
class SegmentResult:
    """What an adaptive solver returns for one segment."""

    t: np.ndarray                 # accepted step points, t[0] = t0
    y: np.ndarray                 # shape (len(t), len(y0))
    sol: Callable | None          # dense output y(t) on [t0, t_stop]
    status: str = "ok"            # ok | event | failed
    event_index: int | None = None
    event_t: float | None = None
    event_y: np.ndarray | None = None
    message: str = ""
    n_steps: int = 0
    n_rejected: int = 0


class AdaptiveSolver(Solver):
    """An error-controlled solver that integrates a smooth segment and locates events."""

    adaptive = True

    def integrate(self, ev, t0, y0, t1, events) -> SegmentResult:  # pragma: no cover
        raise NotImplementedError


registry: dict[str, type[Solver]] = {}


def register(cls):
    """Class decorator: add a solver class to the registry under ``cls.name``."""
    registry[cls.name] = cls
    return cls


#: a number as users type it: ASCII digits, optional sign, point and exponent, or inf/nan
#: (Python's float() would also take full-width digits and underscores: '１００', '1_000')
_NUMBER = re.compile(r"[+-]?(\d+\.?\d*|\.\d+)([eE][+-]?\d+)?|[+-]?(inf|infinity|nan)", re.I | re.ASCII)


def parse_number(text: str) -> float:
    """``text`` as a float; ValueError unless it is written in plain ASCII (``1e-3``, ``-2.5``)."""
    if not _NUMBER.fullmatch(str(text).strip()):
        raise ValueError(f"{text!r} is not a number")
    return float(text)


def parse_value(text: str):
    """A setting's text: an int, a float (ASCII numbers only), else the text."""
    text = text.strip()
    if re.fullmatch(r"[+-]?[0-9]+", text):
        return int(text)
    try:
        return parse_number(text)
    except ValueError:
        return text


def make_solver(spec: str | Solver, **overrides) -> Solver:
    """A solver from a spec string ``NAME[:KEY=VALUE]...`` (or pass a solver through)."""
    if isinstance(spec, Solver):
        return spec
    from . import load_all

    load_all()
    parts = [p for p in str(spec).split(":")]
    name = parts[0].strip()
    if name not in registry:
        raise SettingsError(f"unknown solver {name!r} (valid: {', '.join(sorted(registry))})")
    settings = {}
    for p in parts[1:]:
        if "=" not in p:
            raise SettingsError(f"solver setting {p!r} in {spec!r} is not KEY=VALUE")
        k, v = p.split("=", 1)
        if k.strip() in settings:
            raise SettingsError(f"solver setting {k.strip()!r} appears twice in {spec!r}; give it once")
        settings[k.strip()] = parse_value(v.strip())
    settings.update(overrides)
    return registry[name](**settings)
