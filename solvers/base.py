"""The solver interface and the registry.

The contract, written once (as scipy's ``OdeSolver`` does):

1. A solver is a small object made from validated settings: ``SolverClass(**settings)``.  Its class
   declares ``name``, ``order`` (of the coordinates, on smooth problems), ``adaptive``, ``implicit``
   and ``params`` (setting name -> :class:`Param`).  ``solvers.registry`` maps the
   name a user types to the class; ``solvers.make_solver("hht:alpha=-0.1")`` parses a spec string.
2. A solver sees the problem only through an :class:`Evaluator` (built by :mod:`harness.simulate`),
   which applies the current segment's mode (law pieces, frozen contact states) and counts
   evaluations.  :class:`Evaluator` lists everything a solver may call; a solver never reaches past
   it (no ``ev.problem``), and it may freeze the contact states only through
   ``ev.contacts_frozen(J)``.
3. A fixed-step solver implements ``start(ev, t0, y0) -> state`` and
   ``step(ev, t, state, h) -> state``; ``state.y`` is ``[q, q', Z_T, Z]`` at the step's end.  Any
   algorithmic state (e.g. the Newmark family's acceleration) lives in the state object and is
   carried, never re-derived; ``step`` does not modify the state it is given (the driver may re-step
   from it).  The driver owns the time grid, breakpoints, events and guards.
4. An adaptive solver implements ``integrate(ev, t0, y0, t1, events) -> SegmentResult``: it
   integrates one smooth segment, stops at the first terminal event, and returns its accepted steps,
   a dense output and its counts.  State it carries from one segment of a run to the next (e.g. an
   energy budget) goes into ``SegmentResult.carry``; the driver passes it back as
   ``integrate(..., carry=...)`` for the next segment (never before the first one).  Statistics of
   the run go into ``SegmentResult.stats`` (the last segment's are reported).
5. Every solver's work is counted by the evaluator (RHS and Jacobian evaluations) and by the driver
   (steps, rejected steps, wall time).
6. Bad settings raise :class:`SettingsError` whose message names the setting, the value and the
   valid range; the CLI prints it as one line and exits 2.  A solver raises or catches only the
   exceptions of :mod:`solvers.errors` (``SingularMassMatrix``, ``ConvergenceError``) besides
   numpy's floating-point ones; ``solvers`` imports nothing from ``harness``.
7. A fixed-step solver may declare its arithmetic as a :class:`StepKernel` (class attribute
   ``kernel``): plain numba-compatible Python that the driver runs un-jitted on the interpreted
   backend and jitted (inside the model's compiled module) on the ``numba`` backend, in one loop
   skeleton (:mod:`harness.fast.skeleton`).  Writing the kernel is all a method needs for the
   compiled path.  Such a solver also keeps rule 3 (``start``/``step`` run the same kernel, see
   :class:`KernelSolver`).  A subclass that overrides ``start`` or ``step`` (and declares no kernel
   of its own) has ``kernel = None``: the driver then calls its ``start``/``step``.
"""
from __future__ import annotations

import math
import re
from dataclasses import dataclass, field
from typing import Any, Callable, ClassVar, ContextManager, Protocol, Sequence

import numpy as np

from .errors import ConvergenceError, SettingsError, SingularMassMatrix  # noqa: F401 (the contract's)


@dataclass(frozen=True)
class Param:
    """A solver setting: default, a check returning an error text (or None), a docstring, its type,
    and its role as an error tolerance: ``tolerance="relative"`` (the one a sweep varies and the error
    estimate tightens: scipy's ``rtol``, ``rk4-energy``'s ``eps``), ``"absolute"`` (scaled with it:
    ``atol``) or ``""`` (not a tolerance)."""

    default: Any
    check: Callable[[Any], str | None] | None = None
    doc: str = ""
    kind: type = float
    tolerance: str = ""


#: the roles a setting can have as an error tolerance (:attr:`Param.tolerance`)
TOLERANCE_ROLES = ("relative", "absolute")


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


class Evaluator(Protocol):
    """Everything a solver may call (rule 2): the problem in the current segment's mode, counted.

    States are ``y = [q, q', Z_T, Z]`` (SI units), times in s.  ``select`` (read-only for solvers) is
    the time whose law pieces apply (None: each evaluation at its own time), ``J`` (read-only) the
    contact states frozen for the segment (None: from each evaluation's state).
    """

    n: int                     #: number of coordinates q
    n_contacts: int            #: number of unilateral contacts
    select: float | None
    J: Sequence[float] | None
    dense: bool                #: the driver needs the dense output of an adaptive segment
    n_rhs: int
    n_jac: int

    def F(self, t: float, y) -> np.ndarray:
        """``y' = F(t, y)`` (counted as one RHS evaluation)."""

    def jac(self, t: float, y) -> np.ndarray:
        """``dF/dy`` (one Jacobian evaluation)."""

    def mass_matrix_and_rhs(self, t: float, q, v) -> tuple[np.ndarray, np.ndarray]:
        """``(M, r)`` of ``M(q, t) q'' = r(q, q', t)`` (one RHS evaluation)."""

    def second_order_jacobians(self, t: float, q, v, a) -> tuple:
        """``(M, dr/dq, dr/dq', d(M a)/dq)`` (one Jacobian evaluation)."""

    def rates(self, t: float, q, v, a) -> tuple[float, float]:
        """``(Z_T', Z')`` at ``(q, q', q'')`` (paper eqs. 3, 4)."""

    def contact_state(self, t: float, q, v) -> list:
        """The contact states in force at a state: the frozen ones, or ``J_i = 1`` iff ``u_i > 0``."""

    def contacts_frozen(self, J) -> ContextManager:
        """Context in which the contact states are frozen at ``J`` (the capability of rule 2)."""

    def energies(self, t: float, y, qdd, relative: bool = False) -> tuple:
        """``(T, V, V_g, V_s, T_rel)`` [J] at a state in the segment's mode, not counted
        (``T_rel = q'^T M q' / 2`` only if ``relative``, else 0)."""

    def dynamic_energy_scale(self, T_rel) -> float:
        """The oracle's scale of ``delta_K`` over the values ``T_rel`` [J]."""

    def step_functions(self):
        """The model's functions in kernel form (:class:`StepKernel`), interpreted."""

    def count(self, rhs: int = 0, jac: int = 0) -> None:
        """Add evaluations done outside ``F``/``jac``/... (e.g. by a kernel) to the counts."""


@dataclass(frozen=True)
class StepKernel:
    """A fixed-step method written once as plain numba-compatible Python (rule 7).

    ``make(fns, jit)`` returns the method's four functions ``(alloc, start, step, commit)``; ``fns``
    holds the model's functions in kernel form and ``jit`` is the decorator for any helper function
    the kernel defines (the identity on the interpreted backend, numba's ``njit`` on the compiled
    one).  Bind the functions of ``fns`` to local names (``rhs = fns.rhs``) so that numba sees them
    as constants.

    ``fns``: ``n`` (coordinates), ``nc`` (contacts), ``m = 2 n + 2`` (state length) and

    * ``rhs(t, y, sel, J, jfree, out) -> code``: ``out <- F(t, y)`` (code 0, 1: singular M);
    * ``eom(t, y, sel, J, jfree, out) -> code``: ``out <- [M (row-major), r, Z_T0, Z_T coefficients,
      Z']``, ``n^2 + 2 n + 2`` values (``Z_T' = Z_T0 + coefficients . q''``);
    * ``jac(t, y, a, sel, J, jfree, out) -> code``: ``out <- [M, dr/dq, dr/dq', d(M a)/dq]``, each
      n x n row-major (only if ``uses_jacobian``);
    * ``gaps(t, y, sel, out) -> code``: the contact deformations ``u_i`` (positive: closed);
    * ``solve(A, b, x) -> bool``: ``x <- A^-1 b``, False if ``A`` is singular (``A`` a numpy
      array);
    * ``zeros(n)``, ``zeros2(r, c)``, ``copy(a)``: work vectors (lists of floats on the interpreted
      backend, where element access on numpy arrays is slow; arrays when compiled).  Index a 2-d
      one as ``K[i][j]`` (numba compiles it as ``K[i, j]``).

    ``sel`` is the time whose law pieces apply; ``jfree`` true takes the contact states from the
    state, false from ``J``.

    The method's functions:

    * ``alloc(y0, par) -> ws``: the work state (a tuple of arrays), allocated once a run;
    * ``start(ws, t0, y0, par, stats) -> code``: the method's state at ``t0``;
    * ``step(ws, par, stats, t, y, h, sel, split, J, jfree, ynew) -> code``: one step ``t -> t + h``
      into ``ynew`` (law pieces at ``sel`` if ``split``, else at each evaluation's own time);
      it must not change the carried state (the driver may retake the step, e.g. shorter);
    * ``commit(ws, par, y, h)``: the step was accepted (``y`` is its end state).

    Codes: 0 ok, 2 singular mass matrix or overflow, 4 the step's iteration did not converge
    (:meth:`KernelSolver.kernel_failure` words it).  ``stats`` is a float array with one counter per
    name in ``stats``; ``n_rhs`` and ``n_jac`` among them are the evaluation counts.  ``par`` is the
    float array :meth:`KernelSolver.kernel_params` returns.
    """

    name: str
    make: Callable
    stats: tuple = ("n_rhs",)
    uses_jacobian: bool = False
    #: RHS-equivalents of interpreted work a step (the ``auto`` backend's estimate)
    work_per_step: float = 8.0


class Solver:
    """Base class of all solvers (see the module docstring for the contract)."""

    name: ClassVar[str] = ""
    order: ClassVar[int] = 0
    adaptive: ClassVar[bool] = False
    implicit: ClassVar[bool] = False
    params: ClassVar[dict] = {}
    description: ClassVar[str] = ""

    def __init__(self, **settings):
        unknown = set(settings) - set(self.params)
        if unknown:
            valid = ", ".join(sorted(self.params)) or "none"
            raise SettingsError(f"solver {self.name!r} has no setting {sorted(unknown)[0]!r} "
                                f"(valid: {valid})")
        self.settings = {}
        #: the settings given explicitly (a spec's KEY=VALUE), not taken as defaults
        self.given = frozenset(settings)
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

    @classmethod
    def tolerance_settings(cls) -> dict:
        """``{setting: role}`` of the settings that are error tolerances (:attr:`Param.tolerance`).
        A solver that declares none but has settings named ``rtol`` / ``atol`` gets those (the
        ``solve_ivp`` convention)."""
        roles = {k: p.tolerance for k, p in cls.params.items() if p.tolerance}
        if not roles:
            roles = {k: r for k, r in (("rtol", "relative"), ("atol", "absolute")) if k in cls.params}
        return roles

    def tolerance(self, role: str = "relative"):
        """``(setting, value)`` of this solver's first tolerance of ``role``, or None."""
        name = next((k for k, r in self.tolerance_settings().items() if r == role), None)
        return None if name is None else (name, self.settings[name])

    def sets_own_tolerance(self) -> bool:
        """Whether the spec gives a tolerance setting itself (a sweep then runs it once)."""
        return any(k in self.given for k in self.tolerance_settings())

    def with_tolerances(self, rtol: float | None = None, atol: float | None = None) -> "Solver":
        """This solver with its relative tolerance(s) set to ``rtol`` and its absolute ones to
        ``atol`` (None: unchanged).  A role the solver does not have, or a tolerance the spec gave
        already (``cvode-bdf:rtol=1e-12`` with ``--rtol``), is a :class:`SettingsError`."""
        over = {}
        roles = self.tolerance_settings()
        for role, value, flag in (("relative", rtol, "rtol"), ("absolute", atol, "atol")):
            if value is None:
                continue
            names = [k for k, r in roles.items() if r == role]
            if not names:
                have = ", ".join(f"{k} ({r})" for k, r in roles.items()) or "none"
                raise SettingsError(f"solver {self.name!r} has no {role} tolerance for {flag} "
                                    f"(its tolerance settings: {have})")
            for k in names:
                if k in self.given:
                    raise SettingsError(f"{k} given twice: {k}={self.settings[k]:g} in the solver spec "
                                        f"{self.spec!r} and {flag} {value:g}; give it once")
            over.update({k: value for k in names})
        return type(self)(**{**self.settings, **over})

    def scaled_tolerances(self, factor: float) -> "Solver":
        """This solver with every (numeric) tolerance setting multiplied by ``factor``."""
        return type(self)(**{**self.settings, **{k: self.settings[k] * factor
                                                 for k in self.tolerance_settings()
                                                 if isinstance(self.settings[k], (int, float))}})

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

    #: the method's arithmetic as a kernel (rule 7), or None: the driver calls start/step
    kernel: ClassVar[StepKernel | None] = None

    def start(self, ev, t0: float, y0: np.ndarray) -> StepState:
        return StepState(np.array(y0, dtype=float))

    def step(self, ev, t: float, state: StepState, h: float) -> StepState:  # pragma: no cover
        raise NotImplementedError


def no_jit(fn):
    """The ``jit`` of the interpreted backend (:class:`StepKernel`): the function itself."""
    return fn


class KernelSolver(FixedStepSolver):
    """A fixed-step solver whose arithmetic is its :class:`StepKernel` (``step_kernel``).

    ``start``/``step`` (rule 3) run that kernel interpreted on ``ev.step_functions()`` in the
    evaluator's mode and add its evaluations to the evaluator's counts; the state's ``extra`` is
    :meth:`extra_from_work` of the kernel's work state.  ``kernel`` (what the driver uses) is
    ``step_kernel`` unless a subclass sets it to None.
    """

    step_kernel: ClassVar[StepKernel]

    def __init_subclass__(cls, **kw):
        super().__init_subclass__(**kw)
        if "kernel" in cls.__dict__:
            return
        if "step_kernel" in cls.__dict__:
            cls.kernel = cls.step_kernel
        elif "start" in cls.__dict__ or "step" in cls.__dict__:
            # a subclass that changes start/step (e.g. a seeded error) is run by them (rule 7)
            cls.kernel = None

    def kernel_params(self) -> np.ndarray:
        """The float array ``par`` of the kernel's functions."""
        return np.zeros(0)

    def kernel_failure(self, code: int, t: float, h: float) -> ConvergenceError:
        """The error of a step that ended with ``code`` >= 4 on ``[t, t + h]``."""
        return ConvergenceError(t, f"{self.name}: step [{t:.6g}, {t + h:.6g}] s failed (code {code})")

    def run_stats(self, stats: dict) -> dict:
        """``Run.stats`` entries from the kernel's counters other than ``n_rhs``/``n_jac``."""
        return {k: int(v) for k, v in stats.items()}

    def extra_from_work(self, ws) -> dict:
        """``StepState.extra`` of a work state (default: the work state itself)."""
        return {"work": tuple(np.copy(w) for w in ws)}

    def work_from_extra(self, ws, extra: dict) -> None:
        """Write a state's ``extra`` into the freshly allocated work state ``ws``."""
        for w, v in zip(ws, extra["work"]):
            w[...] = v

    def _run_kernel(self, ev, t, y, fn):
        k = self.step_kernel
        alloc, start, step, commit = k.make(ev.step_functions(), no_jit)
        par = self.kernel_params()
        stats = np.zeros(len(k.stats))
        ws = alloc(y, par)
        try:
            return fn(ws, par, stats, start, step, commit)
        finally:
            named = dict(zip(k.stats, stats))
            ev.count(rhs=int(named.get("n_rhs", 0)), jac=int(named.get("n_jac", 0)))

    def start(self, ev, t0, y0):
        y0 = np.array(y0, dtype=float)

        def go(ws, par, stats, start, step, commit):
            if start(ws, t0, y0, par, stats):
                raise SingularMassMatrix(f"singular mass matrix at t = {t0:.6g} s")
            return StepState(y0, self.extra_from_work(ws))
        return self._run_kernel(ev, t0, y0, go)

    def step(self, ev, t, state, h):
        """One step ``t -> t + h`` in the evaluator's mode (``state`` is not modified)."""
        y = np.asarray(state.y, dtype=float)
        sel, J = ev.select, ev.J
        Jarr = np.array(J if J is not None else [0.0] * ev.n_contacts, dtype=float)

        def go(ws, par, stats, start, step, commit):
            self.work_from_extra(ws, state.extra)
            ynew = np.empty_like(y)
            code = step(ws, par, stats, t, y, h, 0.0 if sel is None else sel, sel is not None,
                        Jarr, J is None, ynew)
            if code == 2:
                raise SingularMassMatrix(f"singular mass matrix or overflow at t = {t:.6g} s")
            if code:
                raise self.kernel_failure(code, t, h)
            commit(ws, par, ynew, h)
            return StepState(ynew, self.extra_from_work(ws))
        return self._run_kernel(ev, t, y, go)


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
    carry: Any = None             # state for the next segment of the run (rule 4)
    stats: dict = field(default_factory=dict)  # statistics of the run so far (merged into Run.stats)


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
