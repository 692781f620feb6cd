"""Interchangeable integrators behind one interface (:mod:`solvers.base`), one module a family;
:mod:`solvers.catalogue` finds them by name."""
from .base import (AdaptiveSolver, FixedStepSolver, Param, SegmentResult, SettingsError, Solver,
                   StepState, register, registry)
from .catalogue import ENTRY_POINT_GROUP, load_all, make_solver, origin, plugins, unavailable

__all__ = ["AdaptiveSolver", "FixedStepSolver", "Param", "SegmentResult", "SettingsError", "Solver",
           "StepState", "make_solver", "register", "registry", "load_all", "unavailable"]
