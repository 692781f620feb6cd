"""Choosing the backend of a fixed-step run (the driver's one hook into :mod:`harness.fast`)."""
from __future__ import annotations

import time

import numpy as np

from . import BACKENDS, compiled, loops

#: estimated numba compile time [s] = JIT_BASE_S + JIT_PER_LINE_S * (lines of the generated module)
JIT_BASE_S, JIT_PER_LINE_S = 2.0, 0.01


def _supported(solver) -> str | None:
    """The compiled loop's name for ``solver``, or None."""
    from solvers.rk4 import RK4

    if type(solver) is RK4:
        return "rk4"
    return None


def _why_not(problem, solver, land_on_events) -> str | None:
    if problem._numba_src is None:
        return "this model has no generated numba module (a law type without generated form)"
    if _supported(solver) is None:
        return f"the compiled loop covers rk4, not {solver.name}"
    if land_on_events:
        return "land_on_events runs on the interpreted driver"
    if not compiled.numba_available():
        return "numba is not importable"
    return None


def _interpreted_estimate_s(problem, y0, n_steps) -> float:
    """Seconds the interpreted loop and post-processing would take (one RHS timed, 8 a step)."""
    t0 = time.perf_counter()
    for _ in range(5):
        problem.rhs(0.0, y0)
    return (time.perf_counter() - t0) / 5 * 8 * n_steps


class CompiledRunner:
    """A fixed-step run on the compiled loop: ``__call__`` is the loop, ``post`` the post-processing."""

    def __init__(self, problem, kind):
        self.problem, self.kind = problem, kind
        self.mod = compiled.load(problem)
        self.load_s = self.mod.load_s
        self.jit_s = compiled.warm(self.mod, problem)

    def __call__(self, setup, h, t_end, breakpoint_aware):
        y0 = np.concatenate([setup.q0, setup.qd0, [0.0, 0.0]])
        return loops.rk4_compiled(self.mod, self.problem, y0, h, t_end, breakpoint_aware)

    def post(self, problem, ts, ys):
        return loops.postprocess_compiled(self.mod, problem, ts, ys)


def compiled_runner(problem, solver, backend: str, land_on_events: bool, h: float, t_end: float,
                    y0=None):
    """A :class:`CompiledRunner` if ``backend`` (``auto``/``python``/``numba``) selects the compiled
    loop for this run, else None.  ``numba`` where the compiled loop does not apply is bad input."""
    from ..case import InputError

    if backend not in BACKENDS:
        raise InputError(f"backend={backend!r} is not one of {', '.join(BACKENDS)}")
    if backend == "python":
        return None
    why = _why_not(problem, solver, land_on_events)
    if why is not None:
        if backend == "numba":
            raise InputError(f"backend='numba' is not available here: {why} (use backend='auto' or 'python')")
        return None
    kind = _supported(solver)
    if backend == "auto" and not compiled.is_compiled(problem):
        n_lines = problem._numba_src.count("\n")
        if y0 is None:
            return None
        est = _interpreted_estimate_s(problem, y0, int(round(t_end / h)))
        if est < JIT_BASE_S + JIT_PER_LINE_S * n_lines:
            return None
    return CompiledRunner(problem, kind)
