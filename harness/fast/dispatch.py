"""Choosing the backend of a fixed-step run (the driver's one hook into :mod:`harness.fast`)."""
from __future__ import annotations

import math
import time

import numpy as np

from solvers.errors import SingularMassMatrix

from ..evaluator import Evaluator
from . import BACKENDS, compiled, postprocess

#: estimated numba compile time [s] = JIT_BASE_S + JIT_PER_LINE_S * (lines of the generated module),
#: times JIT_JAC_FACTOR for a kernel that uses the Jacobian kernel (measured on 2 loaded cores:
#: excavator RK4 loop ~10-20 s, its generalized-alpha loop ~20-30 s)
JIT_BASE_S, JIT_PER_LINE_S, JIT_JAC_FACTOR = 3.0, 0.01, 2.5


def _why_not(problem, solver, land_on_events) -> str | None:
    if problem.numba_source is None:
        return "this model has no generated numba module (a law type without generated form)"
    if getattr(solver, "kernel", None) is None:
        return f"{solver.name} declares no step kernel (solvers.base, rule 7)"
    if land_on_events:
        return "land_on_events runs on the interpreted driver"
    if not compiled.numba_available():
        return "numba is not importable"
    return None


def _interpreted_estimate_s(problem, y0, n_steps, kernel) -> float:
    """Seconds the interpreted loop and post-processing would take (one RHS timed)."""
    t0 = time.perf_counter()
    for _ in range(5):
        problem.rhs(0.0, y0)
    return (time.perf_counter() - t0) / 5 * kernel.work_per_step * n_steps


class CompiledRunner:
    """A fixed-step run on the compiled loop: ``__call__`` is the loop, ``post`` the post-processing."""

    def __init__(self, problem, solver):
        self.problem, self.solver, self.kernel = problem, solver, solver.kernel
        self.par = solver.kernel_params()
        self.mod = compiled.load(problem, self.kernel)
        self.load_s = self.mod.load_s
        self.jit_s = compiled.warm(self.mod, problem, self.kernel, self.par)
        self.loop = getattr(self.mod, f"loop_{self.kernel.name}")

    def post(self, problem, ts, ys):
        return postprocess.columns(problem, ts, ys, postprocess.compiled_table(self.mod))


def compiled_runner(problem, solver, backend: str, land_on_events: bool, h: float, t_end: float,
                    y0=None):
    """A :class:`CompiledRunner` if ``backend`` (``auto``/``python``/``numba``) selects the compiled
    loop for this run, else None.  ``numba`` where the compiled loop does not apply is bad input."""
    from ..errors import InputError

    if backend not in BACKENDS:
        raise InputError(f"backend={backend!r} is not one of {', '.join(BACKENDS)}")
    if backend == "python":
        return None
    why = _why_not(problem, solver, land_on_events)
    if why is not None:
        if backend == "numba":
            raise InputError(f"backend='numba' is not available here: {why} (use backend='auto' or 'python')")
        return None
    if backend == "auto" and not compiled.is_compiled(problem, solver.kernel):
        if y0 is None or not _pays_off(problem, solver.kernel, y0, int(round(t_end / h))):
            return None
    return CompiledRunner(problem, solver)


def _pays_off(problem, kernel, y0, n_steps: int) -> bool:
    """True if ``n_steps`` interpreted steps of ``kernel`` would take longer than compiling its loop
    (:data:`JIT_BASE_S` ...)."""
    try:
        est = _interpreted_estimate_s(problem, y0, n_steps, kernel)
    except ArithmeticError:  # singular mass matrix at t = 0: the driver reports "diverged"
        return False
    n_lines = problem.numba_source.count("\n")
    jit = (JIT_BASE_S + JIT_PER_LINE_S * n_lines) * (JIT_JAC_FACTOR if kernel.uses_jacobian else 1.0)
    return est >= jit


def adaptive_evaluator(problem, backend: str):
    """For adaptive (solve_ivp) runs: an evaluator whose ``F`` is the compiled kernel, or None.

    ``auto`` uses it only when the kernel is already in numba's disk cache (a solve_ivp run is
    rarely long enough to pay for the JIT); ``numba`` compiles it if needed.
    """
    from ..errors import InputError

    if backend not in BACKENDS:
        raise InputError(f"backend={backend!r} is not one of {', '.join(BACKENDS)}")
    if backend == "python" or problem.numba_source is None or not compiled.numba_available():
        if backend == "numba":
            raise InputError("backend='numba' is not available here: numba is not importable or the "
                             "model has no generated numba module (use backend='auto' or 'python')")
        return None
    if backend == "auto" and not compiled.is_compiled(problem):
        return None
    return CompiledEvaluator(problem, compiled.load(problem))


def warm_adaptive(problem) -> None:
    """Compile now (or load from numba's disk cache) the model's kernels that adaptive runs call,
    so that ``auto`` runs of this model use them (:func:`adaptive_evaluator`): for a sweep, whose
    tight reference and tolerance ladder make hundreds of thousands of evaluations (excavator3d:
    137 us interpreted, 2.9 us compiled; its compile takes about 10 s once per machine).  The
    post-processing kernel is not compiled here (excavator3d: 30 s more).  A model without a numba
    module, or numba missing: nothing."""
    if problem.numba_source is None or not compiled.numba_available():
        return
    compiled.warm(compiled.load(problem), problem)


def _state(y) -> np.ndarray:
    """``y`` as the compiled kernels take it: float, C-contiguous and writeable (a read-only array,
    as some solvers pass, is another numba signature: compiled anew, and numba's rewritten index
    then no longer matches its recorded digest)."""
    y = np.ascontiguousarray(y, dtype=float)
    return y if y.flags.writeable else y.copy()


class CompiledEvaluator(Evaluator):
    """:class:`harness.simulate.Evaluator` with ``F`` evaluated by the compiled kernel ``rhs_nb``
    (the same statements as the interpreted fused ``rhs``; everything else interpreted)."""

    def __init__(self, problem, mod):
        super().__init__(problem)
        self.mod = mod
        self._kernel = mod.rhs_nb
        self._J0 = np.zeros(max(len(problem.contact_names), 1))
        self._J_list, self._J_arr = None, self._J0
        self.jit_s = compiled.warm(mod, problem)
        self._gaps_k, self._stops_k = mod.gaps_nb, mod.stops_nb
        self._nc, self._ns = len(problem.contact_names), len(problem.stop_names)
        self.load_s = mod.load_s

    def F(self, t, y):
        self.n_rhs += 1
        y = _state(y)
        out = np.empty(y.shape[0])
        sel = t if self.select is None else self.select
        J = self.J
        if J is None:
            err = self._kernel(t, y, sel, self._J0, True, out)
        else:
            if J is not self._J_list:
                self._J_list, self._J_arr = J, np.array(J, float) if len(J) else self._J0
            err = self._kernel(t, y, sel, self._J_arr, False, out)
        if err:
            raise SingularMassMatrix(f"mass matrix not positive definite at t = {t:.6g} s")
        return out

    def _values(self, kernel, count, t, y):
        """``count`` values of a compiled per-state kernel (laws at the segment's pieces)."""
        if not count:
            return []
        out = np.empty(count)
        kernel(t, _state(y), t if self.select is None else self.select, out)
        return out

    def gaps(self, t, y):
        """The event functions' gaps, by the compiled kernel."""
        return self._values(self._gaps_k, self._nc, t, y)

    def stop_values(self, t, y):
        return self._values(self._stops_k, self._ns, t, y)

def kernel_module(problem, backend: str):
    """Under ``auto``, for a fixed-step run on the interpreted loop: the model's compiled module
    (:func:`kernel_step_functions`) when numba's cache already holds its kernels (a sweep or an
    adaptive run compiled them), else None.  It costs a load, never a compile."""
    if (backend != "auto" or problem.numba_source is None or not compiled.numba_available()
            or not compiled.is_compiled(problem)):
        return None
    mod = compiled.load(problem)
    compiled.warm(mod, problem)
    return mod


def kernel_step_functions(problem, mod):
    """:meth:`harness.problem.Problem.step_functions` with the model's compiled kernels (``rhs_nb``,
    ``eom_nb``, ``gaps_nb``, ``stops_nb`` of ``mod``) in place of the interpreted generated code:
    the interpreted loop's work vectors (lists) are copied to and from arrays at each call.
    ``eom_nb`` is taken where numba's cache holds it (it is not compiled for this: crane3d 10 s),
    else the interpreted one; the Jacobian stays interpreted.  Built once per problem and module."""
    from types import SimpleNamespace

    memo = problem.memo.setdefault("kernel_step_functions", {})
    if id(mod) in memo:
        return memo[id(mod)]
    base = problem.step_functions()
    n, nc, ns, m = base.n, base.nc, base.ns, base.m
    ne = n * n + 2 * n + 2
    J0 = np.zeros(max(nc, 1))

    def contacts(J, jfree):
        return J0 if jfree or not nc else np.array(J, float)

    def rhs(t, y, sel, J, jfree, out):
        o = np.empty(m)
        if mod.rhs_nb(float(t), np.array(y, float), float(sel), contacts(J, jfree), bool(jfree), o):
            out[:] = [math.nan] * m
            return 1
        out[:] = o.tolist()
        return 0

    def eom(t, y, sel, J, jfree, out):
        o = np.empty(ne)
        mod.eom_nb(float(t), np.array(y, float), float(sel), contacts(J, jfree), bool(jfree), o)
        out[:] = o.tolist()
        return 0

    def values(kernel, count):
        def fn(t, y, sel, out):
            if count:
                o = np.empty(count)
                kernel(float(t), np.array(y, float), float(sel), o)
                out[:count] = o.tolist()
            return 0
        return fn

    if not compiled.is_compiled(problem, function="eom_nb"):
        eom = base.eom
    fns = SimpleNamespace(**{**vars(base), "rhs": rhs, "eom": eom, "gaps": values(mod.gaps_nb, nc),
                             "stops": values(mod.stops_nb, ns)})
    memo[id(mod)] = fns
    return fns


def postprocessor(problem, runner, evaluator=None, module=None, backend: str = "auto"):
    """The post-processing of a run (:func:`harness.fast.postprocess.columns`): the compiled table
    of a compiled run (a fixed-step ``runner``; an adaptive run's compiled ``evaluator`` or an
    interpreted loop on the compiled kernels of ``module`` where ``post_all`` is in numba's cache,
    or compiled now under ``backend='numba'``), else the generated one-call version."""
    if runner is not None:
        return runner.post
    if isinstance(evaluator, CompiledEvaluator):
        module = evaluator.mod
    if module is not None and (backend == "numba" or compiled.is_compiled(problem, function="post_all")):
        return lambda p, ts, ys: postprocess.columns(p, ts, ys, postprocess.compiled_table(module))
    return lambda p, ts, ys: postprocess.columns(p, ts, ys, postprocess.interpreted_table)
