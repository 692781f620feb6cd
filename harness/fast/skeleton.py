"""The fixed-step time loop, written once for both backends; a method enters it as its step kernel.

:func:`make_loop` builds the loop from a method's kernel functions (:class:`solvers.base.StepKernel`)
and the model's functions in kernel form.  The interpreted backend calls the result as it is; the
compiled one (:mod:`harness.fast.compiled`) jits the same closures and inlines them into an entry
point of the model's numba module.  What the loop owns:

* the step grid ``t_n = n h`` (the last sub-step of a step lands on ``t_n`` exactly);
* the breakpoint split (``split``): sub-steps end on each law breakpoint inside a step, the law
  pieces taken at the sub-step's midpoint; without it every evaluation takes the pieces at its own
  time (the plain convention);
* ``land``: the contact states are frozen for each sub-step from its start (a gap at zero takes the
  side it moves to), and a step in which a gap changes sign is retaken so that it ends on the zero
  (found on the cubic Hermite interpolant of the step), where the state is flipped;
* the divergence guard (a non-finite state), recording every (sub)step, the gaps and the stop
  conditions at the step points.

Arrays are copied element by element, never by slice assignment (``y[:] = ynew``): numba compiles
each slice assignment through its broadcasting machinery, about half a second of JIT a site.

The Python side (:func:`outcome`) turns the records into what the driver reports: events (switches
between step points from the linear interpolation of the gaps, or the located ones), status and
message, the counts.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

#: information the loop returns: records, steps, status, t_bad, stop index, full steps, h_bad, events
INFO = ("n_rec", "n_steps", "status", "t_bad", "stop_index", "k_full", "h_bad", "n_events", "at_start")
#: status codes besides the kernel's (0 ok, 2 singular, 4 and up: the kernel's failures)
NON_FINITE, SINGULAR, STOPPED, FULL = 1, 2, 3, -1
#: bisection steps of a landing root, and its resolution relative to the step's end time
ROOT_ITERS, ROOT_TOL = 100, 1e-14


def _no_tick(t):
    return 0


def make_loop(kernel_fns, fns, jit, tick=_no_tick, land=False):
    """The loop ``loop(y0, h, N, bps, split, par, stats, ts, ys, G, EV, info)``.

    ``kernel_fns``: the method's ``(alloc, start, step, commit)``; ``fns``: the model's functions
    (``gaps``, ``stops``, sizes, work vectors); ``jit``: the decorator of the loop's helpers
    (identity when interpreted); ``tick(t)`` is called at every step point (e.g. a progress
    report); ``land``: land on contact switches (a constant of the loop, so that the compiled plain
    loop has no branch on the contact mode inside the inlined right-hand side, for which LLVM would
    duplicate the stages).

    Arguments: the initial state ``y0``, step ``h`` [s], ``N`` steps, the breakpoints ``bps`` (cut
    at if ``split``; ``land`` needs it), the kernel's ``par`` and ``stats``; records ``ts``, ``ys``
    (room for every sub-step), ``G`` (gaps at the step points, ``N + 1`` rows), ``EV`` (located
    events: time, contact, 1 opening / 0 closing) and ``info`` (:data:`INFO`).
    """
    alloc, start, step, commit = kernel_fns
    gaps, stops, zeros, copy = fns.gaps, fns.stops, fns.zeros, fns.copy
    tick = jit(tick)
    n, m, nc, ns = fns.n, fns.m, fns.nc, fns.ns

    @jit
    def finite(x):
        for i in range(len(x)):
            if not math.isfinite(x[i]):
                return False
        return True

    @jit
    def state_J(t, y, h, J, g, ya):
        """Contact states at the start of a step; a gap at zero (just landed) takes the side it
        moves to (the gap a millionth of the step ahead)."""
        gaps(t, y, t, g)
        for i in range(m):
            ya[i] = y[i]
        for i in range(n):
            ya[i] += 1e-6 * h * ya[n + i]
        u2 = zeros(max(nc, 1))
        gaps(t + 1e-6 * h, ya, t + 1e-6 * h, u2)
        for i in range(nc):
            if abs(g[i]) < 1e-13:
                J[i] = 1.0 if u2[i] > g[i] else 0.0
            else:
                J[i] = 1.0 if g[i] > 0 else 0.0

    @jit
    def hermite_root(t0, y0, t1, y1, idx, sel, g, yh):
        """Time in (t0, t1) where gap ``idx`` crosses zero, on the cubic Hermite interpolant of q
        (law pieces at ``sel``)."""
        h = t1 - t0
        for i in range(m):
            yh[i] = 0.0
        lo = t0
        hi = t1
        g0 = 0.0
        for it in range(ROOT_ITERS + 1):
            s = t0 if it == 0 else 0.5 * (lo + hi)
            th = (s - t0) / h
            h00 = 2 * th**3 - 3 * th**2 + 1
            h10 = th**3 - 2 * th**2 + th
            h01 = -2 * th**3 + 3 * th**2
            h11 = th**3 - th**2
            for i in range(n):
                yh[i] = h00 * y0[i] + h10 * h * y0[n + i] + h01 * y1[i] + h11 * h * y1[n + i]
            gaps(s, yh, sel, g)
            if it == 0:
                g0 = g[idx]
                continue
            if (g[idx] > 0) == (g0 > 0):
                lo = s
            else:
                hi = s
            if hi - lo < ROOT_TOL * max(1.0, abs(t1)):
                break
        return hi

    def loop(y0, h, N, bps, split, par, stats, ts, ys, G, EV, info):
        cap = ts.shape[0]
        y = copy(y0)
        ynew = zeros(m)
        g = zeros(max(nc, 1))
        gw = zeros(max(nc, 1))
        sv = zeros(max(ns, 1))
        ya = zeros(m)
        J = zeros(max(nc, 1))
        edges = zeros(bps.shape[0] + 2)
        ws = alloc(y0, par)
        status = 0
        t_bad = 0.0
        h_bad = 0.0
        at_start = 0
        ts[0] = 0.0
        for i in range(m):
            ys[0, i] = y[i]
        nrec = 1
        nev = 0
        nsteps = 0
        stop_i = -1
        kfull = 0
        landed = -1
        landed_J = 0.0
        code = start(ws, 0.0, y, par, stats)
        if code != 0:
            status = code
            at_start = 1
        elif nc > 0:
            gaps(0.0, y, 0.0, g)
            for i in range(nc):
                G[0, i] = g[i]
        for k in range(N):
            if status != 0:
                break
            ta = k * h
            tb = (k + 1) * h
            ne = 0
            edges[ne] = ta
            ne += 1
            if split:
                for j in range(bps.shape[0]):
                    bp = bps[j]
                    if ta + 1e-12 < bp and bp < tb - 1e-12:
                        edges[ne] = float(bp)
                        ne += 1
            edges[ne] = tb
            ne += 1
            for e in range(ne - 1):
                eb = edges[e + 1]
                sub_t = edges[e]
                while sub_t < eb - 1e-13:
                    hh = eb - sub_t
                    sel = sub_t + 0.5 * hh
                    jfree = not (land and nc > 0)
                    if land and nc > 0:
                        state_J(sub_t, y, hh, J, g, ya)
                        if landed >= 0:
                            # the step ended on a located switch: the state's gap is only near
                            # zero (either side), so apply the flip instead of re-reading it
                            J[landed] = landed_J
                            landed = -1
                    hs = hh
                    t_new = sub_t + hh
                    cut = False
                    i_star = -1
                    while True:  # one call of the kernel's step; retaken once to land on a switch
                        code = step(ws, par, stats, sub_t, y, hs, sel, split, J, jfree, ynew)
                        if code != 0:
                            break
                        nsteps += 1
                        if cut:
                            break
                        if not finite(ynew):
                            code = NON_FINITE
                            break
                        if not (land and nc > 0):
                            break
                        gaps(t_new, ynew, t_new, gw)
                        t_star = 0.0
                        for i in range(nc):
                            if (1.0 if gw[i] > 0 else 0.0) != J[i]:
                                r = hermite_root(sub_t, y, t_new, ynew, i, sel, g, ya)
                                if i_star < 0 or r < t_star:
                                    t_star = r
                                    i_star = i
                        if i_star < 0 or not (t_star - sub_t > 1e-12 * max(1.0, h)):
                            break
                        hs = t_star - sub_t
                        t_new = t_star
                        cut = True
                    if code != 0:
                        status = code
                        t_bad = sub_t + hh if code == NON_FINITE else (ta if code == SINGULAR else sub_t)
                        h_bad = hs
                        break
                    if i_star >= 0:
                        if nev >= EV.shape[0] or nrec >= cap:
                            status = FULL
                            break
                        EV[nev, 0] = t_new
                        EV[nev, 1] = i_star
                        EV[nev, 2] = 1.0 if J[i_star] > 0 else 0.0
                        nev += 1
                        landed = i_star
                        landed_J = 0.0 if J[i_star] > 0 else 1.0
                    if nrec >= cap:
                        status = FULL
                        break
                    for i in range(m):
                        y[i] = ynew[i]
                    commit(ws, par, y, hs)
                    sub_t = t_new
                    ts[nrec] = sub_t
                    for i in range(m):
                        ys[nrec, i] = y[i]
                    nrec += 1
                if status != 0:
                    break
            if status != 0:
                break
            ts[nrec - 1] = tb  # the grid is t_n = n h exactly (no accumulated round-off)
            kfull = k + 1
            tick(tb)
            if nc > 0:
                gaps(tb, y, tb, g)
                for i in range(nc):
                    G[k + 1, i] = g[i]
            if ns > 0:
                stops(tb, y, tb, sv)
                for i in range(ns):
                    if sv[i] >= 0:
                        status = STOPPED
                        stop_i = i
                        break
                if status != 0:
                    break
        info[0] = nrec
        info[1] = nsteps
        info[2] = status
        info[3] = t_bad
        info[4] = stop_i
        info[5] = kfull
        info[6] = h_bad
        info[7] = nev
        info[8] = at_start

    return loop


def buffers(problem, h: float, t_end: float, split: bool, land: bool, extra: int = 0):
    """The loop's arguments besides the method's: ``N``, the breakpoints (if used), the records
    ``ts, ys`` (room for every sub-step, and ``extra`` more), ``G``, ``EV`` and ``info``."""
    n = problem.n
    N = int(round(t_end / h))
    bps = np.array(problem.breakpoints(0.0, N * h + 0.5 * h) if (split or land) else [], float)
    cap = N + len(bps) + 1 + (N + extra if land else 0)
    return (N, bps, np.empty(cap), np.empty((cap, 2 * n + 2)),
            np.empty((N + 1, len(problem.contact_names))), np.empty((cap if land else 0, 3)),
            np.zeros(len(INFO)))


def switch_event(t, contact, kind, located=True):
    return {"t": float(t), "contact": contact, "kind": kind, "located": located}


def events_from_gaps(G: np.ndarray, kfull: int, h: float, contact_names) -> list:
    """Contact switches between step points: where a gap changes sign from one step point to the
    next, at the zero of the linear interpolation of the two gaps (not located)."""
    events = []
    if G.shape[1] == 0 or kfull == 0:
        return events
    g0, g1 = G[:kfull], G[1:kfull + 1]
    flip = (g0 > 0) != (g1 > 0)
    for k, i in zip(*np.nonzero(flip)):
        u0, u1 = float(g0[k, i]), float(g1[k, i])
        frac = u0 / (u0 - u1) if u0 != u1 else 1.0
        events.append(switch_event(k * h + frac * h, contact_names[i],
                             "opening" if u0 > 0 else "closing", located=False))
    return events


def outcome(problem, h: float, land: bool, ts, ys, G, EV, info, failure):
    """What the driver reports of a finished loop: ``(ts, ys, events, status, message, n_steps)``.

    ``failure(code, t, h)``: the :class:`solvers.errors.ConvergenceError` of a kernel code >= 4."""
    d = dict(zip(INFO, info))
    nrec, code, kfull, nev = int(d["n_rec"]), int(d["status"]), int(d["k_full"]), int(d["n_events"])
    t_bad, h_bad = float(d["t_bad"]), float(d["h_bad"])
    ts, ys = ts[:nrec].copy(), ys[:nrec].copy()
    names = problem.contact_names
    if land:
        events = [switch_event(EV[k, 0], names[int(EV[k, 1])], "opening" if EV[k, 2] > 0 else "closing")
                  for k in range(nev)]
    else:
        events = events_from_gaps(G, kfull, h, names)
    status, message = "ok", ""
    if code and d["at_start"]:
        status, message = "diverged", "singular mass matrix or overflow at t = 0 s"
    elif code in (NON_FINITE, SINGULAR):
        status = "diverged"
        message = f"non-finite state or singular mass matrix at t = {t_bad:.6g} s"
    elif code == STOPPED:
        stop_i = int(d["stop_index"])
        status = problem.stop_status[stop_i]
        message = (f"{problem.stop_names[stop_i]} at t = {kfull * h:.6g} s (first step point past it); "
                   f"state {problem.describe_state(ys[-1])}")
    elif code >= 4:
        exc = failure(code, t_bad, h_bad)
        status, message = "failed", f"{exc} (failed at t = {exc.t:.6g} s)"
    return ts, ys, events, status, message, int(d["n_steps"])


@dataclass
class LoopResult:
    """What a time loop returns: the step times ``t`` [s] and states ``y = [q, q', Z_T, Z]`` at
    them, the contact ``events``, the ``status`` and its ``message``, the counts (``stats``) and,
    for an adaptive solver, the ``dense`` output (a list of ``(t0, t1, y(t))`` pieces)."""

    t: np.ndarray
    y: np.ndarray
    events: list
    status: str
    message: str
    stats: dict
    dense: list | None = None



def run_loop(problem, loop, kernel, par, y0, h: float, t_end: float, split: bool, land: bool,
             failure) -> LoopResult:
    """Run ``loop`` (:func:`make_loop`, interpreted or compiled) over ``[0, round(t_end/h) h]``;
    ``stats`` holds ``n_steps`` and the kernel's named counts."""
    extra = 0
    while True:
        N, bps, ts, ys, G, EV, info = buffers(problem, h, t_end, split, land, extra)
        stats = np.zeros(len(kernel.stats))
        loop(np.asarray(y0, float), float(h), N, bps, bool(split or land), par, stats, ts, ys, G, EV, info)
        if int(info[2]) != FULL:
            break
        extra = 2 * (extra + N + 1)  # landed sub-steps beyond the first estimate: more room, again
    *out, n_steps = outcome(problem, h, land, ts, ys, G, EV, info, failure)
    return LoopResult(*out, {"n_steps": n_steps, **dict(zip(kernel.stats, (float(s) for s in stats)))})
