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

from string import Template

import numpy as np


#: The scaffolding of every compiled fixed-step loop, written once: the step grid ``t_n = n h``,
#: the breakpoint edges of each step, the sub-step loop, the divergence guard (a non-finite
#: ``ynew``: status 1), recording ``ts``/``ys`` (the last sub-step of a step lands on ``t_n``
#: exactly), the gaps ``G`` and the stop conditions at the step points (status 3) and ``info[0:6]``.
#: A loop fills the ``${...}`` slots (:func:`fixed_step_loop`).
_FIXED_STEP = r'''
@njit(cache=True, error_model='numpy')
def ${name}(y0, h, N, bps, split, ${args}ts, ys, G, info):
    """info <- [n_rec, n_steps, status (0 ok, 1 non-finite, 2 singular, 3 stop${codes}),
    t_bad, stop index, full steps done, ${info_doc}].
    ${doc}"""
    m = y0.shape[0]
    y = y0.copy()
    ynew = np.empty(m)
    status = 0
    t_bad = 0.0
${init}
    g = np.empty(max(N_C, 1))
    sv = np.empty(max(N_S, 1))
    edges = np.empty(bps.shape[0] + 2)
    ts[0] = 0.0
    ys[0, :] = y
    nrec = 1
    if N_C > 0:
        gaps_nb(0.0, y, 0.0, g)
        G[0, :] = g[:N_C]
    nsteps = 0
    stop_i = -1
    kfull = 0
    for k in range(N):
        if status != 0:
            break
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
${step}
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
${commit}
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
${info}
'''

#: length of the common part ``info[0:6]`` (read by :func:`_outcome`)
N_INFO_BASE = 6


def _indent(block: str, k: int) -> str:
    """``block`` (written at indentation 0) indented by ``k`` spaces; a line that is only a
    placeholder (``@RHS@``) stays at column 0: :func:`harness.fast.source.numba_module` indents
    what replaces it."""
    lines = block.strip("\n").splitlines()
    return "\n".join(ln if not ln.strip() or (ln.startswith("@") and ln.endswith("@")) else " " * k + ln
                     for ln in lines)


def fixed_step_loop(name: str, args: str, doc: str, init: str, step: str, commit: str,
                    info: list, codes: str = "") -> str:
    """numba source of one compiled fixed-step loop: :data:`_FIXED_STEP` with its slots filled.

    The slots are written at indentation 0.  Besides their own names they may use the
    scaffolding's: ``m`` (state length), ``y`` (the state), ``ynew``, ``status`` and ``t_bad``, the
    step ``k``, ``ta``, ``tb``, the sub-step ``sub_t``, ``hh`` and its midpoint ``sel_mid`` (where
    the breakpoint-aware split takes the law pieces) and the flag ``split``.

    Parameters
    ----------
    name : the function's name.
    args : its arguments between ``split`` and ``ts``, with a trailing ``", "``.
    doc : the docstring's last part (what the loop integrates, and how).
    init : run once before the first step (allocations, the method's start); may set ``status``.
    step : one sub-step of size ``hh`` from ``(sub_t, y)``: fills ``ynew``, or sets ``status``
        and ``t_bad`` and ``break``s.  A ``@RHS@`` line stays at column 0 (its replacement is
        indented to column 20, one level inside the step's top level).
    commit : after an accepted sub-step, ``y`` already ``ynew``: the method's own state.
    info : ``(description, expression)`` pairs of ``info[6:]``, in order.
    codes : the loop's further status codes, for the docstring (``", 4 Newton failed"``).
    """
    fill = "\n".join(f"    info[{N_INFO_BASE + i}] = {expr}" for i, (_, expr) in enumerate(info))
    return Template(_FIXED_STEP).substitute(
        name=name, args=args, doc=doc, codes=codes, info_doc=", ".join(d for d, _ in info),
        init=_indent(init, 4), step=_indent(step, 16), commit=_indent(commit, 16), info=fill)


_RK4_INIT = """
carry = np.zeros(m)
cnew = np.empty(m)
K = np.empty((4, m))
tmp = np.empty(m)
n_rhs = 0
"""

_RK4_STEP = """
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
    inc = c6 * (((K[0, i] + 2.0 * K[1, i]) + 2.0 * K[2, i]) + K[3, i])
    if comp:
        d = inc - carry[i]
        ynew[i] = y[i] + d
        cnew[i] = (ynew[i] - y[i]) - d
    else:
        ynew[i] = y[i] + inc
"""

_RK4_COMMIT = """
if comp:
    carry[:] = cnew
"""

_RK4_INFO = [("n_rhs", "n_rhs")]

#: numba source of the loops.  ``@RHS@`` is replaced by the model's right-hand side written out in
#: place (stage time ``t``, state ``tmp``, law pieces at ``sel_``, contacts from the state, output
#: ``K[st, :]``, ``bad_`` set on a non-positive pivot) and ``@POST@`` by the post-processing of one
#: sample: writing the kernels in place instead of calling them compiles the large straight-line
#: code once instead of once per calling function (numba links a copy of each callee).
LOOPS = fixed_step_loop(
    "rk4_loop", "comp, ",
    "The stages and the (compensated if ``comp``) update follow solvers/rk4.py operation by operation.",
    _RK4_INIT, _RK4_STEP, _RK4_COMMIT, _RK4_INFO) + r'''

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


def _buffers(problem, h: float, t_end: float, breakpoint_aware: bool, n_info: int):
    """The arguments every loop takes: N, the breakpoints (if aware), the records ts, ys (room for
    every sub-step), the gaps G at the step points and info."""
    n = problem.n
    N = int(round(t_end / h))
    bps = np.array(problem.breakpoints(0.0, N * h + 0.5 * h) if breakpoint_aware else [], float)
    cap = N + len(bps) + 1
    return (N, bps, np.empty(cap), np.empty((cap, 2 * n + 2)),
            np.empty((N + 1, len(problem.contact_names))), np.zeros(n_info))


def _outcome(problem, h: float, ts, ys, G, info):
    """What the scaffolding's ``info[0:6]`` says, as the driver says it: the records cut to length,
    the events, status and message (codes 0-3; the caller words its own), code, t_bad, n_steps."""
    nrec, nsteps, code, t_bad, stop_i, kfull = info[:N_INFO_BASE]
    nrec, kfull, code, stop_i, nsteps = int(nrec), int(kfull), int(code), int(stop_i), int(nsteps)
    ts, ys = ts[:nrec].copy(), ys[:nrec].copy()
    events = events_from_gaps(G, kfull, h, problem.contact_names)
    status, message = "ok", ""
    if code in (1, 2):
        status = "diverged"
        message = f"non-finite state or singular mass matrix at t = {t_bad:.6g} s"
    elif code == 3:
        status = problem.stop_status[stop_i]
        message = (f"{problem.stop_names[stop_i]} at t = {kfull * h:.6g} s (first step point past it); "
                   f"state {problem.describe_state(ys[-1])}")
    return ts, ys, events, status, message, code, float(t_bad), nsteps


def rk4_compiled(mod, problem, y0, h: float, t_end: float, breakpoint_aware: bool,
                 compensated: bool = True):
    """The compiled RK4 loop; returns what ``_fixed_step_loop`` returns, plus ``n_rhs``."""
    N, bps, ts, ys, G, info = _buffers(problem, h, t_end, breakpoint_aware, N_INFO_BASE + len(_RK4_INFO))
    mod.rk4_loop(np.asarray(y0, float), float(h), N, bps, bool(breakpoint_aware), bool(compensated),
                 ts, ys, G, info)
    ts, ys, events, status, message, _, _, nsteps = _outcome(problem, h, ts, ys, G, info)
    return ts, ys, events, status, message, {"n_steps": nsteps, "n_rejected": 0}, None, int(info[6])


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


#: numba source of the generalized-alpha loop (solvers/newmark.py, step by step); appended to the
#: model's numba module together with its ``jac_nb`` kernel (:func:`harness.fast.source.jacobian_kernel`)
_GA_KERNELS = r'''
@njit(cache=True, error_model='numpy')
def ga_singular(A):
    """True if Gaussian elimination with partial pivoting meets an exactly zero pivot (where
    numpy.linalg.solve raises LinAlgError), or the matrix is not finite."""
    n = A.shape[0]
    M = A.copy()
    for j in range(n):
        p = j
        big = abs(M[j, j])
        for i in range(j + 1, n):
            if abs(M[i, j]) > big:
                big = abs(M[i, j])
                p = i
        if big == 0.0 or not np.isfinite(big):
            return True
        if p != j:
            for k in range(n):
                tmp = M[j, k]
                M[j, k] = M[p, k]
                M[p, k] = tmp
        for i in range(j + 1, n):
            l = M[i, j] / M[j, j]
            for k in range(j + 1, n):
                M[i, k] -= l * M[j, k]
    return False


@njit(cache=True, error_model='numpy')
def ga_solve(A, b, x):
    """x <- A^-1 b with LAPACK's gesv (numpy.linalg.solve, as solvers/newmark.py); False if singular."""
    if A.shape[0] == 1:
        if A[0, 0] == 0.0 or not np.isfinite(A[0, 0]):
            return False
        x[0] = b[0] / A[0, 0]
        return True
    if ga_singular(A):
        return False
    x[:] = np.linalg.solve(A, b)
    return True


@njit(cache=True, error_model='numpy')
def ga_eom(t, q, v, sel, J, jfree, yb, E, M, r):
    """M, r at (t, q, v); returns (Z_T0, Z') and leaves the Z_T coefficients in E."""
    n = q.shape[0]
    for i in range(n):
        yb[i] = q[i]
        yb[n + i] = v[i]
    eom_nb(t, yb, sel, J, jfree, E)
    for i in range(n):
        for j in range(n):
            M[i, j] = E[i * n + j]
        r[i] = E[n * n + i]
    return E[n * n + n], E[E.shape[0] - 1]


@njit(cache=True, error_model='numpy')
def ga_accel(t, q, v, sel, J, cnt, yb, E, M, r, qdd):
    """qdd <- q''(t) from M q'' = r (contacts from the state, law pieces at sel; one more
    evaluation in cnt[0]); returns (solved, Z_T', Z'), Z_T' = Z_T0 + (Z_T coefficients) . q''."""
    n = q.shape[0]
    zt, z = ga_eom(t, q, v, sel, J, True, yb, E, M, r)
    cnt[0] += 1
    if not ga_solve(M, r, qdd):
        return False, 0.0, z
    return True, zt + np.dot(E[n * n + n + 1:n * n + 2 * n + 1], qdd), z


@njit(cache=True, error_model='numpy')
def ga_newton(h, ta, sq, q, v, a, a1, q1, v1, J, jfree, am, af, beta, gamma, tol, max_iter, cnt, yb, E,
              Jo, M, r, K, aa, qa, va, Ma, R, mR, da):
    """Newton on the balance at ``ta`` (solvers/newmark.py ``_newton``), operation by operation;
    returns (converged, iterations); q1, v1, a1 are left as the iteration ends them."""
    n = q.shape[0]
    for i in range(n):
        a1[i] = a[i]
    conv = False
    iters = 0
    for it in range(max_iter + 1):
        for i in range(n):
            q1[i] = q[i] + h * v[i] + h * h * ((0.5 - beta) * a[i] + beta * a1[i])
            v1[i] = v[i] + h * ((1.0 - gamma) * a[i] + gamma * a1[i])
            qa[i] = (1.0 - af) * q1[i] + af * q[i]
            va[i] = (1.0 - af) * v1[i] + af * v[i]
            aa[i] = (1.0 - am) * a1[i] + am * a[i]
        ga_eom(ta, qa, va, sq, J, jfree, yb, E, M, r)
        cnt[0] += 1
        fin = True
        nR = 0.0
        nMa = 0.0
        nr = 0.0
        Ma[:] = np.dot(M, aa)
        for i in range(n):
            s = Ma[i]
            R[i] = s - r[i]
            if not np.isfinite(R[i]):
                fin = False
            nR = max(nR, abs(R[i]))
            nMa = max(nMa, abs(s))
            nr = max(nr, abs(r[i]))
        if not fin:
            break
        if it > 0 and nR <= tol * (nMa + nr):
            conv = True
            break
        if it == max_iter:
            break
        for i in range(n):
            yb[i] = qa[i]
            yb[n + i] = va[i]
        jac_nb(ta, yb, aa, sq, J, jfree, Jo)
        cnt[1] += 1
        nn = n * n
        for i in range(n):
            for j in range(n):
                K[i, j] = ((1.0 - am) * Jo[i * n + j] + (1.0 - af) * (
                    beta * h * h * (Jo[3 * nn + i * n + j] - Jo[nn + i * n + j])
                    - gamma * h * Jo[2 * nn + i * n + j]))
            mR[i] = -R[i]
        if not ga_solve(K, mR, da):
            break
        fin = True
        nda = 0.0
        na1 = 0.0
        for i in range(n):
            a1[i] = a1[i] + da[i]
            if not np.isfinite(a1[i]):
                fin = False
            nda = max(nda, abs(da[i]))
            na1 = max(na1, abs(a1[i]))
        iters += 1
        if not fin:
            break
        if nda <= tol * (1.0 + na1):
            conv = True
            for i in range(n):
                q1[i] = q[i] + h * v[i] + h * h * ((0.5 - beta) * a[i] + beta * a1[i])
                v1[i] = v[i] + h * ((1.0 - gamma) * a[i] + gamma * a1[i])
            break
    return conv, iters
'''

_GA_INIT = """
n = N_Q
E = np.empty(n * n + 2 * n + 2)
Jo = np.empty(4 * n * n)
yb = np.empty(m)
M = np.empty((n, n))
r = np.empty(n)
K = np.empty((n, n))
a = np.empty(n)
a1 = np.empty(n)
aa = np.empty(n)
qdd0 = np.empty(n)
qdd1 = np.empty(n)
qdd_prev = np.empty(n)
jerk = np.zeros(n)
q1 = np.empty(n)
v1 = np.empty(n)
qa = np.empty(n)
va = np.empty(n)
Ma = np.empty(n)
R = np.empty(n)
mR = np.empty(n)
da = np.empty(n)
cnt = np.zeros(2, np.int64)
Jt = np.zeros(max(N_C, 1))
n_it = 0
n_ns = 0
h_bad = 0.0
# start: a_0 = q''(t_0) (the driver's mode before the loop: laws at t, contacts from the state)
if not ga_accel(0.0, y[:n], y[n:2 * n], 0.0, Jt, cnt, yb, E, M, r, a)[0]:
    status = 2
for i in range(n):
    qdd_prev[i] = a[i]
h_prev = -1.0
has_prev = False
"""

_GA_STEP = """
q = y[:n]
v = y[n:2 * n]
# true acceleration at the step's start, under the step's mode
ok, rz0, z0 = ga_accel(sub_t, q, v, sel_mid if split else sub_t, Jt, cnt, yb, E, M, r, qdd0)
if not ok:
    status = 2
    t_bad = ta
    break
for i in range(n):
    a[i] += qdd0[i] - qdd_prev[i]
if has_prev and hh != h_prev and am != af:
    for i in range(n):
        a[i] += (am - af) * (hh - h_prev) * jerk[i]
tq = sub_t + (1.0 - af) * hh
sq = sel_mid if split else tq
if N_C > 0:
    # contacts frozen across the Newton iterations (solvers/newmark.py): first the
    # states at the step's start, then once more with those at the balance point
    for i in range(m):
        yb[i] = y[i]
    gaps_nb(sub_t, yb, sel_mid if split else sub_t, g)
    for i in range(N_C):
        Jt[i] = 1.0 if g[i] > 0.0 else 0.0
    iters = 0
    conv = False
    for rep in range(2):
        conv, k_ = ga_newton(hh, tq, sq, q, v, a, a1, q1, v1, Jt, False, am, af, beta,
                             gamma, tol, max_iter, cnt, yb, E, Jo, M, r, K, aa, qa, va,
                             Ma, R, mR, da)
        iters += k_
        if not conv:
            break
        for i in range(n):
            yb[i] = (1.0 - af) * q1[i] + af * q[i]
        gaps_nb(tq, yb, sq, g)
        same = True
        for i in range(N_C):
            je = 1.0 if g[i] > 0.0 else 0.0
            if je != Jt[i]:
                same = False
            Jt[i] = je
        if same:
            break
else:
    conv, iters = ga_newton(hh, tq, sq, q, v, a, a1, q1, v1, Jt, True, am, af, beta,
                            gamma, tol, max_iter, cnt, yb, E, Jo, M, r, K, aa, qa, va,
                            Ma, R, mR, da)
n_it += iters
n_ns += 1
if not conv:
    status = 4
    t_bad = sub_t
    h_bad = hh
    break
t1 = sub_t + hh
ok, rz1, z1 = ga_accel(t1, q1, v1, sel_mid if split else t1, Jt, cnt, yb, E, M, r, qdd1)
if not ok:
    status = 2
    t_bad = ta
    break
for i in range(n):
    ynew[i] = q1[i]
    ynew[n + i] = v1[i]
ynew[2 * n] = y[2 * n] + 0.5 * hh * (rz0 + rz1)
ynew[2 * n + 1] = y[2 * n + 1] + 0.5 * hh * (z0 + z1)
"""

_GA_COMMIT = """
for i in range(n):
    a[i] = a1[i]
    qdd_prev[i] = qdd1[i]
    jerk[i] = (qdd1[i] - qdd0[i]) / hh
h_prev = hh
has_prev = True
"""

_GA_INFO = [("n_rhs", "cnt[0]"), ("n_jac", "cnt[1]"), ("newton iterations", "n_it"),
            ("failed step size", "h_bad"), ("newton steps", "n_ns")]

GA_LOOP = _GA_KERNELS + "\n" + fixed_step_loop(
    "ga_loop", "am, af, beta, gamma, tol, max_iter, ",
    "solvers/newmark.py step by step (Newton at the balance point; Z_T, Z by the trapezoidal rule).",
    _GA_INIT, _GA_STEP, _GA_COMMIT, _GA_INFO, codes=", 4 Newton failed")


def ga_compiled(mod, problem, solver, y0, h: float, t_end: float, breakpoint_aware: bool):
    """The compiled generalized-alpha loop; returns what ``_fixed_step_loop`` returns, plus
    ``n_rhs``, ``n_jac`` and the Newton statistics."""
    N, bps, ts, ys, G, info = _buffers(problem, h, t_end, breakpoint_aware, N_INFO_BASE + len(_GA_INFO))
    c = solver.coef
    mod.ga_loop(np.asarray(y0, float), float(h), N, bps, bool(breakpoint_aware), c.alpha_m, c.alpha_f,
                c.beta, c.gamma, float(solver.settings["tol"]), int(solver.settings["max_iter"]),
                ts, ys, G, info)
    ts, ys, events, status, message, code, t_bad, nsteps = _outcome(problem, h, ts, ys, G, info)
    if code == 4:
        hb = float(info[9])
        status = "failed"
        message = (f"{solver.name}: Newton did not converge in {solver.settings['max_iter']} iterations "
                   f"on the step [{t_bad:.6g}, {t_bad + hb:.6g}] s (h = {hb:.3g} s) "
                   f"(failed at t = {t_bad:.6g} s)")
    newton = {"newton_iterations": int(info[8]), "newton_steps": int(info[10])}
    if newton["newton_steps"]:
        newton["newton_per_step"] = newton["newton_iterations"] / newton["newton_steps"]
    return (ts, ys, events, status, message, {"n_steps": nsteps, "n_rejected": 0}, None,
            int(info[6]), int(info[7]), newton)


def postprocess_python(problem, ts, ys, fallback):
    """``harness.simulate._postprocess`` with the generated one-call-per-sample ``post_at``; a sample
    where it raises (singular mass matrix, overflow) is done by ``fallback`` (the reference)."""
    from .. import checking

    n = problem.n
    no = len(problem.output_names)
    fn = problem._fast["post_at"]
    m = len(ts)
    out = np.empty((m, 4 + no + len(problem.stop_names) + 1))
    yl = np.asarray(ys, float).tolist()
    tl = np.asarray(ts, float).tolist()
    for k in range(m):
        try:
            out[k] = fn(tl[k], yl[k])
        except (ValueError, ZeroDivisionError, OverflowError):
            c = fallback(problem, np.asarray(ts[k:k + 1]), np.asarray(ys[k:k + 1]))
            out[k, :4] = c["T"][0], c["V"][0], c["V_g"][0], c["V_s"][0]
            for j, nm in enumerate(problem.output_names):
                out[k, 4 + j] = c[nm][0]
            out[k, -1] = c["T_rel"][0]
    T, V = out[:, 0].copy(), out[:, 1].copy()
    E = checking.energy(T, V)
    ys = np.asarray(ys)
    ZT, Z = ys[:, 2 * n], ys[:, 2 * n + 1]
    C = checking.checking_function(E, ZT, Z)
    cols = {"T": T, "V": V, "E": E, "Z_T": ZT, "Z": Z, "C": C, "V_g": out[:, 2].copy(),
            "V_s": out[:, 3].copy(), "T_rel": out[:, -1].copy()}
    for j, nm in enumerate(problem.output_names):
        cols[nm] = out[:, 4 + j].copy()
    return cols
