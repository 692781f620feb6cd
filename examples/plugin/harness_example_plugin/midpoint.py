"""``midpoint``: the explicit midpoint rule (Runge's second-order method), written against the public
solver contract of :mod:`solvers.base` (rules 1-3): settings as ``Param``, a ``step`` that calls the
evaluator's first-order right-hand side ``ev.F(t, y)`` on ``y = [q, q', Z_T, Z]``."""
from solvers.base import FixedStepSolver, StepState


class ExplicitMidpoint(FixedStepSolver):
    name = "midpoint"
    order = 2
    description = "explicit midpoint rule (plugin example), fixed step h"
    params = {}

    def step(self, ev, t, state, h):
        y = state.y
        k1 = ev.F(t, y)
        k2 = ev.F(t + h / 2, y + h / 2 * k1)
        return StepState(y + h * k2)
