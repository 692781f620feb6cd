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

    Work state: one 8 x m array ``W`` (one array, so that the compiled step takes one reference a
    step, not one per array): rows 0-3 the stages ``k1..k4``, 4 the stage state, 5 the compensation
    and 6 its next value; ``W[7][0] != 0`` when ``W[0]`` already holds ``F(t, y)`` (a caller that
    has it, e.g. rk4-energy, saves one evaluation).  ``stats[0]`` counts the RHS evaluations.
    """
    rhs, m, zeros, zeros2 = fns.rhs, fns.m, fns.zeros, fns.zeros2

    def alloc(y0, par):
        return (zeros2(8, m), zeros(m))

    def start(ws, t0, y0, par, stats):
        return 0

    def step(ws, par, stats, t, y, h, sel, split, J, jfree, ynew):
        W, ko = ws
        for st in range(4):
            if st == 0:
                if W[7][0] != 0.0:
                    continue
                ts = t
                for i in range(m):
                    W[4][i] = y[i]
            else:
                c = h if st == 3 else 0.5 * h
                ts = t + c
                for i in range(m):
                    W[4][i] = y[i] + c * W[st - 1][i]
            stats[0] += 1.0
            if rhs(ts, W[4], sel if split else ts, J, jfree, ko) != 0:
                return 2
            for i in range(m):
                W[st][i] = ko[i]
        c6 = h / 6.0
        comp = par[0] != 0.0
        for i in range(m):
            inc = c6 * (((W[0][i] + 2.0 * W[1][i]) + 2.0 * W[2][i]) + W[3][i])
            if comp:
                d = inc - W[5][i]
                ynew[i] = y[i] + d
                W[6][i] = (ynew[i] - y[i]) - d
            else:
                ynew[i] = y[i] + inc
        return 0

    def commit(ws, par, y, h):
        if par[0] != 0.0:
            W = ws[0]
            for i in range(m):
                W[5][i] = W[6][i]

    return alloc, start, step, commit


RK4_KERNEL = StepKernel("rk4", rk4_kernel, stats=("n_rhs",), work_per_step=8.0)


def compensated_rk4_step(F, t, y, h, k1, carry):
    """One RK4 step of ``y' = F(t, y)`` from ``(t, y)`` with ``k1 = F(t, y)`` given, added with the
    compensated sum: returns ``(y_new, carry_new)`` (the kernel's arithmetic, interpreted; ``F``
    returns an ndarray and counts itself)."""
    y = np.asarray(y, dtype=float).tolist()

    def rhs(ts, yy, sel, J, jfree, out):
        out[:] = F(ts, np.array(yy))
        return 0
    fns = SimpleNamespace(rhs=rhs, m=len(y), zeros=lambda n: [0.0] * n,
                          zeros2=lambda r, c: [[0.0] * c for _ in range(r)])
    alloc, _, step, commit = rk4_kernel(fns, None)
    ws = alloc(y, None)
    W = ws[0]
    W[0][:] = np.asarray(k1, dtype=float).tolist()
    W[5][:] = np.asarray(carry, dtype=float).tolist()
    W[7][0] = 1.0
    y_new = [0.0] * len(y)
    step(ws, [1.0], [0.0], t, y, h, 0.0, False, (), True, y_new)
    return np.array(y_new), np.array(W[6])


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
        return {"carry": np.array(ws[0][5])} if self.compensated else {}

    def work_from_extra(self, ws, extra):
        if "carry" in extra:
            ws[0][5][:] = list(extra["carry"])
