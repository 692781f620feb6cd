"""The ``scipy.integrate.solve_ivp`` methods behind the solver interface.

RK45, RK23, DOP853 (explicit, error-controlled), Radau, BDF (implicit: they get the analytic
Jacobian of the problem) and LSODA (switches between Adams and BDF; gets the Jacobian too).
Each segment is one ``solve_ivp`` call with dense output and the driver's events.
"""
from __future__ import annotations

import numpy as np
from scipy.integrate import solve_ivp

from .base import AdaptiveSolver, Param, SegmentResult, positive, register


class ScipyIVP(AdaptiveSolver):
    method = ""
    params = {"rtol": Param(1e-8, positive, "relative tolerance", tolerance="relative"),
              "atol": Param(1e-10, positive, "absolute tolerance", tolerance="absolute"),
              "max_step": Param(np.inf, positive, "largest step [s]")}

    def _validate(self):
        # solve_ivp raises rtol to 100 eps: record the tolerance it really uses
        self.settings["rtol"] = max(self.settings["rtol"], 100 * np.finfo(float).eps)

    def integrate(self, ev, t0, y0, t1, events):
        kw = dict(method=self.method, rtol=self.settings["rtol"], atol=self.settings["atol"],
                  dense_output=getattr(ev, "dense", True), events=events or None, max_step=self.settings["max_step"])
        if self.implicit:
            kw["jac"] = ev.jac
        sol = solve_ivp(ev.F, (t0, t1), np.asarray(y0, float), **kw)
        res = SegmentResult(t=sol.t, y=sol.y.T, sol=sol.sol, n_steps=len(sol.t) - 1,
                            message=sol.message)
        if sol.status == -1:
            res.status = "failed"
        elif sol.status == 1:
            for k, te in enumerate(sol.t_events):
                if len(te):
                    res.status, res.event_index = "event", k
                    res.event_t, res.event_y = float(te[0]), np.asarray(sol.y_events[k][0])
                    break
        return res


def _make(method, order, implicit, desc):
    cls = type(method, (ScipyIVP,), {"name": method, "method": method, "order": order,
                                      "implicit": implicit, "description": desc})
    return register(cls)


RK45 = _make("RK45", 5, False, "Dormand-Prince 5(4), scipy")
RK23 = _make("RK23", 3, False, "Bogacki-Shampine 3(2), scipy")
DOP853 = _make("DOP853", 8, False, "Dormand-Prince 8(5,3), scipy")
Radau = _make("Radau", 5, True, "implicit Runge-Kutta Radau IIA, order 5, scipy")
BDF = _make("BDF", 5, True, "variable-order BDF 1-5, scipy")
LSODA = _make("LSODA", 12, True, "Adams/BDF switching (ODEPACK), scipy")
