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
``K = (1 - alpha_m) M + (1 - alpha_f) (beta h^2 (d(M a)/dq - dr/dq) - gamma h dr/dq')``.
It stops when ``|da|_inf <= tol (1 + |a|_inf)`` [m/s^2, rad/s^2] or, from the second iteration, when the
residual ``|M a - r|_inf <= tol (|M a|_inf + |r|_inf)`` [N]; after ``max_iter`` iterations it raises
:class:`solvers.base.ConvergenceError` (the driver reports status ``failed`` with the time).

``Z_T`` and ``Z`` (paper eqs. 3, 4) are integrated by the trapezoidal rule on the step, with the rates
``ev.rates(t, q, q', q'')`` at the true accelerations ``q'' = M^{-1} r`` of both step ends (second order,
as the schemes; ``newmark-damped`` is first order anyway).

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

from dataclasses import dataclass

import numpy as np

from harness.problem import SingularMassMatrix

from .base import ConvergenceError, FixedStepSolver, Param, StepState, in_range, positive, register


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


def _norm(x):
    return float(np.max(np.abs(x))) if len(x) else 0.0


def _solve(A, b):
    """``A^-1 b``; a division for one degree of freedom (numpy's solve dominates small steps)."""
    if A.shape == (1, 1):
        if A[0, 0] == 0.0 or not np.isfinite(A[0, 0]):
            raise np.linalg.LinAlgError("singular matrix")
        return b / A[0, 0]
    return np.linalg.solve(A, b)


class GeneralizedAlpha(FixedStepSolver):
    """One implementation of the generalized-alpha step; the presets only choose coefficients."""

    implicit = True
    second_order = True
    params = dict(_NEWTON)

    def _validate(self):
        self.coef = c = PRESETS[self.name][0](self.settings)
        # second order iff gamma = 1/2 - alpha_m + alpha_f (e.g. newmark:gamma=0.6 is first order)
        self.order = 2 if abs(c.gamma - 0.5 + c.alpha_m - c.alpha_f) < 1e-12 else 1
        self.last_stats = {"newton_iterations": 0, "newton_steps": 0}

    # -- helpers -------------------------------------------------------------------------------
    @staticmethod
    def _true_accel(ev, t, q, v):
        M, r = ev.mass_matrix_and_rhs(t, q, v)
        try:
            return _solve(M, np.asarray(r, dtype=float))
        except np.linalg.LinAlgError as exc:
            raise SingularMassMatrix(f"singular mass matrix at t = {t:.6g} s") from exc

    @staticmethod
    def _rates(ev, t, q, v, a):
        zt, z = ev.rates(t, q, v, a)
        return float(zt), float(z)

    # -- the contract --------------------------------------------------------------------------
    def start(self, ev, t0, y0):
        """State at ``t0``: ``a_0 = q''(t_0)`` from the equations of motion."""
        self.last_stats = {"newton_iterations": 0, "newton_steps": 0}
        y0 = np.array(y0, dtype=float)
        n = ev.n
        a0 = self._true_accel(ev, t0, y0[:n], y0[n:2 * n])
        return StepState(y0, {"a": a0, "qdd": a0.copy(), "h": None, "jerk": None})

    def _newton(self, ev, h, ta, q, v, a):
        """Newton on the balance at ``ta``: returns ``(a1, q1, v1, iterations, converged)``."""
        c = self.coef
        am, af, beta, gamma = c.alpha_m, c.alpha_f, c.beta, c.gamma
        tol, max_iter = self.settings["tol"], self.settings["max_iter"]
        a1 = a.copy()
        converged = False
        iters = 0
        for it in range(max_iter + 1):
            q1 = q + h * v + h * h * ((0.5 - beta) * a + beta * a1)
            v1 = v + h * ((1.0 - gamma) * a + gamma * a1)
            qa = (1.0 - af) * q1 + af * q
            va = (1.0 - af) * v1 + af * v
            aa = (1.0 - am) * a1 + am * a
            M, r = ev.mass_matrix_and_rhs(ta, qa, va)
            Ma = M @ aa
            R = Ma - r
            if not np.all(np.isfinite(R)):
                break
            if it > 0 and _norm(R) <= tol * (_norm(Ma) + _norm(r)):
                converged = True
                break
            if it == max_iter:
                break
            _, dr_dq, dr_dv, dMa_dq = ev.second_order_jacobians(ta, qa, va, aa)
            K = (1.0 - am) * M + (1.0 - af) * (beta * h * h * (dMa_dq - dr_dq) - gamma * h * dr_dv)
            try:
                da = _solve(K, -R)
            except np.linalg.LinAlgError:
                break
            a1 = a1 + da
            iters += 1
            if not np.all(np.isfinite(a1)):
                break
            if _norm(da) <= tol * (1.0 + _norm(a1)):
                converged = True
                q1 = q + h * v + h * h * ((0.5 - beta) * a + beta * a1)
                v1 = v + h * ((1.0 - gamma) * a + gamma * a1)
                break
        return a1, q1, v1, iters, converged

    def step(self, ev, t, state, h):
        """One step ``t -> t + h`` (``state`` is not modified; the driver may re-step from it)."""
        c = self.coef
        am, af, beta, gamma = c.alpha_m, c.alpha_f, c.beta, c.gamma
        tol, max_iter = self.settings["tol"], self.settings["max_iter"]
        n = ev.n
        y = state.y
        q, v = y[:n], y[n:2 * n]
        ex = state.extra
        a = np.array(ex["a"], dtype=float)
        qdd0 = self._true_accel(ev, t, q, v)
        if ex.get("qdd") is not None:
            a += qdd0 - ex["qdd"]  # a jump of the true acceleration (new law piece or contact state)
        if ex.get("h") is not None and ex.get("jerk") is not None and h != ex["h"] and am != af:
            a += (am - af) * (h - ex["h"]) * ex["jerk"]
        rate0 = self._rates(ev, t, q, v, qdd0)

        ta = t + (1.0 - af) * h
        if ev.J is None and getattr(ev.problem, "contact_names", None):
            # Contacts are frozen across the Newton iterations (a gated damper makes the residual
            # jump, so iterates that switch a contact back and forth need not converge): first the
            # state at the step's start, then, if the converged balance point lies on the other
            # side, once more with the states found there.
            J_try = ev.contact_state(t, q, v)
            iters = 0
            for _ in range(2):
                with ev.contacts_frozen(J_try):
                    a1, q1, v1, k, converged = self._newton(ev, h, ta, q, v, a)
                iters += k
                if not converged:
                    break
                J_end = ev.contact_state(ta, (1.0 - af) * q1 + af * q, (1.0 - af) * v1 + af * v)
                if J_end == J_try:
                    break
                J_try = J_end
        else:
            a1, q1, v1, iters, converged = self._newton(ev, h, ta, q, v, a)
        st = self.last_stats
        st["newton_iterations"] += iters
        st["newton_steps"] += 1
        st["newton_per_step"] = st["newton_iterations"] / st["newton_steps"]
        if not converged:
            raise ConvergenceError(t, f"{self.name}: Newton did not converge in {max_iter} iterations "
                                      f"on the step [{t:.6g}, {t + h:.6g}] s (h = {h:.3g} s)")

        t1 = t + h
        qdd1 = self._true_accel(ev, t1, q1, v1)
        rate1 = self._rates(ev, t1, q1, v1, qdd1)
        y1 = np.empty_like(y)
        y1[:n] = q1
        y1[n:2 * n] = v1
        y1[2 * n] = y[2 * n] + 0.5 * h * (rate0[0] + rate1[0])
        y1[2 * n + 1] = y[2 * n + 1] + 0.5 * h * (rate0[1] + rate1[1])
        return StepState(y1, {"a": a1, "qdd": qdd1, "h": h, "jerk": (qdd1 - qdd0) / h})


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
