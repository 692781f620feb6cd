"""SUNDIALS' CVODE (variable-order BDF and Adams) and IDA behind the solver interface.

Through ``scikit-sundae`` (module ``sksundae``), an optional dependency: ``pip install 'harness[sundials]'``.
Without it the solvers are still listed (``python -m harness solvers``) and naming one is bad input
whose message gives the install command.

* ``cvode-bdf``, ``cvode-adams``: the first-order form ``y' = F(t, y)``, ``y = [q, q', Z_T, Z]``,
  with the problem's analytic Jacobian ``dF/dy`` in CVODE's Newton iteration (its default nonlinear
  solver, for Adams-Moulton as for BDF).
* ``ida``: the residual (implicit) form on the same state,
  ``G(t, y, y') = [q' - v,  M(q, t) v' - r(q, v, t),  Z_T' - Z_T'(q, v, v'),  Z' - Z'(q, v)] = 0``,
  with ``dG/dy + c_j dG/dy'`` from the second-order Jacobians ``M, dr/dq, dr/dq', d(M a)/dq``; the
  initial derivative ``y'(t0) = F(t0, y0)`` (consistent accelerations ``M^-1 r``).  ``Z_T`` and ``Z``
  are integrated as part of the state, so ``delta_E`` means what it means for every other solver.

Each segment of the driver (:func:`harness.simulate._adaptive_loop`: contact states frozen, law pieces
one-sided, ending at the next breakpoint) is one SUNDIALS integration stepped one internal step at a
time up to a stop time at the segment's end.  The driver's events (contact gaps with a direction,
stop conditions) go to SUNDIALS' own root finding; the driver keeps the event logic and its check for
switches inside a step, which needs a dense output: after every step SUNDIALS' interpolant of that
step (CVODE: the Nordsieck polynomial, degree <= the order used; IDA: the same for its history
array) is sampled at the Chebyshev-Lobatto nodes of the step, and the segment's dense output is that
piecewise polynomial (degree :data:`DENSE_DEGREE`: exact for BDF orders <= 5).

Counts (contract rule 5): RHS evaluations (``F`` for CVODE, ``M, r`` for IDA) and Jacobians by the
evaluator; ``n_steps`` = SUNDIALS' internal steps; ``n_rejected`` = step attempts retried (an error
test or a Newton failure: a second attempt time within one step).  CVODE's first step of a segment is
not counted for retries: its initial-step estimate evaluates ``F`` at trial times that cannot be told
from attempts.

References: A. C. Hindmarsh et al., "SUNDIALS: Suite of nonlinear and differential/algebraic equation
solvers", ACM TOMS 31 (2005) 363-396; D. J. Gardner et al., ACM TOMS 48 (2022) 31.
"""
from __future__ import annotations

import bisect
import importlib.util
import math

import numpy as np

from .base import AdaptiveSolver, Param, SegmentResult, SettingsError, in_range, positive, register

#: the command that installs the optional family (the installed package's extra; in a source
#: checkout ``pip install -e .[sundials]`` does the same)
INSTALL = "pip install 'harness[sundials]' (it brings scikit-sundae)"
#: degree of the per-step polynomial of the dense output (nodes: DENSE_DEGREE + 1 per step)
DENSE_DEGREE = 5
#: test hook: False passes no events to SUNDIALS (contacts and stops are then not located by it)
ROOT_FINDING = True

_LOBATTO = 0.5 * (1.0 - np.cos(np.pi * np.arange(DENSE_DEGREE + 1) / DENSE_DEGREE))
_BARY_W = np.array([(-1.0) ** j * (0.5 if j in (0, DENSE_DEGREE) else 1.0)
                    for j in range(DENSE_DEGREE + 1)])


def available() -> bool:
    """True when ``sksundae`` can be imported (checked without importing it)."""
    try:
        return importlib.util.find_spec("sksundae") is not None
    except (ImportError, ValueError):
        return False


def _nonneg(v):
    return None if v >= 0 else "must be >= 0 (0: estimated)"


def _rtol(v):
    return None if 0 < v < 1 else "must be in (0, 1)"


class PiecewiseDense:
    """Dense output ``y(t)`` of a segment: one polynomial a step, in barycentric form on the step's
    Chebyshev-Lobatto nodes.  Called like scipy's ``OdeSolution``: a scalar ``t`` gives shape
    ``(ny,)``, an array of times ``(ny, len(t))``."""

    def __init__(self, ny):
        self.ends = []        # right end of each step [s]
        self.starts = []
        self.values = []      # (DENSE_DEGREE + 1, ny) node values of each step
        self.ny = ny

    def add(self, ta, tb, values):
        self.starts.append(ta)
        self.ends.append(tb)
        self.values.append(values)

    def _one(self, s):
        k = min(bisect.bisect_left(self.ends, s), len(self.ends) - 1)
        ta, tb, vals = self.starts[k], self.ends[k], self.values[k]
        x = (s - ta) / (tb - ta) if tb > ta else 0.0
        d = x - _LOBATTO
        hit = np.flatnonzero(d == 0.0)
        if len(hit):
            return vals[hit[0]].copy()
        c = _BARY_W / d
        return c @ vals / c.sum()

    def __call__(self, t):
        if np.ndim(t) == 0:
            return self._one(float(t))
        return np.array([self._one(float(s)) for s in np.asarray(t, float)]).T.reshape(self.ny, -1)


class _Events:
    """The driver's event functions as one SUNDIALS root function ``g(t, y, out)``.

    While the dense output samples SUNDIALS' interpolant (``sampling``: normal mode, an output time
    inside the last step), SUNDIALS also searches the interval from its last root-check time to the
    sample for a sign change, and keeps the sample as that time.  It is handed the values of the last
    real evaluation (those at the step's end), so that it finds nothing there and its root state after
    the sampling is the one it had after the step.
    """

    def __init__(self, events):
        self.fns = list(events)
        self.n = len(self.fns)
        self.last = np.ones(self.n)
        self.sampling = False
        self.direction = [int(np.sign(getattr(f, "direction", 0.0))) for f in self.fns]
        self.terminal = [True] * self.n

    def values(self, t, y, out):
        if self.sampling:
            out[:] = self.last
            return
        for k, fn in enumerate(self.fns):
            out[k] = fn(t, y)
        self.last[:] = np.where(out == 0.0, 1.0, out)

    def attach(self, fn):
        fn.direction, fn.terminal = list(self.direction), list(self.terminal)
        return fn


class _Attempts:
    """The attempts of one internal step: a SUNDIALS code evaluates its equations at one time per
    attempt (the step's start plus the attempted step), so the distinct times past the start,
    less one, are the retries (an error-test or a Newton failure)."""

    def __init__(self):
        self.t_start, self.times = -math.inf, set()

    def start(self, t):
        self.t_start = t
        self.times.clear()

    def record(self, t):
        if t > self.t_start:
            self.times.add(t)

    def retries(self) -> int:
        return max(len(self.times) - 1, 0)


class SundialsSolver(AdaptiveSolver):
    """One segment = one SUNDIALS integration, stepped one internal step at a time."""

    implicit = True
    params = {"rtol": Param(1e-8, _rtol, "relative tolerance", tolerance="relative"),
              "atol": Param(1e-10, positive, "absolute tolerance", tolerance="absolute"),
              "max_step": Param(math.inf, positive, "largest step [s]"),
              "first_step": Param(0.0, _nonneg, "first step of each segment [s] (0: estimated; CVODE "
                                                "its own, IDA Hairer-Norsett-Wanner's)"),
              "max_order": Param(5, in_range(1, 5), "largest order of the multistep method", int)}

    #: why the solver cannot run here (set at registration when scikit-sundae is missing), or None
    missing = None
    #: the first step of a segment is preceded by SUNDIALS' initial-step estimate, whose trial
    #: evaluations of F cannot be told from attempts: its retries are not counted
    first_step_estimated = False

    def _validate(self):
        if self.missing:
            raise SettingsError(self.missing)

    def _options(self):
        s = self.settings
        return dict(rtol=s["rtol"], atol=s["atol"], first_step=s["first_step"],
                    max_step=0.0 if math.isinf(s["max_step"]) else s["max_step"],
                    # one internal step a call: the limit of steps per call never binds
                    max_order=int(s["max_order"]), max_num_steps=100000, linsolver="dense")

    # -- the two SUNDIALS codes: build one for a segment -------------------------------------------
    def _make(self, ev, t0, y0, evs, attempts):  # pragma: no cover
        """The SUNDIALS integrator of a segment, initialised at ``(t0, y0)``; its equations call
        ``attempts.record(t)``."""
        raise NotImplementedError

    def integrate(self, ev, t0, y0, t1, events):
        y0 = np.asarray(y0, float)
        evs = _Events(events if ROOT_FINDING else [])
        attempts = _Attempts()
        code = self._make(ev, t0, y0, evs, attempts)
        ts, ys = [t0], [y0.copy()]
        dense = PiecewiseDense(len(y0)) if getattr(ev, "dense", True) else None
        res = SegmentResult(t=None, y=None, sol=dense)
        n_steps = n_rej = 0
        while True:
            attempts.start(ts[-1])
            out = code.step(t1, method="onestep", tstop=t1)
            if out.status < 0:
                res.status, res.message = "failed", str(out.message)
                break
            t_new, y_new = float(out.t), np.array(out.y, float)
            n_steps += 1
            if n_steps > 1 or not self.first_step_estimated:
                n_rej += attempts.retries()
            root = out.status == 2              # the state is at the root's time
            last = root or out.status == 1 or t_new >= t1   # a root or the stop time (segment's end)
            if dense is not None:
                self._sample(code, evs, dense, ts[-1], t_new, ys[-1], y_new, last)
            ts.append(t_new)
            ys.append(y_new)
            if root:
                k = int(np.flatnonzero(np.asarray(out.i_events)[-1])[0])
                res.status, res.event_index = "event", k
                res.event_t, res.event_y = t_new, y_new.copy()
            if last:
                break
        res.t, res.y = np.array(ts), np.array(ys)
        res.n_steps, res.n_rejected = n_steps, n_rej
        return res

    @staticmethod
    def _sample(code, evs, dense, ta, tb, ya, yb, last):
        """SUNDIALS' interpolant of the step ``[ta, tb]`` just taken, at the step's interior nodes;
        the ends are the step's states.  Unless the step is the segment's ``last``, the interpolant is
        also asked for ``tb`` itself, the step's end: in one-step mode SUNDIALS would otherwise spend
        the next call returning ``tb`` again instead of stepping (its last returned time moved back)."""
        vals = np.empty((DENSE_DEGREE + 1, len(yb)))
        vals[0], vals[-1] = ya, yb
        evs.sampling = True
        try:
            for j in range(1, DENSE_DEGREE):
                vals[j] = code.step(ta + (tb - ta) * _LOBATTO[j], method="normal").y
            if not last:
                code.step(tb, method="normal")
        finally:
            evs.sampling = False
        dense.add(ta, tb, vals)


class CVODESolver(SundialsSolver):
    lmm = "BDF"
    first_step_estimated = True

    def _make(self, ev, t0, y0, evs, attempts):
        from sksundae.cvode import CVODE

        def rhs(t, y, yp):
            attempts.record(t)
            yp[:] = ev.F(t, y)

        def jac(t, y, yp, JJ):
            JJ[:, :] = ev.jac(t, y)

        kw = self._options()
        if evs.n:
            kw.update(eventsfn=evs.attach(lambda t, y, out: evs.values(t, y, out)), num_events=evs.n)
        code = CVODE(rhs, method=self.lmm, jacfn=jac, **kw)
        code.init_step(t0, y0)
        return code


class IDASolver(SundialsSolver):
    def _make(self, ev, t0, y0, evs, attempts):
        from sksundae.ida import IDA

        n = ev.n

        def residual(t, y, yp, res):
            attempts.record(t)
            q, v, a = y[:n], y[n:2 * n], yp[n:2 * n]
            M, r = ev.mass_matrix_and_rhs(t, q, v)
            zt, z = ev.rates(t, q, v, a)
            res[:n] = yp[:n] - v
            res[n:2 * n] = M @ a - r
            res[2 * n] = yp[2 * n] - zt
            res[2 * n + 1] = yp[2 * n + 1] - z

        def jac(t, y, yp, res, cj, JJ):
            q, v, a = y[:n], y[n:2 * n], yp[n:2 * n]
            M, dr_dq, dr_dv, dMa_dq = ev.second_order_jacobians(t, q, v, a)
            JJ[:, :] = 0.0
            JJ[:n, :n] = cj * np.eye(n)
            JJ[:n, n:2 * n] = -np.eye(n)
            JJ[n:2 * n, :n] = dMa_dq - dr_dq
            JJ[n:2 * n, n:2 * n] = cj * M - dr_dv
            JJ[2 * n, 2 * n] = JJ[2 * n + 1, 2 * n + 1] = cj
            JJ[2 * n:, :2 * n] = _rate_rows(ev, t, q, v, a, cj)

        kw = self._options()
        if evs.n:
            kw.update(eventsfn=evs.attach(lambda t, y, yp, out: evs.values(t, y, out)), num_events=evs.n)
        yp0 = np.asarray(ev.F(t0, y0), float)
        if not kw["first_step"]:
            kw["first_step"] = _initial_step(ev, t0, y0, yp0, kw["rtol"], kw["atol"])
        code = IDA(residual, jacfn=jac, **kw)
        code.init_step(t0, y0, yp0)
        return code


def _initial_step(ev, t0, y0, yp0, rtol, atol):
    """First step [s] of an IDA segment: the estimate of Hairer, Norsett & Wanner (Solving ODEs I,
    sec. II.4) for order 1, one ``F`` evaluation.

    IDA's own (``0.5 / ||y'_0||`` in its error weights) is 1e-14 s where a velocity passes zero with
    an acceleration (a restart at a contact switch at ``atol = 1e-13``): a step of a few ulps of
    ``t``, on which the driver's check for a switch inside the step sees round-off and flips the
    contact back and forth.
    """
    scale = atol + rtol * np.abs(y0)
    d0 = np.sqrt(np.mean((y0 / scale) ** 2))
    d1 = np.sqrt(np.mean((yp0 / scale) ** 2))
    h0 = 1e-6 if d0 < 1e-5 or d1 < 1e-5 else 0.01 * d0 / d1
    yp1 = np.asarray(ev.F(t0 + h0, y0 + h0 * yp0), float)
    d2 = np.sqrt(np.mean(((yp1 - yp0) / scale) ** 2)) / h0
    h1 = max(1e-6, h0 * 1e-3) if max(d1, d2) <= 1e-15 else (0.01 / max(d1, d2)) ** 0.5
    return float(min(100 * h0, h1))


def _rate_rows(ev, t, q, v, a, cj):
    """``d/d[q, v]`` of the residual rows ``Z_T' - Z_T'(q, v, a)``, ``Z' - Z'(q, v)`` (2, 2n), the
    acceleration's part entering through ``a = v'`` as ``c_j dG/da``.

    Nothing depends on ``Z_T, Z``, but IDA's Newton test weighs their corrections: without these rows
    the ``Z`` correction lags the ``q, v`` one by an iteration, which it takes for divergence near
    ``Z = 0`` (the pendulum: 50 times more steps).  Forward differences of the rates (``Z_T'`` is
    linear in ``a``: its coefficients are exact differences); each is counted as an RHS evaluation.
    """
    n = len(q)
    q, v, a = np.array(q, float), np.array(v, float), np.array(a, float)
    base = np.array(ev.rates(t, q, v, a), float)
    rows = np.empty((2, 2 * n))
    x = np.concatenate([q, v])
    for j in range(2 * n):
        dx = 1e-7 * max(1.0, abs(x[j]))
        xx = x.copy()
        xx[j] += dx
        rows[:, j] = -(np.array(ev.rates(t, xx[:n], xx[n:], a), float) - base) / dx
    for j in range(n):
        aa = a.copy()
        aa[j] += 1.0
        rows[:, n + j] -= cj * (np.array(ev.rates(t, q, v, aa), float) - base)
    ev.n_rhs += 3 * n + 1
    return rows


def _make(name, cls, order, desc, **attrs):
    missing = None if available() else (f"solver {name!r} needs the optional package scikit-sundae, "
                                        f"which is not installed: {INSTALL}")
    status = f" [unavailable: {INSTALL}]" if missing else ""
    return register(type(name, (cls,), {"name": name, "order": order, "description": desc + status,
                                       "missing": missing, **attrs}))


CVODE_BDF = _make("cvode-bdf", CVODESolver, 5, "SUNDIALS CVODE, variable-order BDF 1-5 (scikit-sundae)")
CVODE_ADAMS = _make("cvode-adams", CVODESolver, 12,
                    "SUNDIALS CVODE, variable-order Adams-Moulton 1-12 (scikit-sundae)", lmm="ADAMS",
                    params={**SundialsSolver.params,
                            "max_order": Param(12, in_range(1, 12), "largest order of the Adams method", int)})
IDA_ = _make("ida", IDASolver, 5, "SUNDIALS IDA, variable-order BDF 1-5 on the residual M q'' - r = 0 "
             "(scikit-sundae)")
