"""Compiled fixed-step time loops (numba) with the semantics of the interpreted driver.

:func:`harness.simulate._fixed_step_loop` is the reference: the step grid ``t_n = n h``, the
breakpoint-aware split (sub-steps ending on each law breakpoint, law pieces from the sub-step's
midpoint), the plain convention (each stage's law pieces and contact states from its own time and
state), the divergence guard, contact switches recorded between step points (linear interpolation of
the gaps of neighbouring step points) and stop conditions tested at the step points.  The compiled
loop records every (sub)step, the gaps and the stop values at the step points; the events, status
and message are then derived here exactly as the driver does.  ``land_on_events`` stays interpreted.

The loop text is appended to the model's generated numba module (:mod:`harness.fast.source`), so
that the loop calls the model's kernels directly and both are compiled and cached together.
"""
from __future__ import annotations

import numpy as np

#: numba source of the loops.  ``@RHS@`` is replaced by the model's right-hand side written out in
#: place (stage time ``t``, state ``tmp``, law pieces at ``sel_``, contacts from the state, output
#: ``K[st, :]``, ``bad_`` set on a non-positive pivot) and ``@POST@`` by the post-processing of one
#: sample: writing the kernels in place instead of calling them compiles the large straight-line
#: code once instead of once per calling function (numba links a copy of each callee).
LOOPS = r'''
@njit(cache=True, error_model='numpy')
def rk4_loop(y0, h, N, bps, split, ts, ys, G, info):
    """info <- [n_rec, n_steps, status (0 ok, 1 non-finite, 2 singular, 3 stop), t_bad, stop index,
    full steps done, n_rhs].  The stages follow solvers/rk4.py operation by operation."""
    m = y0.shape[0]
    y = y0.copy()
    ynew = np.empty(m)
    K = np.empty((4, m))
    tmp = np.empty(m)
    g = np.empty(max(N_C, 1))
    sv = np.empty(max(N_S, 1))
    n_rhs = 0
    edges = np.empty(bps.shape[0] + 2)
    ts[0] = 0.0
    ys[0, :] = y
    nrec = 1
    if N_C > 0:
        gaps_nb(0.0, y, 0.0, g)
        G[0, :] = g[:N_C]
    nsteps = 0
    status = 0
    t_bad = 0.0
    stop_i = -1
    kfull = 0
    for k in range(N):
        ta = k * h
        tb = (k + 1) * h
        ne = 0
        edges[ne] = ta
        ne += 1
        for j in range(bps.shape[0]):
            bp = bps[j]
            if ta + 1e-12 < bp and bp < tb - 1e-12:
                edges[ne] = bp
                ne += 1
        edges[ne] = tb
        ne += 1
        for e in range(ne - 1):
            ea = edges[e]
            eb = edges[e + 1]
            sub_t = ea
            while sub_t < eb - 1e-13:
                hh = eb - sub_t
                sel_mid = sub_t + 0.5 * hh
                bad_ = False
                for st in range(4):
                    if st == 0:
                        t = sub_t
                        for i in range(m):
                            tmp[i] = y[i]
                    else:
                        cst = hh if st == 3 else 0.5 * hh
                        t = sub_t + cst
                        for i in range(m):
                            tmp[i] = y[i] + cst * K[st - 1, i]
                    sel_ = sel_mid if split else t
                    n_rhs += 1
@RHS@
                    if bad_:
                        break
                if bad_:
                    status = 2
                    t_bad = ta
                    break
                c6 = hh / 6.0
                for i in range(m):
                    ynew[i] = y[i] + c6 * (((K[0, i] + 2.0 * K[1, i]) + 2.0 * K[2, i]) + K[3, i])
                nsteps += 1
                fin = True
                for i in range(m):
                    if not np.isfinite(ynew[i]):
                        fin = False
                if not fin:
                    status = 1
                    t_bad = sub_t + hh
                    break
                y[:] = ynew
                sub_t = sub_t + hh
                ts[nrec] = sub_t
                ys[nrec, :] = y
                nrec += 1
            if status != 0:
                break
        if status != 0:
            break
        ts[nrec - 1] = tb
        kfull = k + 1
        if N_C > 0:
            gaps_nb(tb, y, tb, g)
            G[k + 1, :] = g[:N_C]
        if N_S > 0:
            stops_nb(tb, y, tb, sv)
            hit = -1
            for i in range(N_S):
                if sv[i] >= 0 and hit < 0:
                    hit = i
            if hit >= 0:
                status = 3
                stop_i = hit
                break
    info[0] = nrec
    info[1] = nsteps
    info[2] = status
    info[3] = t_bad
    info[4] = stop_i
    info[5] = kfull
    info[6] = n_rhs


@njit(cache=True, error_model='numpy')
def post_all(ts, ys, out):
    """Per sample: T, V, V_g, V_s, outputs, stops, T_rel (laws at t, contacts from the state)."""
    for k in range(ts.shape[0]):
        t = ts[k]
        sel_ = t
        yk = ys[k]
@POST@
'''


def events_from_gaps(G: np.ndarray, kfull: int, h: float, contact_names) -> list:
    """Contact switches between step points, as the interpreted plain driver records them."""
    from ..simulate import _event

    events = []
    if G.shape[1] == 0 or kfull == 0:
        return events
    g0, g1 = G[:kfull], G[1:kfull + 1]
    flip = (g0 > 0) != (g1 > 0)
    for k, i in zip(*np.nonzero(flip)):
        u0, u1 = float(g0[k, i]), float(g1[k, i])
        frac = u0 / (u0 - u1) if u0 != u1 else 1.0
        events.append(_event(k * h + frac * h, contact_names[i],
                             "opening" if u0 > 0 else "closing", located=False))
    return events


def rk4_compiled(mod, problem, y0, h: float, t_end: float, breakpoint_aware: bool):
    """The compiled RK4 loop; returns what ``_fixed_step_loop`` returns, plus ``n_rhs``."""
    n = problem.n
    N = int(round(t_end / h))
    bps = np.array(problem.breakpoints(0.0, N * h + 0.5 * h) if breakpoint_aware else [], float)
    cap = N + len(bps) + 1
    ts = np.empty(cap)
    ys = np.empty((cap, 2 * n + 2))
    nc = len(problem.contact_names)
    G = np.empty((N + 1, nc))
    info = np.zeros(7)
    mod.rk4_loop(np.asarray(y0, float), float(h), N, bps, bool(breakpoint_aware), ts, ys, G, info)
    nrec, nsteps, code, t_bad, stop_i, kfull, n_rhs = info
    nrec, kfull, code, stop_i = int(nrec), int(kfull), int(code), int(stop_i)
    ts, ys = ts[:nrec].copy(), ys[:nrec].copy()
    events = events_from_gaps(G, kfull, h, problem.contact_names)
    status, message = "ok", ""
    if code in (1, 2):
        status = "diverged"
        message = f"non-finite state or singular mass matrix at t = {t_bad:.6g} s"
    elif code == 3:
        status = problem.stop_status[stop_i]
        message = f"{problem.stop_names[stop_i]} at t = {kfull * h:.6g} s (first step point past it)"
    return ts, ys, events, status, message, {"n_steps": int(nsteps), "n_rejected": 0}, None, int(n_rhs)


def postprocess_compiled(mod, problem, ts, ys):
    """``harness.simulate._postprocess`` with the compiled per-sample kernel."""
    from .. import checking

    n = problem.n
    no = len(problem.output_names)
    ns = len(problem.stop_names)
    m = len(ts)
    out = np.empty((m, 4 + no + ns + 1))
    if m:
        mod.post_all(np.ascontiguousarray(ts, float), np.ascontiguousarray(ys, float), out)
    T, V, Vg, Vs = out[:, 0], out[:, 1], out[:, 2], out[:, 3]
    E = checking.energy(T, V)
    ZT, Z = ys[:, 2 * n], ys[:, 2 * n + 1]
    C = checking.checking_function(E, ZT, Z)
    cols = {"T": T.copy(), "V": V.copy(), "E": E, "Z_T": ZT, "Z": Z, "C": C, "V_g": Vg.copy(),
            "V_s": Vs.copy(), "T_rel": out[:, -1].copy()}
    for j, nm in enumerate(problem.output_names):
        cols[nm] = out[:, 4 + j].copy()
    return cols
