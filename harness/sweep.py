"""Convergence tables: grids of (solver, h) runs on one case, a tight reference, orders and damping.

``sweep(case, solvers, hs)`` runs every (fixed-step solver, h) and every (adaptive solver, tol) of the
grid as an independent job (a local process pool by default, or an existing Dask cluster), and
judges each run three ways:

* **oracle**: ``delta_E``, ``delta_K`` and ``max|C|`` on the solver's own steps (:mod:`harness.checking`);
* **reference**: ``err_ref`` = ``max_n max_i |q_i(t_n) - q_i,ref(t_n)|`` [m or rad, as the coordinates]
  on the run's grid (a fixed-step run's ``t_n = n h``; an adaptive run's dense output on the
  reference grid).  The reference is the case's exact solution where one exists (``case.exact(p)``),
  otherwise a tight run (:data:`REFERENCE_SOLVER`, contact switches located, restarted at every
  breakpoint) sampled by its dense output on a grid that contains every swept grid.  It is checked
  by its own ``delta_E`` and by a second, different tight solver (:data:`CHECK_SOLVER`), and cached
  on disk (key: case, parameters, interval, grid, solvers, harness version and a hash of the model
  code; the key is stored in the file and verified on load);
* **damping**: ``amp_ratio`` and ``period_err`` of the case's dominant free vibration against the
  reference (:mod:`harness.damping`); on the linear oscillator (``oscillator --set mu=0``) next to the
  theory of the scheme's amplification matrix (:mod:`solvers.amplification`).

Orders (:mod:`harness.orders`): ``order`` between neighbouring h (log-log slope, any ratio), flagged
instead of computed where an error is at round-off; a least-squares fit over the asymptotic range
for ``err_ref`` and ``delta_E`` per solver (``Sweep.orders``).  Adaptive solvers are fitted against
the tolerance (tolerance proportionality: slope 1 is ideal).

The default sweep of each case is :data:`DEFAULT_SWEEPS` (used by ``python -m harness sweep CASE``
without options and by the report).
"""
from __future__ import annotations

import hashlib
import inspect
import json
import math
import os
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Callable

import numpy as np

from .case import InputError, get_case
from .damping import DampingSpec, measure
from .orders import fit_order, observed_orders

#: the tight reference and its independent check (a different method family: DOP853 is a one-step
#: explicit Runge-Kutta method, LSODA a variable-order multistep method, Adams-Moulton switching to
#: BDF with the analytic Jacobian when stiff).  The check was Radau (implicit Runge-Kutta) at
#: rtol 1e-10 until issue 9: 5x slower on the excavator's pad contacts, with the same agreement
#: (crane 2e-11 Radau, 1e-11 LSODA; excavator 3e-14, 1e-12 [m, rad])
REFERENCE_SOLVER = "DOP853:rtol=1e-12:atol=1e-13"
CHECK_SOLVER = "LSODA:rtol=1e-12:atol=1e-14"
_EPS = float(np.finfo(float).eps)
#: the statuses of a run that ended as the case intends (not a numerical failure)
FINISHED = ("ok", "tipped", "stopped")


# ---------------------------------------------------------------------------------------------
@dataclass(frozen=True)
class SweepDefaults:
    """The default sweep of a case: solvers, step sizes [s], tolerances, the damping measurement.

    ``damping``: a :class:`DampingSpec` or a function of the resolved parameters returning one;
    ``linear_omega``: function of the parameters returning the natural circular frequency
    ``w`` [rad/s] where the case is the linear constant-coefficient oscillator (theory columns),
    else None; ``atol_ratio``: ``atol = atol_ratio * tol`` for the adaptive solvers; ``params``: case
    parameters of the default sweep (under the user's ``--set``).
    """

    solvers: tuple
    hs: tuple
    tols: tuple = (1e-4, 1e-5, 1e-6, 1e-7, 1e-8)
    damping: Any = None
    linear_omega: Callable | None = None
    atol_ratio: float = 1e-3
    params: dict = field(default_factory=dict)

    def damping_for(self, p: dict) -> DampingSpec | None:
        return self.damping(p) if callable(self.damping) else self.damping


_NEWMARK = ("newmark-avg", "newmark-linear", "newmark-damped", "hht", "genalpha")


def _oscillator_omega(p):
    const = p["mu"] == 0 and (p["law"] == "linear" or p["mu2"] == 0)
    return math.sqrt(p["k"] / p["m0"]) if const else None


#: the default sweep of each case, in one visible place
DEFAULT_SWEEPS: dict[str, SweepDefaults] = {
    "oscillator": SweepDefaults(
        solvers=("rk4",) + _NEWMARK + ("DOP853",),
        hs=(0.08, 0.04, 0.02, 0.01, 0.005),
        tols=(1e-5, 1e-6, 1e-7, 1e-8, 1e-9),
        damping=DampingSpec("x", window=("last", 0.3), method="fit"),
        linear_omega=_oscillator_omega,
        # 2 s, not the case's 10 s: a damped scheme's error saturates once the amplitude is gone,
        # so its asymptotic range needs (gamma - 1/2) w^2 h t_end << 1 (newmark-damped: h << 0.02 s
        # at 10 s)
        params={"t_end": 2.0}),
    "pendulum": SweepDefaults(
        solvers=("rk4", "newmark-avg", "hht", "DOP853"),
        hs=(0.04, 0.02, 0.01, 0.005),
        damping=DampingSpec("theta", window=("last", 0.3), detrend=None, method="peak")),
    "excavator": SweepDefaults(
        solvers=("rk4", "newmark-avg", "hht", "genalpha", "DOP853", "cvode-bdf", "ida"),
        hs=(0.03, 0.02, 0.01, 0.005, 0.0025),
        tols=(1e-6, 1e-8, 1e-10),
        damping=lambda p: DampingSpec("y", window=(0.5, 1.5) if p["example"] == "A" else (5.0, 6.0),
                                      detrend=2, method="peak")),
    "crane": SweepDefaults(
        solvers=("rk4", "newmark-avg", "hht", "DOP853", "cvode-bdf", "ida"),
        hs=(0.03, 0.02, 0.01, 0.005, 0.0025),
        tols=(1e-6, 1e-8, 1e-10),
        damping=DampingSpec("y", window=(0.0, 0.5), detrend=2, method="peak")),
}


def defaults_for(case) -> SweepDefaults:
    """The case's entry of :data:`DEFAULT_SWEEPS`, or a generic one (rk4 and DOP853 around ``case.h``)."""
    if case.name in DEFAULT_SWEEPS:
        return DEFAULT_SWEEPS[case.name]
    h = float(case.h)
    return SweepDefaults(solvers=("rk4", "DOP853"), hs=(4 * h, 2 * h, h, h / 2),
                         damping=None)


# ---------------------------------------------------------------------------------------------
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
        if all(abs(h / dt - round(h / dt)) < 1e-9 * (h / dt) for h in hs):
            return dt
    return None


def _on_grid(t, h):
    r = np.asarray(t, float) / h
    return np.abs(r - np.round(r)) < 1e-9 * np.maximum(1.0, r)


# ---------------------------------------------------------------------------------------------
def run_task(task: dict) -> dict:
    """One run of the sweep (executed in a worker): its summary numbers and its coordinates on the
    comparison grid.  Any exception is recorded as the row's status, never raised."""
    try:
        r = run_of_task(task)
    except Exception as exc:  # noqa: BLE001  (a failed run is a row, not the end of the sweep)
        return task_error(task, exc)
    return task_result(task, r)


def run_of_task(task: dict):
    """The :class:`harness.simulate.Run` of a sweep task (exceptions propagate)."""
    from .simulate import run

    _warm_case(task["case"], task["params"])
    return run(task["case"], task["spec"], h=task["h"], params=task["params"],
               output_dt=task["output_dt"], breakpoint_aware=task["breakpoint_aware"],
               land_on_events=task.get("land_on_events", False))


def task_error(task: dict, exc: BaseException) -> dict:
    """The result record of a task whose run raised ``exc``."""
    msg = f"{type(exc).__name__}: {exc}".splitlines()[0]
    return {"index": task["index"], "status": "error", "message": msg, "t": np.empty(0),
            "q": np.empty((0, 0))}


def task_result(task: dict, r) -> dict:
    """The result record of a task from its finished run ``r``."""
    out = {"index": task["index"]}
    t, q = np.asarray(r.t, float), np.asarray(r.q, float)
    if task["h"] is not None:
        keep = _on_grid(t, task["h"])
        t, q = t[keep], q[keep]
    st = r.stats
    sizes = np.asarray(r.step_sizes, float)
    out.update(status=r.status, message=r.message, delta_E=r.delta_E, delta_K=r.delta_K,
               delta_P=r.delta_P, max_abs_C=r.max_abs_C, n_rhs=int(st.get("n_rhs", 0)),
               n_jac=int(st.get("n_jac", 0)), n_steps=int(st.get("n_steps", 0)),
               n_rejected=int(st.get("n_rejected", 0)), wall_s=float(st.get("wall_s", math.nan)),
               t_stop=float(r.t_stop), h_min=float(sizes.min()) if sizes.size else math.nan,
               h_max=float(sizes.max()) if sizes.size else math.nan, n_events=len(r.events),
               names=list(r.names), t=t, q=q)
    return out


_WARMED: set = set()


def _warm_case(case: str, params) -> None:
    """Once per process and problem: the lazily generated Jacobians (see :func:`_warm`), so that a
    worker not forked from a warmed parent does not count code generation in a run's ``wall_s``."""
    case_obj = get_case(case)
    setup = case_obj.setup(params)
    key = id(setup.problem)
    if key not in _WARMED:
        _WARMED.add(key)
        _warm(setup, [True])


# ---------------------------------------------------------------------------------------------
_CODE_FILES = ("harness/model.py", "harness/nielsen.py", "harness/problem.py", "harness/simulate.py",
               "harness/laws.py", "harness/codegen.py", "harness/checking.py", "solvers/scipy_ivp.py")


def _code_hash(case) -> str:
    """sha256 over the case module's source and the core files a reference depends on."""
    root = Path(__file__).resolve().parent.parent
    hsh = hashlib.sha256()
    files = [Path(inspect.getfile(type(case)))] + [root / f for f in _CODE_FILES]
    for f in files:
        try:
            hsh.update(f.read_bytes())
        except OSError:
            hsh.update(str(f).encode())
    return hsh.hexdigest()[:16]


def default_cache_dir() -> Path:
    """``$HARNESS_CACHE`` or ``.harness-cache`` in the working directory."""
    return Path(os.environ.get("HARNESS_CACHE", ".harness-cache"))


def reference_key(case, p: dict, t_end: float, dt: float, check: bool) -> dict:
    """The cache key of a reference: everything its numbers depend on."""
    from . import __version__

    return {"case": case.name, "params": {k: p[k] for k in sorted(p)}, "t_end": repr(float(t_end)),
            "dt": repr(float(dt)), "solver": REFERENCE_SOLVER, "check": CHECK_SOLVER if check else None,
            "harness": __version__, "code": _code_hash(case)}


@dataclass
class Reference:
    """The reference solution of one sweep on one grid ``t_k = k dt``.

    ``kind`` is ``"exact"`` (``case.exact(p)``) or ``"solver"`` (a tight run); ``q`` (m, rad) on ``t``;
    ``t_stop`` [s] is where it ends (a tip-over stops the reference too); ``info`` says how it was
    made and checked.
    """

    kind: str
    dt: float
    t: np.ndarray
    q: np.ndarray
    t_stop: float
    status: str
    info: dict = field(default_factory=dict)
    exact: Callable | None = None

    def at(self, t) -> np.ndarray:
        """The reference coordinates at times ``t`` (on its grid, or anywhere for an exact one)."""
        t = np.asarray(t, float)
        if self.exact is not None:
            return _exact_q(self.exact, t, self.q.shape[1])
        k = np.round(t / self.dt).astype(int)
        if np.any(np.abs(k * self.dt - t) > 1e-9 * max(1.0, float(np.max(np.abs(t), initial=0)))) \
                or np.any(k >= len(self.t)):
            raise ValueError("time not on the reference grid")
        return self.q[k]


def _exact_q(fn, t, n):
    q = np.asarray(fn(t)[0], float)
    if q.ndim == 1:
        q = q[:, None]
    elif q.shape[0] == n and q.shape[1] == len(t) and n != len(t):
        q = q.T
    return q


def _tight_run(case, spec, params, t_end, dt):
    from .simulate import run

    return run(case, spec, params=params, t_end=t_end, output_dt=dt)


def _run_info(r) -> dict:
    return {"solver": r.solver, "status": r.status, "message": r.message, "t_stop": r.t_stop,
            "delta_E": r.delta_E, "delta_K": r.delta_K, "max_abs_C": r.max_abs_C,
            "n_steps": r.stats["n_steps"], "n_rhs": r.stats["n_rhs"], "n_events": len(r.events),
            "wall_s": r.stats["wall_s"]}


def _agreement(ta, qa, tb, qb):
    n = min(len(ta), len(tb))
    if n == 0:
        return math.nan
    return float(np.max(np.abs(qa[:n] - qb[:n])))


def get_reference(case, params: dict, t_end: float, dt: float, cache=True, check: bool = True,
                  log=None) -> Reference:
    """The reference of ``case`` on the grid ``t_k = k dt``, ``0 <= t_k <= t_end`` (see module doc).

    ``cache``: True (:func:`default_cache_dir`), False, or a folder.  ``check``: also run
    :data:`CHECK_SOLVER` and report its agreement (for an exact reference: the tight solver's
    agreement with the exact solution).
    """
    prep = prepare_reference(case, params, t_end, dt, cache=cache, check=check)
    if prep.ready is not None:
        return prep.ready
    runs = {}
    for which, spec in prep.needed:
        if log:
            log(f"reference: {spec} on {case.name} (t_end = {t_end:g} s, grid {dt:g} s)"
                if which == "reference" else f"reference check: {spec}")
        runs[which] = _tight_run(case, spec, params, t_end, dt)
    return prep.finish(runs)


@dataclass
class PreparedReference:
    """A reference before its tight runs: ``ready`` (exact without check, or a cache hit) or the
    runs it still ``needed`` (``(which, spec)``, which = "reference" | "check"); :meth:`finish`
    builds it from those runs (wherever they were computed: the numbers do not depend on it)."""

    case: Any
    params: dict
    t_end: float
    dt: float
    key: dict
    path: Path | None
    check: bool
    ready: Reference | None = None
    needed: list = field(default_factory=list)
    exact: Callable | None = None
    q_exact: np.ndarray | None = None
    info: dict = field(default_factory=dict)

    def finish(self, runs: dict) -> Reference:
        if self.ready is not None:
            return self.ready
        dt, t_end, key, path = self.dt, self.t_end, self.key, self.path
        if self.exact is not None:
            info = dict(self.info)
            tgrid = np.arange(int(round(t_end / dt)) + 1) * dt
            r = runs["check"]
            info["check"] = _run_info(r)
            info["check"]["agreement"] = _agreement(tgrid, self.q_exact, r.t, r.q)
            info["agreement"] = info["check"]["agreement"]
            return Reference("exact", dt, tgrid, self.q_exact, float(tgrid[-1]), "ok", info,
                             self.exact)
        r = runs["reference"]
        info = {"kind": "solver", **_run_info(r), "grid_dt": dt, "t_end": t_end,
                "events_located": True, "restarted_at_breakpoints": True}
        if self.check:
            rc = runs["check"]
            info["check"] = _run_info(rc)
            info["check"]["agreement"] = _agreement(r.t, r.q, rc.t, rc.q)
            info["agreement"] = info["check"]["agreement"]
        ref = Reference("solver", dt, np.asarray(r.t, float), np.asarray(r.q, float),
                        float(r.t_stop), r.status, info)
        if path is not None and r.status in FINISHED:
            from .io import _clean

            path.parent.mkdir(parents=True, exist_ok=True)
            tmp = path.with_name(path.name + f".{os.getpid()}.tmp.npz")
            np.savez(tmp, t=ref.t, q=ref.q, key=json.dumps(key, sort_keys=True),
                     info=json.dumps(_clean(info)))
            os.replace(tmp, path)
        info["cache"] = {"path": str(path) if path else None, "hit": False, "key": key}
        return ref


def prepare_reference(case, params: dict, t_end: float, dt: float, cache=True,
                      check: bool = True) -> PreparedReference:
    """The first half of :func:`get_reference`: the exact solution or the cache, else the tight
    runs still needed (which the caller may run anywhere, e.g. in a process pool)."""
    p = case.resolve(params)
    ex = case.exact(p)
    n_grid = int(round(t_end / dt))
    tgrid = np.arange(n_grid + 1) * dt
    key = reference_key(case, p, t_end, dt, check)
    prep = PreparedReference(case, params, t_end, dt, key, None, check)
    if ex is not None:
        info = {"kind": "exact", "source": f"{type(case).__name__}.exact(p), the case's closed-form "
                                          f"solution", "grid_dt": dt, "t_end": t_end}
        n = len(case.setup(params).q0)
        q = _exact_q(ex, tgrid, n)
        if not check:
            prep.ready = Reference("exact", dt, tgrid, q, float(tgrid[-1]), "ok", info, ex)
        else:
            prep.exact, prep.q_exact, prep.info = ex, q, info
            prep.needed = [("check", REFERENCE_SOLVER)]
        return prep

    if cache is not False:
        folder = default_cache_dir() if cache is True else Path(cache)
        digest = hashlib.sha256(json.dumps(key, sort_keys=True).encode()).hexdigest()[:20]
        path = folder / f"ref-{case.name}-{digest}.npz"
        prep.path = path
        if path.exists():
            try:
                with np.load(path, allow_pickle=False) as z:
                    stored = json.loads(str(z["key"]))
                    if stored == key:
                        info = json.loads(str(z["info"]))
                        info["cache"] = {"path": str(path), "hit": True, "key": key}
                        prep.ready = Reference("solver", dt, z["t"], z["q"], float(info["t_stop"]),
                                               info["status"], info)
                        return prep
            except (OSError, ValueError, KeyError):
                pass  # unreadable or stale: recompute and overwrite
    prep.needed = [("reference", REFERENCE_SOLVER)] + ([("check", CHECK_SOLVER)] if check else [])
    return prep


def tight_task(case: str, spec: str, params, t_end: float, dt: float):
    """A reference's tight run in a worker (by case name): the :class:`harness.simulate.Run`."""
    _warm_case(case, params)
    return _tight_run(get_case(case), spec, params, t_end, dt)


# ---------------------------------------------------------------------------------------------
class _Progress:
    """A one-line progress bar on stderr (one line per run when stderr is not a terminal)."""

    def __init__(self, total: int, label: str, enabled: bool, stream=None):
        self.total, self.label, self.enabled = total, label, enabled
        self.stream = stream or sys.stderr
        self.done = 0
        self.t0 = time.perf_counter()
        self.tty = bool(getattr(self.stream, "isatty", lambda: False)())

    def log(self, text):
        if self.enabled:
            print(("\r" if self.tty else "") + text, file=self.stream, flush=True)

    def update(self, what: str):
        self.done += 1
        if not self.enabled:
            return
        width = 30
        fill = int(width * self.done / max(self.total, 1))
        bar = "#" * fill + "-" * (width - fill)
        text = (f"sweep {self.label} [{bar}] {self.done}/{self.total}  "
                f"{time.perf_counter() - self.t0:6.1f} s  {what}")
        if self.tty:
            print("\r" + text[:120].ljust(120), end="", file=self.stream, flush=True)
            if self.done == self.total:
                print(file=self.stream, flush=True)
        else:
            print(text, file=self.stream, flush=True)


def _expected_cost(task) -> float:
    """A rough relative cost of a run (steps ~ 1/h, or ~ tol^(-1/8) for an adaptive solver), so that
    the longest runs start first and the pool's tail is short; results never depend on it."""
    if task["h"] is not None:
        return 1.0 / task["h"]
    return 10.0 * task["tol"] ** (-1.0 / 8.0)


def _map_local(tasks, jobs, progress):
    results = {}
    if jobs <= 1 or len(tasks) <= 1:
        for t in tasks:
            results[t["index"]] = run_task(t)
            progress.update(t["label"])
        return results
    import multiprocessing as mp
    from concurrent.futures import ProcessPoolExecutor, as_completed

    ctx = mp.get_context("fork") if "fork" in mp.get_all_start_methods() else None
    with ProcessPoolExecutor(max_workers=jobs, mp_context=ctx) as pool:
        futs = {pool.submit(run_task, t): t for t in sorted(tasks, key=_expected_cost, reverse=True)}
        for f in as_completed(futs):
            t = futs[f]
            try:
                results[t["index"]] = f.result()
            except Exception as exc:  # noqa: BLE001  (a worker that died)
                results[t["index"]] = {"index": t["index"], "status": "error",
                                       "message": f"{type(exc).__name__}: {exc}".splitlines()[0],
                                       "t": np.empty(0), "q": np.empty((0, 0))}
            progress.update(t["label"])
    return results


def _map_dask(tasks, scheduler, progress):
    from distributed import Client, as_completed

    own = not isinstance(scheduler, Client)
    client = Client(scheduler) if own else scheduler
    try:
        tasks = sorted(tasks, key=_expected_cost, reverse=True)
        futs = client.map(run_task, tasks, pure=False)
        labels = {f.key: t["label"] for f, t in zip(futs, tasks)}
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


# ---------------------------------------------------------------------------------------------
def _theory(solver, omega, h, n_steps, x0, v0) -> dict:
    """Amplification-matrix theory of a fixed-step scheme on ``x'' + w^2 x = 0`` at ``Omega = w h``.

    ``amp_ratio_theory = |lambda|^n`` (principal root, n steps); ``amp_start_theory``: the principal
    mode's amplitude at ``t = 0`` for the run's initial state (the scheme's start-up amplitude) over
    the exact amplitude, so that the measured ``amp_ratio`` is their product.
    """
    try:
        from solvers import amplification as am
    except ImportError:
        return {}
    name = solver.name
    if name not in am.SCHEMES:
        return {}
    sp = {k: v for k, v in solver.settings.items() if k in am.SCHEMES[name]}
    Om = omega * h
    th = am.theory_columns(name, Om, **sp)
    out = {"Omega": Om, "rho": th["rho"], "xi_bar": th["xi_bar"],
           "period_err_theory": th["period_err"],
           "amp_ratio_theory": th["amp_ratio"] ** n_steps if th["amp_ratio"] == th["amp_ratio"] else math.nan}
    A = am.amplification_matrix(name, Om, **sp)
    if A.shape[0] == 2:
        X0 = np.array([x0, v0 / omega])
    else:
        X0 = np.array([x0, h * v0, -(h * omega) ** 2 * x0])
    lam, V = np.linalg.eig(A)
    c = np.linalg.solve(V, X0.astype(complex))
    k = int(np.argmax(np.where(lam.imag > 1e-13, np.abs(lam), -1.0)))
    if lam[k].imag > 1e-13:
        out["amp_start_theory"] = float(2 * abs(V[0, k] * c[k]) / math.hypot(x0, v0 / omega))
    return out


@dataclass
class Sweep:
    """A finished sweep: ``table`` (one row per run, the ``convergence.csv`` columns), ``orders``
    (fitted orders per solver and quantity), ``reference`` (how the reference was made and checked)
    and ``meta`` (the inputs).  :meth:`write` writes them to a folder."""

    case: str
    params: dict
    table: Any
    orders: Any
    reference: dict
    meta: dict

    def order(self, solver: str, quantity: str = "err_ref") -> float:
        """The fitted order of ``quantity`` for ``solver`` (NaN if it could not be fitted)."""
        o = self.orders
        sel = o[(o["solver"] == solver) & (o["quantity"] == quantity)]
        return float(sel["order"].iloc[0]) if len(sel) else math.nan

    def rows(self, solver: str):
        return self.table[self.table["solver"] == solver]

    @property
    def work_precision(self):
        """``delta_E`` and ``err_ref`` against ``n_rhs`` and wall time, per solver."""
        cols = ["case", "solver", "h", "tol", "n_rhs", "n_jac", "n_steps", "wall_s", "delta_E",
                "delta_K", "err_ref", "status"]
        return self.table[[c for c in cols if c in self.table.columns]].copy()

    def write(self, out_dir) -> list:
        """``convergence.csv``, ``orders.csv``, ``work_precision.csv``, ``reference.json`` and
        ``sweep.json`` into ``out_dir``, atomically (all files or none replaced)."""
        from .io import summary_json, write_files_atomically

        out = Path(out_dir)
        files = {
            "convergence.csv": self.table.to_csv(index=False, float_format="%.12g"),
            "orders.csv": self.orders.to_csv(index=False, float_format="%.12g"),
            "work_precision.csv": self.work_precision.to_csv(index=False, float_format="%.12g"),
            "reference.json": summary_json(self.reference),
            "sweep.json": summary_json(self.meta),
        }
        return write_files_atomically(out, files)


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


def sweep(case, solvers=None, hs=None, params: dict | None = None, tols=None, jobs: int | None = None,
          out=None, progress=None, executor: str = "local", scheduler=None, cache=True,
          check: bool = True, breakpoint_aware: bool = False, land_on_events: bool = False) -> Sweep:
    """Run the convergence sweep of ``case`` and return a :class:`Sweep` (written to ``out`` if given).

    Parameters
    ----------
    case : case name or :class:`harness.case.Case`.
    solvers : solver specs ``NAME[:KEY=VALUE]...`` (list or comma string); default: the case's
        entry of :data:`DEFAULT_SWEEPS`.
    hs : step sizes [s] of the fixed-step solvers (default: the case's).
    params : case parameters (``--set``).
    tols : tolerances of the adaptive solvers (``rtol = tol``, ``atol = atol_ratio * tol``); an
        adaptive spec that sets ``rtol`` itself is run once.
    jobs : parallel worker processes (default: the number of cores); results do not depend on it.
    out : folder to write the files into (see :meth:`Sweep.write`).
    progress : True/False for the stderr progress bar (default: only if stderr is a terminal).
    executor : ``"local"`` (process pool) or ``"dask"`` (an existing dask.distributed cluster at
        ``scheduler``, an address or a ``distributed.Client``).
    cache : reference cache: True (``.harness-cache`` or ``$HARNESS_CACHE``), False, or a folder.
    check : also run the reference's independent check solver.
    breakpoint_aware : fixed-step runs split their steps at law breakpoints.
    land_on_events : fixed-step runs also cut their steps at located contact switches (``err_ref``
        and the damping are then measured on the points ``t_n = n h`` of the run).
    """
    plan = plan_sweep(case, solvers, hs, params=params, tols=tols, jobs=jobs, executor=executor,
                      scheduler=scheduler, cache=cache, check=check,
                      breakpoint_aware=breakpoint_aware, land_on_events=land_on_events)
    if progress is None:
        progress = sys.stderr.isatty()
    bar = _Progress(0, plan.case.name, bool(progress))
    if executor == "dask" or plan.jobs <= 1:
        ref_runs = {}
        for g, prep in plan.refs.items():
            for which, spec in prep.needed:
                bar.log(f"reference: {spec} on {plan.case.name} (t_end = {prep.t_end:g} s, grid "
                        f"{prep.dt:g} s)" if which == "reference" else f"reference check: {spec}")
                ref_runs[(g, which)] = _tight_run(plan.case, spec, prep.params, prep.t_end, prep.dt)
        bar.total = len(plan.tasks)
        if executor == "dask":
            results = _map_dask(plan.tasks, scheduler, bar)
        else:
            results = _map_local(plan.tasks, plan.jobs, bar)
    else:
        # one pool for the reference's tight runs and the grid: both cores busy from the start
        results, ref_runs = _map_local_with_refs(plan, bar)
    sw = plan.finish(results, ref_runs)
    if out is not None:
        sw.write(out)
    return sw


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
        return [((g, which), (self.case.name, spec, prep.params, prep.t_end, prep.dt))
                for g, prep in self.refs.items() for which, spec in prep.needed]

    def finish(self, results: dict, ref_runs: dict) -> "Sweep":
        import pandas as pd

        from . import versions

        case_obj, p, setup, dflt = self.case, self.p, self.setup, self.dflt
        refs = {g: prep.finish({w: r for (gg, w), r in ref_runs.items() if gg == g})
                for g, prep in self.refs.items()}
        ref_of_h = {h: refs[g] for g, members in self.groups.items() for h in members}
        adaptive_grid = next(iter(self.groups))
        rows = []
        for t in self.tasks:
            res = results[t["index"]]
            ref = ref_of_h.get(t["h"], refs[adaptive_grid])
            rows.append(_row(case_obj, p, t, res, ref, self.damp, self.omega, setup, dflt))
        table = pd.DataFrame(rows)
        orders = _orders(table, self.objs, refs, setup)
        table = _column_order(table)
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
        return Sweep(case_obj.name, p, table, orders, ref_info, meta)


def task_cost(task: dict, setup=None) -> float:
    """A rough cost of a task comparable across cases: :func:`_expected_cost` times the case's
    ``t_end`` and number of coordinates (ordering only; never changes a result)."""
    scale = 1.0 if setup is None else setup.t_end * setup.problem.n
    return _expected_cost(task) * scale


def _map_local_with_refs(plan: SweepPlan, progress):
    """The reference's tight runs and the grid's runs in one local process pool (the tight runs
    first: the longest), so that no core waits while the reference is computed."""
    import multiprocessing as mp
    from concurrent.futures import ProcessPoolExecutor, as_completed

    ctx = mp.get_context("fork") if "fork" in mp.get_all_start_methods() else None
    results, ref_runs = {}, {}
    jobs = plan.ref_jobs()
    progress.total = len(plan.tasks) + len(jobs)
    with ProcessPoolExecutor(max_workers=plan.jobs, mp_context=ctx) as pool:
        futs = {}
        for key, args in jobs:
            progress.log(f"reference: {args[1]} on {plan.case.name} (t_end = {args[3]:g} s, grid "
                         f"{args[4]:g} s)" if key[1] == "reference" else f"reference check: {args[1]}")
            futs[pool.submit(tight_task, *args)] = ("ref", key, f"reference {args[1]}")
        for t in sorted(plan.tasks, key=_expected_cost, reverse=True):
            futs[pool.submit(run_task, t)] = ("task", t, t["label"])
        for f in as_completed(futs):
            kind, what, label = futs[f]
            if kind == "ref":
                ref_runs[what] = f.result()
            else:
                try:
                    results[what["index"]] = f.result()
                except Exception as exc:  # noqa: BLE001  (a worker that died)
                    results[what["index"]] = task_error(what, exc)
            progress.update(label)
    return results, ref_runs


def plan_sweep(case, solvers=None, hs=None, params: dict | None = None, tols=None,
               jobs: int | None = None, executor: str = "local", scheduler=None, cache=True,
               check: bool = True, breakpoint_aware: bool = False,
               land_on_events: bool = False) -> SweepPlan:
    """Validate the inputs of :func:`sweep` (same arguments), compile the model, prepare the
    references (exact, cached or still to run) and list the run tasks."""
    from solvers import make_solver, unavailable

    case_obj = get_case(case) if isinstance(case, str) else case
    dflt = defaults_for(case_obj)
    # a default solver of an optional family that is not installed is left out (naming it is an error)
    solvers = [s for s in dflt.solvers if not unavailable(s)] if solvers is None else solvers
    objs = _validate(solvers, jobs, executor, scheduler)
    params = {**dflt.params, **(params or {})}
    p = case_obj.resolve(params)
    setup = case_obj.setup(params)  # compiles the model once, before any worker is forked
    _warm(setup, objs)
    t_end = setup.t_end
    fixed = [o for o in objs if not o.adaptive]
    adaptive = [o for o in objs if o.adaptive]
    hs = parse_list(dflt.hs if hs is None else hs, "--h") if fixed else []
    tols = parse_list(dflt.tols if tols is None else tols, "--tols") if adaptive else []
    for h in hs:
        if h > t_end:
            raise InputError(f"--h {h:g} is larger than t_end = {t_end:g} s")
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
    refs = {g: prepare_reference(case_obj, params, t_ref_end, g, cache=cache, check=check)
            for g in groups}
    adaptive_grid = next(iter(groups))

    tasks = []
    for o in objs:
        if o.adaptive:
            # a spec that sets its own rtol is one run; otherwise the tolerances are swept
            own_tol = o.settings["rtol"] != o.params["rtol"].default
            for tol in ([o.settings["rtol"]] if own_tol else tols):
                spec = o.spec if own_tol else make_solver(o.spec, rtol=tol, atol=dflt.atol_ratio * tol).spec
                tasks.append(dict(case=case_obj.name, params=params, spec=spec, solver=o.spec, h=None,
                                  tol=tol, output_dt=adaptive_grid, breakpoint_aware=False,
                                  land_on_events=False, label=f"{o.spec} tol={tol:g}"))
        else:
            for h in sorted(hs, reverse=True):
                tasks.append(dict(case=case_obj.name, params=params, spec=o.spec, solver=o.spec, h=h,
                                  tol=None, output_dt=None, breakpoint_aware=breakpoint_aware,
                                  land_on_events=land_on_events, label=f"{o.spec} h={h:g}"))
    for i, t in enumerate(tasks):
        t["index"] = i
    return SweepPlan(case_obj, objs, params, p, setup, dflt, hs, tols, jobs, groups, refs, tasks,
                     damp, omega, executor, check, breakpoint_aware, land_on_events)


def _warm(setup, objs):
    """Generate the lazily compiled Jacobians in this process when a solver needs them, so that the
    forked workers inherit them (and no run's ``wall_s`` contains code generation)."""
    if objs:  # the reference's check solver (Radau) uses them too
        n = setup.problem.n
        try:
            setup.problem.second_order_jacobians(0.0, setup.q0, setup.qd0, np.zeros(n))
        except Exception:  # noqa: BLE001  (a problem without them: the runs will say so)
            pass


def _row(case, p, task, res, ref, damp, omega, setup, dflt) -> dict:
    nan = math.nan
    row = {"case": case.name, "solver": task["solver"], "h": task["h"] if task["h"] is not None else nan,
           "tol": task["tol"] if task["tol"] is not None else nan, "status": res.get("status", "error")}
    for k in ("delta_E", "delta_K", "delta_P", "max_abs_C"):
        row[k] = res.get(k, nan)
    row.update(err_ref=nan, amp_ratio=nan, amp_decay=nan, period_err=nan)
    for k in ("n_rhs", "n_jac", "n_steps", "n_rejected", "n_events"):
        row[k] = res.get(k, 0)
    row["wall_s"] = res.get("wall_s", nan)
    row["t_last"] = res.get("t_stop", nan)
    row["h_min"], row["h_max"] = res.get("h_min", nan), res.get("h_max", nan)
    row["h_mean"] = (row["t_last"] / row["n_steps"]) if row["n_steps"] else nan
    if task["tol"] is not None:
        from solvers import make_solver

        s = make_solver(task["spec"]).settings
        row["rtol"], row["atol"] = s.get("rtol", nan), s.get("atol", nan)
    row["message"] = res.get("message", "")
    t, q = res.get("t"), res.get("q")
    ok_ref = ref.status in FINISHED
    if t is not None and len(t) and ok_ref and row["status"] in FINISHED + ("diverged", "failed"):
        t_common = min(float(t[-1]), ref.t_stop)
        m = t <= t_common + 1e-9
        tc, qc = t[m], q[m]
        qr = ref.at(tc)
        with np.errstate(invalid="ignore"):
            err = np.abs(qc - qr)
        row["err_ref"] = float(np.max(err)) if np.all(np.isfinite(err)) else math.inf
        if row["status"] not in FINISHED:
            row["err_ref"] = math.inf
        if damp is not None and row["status"] in FINISHED:
            i = setup.problem.names.index(damp.coordinate)
            row.update(measure(damp, tc, qc[:, i], qr[:, i], float(tc[-1])))
        row["t_common"] = float(t_common)
    if omega is not None and task["h"] is not None:
        from solvers import make_solver

        t_amp = row.get("t_common", row["t_last"])     # the amplitude is compared at this time
        n_steps = int(round(t_amp / task["h"])) if t_amp == t_amp else 0
        row.update(_theory(make_solver(task["spec"]), omega, task["h"], n_steps,
                           float(setup.q0[0]), float(setup.qd0[0])))
    return row


def _floors(table, refs, setup):
    """Round-off floors of ``err_ref`` and ``delta_E`` per row: the reference's own uncertainty plus
    ``10 eps sqrt(n_steps)`` times the coordinate scale (``err_ref``) or 1 (``delta_E``)."""
    ref = next(iter(refs.values()))
    scale = float(np.max(np.abs(ref.q))) if ref.q.size else 1.0
    agree = ref.info.get("agreement", 0.0) if ref.kind == "solver" else 0.0
    agree = agree if (agree == agree and agree is not None) else 0.0
    n = np.maximum(np.asarray(table["n_steps"], float), 1.0)
    roff = 10 * _EPS * np.sqrt(n)
    return agree + roff * scale, roff


def _orders(table, objs, refs, setup):
    import pandas as pd

    f_err, f_dE = _floors(table, refs, setup)
    table["order"] = math.nan
    table["order_note"] = ""
    table["order_dE"] = math.nan
    recs = []
    for o in objs:
        sel = np.where(table["solver"].values == o.spec)[0]
        if not len(sel):
            continue
        var = "tol" if o.adaptive else "h"
        x = table[var].values[sel].astype(float)
        for qty, fl, col in (("err_ref", f_err, "order"), ("delta_E", f_dE, "order_dE")):
            e = table[qty].values[sel].astype(float)
            fin = np.array([s in FINISHED for s in table["status"].values[sel]])
            e = np.where(fin, e, math.nan)
            ords, notes = observed_orders(x, e, fl[sel])
            table.loc[table.index[sel], col] = ords
            if qty == "err_ref":
                table.loc[table.index[sel], "order_note"] = notes
            fit = fit_order(x, e, fl[sel])
            recs.append({"solver": o.spec, "quantity": qty, "versus": var, "order": fit.order,
                         "declared_order": float(o.order) if not o.adaptive else 1.0,
                         "n_points": fit.n, "x_min": fit.x_min, "x_max": fit.x_max,
                         "constant": fit.constant,
                         "n_round_off": int(sum(1 for nt in notes if nt == "round-off"))})
    return pd.DataFrame(recs)


_FIRST = ["case", "solver", "h", "tol", "status", "delta_E", "delta_K", "max_abs_C", "err_ref", "order",
          "order_note", "order_dE", "amp_ratio", "amp_decay", "period_err", "Omega", "rho", "xi_bar",
          "period_err_theory", "amp_ratio_theory", "amp_start_theory", "rho_meas", "n_rhs", "n_jac",
          "n_steps", "wall_s"]


def _column_order(table):
    first = [c for c in _FIRST if c in table.columns]
    return table[first + [c for c in table.columns if c not in first]]


# ---------------------------------------------------------------------------------------------
def add_arguments(p):
    """The ``sweep`` subcommand's options (argparse subparser)."""
    p.add_argument("case")
    p.add_argument("--solvers", help="comma list of NAME[:KEY=VALUE]... (default: the case's)")
    p.add_argument("--h", help="comma list of step sizes [s] for the fixed-step solvers")
    p.add_argument("--tols", help="comma list of tolerances for the adaptive solvers")
    p.add_argument("--jobs", type=int, help="parallel runs (default: the number of cores)")
    p.add_argument("--out", help="output folder (default runs/sweep-CASE)")
    p.add_argument("--set", action="append", metavar="KEY=VALUE", help="case parameter")
    p.add_argument("--executor", default="local", help="local (process pool) or dask")
    p.add_argument("--scheduler", help="dask scheduler address, e.g. tcp://10.0.0.1:8786")
    p.add_argument("--breakpoint-aware", action="store_true",
                   help="fixed step: split steps at law breakpoints")
    p.add_argument("--land-on-events", action="store_true",
                   help="fixed step: also cut steps at located contact switches")
    p.add_argument("--cache", help="reference cache folder (default .harness-cache or $HARNESS_CACHE)")
    p.add_argument("--no-cache", action="store_true", help="recompute the reference, store nothing")
    p.add_argument("--no-check", action="store_true", help="skip the reference's second tight solver")
    p.add_argument("--quiet", action="store_true", help="no progress bar")


def _fmt(v, spec=".3e"):
    return "-" if v is None or (isinstance(v, float) and not math.isfinite(v)) else format(v, spec)


def format_table(sw: Sweep) -> str:
    """A compact text view of the table and the fitted orders."""
    lines = [f"{'solver':16s} {'h/tol':>9s} {'status':8s} {'delta_E':>10s} {'delta_K':>10s} "
             f"{'err_ref':>10s} {'order':>6s} {'amp':>7s} {'T_err':>10s} {'n_rhs':>8s} {'wall_s':>7s}"]
    for _, r in sw.table.iterrows():
        x = r["h"] if r["h"] == r["h"] else r["tol"]
        o = r["order"]
        ord_txt = r["order_note"] if r["order_note"] in ("round-off", "failed") else _fmt(o, ".2f")
        lines.append(f"{r['solver']:16s} {x:9.3g} {r['status']:8s} {_fmt(r['delta_E']):>10s} "
                     f"{_fmt(r['delta_K']):>10s} {_fmt(r['err_ref']):>10s} {ord_txt:>6s} "
                     f"{_fmt(r['amp_ratio'], '.4f'):>7s} {_fmt(r['period_err']):>10s} "
                     f"{int(r['n_rhs']):8d} {_fmt(r['wall_s'], '.3f'):>7s}")
    lines.append("fitted orders (least squares over the asymptotic range):")
    for _, o in sw.orders.iterrows():
        lines.append(f"  {o['solver']:16s} {o['quantity']:8s} vs {o['versus']:3s}: "
                     f"{_fmt(o['order'], '.2f')} (declared {o['declared_order']:g}; {o['n_points']} points "
                     f"{_fmt(o['x_min'], '.3g')}..{_fmt(o['x_max'], '.3g')})")
    r = sw.reference
    if r.get("kind") == "exact":
        lines.append(f"reference: exact solution; tight-solver agreement {_fmt(r.get('agreement'))}")
    else:
        lines.append(f"reference: {r.get('solver')} status {r.get('status')} "
                     f"delta_E {_fmt(r.get('delta_E'))}; agreement with {CHECK_SOLVER}: "
                     f"{_fmt(r.get('agreement'))}")
    return "\n".join(lines)


def main(args) -> int:
    from .cli import parse_sets

    params = parse_sets(args.set)
    cache = False if args.no_cache else (args.cache or True)
    out = args.out or f"runs/sweep-{args.case}"
    sw = sweep(args.case, solvers=args.solvers, hs=args.h, params=params, tols=args.tols,
               jobs=args.jobs, out=None, progress=not args.quiet, executor=args.executor,
               scheduler=args.scheduler, cache=cache, check=not args.no_check,
               breakpoint_aware=args.breakpoint_aware, land_on_events=args.land_on_events)
    sw.write(out)
    print(format_table(sw))
    print(f"wrote {out}/convergence.csv, orders.csv, work_precision.csv, reference.json, sweep.json")
    return 0 if sw.reference.get("kind") == "exact" or sw.reference.get("status") in FINISHED else 1
