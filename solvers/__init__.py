"""Interchangeable integrators behind one interface (:mod:`solvers.base`), one module a family."""
from .base import (AdaptiveSolver, FixedStepSolver, Param, SegmentResult, SettingsError, Solver,
                   StepState, make_solver, register, registry)

_FAMILIES = ("rk4", "scipy_ivp", "newmark", "energy_adaptive", "sundials")


def load_all():
    """Import every solver family so that it registers itself."""
    import importlib

    for fam in _FAMILIES:
        try:
            importlib.import_module(f"{__name__}.{fam}")
        except ModuleNotFoundError as exc:
            if exc.name != f"{__name__}.{fam}":
                raise


def unavailable(spec) -> str | None:
    """Why the solver named in ``spec`` cannot run in this installation (an optional package is
    missing: the message gives the install command), or None."""
    load_all()
    cls = registry.get(str(spec).split(":")[0].strip())
    return getattr(cls, "missing", None)


__all__ = ["AdaptiveSolver", "FixedStepSolver", "Param", "SegmentResult", "SettingsError", "Solver",
           "StepState", "make_solver", "register", "registry", "load_all", "unavailable"]
