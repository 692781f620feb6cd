"""Classical fourth-order Runge-Kutta with a fixed step (the paper's integrator)."""
from __future__ import annotations

from .base import FixedStepSolver, StepState, register


@register
class RK4(FixedStepSolver):
    """Classical RK4 on ``y' = F(t, y)``, ``y = [q, q', Z_T, Z]``; four RHS evaluations a step.

    Contact states and law pieces are evaluated per stage by the evaluator (the specs' plain
    convention) unless the driver freezes them for the step.
    """

    name = "rk4"
    order = 4
    description = "classical Runge-Kutta, fixed step h"

    def step(self, ev, t, state, h):
        y = state.y
        F = ev.F
        k1 = F(t, y)
        k2 = F(t + 0.5 * h, y + 0.5 * h * k1)
        k3 = F(t + 0.5 * h, y + 0.5 * h * k2)
        k4 = F(t + h, y + h * k3)
        return StepState(y + (h / 6.0) * (k1 + 2.0 * k2 + 2.0 * k3 + k4))
