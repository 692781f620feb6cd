"""The exceptions a solver raises or catches (no dependencies: the harness imports them from here)."""
from __future__ import annotations


class SettingsError(ValueError):
    """A bad solver name or setting (the message names it and what would be right)."""


class ConvergenceError(ArithmeticError):
    """An implicit solver's iteration did not converge on a step; ``t`` [s] is the step's start.

    The fixed-step driver turns it into status ``failed`` with the time (not a traceback).
    """

    def __init__(self, t: float, message: str):
        super().__init__(message)
        self.t = float(t)


class SingularMassMatrix(ArithmeticError):
    """The mass matrix is not positive definite at the state (a degenerate model or a blow-up)."""
