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
import sys
import time
from contextlib import contextmanager
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from . import checking
from . import budget
from .blind_spots import stepping_warnings
from .case import Case, InputError, Setup, get_case
from .problem import Problem, SingularMassMatrix
from solvers.base import ConvergenceError

#: stop a run whose contacts switch more often than this (chattering)
MAX_EVENTS = 20000
#: interior points of each adaptive step at which the gaps are checked against the segment's contact
#: states: a contact that opens and closes inside one step (a short lift-off) has the same sign at
#: both step ends, and a sign test there, as ``solve_ivp``'s, misses it (0 disables the check)
MISS_SAMPLES = 4


class Evaluator:
    """The problem as a solver sees it: the current segment's mode applied, evaluations counted.

    ``J``: contact states frozen for the segment (None: from each stage's state); ``select``: the
    time whose law pieces apply (None: each evaluation at its own time).
    """

    def __init__(self, problem: Problem):
        self.problem = problem
        self.n = problem.n
        self.J = None
        self.select = None
        self.dense = True
        self.n_rhs = 0
        self.n_jac = 0

    def F(self, t, y):
        self.n_rhs += 1
        return self.problem.rhs(t, y, self.J, self.select)

    def jac(self, t, y):
        self.n_jac += 1
        return self.problem.jacobian(t, y, self.J, self.select)

    def _lv_J(self, t, q, v):
        lv = self.problem.law_values(t, self.select)
        J = self.J
        if J is None:
            J = self.problem.contact_state(t, list(q) + list(v), lv)
        return lv, J

    def mass_matrix_and_rhs(self, t, q, v):
        self.n_rhs += 1
        lv, J = self._lv_J(t, q, v)
        return self.problem.mass_matrix_and_rhs(t, q, v, lv, J)

    def second_order_jacobians(self, t, q, v, a):
        self.n_jac += 1
        lv, J = self._lv_J(t, q, v)
        return self.problem.second_order_jacobians(t, q, v, a, lv, J)

    def rates(self, t, q, v, a):
        lv, J = self._lv_J(t, q, v)
        return self.problem.rates(t, q, v, a, lv, J)

    def gaps(self, t, y):
        return self.problem.gaps(t, y, self.problem.law_values(t, self.select))

    def contact_state(self, t, q, v):
        """Contact states in force at a state: the frozen ones, or ``u_i > 0`` from the state."""
        if self.J is not None:
            return list(self.J)
        return self.problem.contact_state(t, list(q) + list(v), self.problem.law_values(t, self.select))

    @contextmanager
    def contacts_frozen(self, J):
        """Freeze the contact states (e.g. across the Newton iterations of an implicit step, whose
        iterates must not switch a contact back and forth); restores the previous mode after."""
        prev = self.J
        self.J = list(J) if J is not None else None
        try:
            yield
        finally:
            self.J = prev

    def stop_values(self, t, y):
        return self.problem.stop_values(t, y, self.problem.law_values(t, self.select))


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
        from . import versions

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


def _hermite_gap_root(problem, ev, t0, y0, t1, y1, idx, n):
    """Time in (t0, t1) where gap ``idx`` crosses zero, on the cubic Hermite interpolant of q."""
    h = t1 - t0
    q0, v0, q1, v1 = y0[:n], y0[n:2 * n], y1[:n], y1[n:2 * n]

    def yat(s):
        th = (s - t0) / h
        h00 = 2 * th**3 - 3 * th**2 + 1
        h10 = th**3 - 2 * th**2 + th
        h01 = -2 * th**3 + 3 * th**2
        h11 = th**3 - th**2
        q = h00 * q0 + h10 * h * v0 + h01 * q1 + h11 * h * v1
        return np.concatenate([q, np.zeros(n + 2)])

    g0 = ev.gaps(t0, yat(t0))[idx]
    lo, hi = t0, t1
    for _ in range(100):
        mid = 0.5 * (lo + hi)
        gm = ev.gaps(mid, yat(mid))[idx]
        if (gm > 0) == (g0 > 0):
            lo = mid
        else:
            hi = mid
        if hi - lo < 1e-14 * max(1.0, abs(t1)):
            break
    return hi


def _deflated_gap(ev, i, t0, y0, n):
    """Event function of gap ``i`` for a segment that starts on its own zero at ``t0``.

    The located switch leaves the gap at round-off (either sign) and the gap may cross zero again
    inside the first step (a short lift-off), which a sign test on the step ends cannot see.
    ``u(t) / (t - t0)`` removes the known root: it starts at ``u'(t0)`` (the side the gap moves
    to) and changes sign at the next zero of ``u`` only.
    """
    y0 = np.asarray(y0, float)
    u0 = ev.gaps(t0, y0)[i]
    eps = 1e-7 * max(1.0, abs(t0))
    y_ahead = y0.copy()
    y_ahead[:n] += eps * y0[n:2 * n]
    rate0 = (ev.gaps(t0 + eps, y_ahead)[i] - u0) / eps

    def fn(s, yy):
        if s - t0 <= 0.0:
            return rate0
        return (ev.gaps(s, yy)[i] - u0) / (s - t0)
    return fn


_CHATTER = f"more than {MAX_EVENTS} contact switches (chattering)"


def _flip(events, J, names, k, t) -> bool:
    """Record the switch of contact ``k`` at ``t`` and flip its state; True if the run chatters."""
    events.append(_event(t, names[k], "opening" if J[k] > 0 else "closing"))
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
        u_base[switched[0]] = ev.gaps(t0, res.y[0])[switched[0]]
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


def _state_J(problem, t, y, h):
    """Contact states at the start of a step; a gap at zero (just landed) takes the side it moves to."""
    n = problem.n
    u = problem.gaps(t, y)
    if not u:
        return ()
    y_ahead = np.array(y, float)
    y_ahead[:n] += 1e-6 * h * y_ahead[n:2 * n]
    u2 = problem.gaps(t + 1e-6 * h, y_ahead)
    J = []
    for a, b in zip(u, u2):
        if abs(a) < 1e-13:
            J.append(1.0 if b > a else 0.0)
        else:
            J.append(1.0 if a > 0 else 0.0)
    return J


class _Diverged(Exception):
    pass


def _fixed_step_loop(setup: Setup, solver, ev: Evaluator, h: float, t_end: float,
                     breakpoint_aware: bool, land_on_events: bool, progress):
    problem = setup.problem
    n = problem.n
    y0 = np.concatenate([setup.q0, setup.qd0, [0.0, 0.0]])
    N = int(round(t_end / h))
    ts, ys = [0.0], [y0.copy()]
    events = []
    status, message = "ok", ""
    try:
        state = solver.start(ev, 0.0, y0)
    except (SingularMassMatrix, OverflowError, ZeroDivisionError, FloatingPointError):
        return (np.array(ts), np.array(ys), events, "diverged",
                "singular mass matrix or overflow at t = 0 s", {"n_steps": 0, "n_rejected": 0}, None)
    split = breakpoint_aware or land_on_events
    bps = problem.breakpoints(0.0, N * h + 0.5 * h) if split else []
    gaps_prev = problem.gaps(0.0, y0)
    landed = None  # (contact, state) of a switch the last step was cut to land on
    n_steps = 0
    t_last_print = time.perf_counter()
    for k in range(N):
        ta, tb = k * h, (k + 1) * h
        cuts = [b for b in bps if ta + 1e-12 < b < tb - 1e-12]
        edges = [ta] + cuts + [tb]
        try:
            for a, b in zip(edges[:-1], edges[1:]):
                sub_t = a
                while sub_t < b - 1e-13:
                    hh = b - sub_t
                    if split:
                        ev.select = sub_t + 0.5 * hh
                    if land_on_events:
                        ev.J = _state_J(problem, sub_t, state.y, hh)
                        if landed is not None:
                            # the step ended on a located switch: the RK state's gap is only
                            # near zero (either side), so apply the flip instead of re-reading it
                            ev.J[landed[0]] = landed[1]
                            landed = None
                    new = solver.step(ev, sub_t, state, hh)
                    n_steps += 1
                    if not np.all(np.isfinite(new.y)):
                        raise _Diverged(sub_t + hh)
                    t_new = sub_t + hh
                    if land_on_events and problem.contact_names:
                        u_new = problem.gaps(t_new, new.y)
                        J_new = [1.0 if u > 0 else 0.0 for u in u_new]
                        flips = [i for i, (j0, j1) in enumerate(zip(ev.J, J_new)) if j0 != j1]
                        if flips:
                            # land on the earliest switch in this step
                            roots = [(_hermite_gap_root(problem, ev, sub_t, state.y, t_new, new.y, i, n), i)
                                     for i in flips]
                            t_star, i_star = min(roots)
                            if t_star - sub_t > 1e-12 * max(1.0, h):
                                new = solver.step(ev, sub_t, state, t_star - sub_t)
                                n_steps += 1
                                t_new = t_star
                            events.append(_event(t_new, problem.contact_names[i_star],
                                                 "opening" if ev.J[i_star] > 0 else "closing"))
                            landed = (i_star, 0.0 if ev.J[i_star] > 0 else 1.0)
                    state = new
                    sub_t = t_new
                    ts.append(sub_t)
                    ys.append(state.y.copy())
        except ConvergenceError as exc:
            status, message = "failed", f"{exc} (failed at t = {exc.t:.6g} s)"
            break
        except (_Diverged, SingularMassMatrix, OverflowError, ZeroDivisionError, FloatingPointError) as exc:
            t_bad = exc.args[0] if isinstance(exc, _Diverged) else ta
            status, message = "diverged", f"non-finite state or singular mass matrix at t = {t_bad:.6g} s"
            break
        ts[-1] = tb  # the grid is t_n = n h exactly (no accumulated round-off)
        if not land_on_events and problem.contact_names:
            g = problem.gaps(tb, state.y)
            for i, (u0, u1) in enumerate(zip(gaps_prev, g)):
                if (u0 > 0) != (u1 > 0):
                    frac = u0 / (u0 - u1) if u0 != u1 else 1.0
                    events.append(_event(ta + frac * h, problem.contact_names[i],
                                         "opening" if u0 > 0 else "closing", located=False))
            gaps_prev = g
        if problem.stop_names:
            sv = problem.stop_values(tb, state.y)
            hit = [i for i, s in enumerate(sv) if s >= 0]
            if hit:
                status = problem.stop_status[hit[0]]
                message = (f"{problem.stop_names[hit[0]]} at t = {tb:.6g} s (first step point past it); "
                           f"state {problem.describe_state(state.y)}")
                break
        if progress and time.perf_counter() - t_last_print > 1.0:
            progress(tb, t_end)
            t_last_print = time.perf_counter()
    return (np.array(ts), np.array(ys), events, status, message,
            {"n_steps": n_steps, "n_rejected": 0}, None)


def _event(t, contact, kind, located=True):
    return {"t": float(t), "contact": contact, "kind": kind, "located": located}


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
    switched = None  # (contact index, time) of the switch the current segment starts at
    while t < t_end - 1e-14:
        seg_end = next(b for b in edges if b > t + 1e-14)
        ev.select = 0.5 * (t + seg_end)
        ev.J = list(J)
        evs = []
        for i in range(nc):
            if switched is not None and switched[0] == i and switched[1] == t:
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
            res = solver.integrate(ev, t, y, seg_end, evs)
        except (SingularMassMatrix, OverflowError, ZeroDivisionError, FloatingPointError):
            status, message = "diverged", f"singular mass matrix or overflow after t = {t:.6g} s"
            break
        n_steps += res.n_steps
        n_rej += res.n_rejected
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
            if _flip(events, J, problem.contact_names, k, tm):
                status, message = "diverged", _CHATTER
                break
            t, y, switched = tm, ym, (k, tm)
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
                if _flip(events, J, problem.contact_names, k, te):
                    status, message = "diverged", _CHATTER
                    break
                t, y, switched = te, ye, (k, te)
                continue
            s = k - nc
            status = problem.stop_status[s]
            message = f"{problem.stop_names[s]} at t = {te:.6g} s; state {problem.describe_state(ye)}"
            t = te
            break
        t, y = seg_end, res.y[-1]
        if progress:
            progress(t, t_end)
    return (np.array(ts), np.array(ys), events, status, message,
            {"n_steps": n_steps, "n_rejected": n_rej}, dense)


# ---------------------------------------------------------------------------------------------
def _postprocess(problem: Problem, ts, ys):
    """Energies, C and the case outputs at each sample (contacts from the state, laws at t)."""
    n = problem.n
    m = len(ts)
    T = np.empty(m)
    V = np.empty(m)
    Vg = np.empty(m)
    Vs = np.empty(m)
    T2 = np.empty(m)
    outs = np.empty((m, len(problem.output_names)))
    no = len(problem.output_names)
    for k in range(m):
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
        T[k], V[k], Vg[k], Vs[k] = vals[:4]
        outs[k] = vals[4:4 + no]
        v = np.asarray(y[n:2 * n])
        T2[k] = 0.5 * v @ M @ v
    E = checking.energy(T, V)
    ZT, Z = ys[:, 2 * n], ys[:, 2 * n + 1]
    C = checking.checking_function(E, ZT, Z)
    cols = {"T": T, "V": V, "E": E, "Z_T": ZT, "Z": Z, "C": C, "V_g": Vg, "V_s": Vs, "T_rel": T2}
    for j, nm in enumerate(problem.output_names):
        cols[nm] = outs[:, j]
    return cols


def run(case: str | Case, solver: Any = "rk4", h: float | None = None, t_end: float | None = None,
        params: dict | None = None, output_dt: float | None = None, rtol: float | None = None,
        atol: float | None = None, breakpoint_aware: bool = False, land_on_events: bool = False,
        progress=None, form: str = "nielsen", mutate: dict | None = None,
        setup: Setup | None = None, backend: str = "auto") -> Run:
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
    form, mutate : equation form and seeded errors (tests of the oracle).
    setup : a prepared :class:`Setup` (skips building the case).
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
        overrides = {}
        if rtol is not None:
            overrides["rtol"] = rtol
        if atol is not None:
            overrides["atol"] = atol
        slv = make_solver(solver)
        if overrides:
            if not slv.adaptive:
                raise InputError(f"--rtol/--atol apply to adaptive solvers; {slv.name} is fixed-step (use --h)")
            slv = make_solver(slv.spec, **overrides)
    except SettingsError as exc:
        raise InputError(str(exc)) from None
    if setup is None:
        setup = case_obj.setup(params, form=form, mutate=mutate)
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
    if output_dt is not None:
        _check_positive("output_dt", output_dt)
        budget.check_output_grid(output_dt, t_end, problem)
        if not slv.adaptive:
            ratio = output_dt / h
            if abs(ratio - round(ratio)) > 1e-9 * max(1.0, ratio) or round(ratio) < 1:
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

    from .fast import dispatch

    runner = None if slv.adaptive else dispatch.compiled_runner(
        problem, slv, backend, land_on_events, h, t_end,
        np.concatenate([setup.q0, setup.qd0, [0.0, 0.0]]))
    ev = (dispatch.adaptive_evaluator(problem, backend) if slv.adaptive else None) or Evaluator(problem)
    # an adaptive solver builds its dense output only when the output grid or the contacts need it
    # (DOP853's interpolant costs 3 extra RHS evaluations a step): the check for switches inside a
    # step (_missed_switch) evaluates the gaps on it
    ev.dense = output_dt is not None or (bool(problem.contact_names) and MISS_SAMPLES > 0)
    wall0 = time.perf_counter()
    if runner is not None:
        ts, ys, events, status, message, st, dense, ev.n_rhs = runner(setup, h, t_end, breakpoint_aware)
    elif slv.adaptive:
        ts, ys, events, status, message, st, dense = _adaptive_loop(setup, slv, ev, t_end, progress)
    else:
        ts, ys, events, status, message, st, dense = _fixed_step_loop(
            setup, slv, ev, h, t_end, breakpoint_aware, land_on_events, progress)
    wall = time.perf_counter() - wall0
    if runner is not None:
        ev.n_jac = runner.n_jac
    stats = {**st, "n_rhs": ev.n_rhs, "n_jac": ev.n_jac, "wall_s": wall,
             "h": h, "breakpoint_aware": bool(breakpoint_aware), "land_on_events": bool(land_on_events),
             "backend": "python" if runner is None and not hasattr(ev, "jit_s") else "numba"}
    if runner is not None or hasattr(ev, "jit_s"):
        stats.update(jit_s=(runner or ev).jit_s, load_s=(runner or ev).load_s)
    stats.update((runner.last_stats if runner is not None else getattr(slv, "last_stats", {})) or {})
    postprocess = dispatch.postprocessor(problem, runner, _postprocess)

    step_cols = postprocess(problem, ts, ys)
    n = problem.n
    if output_dt is None:
        t_out, y_out, cols = ts, ys, step_cols
    else:
        t_out = np.arange(0.0, ts[-1] + 1e-9 * output_dt, output_dt)
        if slv.adaptive:
            y_out = _dense_eval(dense, t_out, ts, ys)
        else:
            k = int(round(output_dt / h))
            y_out = ys[::k]
            t_out = ts[::k]
        cols = postprocess(problem, t_out, y_out)
    sc = step_cols
    dE = checking.delta_E(sc["C"], sc["E"], sc["Z_T"], sc["Z"])
    dP = checking.delta_P(ts, sc["C"], sc["E"], sc["Z_T"], sc["Z"])
    dK = checking.delta_K(sc["C"], sc["T_rel"], sc["V_s"])
    finite = np.isfinite(sc["C"])
    max_C = float(np.max(np.abs(sc["C"]))) if finite.all() else float("inf")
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
    opened = {e["contact"] for e in events if e["kind"] == "opening"}
    bad = sorted(s.name for s in model.springs if s.gate in opened)
    if not bad:
        return []
    return [f"spring(s) {', '.join(bad)} in V are gated by a contact that opened: their energy jumps "
            f"at the opening and C with it; model them as force elements (add_force_element)"]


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
