"""Classical fourth-order Runge-Kutta with a fixed step (the paper's integrator)."""
from __future__ import annotations

import numpy as np

from .base import FixedStepSolver, Param, StepState, register

SUMMATIONS = ("compensated", "plain")


def _summation_check(v):
    return None if v in SUMMATIONS else f"is not one of {', '.join(SUMMATIONS)}"


def rk4_increment(F, t, y, h, k1=None):
    """``y_{n+1} - y_n`` of one classical RK4 step of size ``h`` from ``(t, y)``; ``k1 = F(t, y)`` if
    the caller has it."""
    k1 = F(t, y) if k1 is None else k1
    k2 = F(t + 0.5 * h, y + 0.5 * h * k1)
    k3 = F(t + 0.5 * h, y + 0.5 * h * k2)
    k4 = F(t + h, y + h * k3)
    return (h / 6.0) * (k1 + 2.0 * k2 + 2.0 * k3 + k4)


def compensated_add(y, incr, carry):
    """Kahan's compensated ``y + incr``: returns ``(y_new, carry_new)``; ``carry`` is the rounding
    error of the previous addition (start with zeros)."""
    d = incr - carry
    y_new = y + d
    return y_new, (y_new - y) - d


@register
class RK4(FixedStepSolver):
    """Classical RK4 on ``y' = F(t, y)``, ``y = [q, q', Z_T, Z]``; four RHS evaluations a step.

    Contact states and law pieces are evaluated per stage by the evaluator (the specs' plain
    convention) unless the driver freezes them for the step.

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

    @property
    def compensated(self) -> bool:
        return self.settings["summation"] == "compensated"

    def start(self, ev, t0, y0):
        y = np.array(y0, dtype=float)
        return StepState(y, {"carry": np.zeros_like(y)} if self.compensated else {})

    def step(self, ev, t, state, h):
        incr = rk4_increment(ev.F, t, state.y, h)
        if not self.compensated:
            return StepState(state.y + incr)
        y_new, carry = compensated_add(state.y, incr, state.extra["carry"])
        return StepState(y_new, {"carry": carry})
