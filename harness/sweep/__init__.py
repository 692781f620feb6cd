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

The default sweep of a case is what the case declares (:attr:`harness.case.Case.sweep`), used by
``python -m harness sweep CASE`` without options and by the report.

The package: :mod:`.plan` (inputs validated, reference grids, the run tasks), :mod:`.reference`
(exact or tight reference solutions and their cache), :mod:`.execute` (serial, local pool, Dask),
:mod:`.analysis` (the :class:`Sweep` result: rows, orders, damping, work-precision), :mod:`.driver`
(:func:`sweep`) and :mod:`.cli` (``python -m harness sweep``).
"""
from .analysis import SWEEP_FILES, Sweep, check_out
from .driver import sweep
from .execute import Task, run_of_task, run_task, solver_class, task_cost, tight_task, warm_case
from .plan import SweepPlan, common_grid, defaults_for, parse_list, plan_sweep
from .reference import (
                        CHECK_SOLVER,
                        REFERENCE_SOLVER,
                        PreparedReference,
                        Reference,
                        default_cache_dir,
                        get_reference,
                        prepare_reference,
                        reference_key,
)

__all__ = ["CHECK_SOLVER", "REFERENCE_SOLVER", "SWEEP_FILES", "PreparedReference", "Reference", "Sweep",
           "SweepPlan", "Task", "check_out", "common_grid", "default_cache_dir", "defaults_for",
           "get_reference", "parse_list", "plan_sweep", "prepare_reference",
           "reference_key", "run_of_task", "run_task", "solver_class", "sweep", "task_cost",
           "tight_task", "warm_case"]
