"""The pieces of a report page: figures, tables, notes and sections, plus the build context.

Every figure and table carries the data behind it (a DataFrame written as CSV beside the page), a
caption that says what to see, and the commands that regenerate it.
"""
from __future__ import annotations

import re
import time
from dataclasses import dataclass, field

import pandas as pd

from ..progress import Bar
from ..runspec import RunSpec


def slug(text: str) -> str:
    return re.sub(r"[^A-Za-z0-9]+", "-", text).strip("-").lower()


@dataclass
class Figure:
    """A PNG figure (base64), its caption, the CSV data behind it and the regenerating commands."""

    key: str
    title: str
    png_b64: str
    caption: str
    data: pd.DataFrame | None = None
    commands: list = field(default_factory=list)
    width_px: int = 0


@dataclass
class Table:
    """A table shown in the page (``shown``: formatted strings) and written as CSV (``data``)."""

    key: str
    title: str
    data: pd.DataFrame
    caption: str = ""
    commands: list = field(default_factory=list)
    shown: pd.DataFrame | None = None
    #: optional CSS class per cell (same shape as ``shown``), e.g. "pass"/"fail"
    classes: pd.DataFrame | None = None


@dataclass
class Note:
    """A paragraph; ``kind`` is "info", "missing" (a source module not in this build) or
    "warning" (the numbers beside it are not what they seem: e.g. unlanded fixed steps)."""

    text: str
    kind: str = "info"


@dataclass
class Section:
    title: str
    blocks: list = field(default_factory=list)
    intro: str = ""
    subsections: list = field(default_factory=list)

    @property
    def anchor(self) -> str:
        return slug(self.title)


class Context:
    """State of one report build: options, progress on stderr, a cache of runs."""

    def __init__(self, quick: bool = False, jobs: int | None = None, progress: bool | None = True,
                 cases_cmd: str = ""):
        self.quick = quick
        self.jobs = jobs
        self.status = Bar(None, "report", enabled=progress)   # harness.progress: the stage shown
        self.t0 = time.perf_counter()
        self.runs: dict = {}
        self.cases_cmd = cases_cmd
        self.timings: dict = {}
        self.pool = None
        self.futures: dict = {}
        self.pending_sweeps: dict = {}

    def progress(self, text: str):
        self.status.update(text)

    def run(self, case: str, solver: str = "rk4", h=None, params=None, **kw):
        """:func:`harness.simulate.run`, cached by its :class:`harness.runspec.RunSpec` (one run
        feeds several figures).

        A run the report started early in its pool (:meth:`prefetch`) is taken from there; one
        still queued is taken back and computed here (the main process would only wait)."""
        key = RunSpec.of(case, solver, params, h=h, **kw)
        if key not in self.runs:
            hs = "" if h is None else f" h={h:g}"
            ps = " ".join(f"{k}={v}" for k, v in (params or {}).items())
            fut = self.futures.pop(key, None)
            if fut is not None and not fut.cancel():
                self.progress(f"{case} {ps} run {solver}{hs} (pool)")
                self.runs[key] = fut.result()
            else:
                self.progress(f"{case} {ps} run {solver}{hs}")
                self.runs[key] = key.run()
        return self.runs[key]

    # -- the report's pool: every run and sweep of the page started up front ------------------
    def prefetch(self, cases, planned_runs, sweep_inputs, planned_sweeps):
        """Start, in one process pool of ``jobs`` workers, every sweep's reference and grid runs
        and every run the sections will ask for, the longest first, so that both cores stay busy
        while the main process builds the figures.  A section run that is also a sweep task is
        run once.  The models are compiled here first, so the forked workers inherit them (on a
        cold cache they are generated in a pool first, :meth:`_generate`)."""
        from ..case import get_case
        from ..processes import new_pool

        try:
            from .. import sweep as S
        except ModuleNotFoundError:     # the sections say so; nothing to start
            return
        planned = [(c, [("run", c, params or None, solver) for solver, _, params, _ in planned_runs(c)]
                    + [("sweep", c, sweep_inputs(self, c, sp)) for sp in planned_sweeps(self, c)])
                   for c in cases]
        self._generate([t for _, tasks in planned for t in tasks])
        runs, sweeps = [], []
        for c, tasks in planned:
            self.progress(f"{c}: loading the models of its runs")
            for solver, h, params, kw in planned_runs(c):
                runs.append(RunSpec.of(c, solver, params, h=h, **kw))
            for task in tasks:
                if task[0] == "sweep":
                    tag = " ".join(f"{k}={v}" for k, v in (task[2]["params"] or {}).items())
                    self.progress(f"{c}: planning the sweep {tag}".rstrip())
                    sweeps.append((task[2], _prepare(*task)))
                else:
                    _prepare(*task)
        jobs = []                                   # (cost, kind, key, fn, args)
        for a, plan in sweeps:
            ref_f = {}
            for key, args in plan.ref_jobs():
                # the tight runs are the longest: first in the queue
                jobs.append((1e12 * plan.setup.t_end * plan.setup.problem.n, "ref", (ref_f, key),
                             S.tight_task, args))
            for t in plan.tasks:
                jobs.append((S.task_cost(t, plan.setup), "run", t.run, _pool_run, (t.run,)))
            self.pending_sweeps[_sweep_key(a)] = (plan, ref_f)
        for spec in runs:
            setup = get_case(spec.case).setup(spec.param_dict or None)
            task = S.Task(-1, "", spec.solver, 1e-10 if spec.h is None else None, spec)
            jobs.append((S.task_cost(task, setup), "run", spec, _pool_run, (spec,)))
        if not jobs:
            return
        self.pool = new_pool(min(self.jobs, len(jobs)))
        for cost, kind, key, fn, args in sorted(jobs, key=lambda j: -j[0]):
            if kind == "ref":
                store, k = key
                store[k] = self.pool.submit(fn, *args)
            elif key not in self.futures:
                self.futures[key] = self.pool.submit(fn, *args)
        self.progress(f"pool: {len(self.futures)} runs and "
                      f"{sum(len(r) for _, r in self.pending_sweeps.values())} reference runs "
                      f"on {self.jobs} workers")

    def _generate(self, tasks):
        """Generate and compile, into the disk caches, the models the tasks (:func:`_prepare`) need:
        in this process while they are found in the code cache; from the first one that is not
        (a cold cache: sympy and numba take minutes for the large models) the rest in a pool of
        ``jobs`` workers, so that the cores share the generation.  The sections then load them."""
        from ..processes import kill_pool, new_pool

        gen, rest = None, {}
        try:
            for k, task in enumerate(tasks):
                if gen is not None:
                    # one worker per model: two would generate the same one at the same time
                    params = task[2]["params"] if task[0] == "sweep" else task[2]
                    rest.setdefault(repr((task[1], sorted((params or {}).items()))), []).append(task)
                    continue
                self.progress(f"{task[1]}: generating the models of its runs")
                if not _prepare(*task, report=True) and self.jobs > 1 and k + 1 < len(tasks):
                    gen = new_pool(self.jobs)
            pending = [gen.submit(_prepare_quietly, group) for group in rest.values()] if gen else []
            for k, fut in enumerate(pending):
                self.progress(f"generating the models: {k}/{len(pending)} in {self.jobs} workers")
                fut.result()
        except BaseException:
            if gen is not None:
                kill_pool(gen)
            raise
        if gen is not None:
            gen.shutdown(wait=True)

    def sweep(self, mod, a):
        """``harness.sweep.sweep`` with the inputs ``a`` (:func:`sections.sweep_inputs`), from the
        runs started by :meth:`prefetch` where there are any."""
        pend = self.pending_sweeps.pop(_sweep_key(a), None)
        if pend is None:
            return mod.sweep(a["case"], a["solvers"], a["hs"], params=a["params"], tols=a["tols"],
                             jobs=a["jobs"], progress=False, **a["kw"])
        plan, ref_f = pend

        def reference_for(key, args):
            fut = ref_f[key]
            return mod.tight_task(*args) if fut.cancel() else fut.result()

        def run_for(task):
            key = task.run
            if key in self.runs:                     # also a section's run
                return self.runs[key]
            fut = self.futures.pop(key, None)
            return mod.run_of_task(task) if fut is None or fut.cancel() else fut.result()

        return plan.complete(run_for, reference_for)

    def close(self, kill: bool = False):
        """Shut the pool down (``kill``: now, its workers killed, after an error or a signal)."""
        if self.pool is not None:
            from ..processes import kill_pool

            if kill:
                kill_pool(self.pool)
            else:
                self.pool.shutdown(wait=False, cancel_futures=True)
            self.pool = None


def _prepare(kind, case, params, solver=None, report=False):
    """What a task of the report's pool needs in this process: the model of a run (``kind="run"``,
    with the compiled kernels of an adaptive ``solver``) or a sweep's plan (``kind="sweep"``,
    ``params``: its :func:`sections.sweep_inputs`; the plan is returned).  With ``report``: True if
    its model was found in the code cache, False if it was generated in this process."""
    from .. import sweep as S
    from ..case import get_case
    from ..fast import dispatch

    if kind == "sweep":
        a = params
        plan = S.plan_sweep(a["case"], a["solvers"], a["hs"], params=a["params"], tols=a["tols"],
                            jobs=a["jobs"], **a["kw"])
        setup = plan.setup
    else:
        setup = plan = get_case(case).setup(params)
        if getattr(S.solver_class(solver), "adaptive", False):
            dispatch.warm_adaptive(setup.problem)   # compiled once here, not in each worker
    return getattr(setup.problem, "cache_hit", True) if report else plan


def _prepare_quietly(tasks):
    """:func:`_prepare` of each task in a worker of the generation pool: the results stay in the
    disk caches, and an error is left for the main process, which meets it again and reports it."""
    for task in tasks:
        try:
            _prepare(*task)
        except Exception:  # noqa: BLE001
            pass


def _sweep_key(a: dict) -> str:
    return repr(sorted((k, v) for k, v in a.items() if k != "absent"))


def _pool_run(spec: RunSpec):
    """A run in a worker of the report's pool (Jacobians generated before the clock starts)."""
    from ..sweep import warm_case

    warm_case(spec.case, spec.param_dict or None, spec.solver)
    return spec.run()


def run_command(case: str, solver: str = "rk4", h=None, params=None, **kw) -> str:
    """The ``python -m harness run`` command line that reproduces a run's data."""
    return RunSpec.of(case, solver, params, h=h, **kw).command()
