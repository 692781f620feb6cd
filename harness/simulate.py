"""The one driver: ``run(case, solver, ...) -> Run``.

It owns the time loop, the output grid, the events and the guards; solvers only step
(:mod:`solvers.base`).

Events
------
* **Law breakpoints** (jumps of ``m'`` and ``p''``): an adaptive solver is restarted at each, with
  the law pieces taken one-sided inside each segment; a fixed-step solver either evaluates every
  stage at its own time (*plain*, a stage within 1e-9 s of a breakpoint takes the new piece) or, with
  ``breakpoint_aware`` / ``land_on_events``, splits the step there and takes all pieces from the
  (sub)step's midpoint.
* **Contact switches** (zeros of the unilateral spring deformations): an adaptive solver locates each
  zero, freezes the contact states inside a segment and restarts with the flipped state; a fixed-step
  solver evaluates the states per stage (plain) and records the switch between step points, or with
  ``land_on_events`` cuts the step so that it ends on the located zero (found on the cubic Hermite
  interpolant of the step) and flips the state there.
* **Stop conditions** (e.g. the crane's tip-over, ``|phi| >= 0.3 rad``) are terminal: status, time
  and state are recorded.

Guards: a mass or inertia law reaching zero inside the interval is refused before any step; a
non-finite state or a mass matrix that is no longer positive definite ends the run with status
``diverged`` and the time.
"""
from __future__ import annotations

import math
import time
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from solvers.base import StepKernel, no_jit
from solvers.errors import ConvergenceError, SingularMassMatrix

from . import checking
from . import budget
from . import singularity
from .blind_spots import stepping_warnings
from .case import Case, Setup, get_case
from .errors import InputError
from .settings import SAME_TIME, SIMULTANEOUS_SWITCH
from .evaluator import Evaluator  # noqa: F401 (harness.simulate.Evaluator)
from .fast import skeleton
from .fast.skeleton import LoopResult, switch_event

#: stop a run whose contacts switch more often than this (chattering)
MAX_EVENTS = 20000
#: interior points of each adaptive step at which the gaps are checked against the segment's contact
#: states: a contact that opens and closes inside one step (a short lift-off) has the same sign at
#: both step ends, and a sign test there, as ``solve_ivp``'s, misses it (0 disables the check)
MISS_SAMPLES = 4


@dataclass
class Run:
    """A finished run: trajectory on the output grid, the solver's own steps, oracle and counts.

    Arrays: ``t`` [s], ``q``, ``qd`` (n_out, n) in SI units; ``columns`` holds ``T, V, E, Z_T, Z, C``
    [J] and the case's outputs on the output grid; ``step_t`` and ``step_C`` on the solver's steps
    (on which ``delta_E`` is computed).
    """

    case: str
    solver: str
    settings: dict
    params: dict
    t: np.ndarray
    q: np.ndarray
    qd: np.ndarray
    names: list
    columns: dict
    step_t: np.ndarray
    step_C: np.ndarray
    events: list
    status: str
    message: str
    t_stop: float
    t_end: float
    delta_E: float
    delta_P: float
    delta_K: float
    max_abs_C: float
    max_scale: float
    t_peak_C: float
    datum: float
    stats: dict
    step_sizes: np.ndarray = field(default_factory=lambda: np.empty(0))
    warnings: list = field(default_factory=list)
    step_y: np.ndarray = field(default_factory=lambda: np.empty((0, 0)))
    #: the statuses that mean the run ended as the case intends (``Problem.finished_statuses``)
    finished_statuses: tuple = ("ok",)
    #: the reference-free estimate, when one was made (:func:`harness.error_estimate.estimate`)
    error_estimate: Any = None

    @property
    def C(self):
        return self.columns["C"]

    @property
    def finished(self) -> bool:
        """True if the run ended as the case intends (``ok`` or a stop declared finished)."""
        return self.status in self.finished_statuses

    def to_dataframe(self):
        import pandas as pd

        data = {"t": self.t}
        for i, nm in enumerate(self.names):
            data[nm] = self.q[:, i]
        for i, nm in enumerate(self.names):
            data[nm + "_dot"] = self.qd[:, i]
        data.update(self.columns)
        return pd.DataFrame(data)

    def summary(self) -> dict:
        from .version import versions

        return {
            "case": self.case, "solver": self.solver, "settings": self.settings,
            "params": self.params, "t_end": self.t_end, "t_stop": self.t_stop,
            "status": self.status, "finished": self.finished, "message": self.message,
            "delta_E": self.delta_E, "delta_K": self.delta_K, "delta_P": self.delta_P,
            "max_abs_C": self.max_abs_C, "max_scale": self.max_scale, "t_peak_C": self.t_peak_C,
            "datum_m": self.datum, **self.stats, "n_events": len(self.events),
            "warnings": list(self.warnings), "versions": versions(),
            **(self.error_estimate.summary() if self.error_estimate is not None else {}),
        }

    def summary_line(self) -> str:
        s = (f"{self.case} {self.solver}: status={self.status} t={self.t_stop:.6g}s "
             f"delta_E={self.delta_E:.3e} delta_K={self.delta_K:.3e} max|C|={self.max_abs_C:.3e}J "
             f"steps={self.stats['n_steps']} n_rhs={self.stats['n_rhs']} events={len(self.events)} "
             f"wall={self.stats['wall_s']:.3g}s")
        if self.status not in ("ok",):
            s += f" ({self.message})"
        if self.error_estimate is not None:
            s += " " + self.error_estimate.line()
        for w in self.warnings:
            s += f" WARNING: {w}"
        return s


# ---------------------------------------------------------------------------------------------
def _check_positive(name, value):
    if value is None:
        return
    if not (isinstance(value, (int, float)) and math.isfinite(value) and value > 0):
        raise InputError(f"{name} must be a finite number > 0, got {value!r}")


def _deflated_gap(ev, i, t0, y0, n):
    """Event function of gap ``i`` for a segment that starts on its own zero at ``t0``.

    The located switch leaves the gap at round-off (either sign) and the gap may cross zero again
    inside the first step (a short lift-off), which a sign test on the step ends cannot see.
    ``u(t) / (t - t0)`` removes the known root: it starts at ``u'(t0)`` (the side the gap moves
    to) and changes sign at the next zero of ``u`` only.
    """
    u0 = ev.gaps(t0, np.asarray(y0, float))[i]
    rate0 = _gap_rates(ev, t0, y0, n)[i]

    def fn(s, yy):
        if s - t0 <= 0.0:
            return rate0
        return (ev.gaps(s, yy)[i] - u0) / (s - t0)
    return fn


def _gap_rates(ev, t0, y0, n) -> np.ndarray:
    """``du/dt`` of every gap at ``(t0, y0)`` by a forward difference along ``q'`` (the gaps depend
    on ``q`` and ``t``)."""
    y0 = np.asarray(y0, float)
    eps = 1e-7 * max(1.0, abs(t0))
    y_ahead = y0.copy()
    y_ahead[:n] += eps * y0[n:2 * n]
    return (np.asarray(ev.gaps(t0 + eps, y_ahead), float)
            - np.asarray(ev.gaps(t0, y0), float)) / eps


def _simultaneous(ev, J, te, ye, k, n) -> list:
    """The contacts other than ``k`` that switch with it at ``te``: those whose gap, continued
    linearly, has its zero within ``SIMULTANEOUS_SWITCH`` of ``te`` and moves to the side that
    contradicts its state ``J`` (opening while in contact, closing while open).  A gap far from
    zero is left alone, even if it contradicts its state (a missed switch is
    :func:`_missed_switch`'s to find, at its own time).

    Two zeros that are one in exact arithmetic (the pads of a symmetric pair) are located apart by
    round-off over ``|u'|``; taken one after the other, the state between them is asymmetric and
    the run leaves the symmetric solution (crane3d with ``psi_law=0``: out-of-plane coordinates
    from 1e-16 to 1e-7 over 14 such switches).
    """
    tau = SIMULTANEOUS_SWITCH * max(1.0, abs(te))
    u = np.asarray(ev.gaps(te, ye), float)
    rate = _gap_rates(ev, te, ye, n)
    closed = np.asarray(J, float) > 0
    towards = np.where(closed, rate < 0.0, rate > 0.0)
    near = np.abs(u) <= tau * np.abs(rate)
    return [j for j in np.flatnonzero(towards & near) if j != k]


_CHATTER = f"more than {MAX_EVENTS} contact switches (chattering)"


def _flip(events, J, names, k, t) -> bool:
    """Record the switch of contact ``k`` at ``t`` and flip its state; True if the run chatters."""
    events.append(switch_event(t, names[k], "opening" if J[k] > 0 else "closing"))
    J[k] = 0.0 if J[k] > 0 else 1.0
    return len(events) > MAX_EVENTS


def _missed_switch(ev, J, res, t0, switched):
    """``(t, i)``: the earliest time in an adaptive segment at which gap ``i`` contradicts the
    segment's state ``J[i]`` (open while in contact, or closed while open) although no event was
    located there, or None.

    The gaps are evaluated on the dense output at ``MISS_SAMPLES`` interior points of every step and
    at the segment's end; the first contradicting interval is bisected for the crossing.  The
    contact the segment started on (``switched``) is judged by ``u - u(t0)``, as its deflated event
    function is; at a located event the event's own contact is not judged.
    """
    if MISS_SAMPLES <= 0 or not len(J) or res.sol is None:
        return None
    t_hi = float(res.event_t) if res.status == "event" else float(res.t[-1])
    tt = np.asarray(res.t, float)
    a, b = tt[:-1], np.minimum(tt[1:], t_hi)
    frac = np.arange(1, MISS_SAMPLES + 1) / MISS_SAMPLES
    samples = (a[:, None] + (b - a)[:, None] * frac[None, :]).ravel()
    samples = np.unique(np.append(samples[(samples > t0) & (samples <= t_hi)], t_hi))
    if not len(samples):
        return None
    u_base = np.zeros(len(J))
    if switched is not None and switched[1] == t0:
        idx = list(switched[0])
        u_base[idx] = np.asarray(ev.gaps(t0, res.y[0]), float)[idx]
    skip = res.event_index if res.status == "event" else None
    closed = np.asarray(J, float) > 0

    def wrong(s, y):
        u = np.asarray(ev.gaps(s, y), float) - u_base
        bad = np.where(closed, u < 0.0, u > 0.0)
        if skip is not None and skip < len(J) and s == t_hi:
            bad[skip] = False
        return bad

    Y = np.asarray(res.sol(samples)).reshape(-1, len(samples))
    prev = t0
    for k, s in enumerate(samples):
        bad = wrong(s, Y[:, k])
        if not bad.any():
            prev = s
            continue
        best = None
        for i in np.flatnonzero(bad):
            lo, hi = prev, s
            for _ in range(200):
                mid = 0.5 * (lo + hi)
                if wrong(mid, res.sol(mid))[i]:
                    hi = mid
                else:
                    lo = mid
                if hi - lo < 1e-14 * max(1.0, abs(hi)):
                    break
            if best is None or hi < best[0]:
                best = (hi, int(i))
        return best
    return None


def _adaptive_loop(setup: Setup, solver, ev: Evaluator, t_end: float, progress):
    problem = setup.problem
    y = np.concatenate([setup.q0, setup.qd0, [0.0, 0.0]])
    t = 0.0
    J = problem.contact_state(0.0, y)
    edges = problem.breakpoints(0.0, t_end) + [t_end]
    ts, ys = [0.0], [y.copy()]
    dense = []
    events = []
    status, message = "ok", ""
    n_steps = n_rej = 0
    nc = len(problem.contact_names)
    switched = None  # (contact indices, time) of the switch the current segment starts at
    carry, run_stats = None, {}  # what the solver carries between segments, its statistics
    while t < t_end - 1e-14:
        seg_end = next(b for b in edges if b > t + 1e-14)
        ev.select = 0.5 * (t + seg_end)
        ev.J = list(J)
        evs = []
        for i in range(nc):
            if switched is not None and i in switched[0] and switched[1] == t:
                fn = _deflated_gap(ev, i, t, y, problem.n)
            else:
                fn = (lambda s, yy, i=i: ev.gaps(s, yy)[i])
            fn.terminal = True
            fn.direction = -1.0 if J[i] > 0 else 1.0
            evs.append(fn)
        for i in range(len(problem.stop_names)):
            fn = (lambda s, yy, i=i: ev.stop_values(s, yy)[i])
            fn.terminal = True
            fn.direction = 1.0
            evs.append(fn)
        try:
            res = solver.integrate(ev, t, y, seg_end, evs,
                                   **({} if carry is None else {"carry": carry}))
        except (SingularMassMatrix, OverflowError, ZeroDivisionError, FloatingPointError):
            status, message = "diverged", f"singular mass matrix or overflow after t = {t:.6g} s"
            break
        n_steps += res.n_steps
        n_rej += res.n_rejected
        carry = getattr(res, "carry", None)
        run_stats = getattr(res, "stats", None) or run_stats
        miss = (_missed_switch(ev, J, res, t, switched)
                if nc and res.status != "failed" and np.all(np.isfinite(res.y[-1])) else None)
        if miss is not None:
            # a switch inside a step that the step-end sign test did not see: end the segment
            # there (the steps after it are discarded) and restart with the contact flipped
            tm, k = miss
            keep = res.t[1:] < tm
            ts.extend(res.t[1:][keep].tolist())
            ys.extend(list(res.y[1:][keep]))
            ym = np.asarray(res.sol(tm), float)
            ts.append(tm)
            ys.append(ym.copy())
            dense.append((t, tm, res.sol))
            ks = [k] + _simultaneous(ev, J, tm, ym, k, problem.n)
            if any([_flip(events, J, problem.contact_names, j, tm) for j in ks]):
                status, message = "diverged", _CHATTER
                break
            t, y, switched = tm, ym, (tuple(ks), tm)
            continue
        ts.extend(res.t[1:].tolist())
        ys.extend(list(res.y[1:]))
        if res.sol is not None:
            dense.append((t, res.t[-1] if res.event_t is None else res.event_t, res.sol))
        if res.status == "failed":
            status, message = "failed", f"{solver.name} failed at t = {res.t[-1]:.6g} s: {res.message}"
            break
        if not np.all(np.isfinite(res.y[-1])):
            status, message = "diverged", f"non-finite state at t = {res.t[-1]:.6g} s"
            break
        if res.status == "event":
            te, ye, k = res.event_t, np.array(res.event_y), res.event_index
            if ts[-1] != te:
                ts.append(te)
                ys.append(ye.copy())
            if k < nc:
                ks = [k] + _simultaneous(ev, J, te, ye, k, problem.n)
                if any([_flip(events, J, problem.contact_names, j, te) for j in ks]):
                    status, message = "diverged", _CHATTER
                    break
                t, y, switched = te, ye, (tuple(ks), te)
                continue
            s = k - nc
            status = problem.stop_status[s]
            message = f"{problem.stop_names[s]} at t = {te:.6g} s; state {problem.describe_state(ye)}"
            t = te
            break
        t, y = seg_end, res.y[-1]
        if progress:
            progress(t, t_end)
    return LoopResult(np.array(ts), np.array(ys), events, status, message,
                      {"n_steps": n_steps, "n_rejected": n_rej, "run_stats": run_stats}, dense)


def _state_kernel(solver, ev):
    """The loop skeleton's kernel functions for a solver without a kernel (rule 3 of
    :mod:`solvers.base`): its ``start``/``step`` called through the evaluator, interpreted."""
    failure = {}

    def alloc(y0, par):
        return [None, None]

    def start(ws, t0, y0, par, stats):
        try:
            ws[0] = solver.start(ev, t0, y0.copy())
        except (SingularMassMatrix, OverflowError, ZeroDivisionError, FloatingPointError):
            return 2
        return 0

    def step(ws, par, stats, t, y, h, sel, split, J, jfree, ynew):
        ev.select = sel if split else None
        ev.J = None if jfree else J[:ev.n_contacts].tolist()
        try:
            new = solver.step(ev, t, ws[0], h)
        except ConvergenceError as exc:
            failure["exc"] = exc
            return 4
        except (SingularMassMatrix, OverflowError, ZeroDivisionError, FloatingPointError):
            return 2
        ynew[:] = new.y
        ws[1] = new
        return 0

    def commit(ws, par, y, h):
        ws[0] = ws[1]

    return (alloc, start, step, commit), (lambda code, t, h: failure["exc"])


#: the kernel of solvers that have none: their start/step (no counters of its own)
_STATE_KERNEL = StepKernel("state", None, stats=())


def _ticker(progress, t_end):
    """``tick(t)`` of the interpreted loop: ``progress(t, t_end)`` at most once a second."""
    last = [time.perf_counter()]

    def tick(t):
        if progress and time.perf_counter() - last[0] > 1.0:
            progress(float(t), t_end)
            last[0] = time.perf_counter()
        return 0
    return tick


def _fixed_step(setup: Setup, solver, ev: Evaluator, h: float, t_end: float, breakpoint_aware: bool,
                land_on_events: bool, runner, progress=None, fns=None):
    """A fixed-step run on the loop skeleton (:mod:`harness.fast.skeleton`): the compiled loop of
    ``runner``, or the interpreted one with the solver's kernel (or its start/step) on the model's
    step functions ``fns`` (default: the interpreted ones)."""
    problem = setup.problem
    y0 = np.concatenate([setup.q0, setup.qd0, [0.0, 0.0]])
    kernel = getattr(solver, "kernel", None)
    tick = _ticker(progress, t_end)
    if runner is not None:
        loop, par, failure = runner.loop, runner.par, solver.kernel_failure
    elif kernel is not None:
        fns = fns or problem.step_functions()
        loop = skeleton.make_loop(kernel.make(fns, no_jit), fns, no_jit, tick, land_on_events)
        par, failure = solver.kernel_params().tolist(), solver.kernel_failure
    else:
        kernel = _STATE_KERNEL
        kfns, failure = _state_kernel(solver, ev)
        loop = skeleton.make_loop(kfns, fns or problem.step_functions(), no_jit, tick, land_on_events)
        par = np.zeros(0)
    res = skeleton.run_loop(problem, loop, kernel, par, y0, h, t_end, breakpoint_aware,
                            land_on_events, failure)
    kstats = res.stats
    ev.count(rhs=int(kstats.pop("n_rhs", 0)), jac=int(kstats.pop("n_jac", 0)))
    res.stats = {"n_steps": kstats.pop("n_steps"), "n_rejected": 0}
    if kernel is not _STATE_KERNEL:
        res.stats["run_stats"] = solver.run_stats(kstats)
    return res


def run(case: str | Case, solver: Any = "rk4", h: float | None = None, t_end: float | None = None,
        params: dict | None = None, output_dt: float | None = None, rtol: float | None = None,
        atol: float | None = None, breakpoint_aware: bool = False, land_on_events: bool = False,
        progress=None, form: str = "nielsen", setup: Setup | None = None,
        backend: str = "auto") -> Run:
    """Simulate ``case`` with ``solver`` and judge the run with the checking function.

    Parameters
    ----------
    case : a case name (``python -m harness cases``), ``path/to/file.py:Class``, ``module:Class``,
        or a :class:`harness.case.Case` instance or subclass (:func:`harness.case.get_case`).
    solver : a spec string ``NAME[:KEY=VALUE]...`` or a solver object.
    h : step size [s] for fixed-step solvers (default: the case's).
    t_end : end of the interval [s] (default: the case's); the run covers ``[0, t_end]``.
    params : case parameters (``--set``).
    output_dt : output grid spacing [s]; for fixed-step solvers a multiple of ``h``.
    rtol, atol : tolerances of adaptive solvers (override the solver's settings).
    breakpoint_aware : fixed-step only: split steps at law breakpoints, one-sided pieces.
    land_on_events : fixed-step only: also cut steps at located contact switches.
    form : equation form, ``nielsen`` or ``lagrange``.
    setup : a prepared :class:`Setup` (skips building the case), e.g. one with a seeded error
        (:func:`harness.mutation.seeded_setup`).
    backend : ``auto`` | ``python`` | ``numba``: the compiled fixed-step loop (:mod:`harness.fast`;
        same steps, status and events as the interpreted one) or the interpreted driver.

    Returns
    -------
    Run, with ``delta_E`` computed on the solver's own steps.
    """
    from solvers import make_solver
    from solvers.base import SettingsError

    case_obj = get_case(case)
    try:
        slv = make_solver(solver)
        if rtol is not None or atol is not None:
            if not slv.adaptive:
                raise InputError(f"--rtol/--atol apply to adaptive solvers; {slv.name} is fixed-step (use --h)")
            # the solver's own relative / absolute tolerance settings (rk4-energy: rtol is eps)
            slv = slv.with_tolerances(rtol, atol)
    except SettingsError as exc:
        raise InputError(str(exc)) from None
    if setup is None:
        setup = case_obj.setup(params, form=form)
    t_end = setup.t_end if t_end is None else t_end
    _check_positive("t_end", t_end)
    problem = setup.problem
    if not slv.adaptive:
        h = case_obj.h if h is None else h
        _check_positive("h", h)
        if h > t_end:
            raise InputError(f"h = {h:g} s is larger than t_end = {t_end:g} s")
        budget.check_fixed_step(h, t_end, problem)
    elif h is not None:
        raise InputError(f"{slv.name} is adaptive: give --rtol/--atol (or a solver setting), not --h")
    else:
        budget.check_adaptive(slv, t_end, problem)
    if output_dt is not None:
        _check_positive("output_dt", output_dt)
        budget.check_output_grid(output_dt, t_end, problem)
        if not slv.adaptive:
            ratio = output_dt / h
            if abs(ratio - round(ratio)) > SAME_TIME * max(1.0, ratio) or round(ratio) < 1:
                raise InputError(f"--output-dt {output_dt:g} must be a multiple of h = {h:g} for "
                                 f"fixed-step solver {slv.name}")
            if land_on_events:
                raise InputError("--output-dt cannot be combined with --land-on-events "
                                 "(the step grid is not uniform)")
    if (breakpoint_aware or land_on_events) and slv.adaptive:
        raise InputError(f"{slv.name} is adaptive: it always restarts at breakpoints and locates "
                         f"contact switches; --breakpoint-aware/--land-on-events are for fixed-step solvers")
    t_span_end = t_end if slv.adaptive else round(t_end / h) * h
    budget.check_masses(case_obj.name, problem, max(t_end, t_span_end))
    singularity.check_initial(case_obj.name, problem, setup.q0, setup.qd0)

    from .fast import dispatch

    runner = None if slv.adaptive else dispatch.compiled_runner(
        problem, slv, backend, land_on_events, h, t_end,
        np.concatenate([setup.q0, setup.qd0, [0.0, 0.0]]))
    ev = (dispatch.adaptive_evaluator(problem, backend) if slv.adaptive else None) or Evaluator(problem)
    # the interpreted fixed-step loop on the model's compiled kernels, where numba's cache has them
    kmod = None if slv.adaptive or runner is not None else dispatch.kernel_module(problem, backend)
    # an adaptive solver builds its dense output only when the output grid or the contacts need it
    # (DOP853's interpolant costs 3 extra RHS evaluations a step): the check for switches inside a
    # step (_missed_switch) evaluates the gaps on it
    ev.dense = output_dt is not None or (bool(problem.contact_names) and MISS_SAMPLES > 0)
    wall0 = time.perf_counter()
    if slv.adaptive:
        res = _adaptive_loop(setup, slv, ev, t_end, progress)
    else:
        res = _fixed_step(setup, slv, ev, h, t_end, breakpoint_aware, land_on_events, runner, progress,
                          None if kmod is None else dispatch.kernel_step_functions(problem, kmod))
    ts, ys, events, status, message, st, dense = (res.t, res.y, res.events, res.status, res.message,
                                                  res.stats, res.dense)
    wall = time.perf_counter() - wall0
    run_stats = st.pop("run_stats", {})
    stats = {**st, "n_rhs": ev.n_rhs, "n_jac": ev.n_jac, "wall_s": wall,
             "h": h, "breakpoint_aware": bool(breakpoint_aware), "land_on_events": bool(land_on_events),
             "backend": "python" if runner is None and not hasattr(ev, "jit_s") else "numba"}
    if runner is not None or hasattr(ev, "jit_s"):
        stats.update(jit_s=(runner or ev).jit_s, load_s=(runner or ev).load_s)
    if kmod is not None:
        stats["kernels"] = "numba"      # the loop interpreted, the model's functions compiled
    stats.update(run_stats)
    postprocess = dispatch.postprocessor(problem, runner, ev, kmod, backend)

    step_cols = postprocess(problem, ts, ys)
    n = problem.n
    if output_dt is None:
        t_out, y_out, cols = ts, ys, step_cols
    else:
        t_out = np.arange(0.0, ts[-1] + SAME_TIME * output_dt, output_dt)
        if slv.adaptive:
            y_out = _dense_eval(dense, t_out, ts, ys)
        else:
            k = int(round(output_dt / h))
            y_out = ys[::k]
            t_out = ts[::k]
        cols = postprocess(problem, t_out, y_out)
    sc = step_cols
    dE = checking.delta_E(sc["C"], sc["E"], sc["Z_T"], sc["Z"])
    dP = checking.delta_P(sc["C"], sc["E"], sc["Z_T"], sc["Z"])
    dK = checking.delta_K(sc["C"], sc["T_rel"])
    finite = np.isfinite(sc["C"])
    max_C = float(np.max(np.abs(sc["C"]))) if finite.all() else float("inf")
    if status == "diverged":
        message = singularity.diverged_message(problem, ts, ys, message)
    if status in ("diverged", "failed"):
        # a run that blew up or stopped integrating is never "correct", however small C was
        # on the part computed before (a singular mass matrix at t = 0 leaves C = 0 on one sample)
        dE = dP = dK = max_C = float("inf")
    settings = dict(slv.settings)
    return Run(warnings=_model_warnings(problem.model, events)
               + stepping_warnings(events, stats, float(ts[-1]), problem.breakpoints),
               finished_statuses=problem.finished_statuses,
               case=case_obj.name, solver=slv.spec, settings=settings, params=setup.params,
               t=np.asarray(t_out), q=np.asarray(y_out)[:, :n], qd=np.asarray(y_out)[:, n:2 * n],
               names=list(problem.names), columns=cols, step_t=ts, step_C=sc["C"], events=events,
               status=status, message=message, t_stop=float(ts[-1]), t_end=float(t_end),
               delta_E=dE, delta_P=dP, delta_K=dK, max_abs_C=max_C,
               max_scale=checking.energy_scale(sc["E"], sc["Z_T"], sc["Z"]),
               t_peak_C=checking.peak_time(ts, np.nan_to_num(sc["C"], nan=np.inf)),
               datum=problem.model.datum, stats=stats, step_sizes=np.diff(ts), step_y=ys)


def _model_warnings(model, events) -> list:
    """Modelling problems the run revealed: a spring kept in ``V`` but gated by a contact that opened
    (its stored energy vanishes at the opening, so ``C`` jumps there; method.md: model it as a force)."""
    out = list(getattr(model, "notes", []))
    opened = {e["contact"] for e in events if e["kind"] == "opening"}
    bad = sorted(s.name for s in getattr(model, "springs", ()) if s.gate in opened)
    if not bad:
        return out
    return out + [f"spring(s) {', '.join(bad)} in V are gated by a contact that opened: their "
                  f"energy jumps at the opening and C with it; model them as force elements "
                  f"(add_force_element)"]


def _dense_eval(dense, t_out, ts, ys):
    out = np.empty((len(t_out), ys.shape[1]))
    for k, s in enumerate(t_out):
        for (a, b, sol) in dense:
            if a - 1e-12 <= s <= b + 1e-12:
                out[k] = sol(min(max(s, a), b))
                break
        else:
            out[k] = ys[int(np.argmin(np.abs(ts - s)))]
    return out
