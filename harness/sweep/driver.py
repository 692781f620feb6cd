"""The sweep's driver: plan it, run its tasks where asked, judge them (one function, :func:`sweep`)."""
from __future__ import annotations

from ..progress import Bar
from .analysis import Sweep, check_out
from .execute import map_dask, map_local, map_local_with_refs
from .plan import plan_sweep
from .reference import tight_run


def sweep(case, solvers=None, hs=None, params: dict | None = None, tols=None, jobs: int | None = None,
          out=None, progress=None, executor: str = "local", scheduler=None, cache=True,
          check: bool = True, breakpoint_aware: bool = False, land_on_events: bool = False) -> Sweep:
    """Run the convergence sweep of ``case`` and return a :class:`Sweep` (written to ``out`` if given).

    Parameters
    ----------
    case : anything :func:`harness.case.get_case` accepts (a name, ``file.py:Class``,
        ``module:Class``, a Case instance or subclass).
    solvers : solver specs ``NAME[:KEY=VALUE]...`` (list or comma string); default: the case's
        entry of :data:`DEFAULT_SWEEPS`.
    hs : step sizes [s] of the fixed-step solvers (default: the case's).
    params : case parameters (``--set``).
    tols : tolerances of the adaptive solvers (``rtol = tol``, ``atol = atol_ratio * tol``); an
        adaptive spec that sets ``rtol`` itself is run once.
    jobs : parallel worker processes (default: the number of cores); results do not depend on it.
    out : folder to write the files into (see :meth:`Sweep.write`).
    progress : the stderr progress bar: None (only if stderr is a terminal), True, False
        (:mod:`harness.progress`).
    executor : ``"local"`` (process pool) or ``"dask"`` (an existing dask.distributed cluster at
        ``scheduler``, an address or a ``distributed.Client``).
    cache : reference cache: True (``references/`` below :func:`harness.settings.cache_root`),
        False, or a folder.
    check : also run the reference's independent check solver.
    breakpoint_aware : fixed-step runs split their steps at law breakpoints.
    land_on_events : fixed-step runs also cut their steps at located contact switches (``err_ref``
        and the damping are then measured on the points ``t_n = n h`` of the run).
    """
    if out is not None:
        check_out(out)
    plan = plan_sweep(case, solvers, hs, params=params, tols=tols, jobs=jobs, executor=executor,
                      scheduler=scheduler, cache=cache, check=check,
                      breakpoint_aware=breakpoint_aware, land_on_events=land_on_events)
    bar = Bar(0, f"sweep {plan.case.name}", enabled=progress)
    if executor == "dask" or plan.jobs <= 1:
        ref_runs = {}
        for g, prep in plan.refs.items():
            for which, spec in prep.needed:
                bar.log(f"reference: {spec} on {plan.case.name} (t_end = {prep.t_end:g} s, grid "
                        f"{prep.dt:g} s)" if which == "reference" else f"reference check: {spec}")
                ref_runs[(g, which)] = tight_run(plan.case, spec, prep.params, prep.t_end, prep.dt)
        bar.total = len(plan.tasks)
        if executor == "dask":
            results = map_dask(plan.tasks, scheduler, bar)
        else:
            results = map_local(plan.tasks, plan.jobs, bar)
    else:
        # one pool for the reference's tight runs and the grid: both cores busy from the start
        results, ref_runs = map_local_with_refs(plan, bar)
    sw = plan.finish(results, ref_runs)
    if out is not None:
        sw.write(out)
    return sw

