"""Classical fourth-order Runge-Kutta with a fixed step (the paper's integrator), as a step kernel."""
from __future__ import annotations

from types import SimpleNamespace

import numpy as np

from .base import KernelSolver, Param, StepKernel, register

SUMMATIONS = ("compensated", "plain")


def _summation_check(v):
    return None if v in SUMMATIONS else f"is not one of {', '.join(SUMMATIONS)}"


def rk4_kernel(fns, jit):
    """RK4's step (:class:`solvers.base.StepKernel`): four stages of ``fns.rhs``, the update
    ``y_{n+1} = y_n + (h/6) (k1 + 2 k2 + 2 k3 + k4)`` added plainly or, with ``par[0] != 0``, by
    Kahan's compensated summation (the rounding error of ``y_n + incr`` is carried in the work state
    and subtracted from the next increment).

    Work state ``(K, tmp, carry, cnew, first)``: the stages, a stage state, the compensation and its
    next value, and ``first[0] != 0`` when ``K[0]`` already holds ``F(t, y)`` (a caller that has
    it, e.g. rk4-energy, saves one evaluation).  ``stats[0]`` counts the RHS evaluations.
    """
    rhs, m = fns.rhs, fns.m

    def alloc(y0, par):
        return (np.zeros((4, m)), np.empty(m), np.zeros(m), np.zeros(m), np.zeros(1))

    def start(ws, t0, y0, par, stats):
        return 0

    def step(ws, par, stats, t, y, h, sel, split, J, jfree, ynew):
        K, tmp, carry, cnew, first = ws
        for st in range(4):
            if st == 0:
                if first[0] != 0.0:
                    continue
                ts = t
                for i in range(m):
                    tmp[i] = y[i]
            else:
                c = h if st == 3 else 0.5 * h
                ts = t + c
                for i in range(m):
                    tmp[i] = y[i] + c * K[st - 1, i]
            stats[0] += 1.0
            if rhs(ts, tmp, sel if split else ts, J, jfree, K[st]) != 0:
                return 2
        c6 = h / 6.0
        comp = par[0] != 0.0
        for i in range(m):
            inc = c6 * (((K[0, i] + 2.0 * K[1, i]) + 2.0 * K[2, i]) + K[3, i])
            if comp:
                d = inc - carry[i]
                ynew[i] = y[i] + d
                cnew[i] = (ynew[i] - y[i]) - d
            else:
                ynew[i] = y[i] + inc
        return 0

    def commit(ws, par, y, h):
        if par[0] != 0.0:
            ws[2][:] = ws[3]

    return alloc, start, step, commit


RK4_KERNEL = StepKernel("rk4", rk4_kernel, stats=("n_rhs",), work_per_step=8.0)


def compensated_rk4_step(F, t, y, h, k1, carry):
    """One RK4 step of ``y' = F(t, y)`` from ``(t, y)`` with ``k1 = F(t, y)`` given, added with the
    compensated sum: returns ``(y_new, carry_new)`` (the kernel's arithmetic, interpreted; ``F``
    returns an ndarray and counts itself)."""
    y = np.asarray(y, dtype=float)

    def rhs(ts, yy, sel, J, jfree, out):
        out[:] = F(ts, yy)
        return 0
    alloc, _, step, commit = rk4_kernel(SimpleNamespace(rhs=rhs, m=len(y)), None)
    ws = alloc(y, None)
    ws[0][0] = k1
    ws[2][:] = carry
    ws[4][0] = 1.0
    y_new = np.empty_like(y)
    step(ws, np.ones(1), np.zeros(1), t, y, h, 0.0, False, np.zeros(0), True, y_new)
    return y_new, ws[3].copy()


@register
class RK4(KernelSolver):
    """Classical RK4 on ``y' = F(t, y)``, ``y = [q, q', Z_T, Z]``; four RHS evaluations a step.

    Contact states and law pieces are evaluated per stage (the specs' plain convention) unless the
    driver freezes them for the step.

    ``summation=compensated`` (the default) adds each step's increment to ``y`` with Kahan's
    compensated summation: the rounding error of ``y_n + incr`` is carried in the state and
    subtracted from the next increment.  Plain summation lets round-off grow with the number of
    steps ``N`` (roughly ``N eps`` relative in the running integrals ``Z_T, Z`` and so in ``C``),
    which puts a floor under ``delta_E`` that rises as ``h`` falls; compensated, the floor stays near
    ``eps``.  The stages are the same in both; only the sum that forms ``y_{n+1}`` differs.
    ``summation=plain`` reproduces the textbook update bit for bit.
    """

    name = "rk4"
    order = 4
    description = "classical Runge-Kutta, fixed step h"
    params = {"summation": Param("compensated", _summation_check,
                                 "update of y: compensated (Kahan, default) | plain", kind=str)}
    step_kernel = RK4_KERNEL

    @property
    def compensated(self) -> bool:
        return self.settings["summation"] == "compensated"

    def kernel_params(self):
        return np.array([1.0 if self.compensated else 0.0])

    def extra_from_work(self, ws):
        return {"carry": ws[2].copy()} if self.compensated else {}

    def work_from_extra(self, ws, extra):
        if "carry" in extra:
            ws[2][:] = extra["carry"]
