"""Running a sweep's tasks: serially, in the local process pool (:mod:`harness.processes`) or on a
Dask cluster; where a task runs never changes a number."""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..case import get_case
from ..runspec import RunSpec
from ..settings import SAME_TIME
from .reference import tight_run



@dataclass(frozen=True)
class Task:
    """One run of a sweep: its :class:`harness.runspec.RunSpec`, the solver as swept (``solver``,
    without the swept tolerance), the tolerance ``tol`` of an adaptive run (None: fixed step),
    its position ``index`` in the table and a ``label`` for progress lines."""

    index: int
    label: str
    solver: str
    tol: float | None
    run: RunSpec


def run_task(task: Task) -> dict:
    """One run of the sweep (executed in a worker): its summary numbers and its coordinates on the
    comparison grid.  Any exception is recorded as the row's status, never raised."""
    try:
        r = run_of_task(task)
    except Exception as exc:  # noqa: BLE001  (a failed run is a row, not the end of the sweep)
        return task_error(task, exc)
    return task_result(task, r)


def run_of_task(task: Task):
    """The :class:`harness.simulate.Run` of a sweep task (exceptions propagate)."""
    warm_case(task.run.case, task.run.param_dict, task.run.solver)
    return task.run.run()


def task_error(task: Task, exc: BaseException) -> dict:
    """The result record of a task whose run raised ``exc``."""
    msg = f"{type(exc).__name__}: {exc}".splitlines()[0]
    return {"index": task.index, "status": "error", "message": msg, "t": np.empty(0),
            "q": np.empty((0, 0))}


def task_result(task: Task, r) -> dict:
    """The result record of a task from its finished run ``r``."""
    out = {"index": task.index}
    t, q = np.asarray(r.t, float), np.asarray(r.q, float)
    if task.run.h is not None:
        keep = _on_grid(t, task.run.h)
        t, q = t[keep], q[keep]
    st = r.stats
    sizes = np.asarray(r.step_sizes, float)
    out.update(status=r.status, message=r.message, delta_E=r.delta_E, delta_K=r.delta_K,
               delta_P=r.delta_P, max_abs_C=r.max_abs_C, n_rhs=int(st.get("n_rhs", 0)),
               n_jac=int(st.get("n_jac", 0)), n_steps=int(st.get("n_steps", 0)),
               n_rejected=int(st.get("n_rejected", 0)), wall_s=float(st.get("wall_s", math.nan)),
               t_stop=float(r.t_stop), h_min=float(sizes.min()) if sizes.size else math.nan,
               h_max=float(sizes.max()) if sizes.size else math.nan, n_events=len(r.events),
               warnings=list(r.warnings), names=list(r.names), t=t, q=q)
    return out


_WARMED: set = set()


def solver_class(solver: str):
    """The registered class of the solver named by the spec ``solver`` (None: unknown here)."""
    from solvers import load_all, registry

    load_all()
    return registry.get(str(solver).split(":")[0])


def _implicit(solver: str, cls=None) -> bool:
    """True if the solver named by the spec ``solver`` (its class ``cls`` where known) uses the
    Jacobians (or is unknown here)."""
    cls = cls or solver_class(solver)
    return True if cls is None else bool(getattr(cls, "implicit", True))


def warm_case(case: str, params, solver: str) -> None:
    """Once per process and problem, for a run of ``solver`` that needs them: the lazily generated
    Jacobians (see :func:`warm_jacobians`) and, for an adaptive solver, the model's compiled kernels
    (:func:`harness.fast.dispatch.warm_adaptive`), so that a worker not forked from a warmed parent
    does not count code generation in a run's ``wall_s``, and a parent that warms before forking
    compiles once for all its workers."""
    from ..fast import dispatch

    cls = solver_class(solver)
    implicit = _implicit(solver, cls)
    adaptive = bool(getattr(cls, "adaptive", False))
    if not (implicit or adaptive):
        return
    setup = get_case(case).setup(params)
    key = (id(setup.problem), implicit, adaptive)
    if key not in _WARMED:
        _WARMED.add(key)
        if implicit:
            _generate_jacobians(setup)
        if adaptive:
            dispatch.warm_adaptive(setup.problem)


def _expected_cost(task) -> float:
    """A rough relative cost of a run (steps ~ 1/h, or ~ tol^(-1/8) for an adaptive solver), so that
    the longest runs start first and the pool's tail is short; results never depend on it."""
    if task.run.h is not None:
        return 1.0 / task.run.h
    return 10.0 * task.tol ** (-1.0 / 8.0)


def map_local(tasks, jobs, progress):
    results = {}
    if jobs <= 1 or len(tasks) <= 1:
        for t in tasks:
            results[t.index] = run_task(t)
            progress.update(t.label)
        return results
    from concurrent.futures import as_completed

    from ..processes import worker_pool

    with worker_pool(min(jobs, len(tasks))) as pool:
        futs = {pool.submit(run_task, t): t for t in sorted(tasks, key=_expected_cost, reverse=True)}
        for f in as_completed(futs):
            t = futs[f]
            try:
                results[t.index] = f.result()
            except Exception as exc:  # noqa: BLE001  (a worker that died)
                results[t.index] = {"index": t.index, "status": "error",
                                       "message": f"{type(exc).__name__}: {exc}".splitlines()[0],
                                       "t": np.empty(0), "q": np.empty((0, 0))}
            progress.update(t.label)
    return results


def map_dask(tasks, scheduler, progress):
    from distributed import Client, as_completed

    own = not isinstance(scheduler, Client)
    client = Client(scheduler) if own else scheduler
    try:
        tasks = sorted(tasks, key=_expected_cost, reverse=True)
        futs = client.map(run_task, tasks, pure=False)
        labels = {f.key: t.label for f, t in zip(futs, tasks)}
        results = {}
        for f in as_completed(futs):
            try:
                res = f.result()
            except Exception as exc:  # noqa: BLE001
                i = futs.index(f)
                res = {"index": tasks[i]["index"], "status": "error",
                       "message": f"{type(exc).__name__}: {exc}".splitlines()[0],
                       "t": np.empty(0), "q": np.empty((0, 0))}
            results[res["index"]] = res
            progress.update(labels[f.key])
        return results
    finally:
        if own:
            client.close()


def map_local_with_refs(plan, progress):
    """``plan``: a :class:`harness.sweep.plan.SweepPlan`.  The reference's tight runs and the grid's runs in one local process pool (the tight runs
    first: the longest), so that no core waits while the reference is computed."""
    from concurrent.futures import as_completed

    from ..processes import worker_pool

    results, ref_runs = {}, {}
    jobs = plan.ref_jobs()
    progress.total = len(plan.tasks) + len(jobs)
    with worker_pool(min(plan.jobs, len(plan.tasks) + len(jobs))) as pool:
        futs = {}
        for key, args in jobs:
            progress.log(f"reference: {args[1]} on {plan.case.name} (t_end = {args[3]:g} s, grid "
                         f"{args[4]:g} s)" if key[1] == "reference" else f"reference check: {args[1]}")
            futs[pool.submit(tight_task, *args)] = ("ref", key, f"reference {args[1]}")
        for t in sorted(plan.tasks, key=_expected_cost, reverse=True):
            futs[pool.submit(run_task, t)] = ("task", t, t.label)
        for f in as_completed(futs):
            kind, what, label = futs[f]
            if kind == "ref":
                ref_runs[what] = f.result()
            else:
                try:
                    results[what.index] = f.result()
                except Exception as exc:  # noqa: BLE001  (a worker that died)
                    results[what.index] = task_error(what, exc)
            progress.update(label)
    return results, ref_runs


def _on_grid(t, h):
    r = np.asarray(t, float) / h
    return np.abs(r - np.round(r)) < SAME_TIME * np.maximum(1.0, r)


def warm_jacobians(setup, objs, check: bool = True):
    """Generate the lazily compiled Jacobians in this process when a solver needs them (an implicit
    one, or the reference's check solver, LSODA, when ``check``), so that the forked workers
    inherit them (and no run's ``wall_s`` contains code generation).  Explicit solvers alone do not
    need them: on a large spatial model they take minutes to generate cold (excavator3d: 235 s)."""
    if any(o.implicit for o in objs) or check:
        _generate_jacobians(setup)


def _generate_jacobians(setup):
    n = setup.problem.n
    try:
        setup.problem.second_order_jacobians(0.0, setup.q0, setup.qd0, np.zeros(n))
    except Exception:  # noqa: BLE001  (a problem without them: the runs will say so)
        pass


def task_cost(task: Task, setup=None) -> float:
    """A rough cost of a task comparable across cases: :func:`_expected_cost` times the case's
    ``t_end`` and number of coordinates (ordering only; never changes a result)."""
    scale = 1.0 if setup is None else setup.t_end * setup.problem.n
    return _expected_cost(task) * scale


def tight_task(case: str, spec: str, params, t_end: float, dt: float):
    """A reference's tight run in a worker (by case name): the :class:`harness.simulate.Run`."""
    warm_case(case, params, spec)
    return tight_run(get_case(case), spec, params, t_end, dt)
