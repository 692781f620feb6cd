"""The plan of a sweep: validated inputs, the reference grids and the run tasks (:class:`SweepPlan`)."""
from __future__ import annotations

import math
import os
from dataclasses import dataclass
from typing import Any, Callable

from .. import budget
from ..case import SweepDefaults, case_key, get_case
from ..errors import InputError
from ..fast import dispatch
from ..runspec import RunSpec
from ..settings import SAME_TIME
from .analysis import Sweep, column_order, fitted_orders, table_row
from .execute import Task, warm_jacobians
from .reference import CHECK_SOLVER, REFERENCE_SOLVER, prepare_reference


def defaults_for(case) -> SweepDefaults:
    """The default sweep ``case`` declares (:meth:`harness.case.Case.sweep_defaults`)."""
    return case.sweep_defaults()


def parse_list(text, name: str, positive: bool = True) -> list:
    """``"a,b,c"`` -> floats; empty, non-numeric or (``positive``) non-positive entries are bad input."""
    if isinstance(text, (list, tuple)):
        items = list(text)
    else:
        items = [s for s in str(text).split(",")]
    if not items or all(str(s).strip() == "" for s in items):
        raise InputError(f"{name} is empty; give a comma list of numbers > 0, e.g. 0.02,0.01,0.005")
    out = []
    for s in items:
        try:
            v = float(s)
        except (TypeError, ValueError):
            raise InputError(f"{name}: {s!r} is not a number (give a comma list of numbers > 0)") from None
        if not math.isfinite(v) or (positive and v <= 0):
            raise InputError(f"{name}: {s!r} must be a finite number > 0")
        out.append(v)
    if len(set(out)) != len(out):
        raise InputError(f"{name}: {text!r} repeats a value")
    return out


def common_grid(hs, max_ratio: int = 2000) -> float | None:
    """The largest ``dt`` with every ``h / dt`` an integer (to 1e-9 relative), or None."""
    hmin = min(hs)
    for k in range(1, max_ratio + 1):
        dt = hmin / k
        if all(abs(h / dt - round(h / dt)) < SAME_TIME * (h / dt) for h in hs):
            return dt
    return None




def _validate(solvers, jobs, executor, scheduler):
    """The solver objects of ``solvers``; bad names, settings, jobs or executor are bad input."""
    from solvers import make_solver
    from solvers.base import SettingsError

    if isinstance(solvers, str):
        solvers = [s for s in solvers.split(",")]
    solvers = [str(s).strip() for s in solvers]
    if not solvers or any(not s for s in solvers):
        raise InputError(f"--solvers {','.join(solvers)!r}: give a comma list of solver names "
                         f"(see `python -m harness solvers`)")
    objs = []
    for s in solvers:
        try:
            objs.append(make_solver(s))
        except SettingsError as exc:
            raise InputError(str(exc)) from None
    if len(set(o.spec for o in objs)) != len(objs):
        raise InputError(f"--solvers {','.join(solvers)}: a solver appears twice")
    if jobs is not None and (not isinstance(jobs, int) or jobs < 1):
        raise InputError(f"--jobs {jobs!r} must be an integer >= 1")
    if executor not in ("local", "dask"):
        raise InputError(f"--executor {executor!r}: valid are local, dask")
    if executor == "dask":
        try:
            import distributed  # noqa: F401
        except ImportError:
            raise InputError("--executor dask needs dask.distributed: pip install 'harness[dask]'") from None
        if not scheduler:
            raise InputError("--executor dask needs --scheduler ADDRESS (e.g. tcp://127.0.0.1:8786)")
    return objs


@dataclass
class SweepPlan:
    """A sweep before its runs: the validated inputs, the reference preparations per grid
    (:class:`PreparedReference`) and the run ``tasks`` (dicts for :func:`run_task`).
    :meth:`finish` turns the task results and the references' tight runs into the :class:`Sweep`;
    where the runs were computed (serially, a pool, a cluster) does not change a number."""

    case: Any
    objs: list
    params: dict
    p: dict
    setup: Any
    dflt: SweepDefaults
    hs: list
    tols: list
    jobs: int
    groups: dict
    refs: dict
    tasks: list
    damp: Any
    omega: Any
    executor: str
    check: bool
    breakpoint_aware: bool
    land_on_events: bool

    def ref_jobs(self) -> list:
        """``((grid, which), (case name, spec, params, t_end, dt))`` of every tight run still needed."""
        return [((g, which), (case_key(self.case), spec, prep.params, prep.t_end, prep.dt))
                for g, prep in self.refs.items() for which, spec in prep.needed]

    def complete(self, run_for: Callable, reference_for: Callable) -> "Sweep":
        """The :class:`Sweep` from runs the caller provides: ``run_for(task)`` returns the
        :class:`harness.simulate.Run` of a task (an exception is that row's error),
        ``reference_for(key, args)`` the tight run of :meth:`ref_jobs`' entry ``(key, args)``.
        Where the runs come from (a pool started early, a cache) never changes a number."""
        from .execute import task_error, task_result

        ref_runs = {key: reference_for(key, args) for key, args in self.ref_jobs()}
        results = {}
        for t in self.tasks:
            try:
                results[t.index] = task_result(t, run_for(t))
            except Exception as exc:  # noqa: BLE001  (a failed run is a row)
                results[t.index] = task_error(t, exc)
        return self.finish(results, ref_runs)

    def finish(self, results: dict, ref_runs: dict) -> "Sweep":
        import pandas as pd

        from ..version import versions

        case_obj, p, setup, dflt = self.case, self.p, self.setup, self.dflt
        refs = {g: prep.finish({w: r for (gg, w), r in ref_runs.items() if gg == g})
                for g, prep in self.refs.items()}
        ref_of_h = {h: refs[g] for g, members in self.groups.items() for h in members}
        adaptive_grid = next(iter(self.groups))
        rows = []
        for t in self.tasks:
            res = results[t.index]
            ref = ref_of_h.get(t.run.h, refs[adaptive_grid])
            rows.append(table_row(case_obj, p, t, res, ref, self.damp, self.omega, setup, dflt))
        table = pd.DataFrame(rows)
        orders = fitted_orders(table, self.objs, refs, setup)
        table = column_order(table)
        ref_info = {"grids": {repr(g): r.info for g, r in refs.items()},
                    "kind": next(iter(refs.values())).kind}
        first = next(iter(refs.values())).info
        ref_info.update({k: first.get(k) for k in ("source", "solver", "status", "delta_E", "agreement")
                         if k in first})
        meta = {"case": case_obj.name, "params": p, "solvers": [o.spec for o in self.objs],
                "hs": self.hs, "tols": self.tols, "atol_ratio": dflt.atol_ratio,
                "t_end": setup.t_end, "jobs": self.jobs, "executor": self.executor,
                "breakpoint_aware": self.breakpoint_aware, "land_on_events": self.land_on_events,
                "damping": None if self.damp is None else self.damp.__dict__,
                "linear_omega": self.omega, "reference_solver": REFERENCE_SOLVER,
                "check_solver": CHECK_SOLVER if self.check else None, "versions": versions()}
        return Sweep(case_obj.name, p, table, orders, ref_info, meta,
                     finished=setup.problem.finished_statuses)




def plan_sweep(case, solvers=None, hs=None, params: dict | None = None, tols=None,
               jobs: int | None = None, executor: str = "local", scheduler=None, cache=True,
               check: bool = True, breakpoint_aware: bool = False,
               land_on_events: bool = False) -> SweepPlan:
    """Validate the inputs of :func:`sweep` (same arguments), compile the model, prepare the
    references (exact, cached or still to run) and list the run tasks."""
    from solvers import unavailable

    case_obj = get_case(case)
    dflt = defaults_for(case_obj)
    # a default solver of an optional family that is not installed is left out (naming it is an error)
    solvers = [s for s in dflt.solvers if not unavailable(s)] if solvers is None else solvers
    objs = _validate(solvers, jobs, executor, scheduler)
    params = {**dflt.params, **(params or {})}
    p = case_obj.resolve(params)
    setup = case_obj.setup(params)  # compiles the model once, before any worker is forked
    warm_jacobians(setup, objs, check)
    # the tight reference and the adaptive runs on the compiled kernels, compiled once here
    dispatch.warm_adaptive(setup.problem)
    t_end = setup.t_end
    fixed = [o for o in objs if not o.adaptive]
    adaptive = [o for o in objs if o.adaptive]
    hs = parse_list(dflt.hs if hs is None else hs, "--h") if fixed else []
    tols = parse_list(dflt.tols if tols is None else tols, "--tols") if adaptive else []
    for h in hs:
        if h > t_end:
            raise InputError(f"--h {h:g} is larger than t_end = {t_end:g} s")
        budget.check_fixed_step(h, t_end, setup.problem)
    for o in adaptive:
        budget.check_adaptive(o, t_end, setup.problem)
    jobs = jobs or os.cpu_count() or 1
    damp = dflt.damping_for(p)
    if damp is not None and damp.coordinate not in setup.problem.names:
        damp = None
    omega = dflt.linear_omega(p) if dflt.linear_omega else None

    # the reference grid(s): one grid containing every swept grid where possible
    dt = common_grid(hs) if hs else None
    groups = {dt: list(hs)} if (dt is not None or not hs) else {h: [h] for h in hs}
    if not hs:
        groups = {float(case_obj.h): []}
    t_last = {h: round(t_end / h) * h for h in hs}
    t_ref_end = max([t_end] + list(t_last.values()))
    budget.check_masses(case_obj.name, setup.problem, t_ref_end)
    for g in groups:
        budget.check_output_grid(g, t_ref_end, setup.problem)
    refs = {g: prepare_reference(case_obj, params, t_ref_end, g, cache=cache, check=check)
            for g in groups}
    adaptive_grid = next(iter(groups))

    rows = []                                       # (solver, tol, label, RunSpec)
    for o in objs:
        if o.adaptive:
            # a spec that sets its own tolerance is one run; otherwise the tolerances are swept
            # (the solver's relative tolerance = tol, its absolute one, if it has one, ratio * tol)
            own_tol = o.sets_own_tolerance()
            rel = o.tolerance("relative")
            if rel is None:
                raise InputError(f"sweep: adaptive solver {o.name!r} declares no relative tolerance "
                                 f"to sweep (a setting Param(..., tolerance='relative'))")
            for tol in ([rel[1]] if own_tol else tols):
                spec = o.spec if own_tol else o.with_tolerances(
                    tol, dflt.atol_ratio * tol if o.tolerance("absolute") else None).spec
                rows.append((o.spec, tol, f"{o.spec} tol={tol:g}",
                             RunSpec.of(case_obj, spec, params, output_dt=adaptive_grid)))
        else:
            for h in sorted(hs, reverse=True):
                rows.append((o.spec, None, f"{o.spec} h={h:g}",
                             RunSpec.of(case_obj, o.spec, params, h=h,
                                        breakpoint_aware=breakpoint_aware,
                                        land_on_events=land_on_events)))
    tasks = [Task(i, label, solver, tol, spec) for i, (solver, tol, label, spec) in enumerate(rows)]
    return SweepPlan(case_obj, objs, params, p, setup, dflt, hs, tols, jobs, groups, refs, tasks,
                     damp, omega, executor, check, breakpoint_aware, land_on_events)



