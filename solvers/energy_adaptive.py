"""Energy-controlled stepping: RK4 whose step is chosen by the checking function (the paper's proposal).

The paper (section 4): "the time step is reduced as soon as ``delta_E > eps``, where ``eps`` is the
assumed accuracy".  ``rk4-energy`` takes classical RK4 steps and computes ``C(t)`` after each one,
as the driver's post-processing does (``E = T + V`` from ``ev.energies``; ``Z_T``, ``Z``
integrated with the run; contact states and law pieces of the segment), and

* **halves** the step and retakes it while the run's measure after the step exceeds ``eps``
  (``delta_E = sup|C| / sup max(|E|, |Z_T|, |Z|)``, or with ``measure=delta_K`` the oracle's
  ``delta_K``, whose scale (``ev.dynamic_energy_scale``, the oracle's) is applied to the running
  ``sup T_rel`` and ``V_s`` range), or while the growth of ``|C|`` over the step exceeds its share of the
  budget, ``|C_{n+1} - C_n| > safety * eps * S * h / t_ref`` (``S`` the running scale of the measure,
  ``t_ref`` the setting or, by default, the end of the current segment measured from ``t = 0``);
  the share keeps the run from spending its whole budget early and then stalling;
* lets it **grow** for the next step, by ``min(2, 0.9 (share / growth)^(1/5))`` (RK4's energy error
  per step goes as ``h^5`` or faster), while the run's measure is below ``eps / 2``; an accepted step
  never shrinks the next one.

The steps are RK4's kernel added with the compensated sum (:func:`solvers.rk4.compensated_rk4_step`,
as ``rk4``'s default), so that a small ``eps`` is not met by round-off growing with the step count.

The first trial step is automatic (``0.01 |y| / |y'|`` at the start, as scipy's first guess) unless
``h0`` is set: no a-priori step size is needed.  ``SegmentResult.stats`` (merged into ``Run.stats``) reports the measure reached
(``energy_measure``), ``eps``, the smallest and largest step used and the number of halvings; the
steps themselves are ``Run.step_sizes``.

It is an :class:`solvers.base.AdaptiveSolver`: the driver restarts it at law breakpoints and contact
switches; the run's ``E(0)``, ``sup|C|``, scale and step are carried from one segment to the next in
``SegmentResult.carry`` (rule 4 of :mod:`solvers.base`).  Events are handled as ``solve_ivp`` does: after each accepted step the event
functions are evaluated, a sign change in the event's ``direction`` (0: either) is located by Brent's
method on the step's cubic Hermite interpolant, and the first terminal one ends the segment; the dense
output is the piecewise cubic Hermite interpolant of the accepted steps.  Non-terminal events are not
recorded (the driver passes only terminal ones).
"""
from __future__ import annotations

import bisect
import math

import numpy as np
from scipy.optimize import brentq

from .base import AdaptiveSolver, Param, SegmentResult, positive, register
from .errors import SingularMassMatrix
from .rk4 import compensated_rk4_step


def _hermite(t0, y0, f0, t1, y1, f1, s):
    """Cubic Hermite interpolant of one step at ``s``."""
    h = t1 - t0
    th = (s - t0) / h
    h00 = 2 * th**3 - 3 * th**2 + 1
    h10 = th**3 - 2 * th**2 + th
    h01 = -2 * th**3 + 3 * th**2
    h11 = th**3 - th**2
    return h00 * y0 + h10 * h * f0 + h01 * y1 + h11 * h * f1


class HermiteDense:
    """Piecewise cubic Hermite dense output ``y(t)`` on the accepted steps of a segment."""

    def __init__(self, ts, ys, fs):
        self.ts, self.ys, self.fs = list(ts), list(ys), list(fs)

    def __call__(self, t):
        if np.ndim(t):
            return np.array([self(s) for s in np.asarray(t)]).T
        ts = self.ts
        if len(ts) == 1:
            return np.array(self.ys[0])
        k = min(max(bisect.bisect_right(ts, t) - 1, 0), len(ts) - 2)
        return _hermite(ts[k], self.ys[k], self.fs[k], ts[k + 1], self.ys[k + 1], self.fs[k + 1], t)


def _measure_check(v):
    return None if v in ("delta_E", "delta_K") else "must be delta_E or delta_K"


@register
class RK4Energy(AdaptiveSolver):
    """Classical RK4 with the step controlled by the checking function (see the module docstring)."""

    name = "rk4-energy"
    order = 4
    description = "RK4, step halved while delta_E > eps (the paper's energy control)"
    params = {
        "eps": Param(1e-3, positive, "target of the run's energy measure (> 0)",
                     tolerance="relative"),
        "measure": Param("delta_E", _measure_check, "controlled measure: delta_E | delta_K", kind=str),
        "h0": Param(None, positive, "first trial step [s] (default: automatic)"),
        "h_min": Param(1e-10, positive, "smallest step [s]; below it the run fails"),
        "t_ref": Param(None, positive, "time over which the budget eps is spread [s] "
                                       "(default: end of the current segment)"),
        "safety": Param(0.5, lambda v: None if 0 < v <= 1 else "must be in (0, 1]",
                        "fraction of the budget a step may use"),
    }

    # -- the run's energy bookkeeping ----------------------------------------------------------
    def _sample(self, ev, t, y, qdd):
        """``(E, Z_T, Z, T_rel, V_s)`` at one state, as the driver's post-processing computes them but
        in the segment's mode (frozen contact states and law pieces): a trial step that overshoots a
        contact switch then sees the smooth continuation, not the jump of ``V_s`` a flipped state would
        add (which no step size could make small, and would stall the controller before the switch).
        On the accepted points, which never lie past a switch, both give the same values."""
        n = ev.n
        T, V, _, Vs, Trel = ev.energies(t, y, qdd, relative=self.settings["measure"] == "delta_K")
        return T + V, float(y[2 * n]), float(y[2 * n + 1]), Trel, Vs

    def _start_run(self, ev, t0, y0, f0):
        E, ZT, Z, Trel, Vs = self._sample(ev, t0, y0, f0[ev.n:2 * ev.n])
        return {"E0": E, "supC": 0.0, "C": ZT + Z, "scaleE": max(abs(E), abs(ZT), abs(Z)),
                     "supT": abs(Trel), "Vmin": Vs, "Vmax": Vs, "h": None,
                     "h_used_min": math.inf, "h_used_max": 0.0, "n_halvings": 0}

    def _after(self, ev, r, sample):
        """``(C, supC, scale)`` of the run ``r`` if ``sample`` were accepted."""
        E, ZT, Z, Trel, Vs = sample
        C = E - r["E0"] + ZT + Z
        supC = max(r["supC"], abs(C))
        if self.settings["measure"] == "delta_E":
            scale = max(r["scaleE"], abs(E), abs(ZT), abs(Z))
        else:
            scale = ev.dynamic_energy_scale([r["supT"], Trel])
        return C, supC, scale

    @staticmethod
    def _commit(r, sample, C, supC):
        E, ZT, Z, Trel, Vs = sample
        r["C"], r["supC"] = C, supC
        r["scaleE"] = max(r["scaleE"], abs(E), abs(ZT), abs(Z))
        r["supT"] = max(r["supT"], abs(Trel))
        r["Vmin"], r["Vmax"] = min(r["Vmin"], Vs), max(r["Vmax"], Vs)

    def _scale(self, ev, r):
        if self.settings["measure"] == "delta_E":
            return r["scaleE"]
        return ev.dynamic_energy_scale([r["supT"]])

    # -- the contract --------------------------------------------------------------------------
    def integrate(self, ev, t0, y0, t1, events, carry=None):
        eps, safety = self.settings["eps"], self.settings["safety"]
        h_min = self.settings["h_min"]
        t_ref = self.settings["t_ref"] or max(t1, t1 - t0)
        n = ev.n
        y = np.array(y0, dtype=float)
        t = float(t0)
        try:
            f = ev.F(t, y)
        except (SingularMassMatrix, OverflowError, ZeroDivisionError) as exc:
            return SegmentResult(np.array([t]), y[None, :], None, status="failed", message=str(exc))
        # the run's energy bookkeeping: started on its first segment, then carried (rule 4)
        r = self._start_run(ev, t, y, f) if carry is None else dict(carry)
        h = r["h"] or self.settings["h0"] or self._initial_step(y, f, n, t1 - t0)
        ts, ys, fs = [t], [y], [f]
        comp = np.zeros_like(y)  # the compensated sum's rounding error (as rk4's default)
        g_prev = [e(t, y) for e in events]
        n_steps = n_rej = 0
        status, message = "ok", ""
        ev_index = ev_t = ev_y = None
        dense = None
        while t < t1 - 1e-12 * max(1.0, abs(t1)):
            hs = h if t + h < t1 - 1e-9 * h else t1 - t
            try:
                y_new, carry_new = compensated_rk4_step(ev.F, t, y, hs, f, comp)
                f_new = ev.F(t + hs, y_new) if np.all(np.isfinite(y_new)) else None
                sample = self._sample(ev, t + hs, y_new, f_new[n:2 * n]) if f_new is not None else None
            except (SingularMassMatrix, OverflowError, ZeroDivisionError, FloatingPointError, ValueError):
                f_new = sample = None
            ok = sample is not None and all(math.isfinite(x) for x in sample)
            if ok:
                C, supC, scale = self._after(ev, r, sample)
                budget = safety * eps * scale * hs / t_ref
                growth = abs(C - r["C"])
                ok = supC <= eps * scale and growth <= budget
            if not ok:
                n_rej += 1
                r["n_halvings"] += 1
                h = 0.5 * hs
                if h < h_min:
                    status = "failed"
                    message = (f"rk4-energy: step below h_min = {h_min:g} s at t = {t:.6g} s "
                               f"without reaching {self.settings['measure']} <= eps = {eps:g}")
                    break
                continue
            # accepted: events on the step
            t_new = t + hs
            g_new = [e(t_new, y_new) for e in events]
            hit = self._first_event(events, g_prev, g_new, t, y, f, t_new, y_new, f_new)
            n_steps += 1
            r["h_used_min"] = min(r["h_used_min"], hs)
            r["h_used_max"] = max(r["h_used_max"], hs)
            if hit is not None:
                k, te = hit
                ye = _hermite(t, y, f, t_new, y_new, f_new, te)
                fe = ev.F(te, ye)
                se = self._sample(ev, te, ye, fe[n:2 * n])
                Ce, supCe, _ = self._after(ev, r, se)
                self._commit(r, se, Ce, supCe)
                ts.append(t_new)
                ys.append(y_new)
                fs.append(f_new)
                dense = HermiteDense(ts, ys, fs)
                ts[-1], ys[-1], fs[-1] = te, ye, fe
                status, ev_index, ev_t, ev_y = "event", k, te, ye
                break
            self._commit(r, sample, C, supC)
            if hs == h and supC <= 0.5 * eps * scale:
                # grow towards the budget (RK4's energy error per step ~ h^5), at most doubling
                ratio = budget / growth if growth > 0 else math.inf
                h = h * min(2.0, max(1.0, 0.9 * ratio ** 0.2))
            t, y, f, comp = t_new, y_new, f_new, carry_new
            ts.append(t)
            ys.append(y)
            fs.append(f)
            g_prev = g_new
        r["h"] = h
        if status != "event":
            dense = HermiteDense(ts, ys, fs)
        scale = self._scale(ev, r)
        stats = {"energy_measure": r["supC"] / scale if scale > 0 else 0.0,
                 "energy_measure_name": self.settings["measure"], "eps": eps,
                 "h_used_min": r["h_used_min"], "h_used_max": r["h_used_max"],
                 "n_halvings": r["n_halvings"]}
        return SegmentResult(t=np.array(ts), y=np.array(ys), sol=dense, status=status,
                             event_index=ev_index, event_t=ev_t, event_y=ev_y, message=message,
                             n_steps=n_steps, n_rejected=n_rej, carry=r, stats=stats)

    @staticmethod
    def _initial_step(y, f, n, span):
        """``0.01 |y| / |y'|`` on the ``q, q'`` part (as scipy's first guess), at most ``span/16``."""
        d0 = float(np.linalg.norm(y[:2 * n]))
        d1 = float(np.linalg.norm(f[:2 * n]))
        h = 0.01 * d0 / d1 if d0 > 1e-5 and d1 > 1e-5 else 1e-3
        return min(h, span / 16.0) if span > 0 else h

    @staticmethod
    def _first_event(events, g_prev, g_new, t, y, f, t_new, y_new, f_new):
        """``(index, time)`` of the first terminal event on the step, located as solve_ivp does."""
        found = []
        for k, (e, a, b) in enumerate(zip(events, g_prev, g_new)):
            direction = getattr(e, "direction", 0.0)
            up = a <= 0 <= b
            down = a >= 0 >= b
            active = (up or down) if direction == 0 else (up if direction > 0 else down)
            if not active or a == b or not getattr(e, "terminal", False):
                continue
            if a == 0.0:
                # a zero at the step's start is the event that began the segment: not a new one
                continue
            if b == 0.0:
                te = t_new
            else:
                te = brentq(lambda s: e(s, _hermite(t, y, f, t_new, y_new, f_new, s)), t, t_new,
                            xtol=4 * np.finfo(float).eps)
            found.append((te, k))
        if not found:
            return None
        te, k = min(found)
        return k, te
