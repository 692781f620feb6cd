"""The Newmark family: one generalized-alpha step, with Newmark, HHT-alpha and generalized-alpha presets.

The scheme (Chung & Hulbert 1993, their convention) for ``M(q,t) q'' = r(q, q', t)``, step ``h``:

* ``q_{n+1} = q_n + h v_n + h^2 ((1/2 - beta) a_n + beta a_{n+1})``
* ``v_{n+1} = v_n + h ((1 - gamma) a_n + gamma a_{n+1})``
* ``M(q_af, t_af) a_am = r(q_af, v_af, t_af)``, with ``x_af = (1 - alpha_f) x_{n+1} + alpha_f x_n``
  (``q``, ``v`` and ``t``) and ``a_am = (1 - alpha_m) a_{n+1} + alpha_m a_n``.

The whole balance, inertia included, is evaluated at the scheme's intermediate time ``t_af``: with a
time-varying mass matrix, weighting ``M(t_{n+1}) a_{n+1}`` and ``M(t_n) a_n`` separately would make
the scheme first order.  ``a_n`` is the *algorithmic* acceleration: it is carried as state
(``StepState.extra['a']``), never re-derived from the equations of motion (that would also make HHT and
generalized-alpha first order whenever ``alpha_m != alpha_f``); it approximates
``q''(t_n + (alpha_m - alpha_f) h)`` to O(h^2).  The initial ``a_0`` is ``q''(t_0)`` from the equations
of motion.

Presets (methods as data, :data:`PRESETS`), in Chung & Hulbert's convention (some codes write
``alpha -> 1 - alpha``):

==================  =========================  ===========  ==============================
name                alpha_m                    alpha_f      beta, gamma
==================  =========================  ===========  ==============================
``newmark``         0                          0            settings (default 1/4, 1/2)
``newmark-avg``     0                          0            1/4, 1/2 (trapezoidal rule)
``newmark-linear``  0                          0            1/6, 1/2
``newmark-damped``  0                          0            ``(gamma + 1/2)^2 / 4``, ``gamma`` > 1/2
``hht``             0                          ``-alpha``   ``(1 - alpha)^2 / 4``, ``1/2 - alpha``
``genalpha``        ``(2 rho - 1)/(rho + 1)``  ``rho/(rho + 1)``   ``(1 - am + af)^2/4``, ``1/2 - am + af``
==================  =========================  ===========  ==============================

Newton's method on ``a_{n+1}`` uses the problem's analytic Jacobians ``(M, dr/dq, dr/dq', d(M a)/dq)``:
``K = (1 - alpha_m) M + (1 - alpha_f) (beta h^2 (d(M a)/dq - dr/dq) - gamma h dr/dq')`` (``M`` the
residual's own mass matrix).
It stops when ``|da|_inf <= tol (1 + |a|_inf)`` [m/s^2, rad/s^2] or, from the second iteration, when the
residual ``|M a - r|_inf <= tol (|M a|_inf + |r|_inf)`` [N]; after ``max_iter`` iterations it raises
:class:`solvers.base.ConvergenceError` (the driver reports status ``failed`` with the time).

``Z_T`` and ``Z`` (paper eqs. 3, 4) are integrated by the trapezoidal rule on the step, with the rates
``Z_T' = Z_T0 + (Z_T coefficients) . q''`` and ``Z'`` at the true accelerations ``q'' = M^{-1} r`` of
both step ends (second order, as the schemes; ``newmark-damped`` is first order anyway).

Contacts are frozen across the Newton iterations (a gated damper makes the residual jump, so iterates
that switch a contact back and forth need not converge): first the states at the step's start, then,
if the converged balance point lies on the other side, once more with the states found there.

The step is one kernel (:func:`alpha_kernel`, rule 7 of :mod:`solvers.base`): the interpreted and
the compiled backend run the same code.

Driver interplay (cut steps, changed law pieces or contacts): the start of every step evaluates the
true acceleration under the evaluator's *current* mode; if it differs from the one the previous step
ended with (a jump of ``m'`` or ``p''`` at a breakpoint, a gated damper at a contact switch), the
carried ``a_n`` is shifted by the jump, so that it stays the algorithmic acceleration of the new piece.
When the step size changes (a cut), ``a_n`` is moved by ``(alpha_m - alpha_f) (h_new - h_old) q'''``
(``q'''`` from the previous step), keeping ``a_n ~ q''(t_n + (alpha_m - alpha_f) h)``.

References
----------
N. M. Newmark (1959); H. M. Hilber, T. J. R. Hughes, R. L. Taylor (1977); J. Chung, G. M. Hulbert,
J. Appl. Mech. 60 (1993) 371-375; M. Arnold, O. Bruls, Multibody Syst. Dyn. 18 (2007) 185-202.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .base import (ConvergenceError, KernelSolver, Param, StepKernel, in_range, positive,
                   register)


@dataclass(frozen=True)
class AlphaCoefficients:
    """The four numbers of a generalized-alpha scheme (Chung-Hulbert convention)."""

    alpha_m: float
    alpha_f: float
    beta: float
    gamma: float


def newmark_coefficients(beta, gamma):
    return AlphaCoefficients(0.0, 0.0, beta, gamma)


def damped_newmark_coefficients(gamma):
    return AlphaCoefficients(0.0, 0.0, (gamma + 0.5) ** 2 / 4.0, gamma)


def hht_coefficients(alpha):
    """HHT-alpha, Hilber's ``alpha in [-1/3, 0]``: ``alpha_f = -alpha``, ``alpha_m = 0``."""
    return AlphaCoefficients(0.0, -alpha, (1.0 - alpha) ** 2 / 4.0, 0.5 - alpha)


def genalpha_coefficients(rho_inf):
    """Chung & Hulbert's optimal parameters for the spectral radius at infinity ``rho_inf``."""
    am = (2.0 * rho_inf - 1.0) / (rho_inf + 1.0)
    af = rho_inf / (rho_inf + 1.0)
    return AlphaCoefficients(am, af, 0.25 * (1.0 - am + af) ** 2, 0.5 - am + af)


#: preset name -> (coefficients from the settings, declared order, description)
PRESETS = {
    "newmark": (lambda s: newmark_coefficients(s["beta"], s["gamma"]), 2,
                "Newmark beta-gamma (settings beta, gamma; order 2 iff gamma = 1/2)"),
    "newmark-avg": (lambda s: newmark_coefficients(0.25, 0.5), 2,
                    "Newmark average acceleration (beta=1/4, gamma=1/2), no algorithmic damping"),
    "newmark-linear": (lambda s: newmark_coefficients(1.0 / 6.0, 0.5), 2,
                       "Newmark linear acceleration (beta=1/6, gamma=1/2), stable for w h < 2 sqrt(3)"),
    "newmark-damped": (lambda s: damped_newmark_coefficients(s["gamma"]), 1,
                       "Newmark with gamma > 1/2, beta = (gamma + 1/2)^2/4: damped, first order"),
    "hht": (lambda s: hht_coefficients(s["alpha"]), 2,
            "HHT-alpha (Hilber-Hughes-Taylor), alpha in [-1/3, 0]"),
    "genalpha": (lambda s: genalpha_coefficients(s["rho_inf"]), 2,
                 "generalized-alpha (Chung-Hulbert 1993), rho_inf in [0, 1]"),
}

_NEWTON = {"tol": Param(1e-10, positive, "Newton tolerance (relative, see module docstring)"),
           "max_iter": Param(20, lambda v: None if v >= 1 else "must be >= 1",
                             "Newton iteration cap per step", kind=int)}

#: the work state's carried part: a_n, the true q'' at t_n, its rate, [h_prev, has h_prev, has q''_n]
_A, _QDD, _JERK, _HIST = 0, 1, 2, 3


def alpha_kernel(fns, jit):
    """The generalized-alpha step (:class:`solvers.base.StepKernel`), Newton and frozen contacts
    included; ``par = [alpha_m, alpha_f, beta, gamma, tol, max_iter]``; stats ``n_rhs`` (evaluations
    of M, r), ``n_jac``, Newton iterations and Newton steps."""
    eom, jac, gaps, solve, z = fns.eom, fns.jac, fns.gaps, fns.solve, fns.zeros
    n, nc, m = fns.n, fns.nc, fns.m
    nn = n * n
    ne = nn + 2 * n + 2

    def alloc(y0, par):
        # M and K are numpy arrays (matrix product, solve); the rest work vectors
        return (z(n), z(n), z(n), z(3), z(n), z(n), z(n), z(n), z(max(nc, 1)), z(max(nc, 1)), z(m),
                z(ne), z(4 * nn), np.zeros((n, n)), z(n), np.zeros((n, n)), z(n), z(n), z(n), z(n),
                z(n), z(n), z(n), z(n), z(n))

    @jit
    def flag(x):
        """``x != 0`` as a run-time bool: compiled, a literal ``True``/``False`` argument is a type
        of its own (floats have none), and the helper taking it would be compiled once more."""
        return x != 0.0

    # The helpers take the arrays they use, not the work-state tuple: compiled, every array taken
    # out of a tuple passed to a called function costs a reference-count pair (atomic) a use.
    @jit
    def mass_rhs(t, q, v, sel, J, jfree, yb, E, M, r):
        """M, r at (t, q, v) into ``M``, ``r``; returns (Z_T0, Z'), the Z_T coefficients in E."""
        for i in range(n):
            yb[i] = q[i]
            yb[n + i] = v[i]
        eom(t, yb, sel, J, jfree, E)
        for i in range(n):
            for j in range(n):
                M[i, j] = E[i * n + j]
            r[i] = E[nn + i]
        return E[nn + n], E[ne - 1]

    @jit
    def accel(t, q, v, sel, J, jfree, stats, yb, E, M, r, qdd):
        """qdd <- q''(t) from M q'' = r; returns (solved, Z_T', Z')."""
        zt, z = mass_rhs(t, q, v, sel, J, jfree, yb, E, M, r)
        stats[0] += 1.0
        if not solve(M, r, qdd):
            return False, 0.0, z
        return True, zt + np.dot(E[nn + n + 1:nn + 2 * n + 1], qdd), z

    @jit
    def newton(h, ta, sq, q, v, a, J, jfree, par, stats, a1, yb, E, Jo, M, r, K, aa, qa, va, q1,
               v1, Ma, R, mR, da):
        """Newton on the balance at ``ta`` from ``a``: returns (converged, iterations) and leaves
        a_{n+1} in ``a1``, q_{n+1} in ``q1``, v_{n+1} in ``v1`` as the iteration ends them."""
        am, af, beta, gamma, tol, max_iter = par[0], par[1], par[2], par[3], par[4], int(par[5])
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
            mass_rhs(ta, qa, va, sq, J, jfree, yb, E, M, r)
            stats[0] += 1.0
            Maa = M @ aa
            for i in range(n):
                Ma[i] = Maa[i]
            fin = True
            nR = 0.0
            nMa = 0.0
            nr = 0.0
            for i in range(n):
                R[i] = Ma[i] - r[i]
                if not math.isfinite(R[i]):
                    fin = False
                nR = max(nR, abs(R[i]))
                nMa = max(nMa, abs(Ma[i]))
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
            jac(ta, yb, aa, sq, J, jfree, Jo)
            stats[1] += 1.0
            for i in range(n):
                for j in range(n):
                    K[i, j] = ((1.0 - am) * M[i, j] + (1.0 - af) * (
                        beta * h * h * (Jo[3 * nn + i * n + j] - Jo[nn + i * n + j])
                        - gamma * h * Jo[2 * nn + i * n + j]))
                mR[i] = -R[i]
            if not solve(K, mR, da):
                break
            fin = True
            nda = 0.0
            na1 = 0.0
            for i in range(n):
                a1[i] = a1[i] + da[i]
                if not math.isfinite(a1[i]):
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

    def start(ws, t0, y0, par, stats):
        """a_0 = q''(t_0) from the equations of motion (laws at t_0, contacts from the state)."""
        ok, _, _ = accel(t0, y0[:n], y0[n:2 * n], t0, ws[8], flag(1.0), stats, ws[10], ws[11], ws[13],
                         ws[14], ws[_A])
        for i in range(n):
            ws[_QDD][i] = ws[_A][i]
        ws[_HIST][1] = 0.0
        ws[_HIST][2] = 1.0
        return 0 if ok else 2

    def step(ws, par, stats, t, y, h, sel, split, J, jfree, ynew):
        am, af = par[0], par[1]
        a, qdd_prev, jerk, hist = ws[_A], ws[_QDD], ws[_JERK], ws[_HIST]
        a0, q1, v1, qdd0, qdd1, Jt, g, yb = ws[4], ws[19], ws[20], ws[6], ws[7], ws[8], ws[9], ws[10]
        a1, E, Jo, M, r, K, aa, qa, va = ws[5], ws[11], ws[12], ws[13], ws[14], ws[15], ws[16], ws[17], ws[18]
        Ma, R, mR, da = ws[21], ws[22], ws[23], ws[24]
        q = y[:n]
        v = y[n:2 * n]
        s0 = sel if split else t
        # the true acceleration at the step's start, under the step's mode; a jump from the one the
        # previous step ended with (new law piece or contact state) shifts the carried a_n
        ok, rz0, z0 = accel(t, q, v, s0, J, jfree, stats, yb, E, M, r, qdd0)
        if not ok:
            return 2
        for i in range(n):
            a0[i] = a[i]
        if hist[2] != 0.0:
            for i in range(n):
                a0[i] += qdd0[i] - qdd_prev[i]
        if hist[1] != 0.0 and h != hist[0] and am != af:
            for i in range(n):
                a0[i] += (am - af) * (h - hist[0]) * jerk[i]
        tq = t + (1.0 - af) * h
        sq = sel if split else tq
        if nc > 0 and jfree:
            for i in range(m):
                yb[i] = y[i]
            gaps(t, yb, s0, g)
            for i in range(nc):
                Jt[i] = 1.0 if g[i] > 0.0 else 0.0
            iters = 0
            conv = False
            for rep in range(2):
                conv, k_ = newton(h, tq, sq, q, v, a0, Jt, flag(0.0), par, stats, a1, yb, E, Jo, M, r, K,
                                  aa, qa, va, q1, v1, Ma, R, mR, da)
                iters += k_
                if not conv:
                    break
                for i in range(n):
                    yb[i] = (1.0 - af) * q1[i] + af * q[i]
                gaps(tq, yb, sq, g)
                same = True
                for i in range(nc):
                    je = 1.0 if g[i] > 0.0 else 0.0
                    if je != Jt[i]:
                        same = False
                    Jt[i] = je
                if same:
                    break
        else:
            conv, iters = newton(h, tq, sq, q, v, a0, J, jfree, par, stats, a1, yb, E, Jo, M, r, K, aa,
                                 qa, va, q1, v1, Ma, R, mR, da)
        stats[2] += iters
        stats[3] += 1.0
        if not conv:
            return 4
        t1 = t + h
        ok, rz1, z1 = accel(t1, q1, v1, sel if split else t1, J, jfree, stats, yb, E, M, r, qdd1)
        if not ok:
            return 2
        for i in range(n):
            ynew[i] = q1[i]
            ynew[n + i] = v1[i]
        ynew[2 * n] = y[2 * n] + 0.5 * h * (rz0 + rz1)
        ynew[2 * n + 1] = y[2 * n + 1] + 0.5 * h * (z0 + z1)
        return 0

    def commit(ws, par, y, h):
        a, qdd_prev, jerk, hist = ws[_A], ws[_QDD], ws[_JERK], ws[_HIST]
        a1, qdd0, qdd1 = ws[5], ws[6], ws[7]
        for i in range(n):
            a[i] = a1[i]
            qdd_prev[i] = qdd1[i]
            jerk[i] = (qdd1[i] - qdd0[i]) / h
        hist[0] = h
        hist[1] = 1.0
        hist[2] = 1.0

    return alloc, start, step, commit


ALPHA_KERNEL = StepKernel("ga", alpha_kernel, stats=("n_rhs", "n_jac", "newton_iterations",
                                                      "newton_steps"),
                          uses_jacobian=True, work_per_step=20.0)


class GeneralizedAlpha(KernelSolver):
    """One implementation of the generalized-alpha step; the presets only choose coefficients.

    ``StepState.extra`` (rule 3): ``a`` (the algorithmic acceleration ``a_n``), ``qdd`` (the true
    ``q''`` the previous step ended with; None: no jump shift), ``h`` and ``jerk`` (the previous step
    and the rate of ``q''`` over it; None: no step-size shift)."""

    implicit = True
    params = dict(_NEWTON)
    step_kernel = ALPHA_KERNEL

    def _validate(self):
        self.coef = c = PRESETS[self.name][0](self.settings)
        # second order iff gamma = 1/2 - alpha_m + alpha_f (e.g. newmark:gamma=0.6 is first order)
        self.order = 2 if abs(c.gamma - 0.5 + c.alpha_m - c.alpha_f) < 1e-12 else 1

    def kernel_params(self):
        c = self.coef
        return np.array([c.alpha_m, c.alpha_f, c.beta, c.gamma, float(self.settings["tol"]),
                         float(self.settings["max_iter"])])

    def kernel_failure(self, code, t, h):
        return ConvergenceError(t, f"{self.name}: Newton did not converge in {self.settings['max_iter']} "
                                   f"iterations on the step [{t:.6g}, {t + h:.6g}] s (h = {h:.3g} s)")

    def run_stats(self, stats):
        st = super().run_stats(stats)
        if st["newton_steps"]:
            st["newton_per_step"] = st["newton_iterations"] / st["newton_steps"]
        return st

    def extra_from_work(self, ws):
        hist = ws[_HIST]
        return {"a": ws[_A].copy(), "qdd": ws[_QDD].copy() if hist[2] else None,
                "h": float(hist[0]) if hist[1] else None, "jerk": ws[_JERK].copy() if hist[1] else None}

    def work_from_extra(self, ws, extra):
        ws[_A][:] = extra["a"]
        hist = ws[_HIST]
        hist[2] = extra.get("qdd") is not None
        if hist[2]:
            ws[_QDD][:] = extra["qdd"]
        hist[1] = extra.get("h") is not None and extra.get("jerk") is not None
        if hist[1]:
            hist[0] = extra["h"]
            ws[_JERK][:] = extra["jerk"]


def _preset(name, extra_params=None):
    make, order, desc = PRESETS[name]
    cls = type(name.replace("-", "_").title().replace("_", ""), (GeneralizedAlpha,),
               {"name": name, "order": order, "description": desc,
                "params": {**(extra_params or {}), **_NEWTON},
                "__doc__": f"{desc} (see :mod:`solvers.newmark`)."})
    return register(cls)


Newmark = _preset("newmark", {
    "beta": Param(0.25, in_range(0.0, 0.5, lo_open=True), "Newmark beta (> 0)"),
    "gamma": Param(0.5, in_range(0.5, 1.0), "Newmark gamma (>= 1/2; order 2 iff = 1/2)")})
NewmarkAvg = _preset("newmark-avg")
NewmarkLinear = _preset("newmark-linear")
NewmarkDamped = _preset("newmark-damped", {
    "gamma": Param(0.6, in_range(0.5, 1.0, lo_open=True),
                   "gamma > 1/2 (beta = (gamma + 1/2)^2/4); numerical damping, first order")})
HHT = _preset("hht", {"alpha": Param(-0.05, in_range(-1.0 / 3.0, 0.0),
                                     "HHT alpha in [-1/3, 0] (Hilber's sign; 0 = average acceleration)")})
GenAlpha = _preset("genalpha", {"rho_inf": Param(0.8, in_range(0.0, 1.0),
                                                 "spectral radius at infinite w h, in [0, 1]")})
