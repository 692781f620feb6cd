"""A reference-free error estimate of a run: the same run repeated finer, and the two compared.

``estimate(case, solver, ...)`` runs ``case`` as :func:`harness.simulate.run` would, then once more
with the step halved (fixed-step solvers: ``h * H_FACTOR``) or the tolerances divided by 100
(adaptive solvers: ``* TOL_FACTOR``), and reports

* ``err_est``: ``max_t max_i |q_i - q_i,fine|`` over the times both runs share [m or rad, the
  coordinates' units; the largest entry of ``err_est_by_coord``];
* ``err_est_by_coord``: the same maximum per coordinate, with its unit (``m`` or ``rad``, read off
  the model: :func:`coordinate_units`);
* ``events_agree``: both runs have the same sequence of contact switches (contact and kind), each
  pair within one step of the coarser run;
* ``delta_E_ratio``: ``delta_E`` of the run over ``delta_E`` of the finer run (about ``2^p`` or
  more for a fixed-step method of order ``p`` converging on a smooth problem: RK4 16 to 32).

When it under-estimates (``docs/limits.md``): on a smooth problem a method of order ``p`` has
``e(h) ~ K h^p``, so ``|q_h - q_{h/2}| ~ (1 - 2^-p) e(h)`` (RK4: 15/16 of the run's error; a
second-order Newmark run: 3/4).  On a run that does not converge as ``h`` falls (a plain fixed step
mistiming contact switches) the difference says nothing about the error; ``events_agree`` false and
a ``delta_E_ratio`` below ``2^(p-1)`` flag it (:meth:`ErrorEstimate.warnings`).

Common times: a fixed-step run's points ``t_n = n h`` (every one is also a point of the finer run;
the extra points of a run that lands on switches are not compared); an adaptive run is compared on
its output grid ``t = k dt`` (``output_dt``, default the case's ``h``), on which both runs write
their dense output.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from .case import Case, get_case
from .model import coordinate_units  # noqa: F401 (harness.error_estimate.coordinate_units)
from .errors import InputError
from .settings import SAME_TIME

#: fixed-step solvers: the second run's step is ``H_FACTOR * h``
H_FACTOR = 0.5
#: adaptive solvers: the second run's tolerance settings are ``TOL_FACTOR *`` the run's
TOL_FACTOR = 0.01
#: the smallest rtol ``solve_ivp`` honours (it raises a smaller one to this, with a warning)
RTOL_FLOOR = 100 * np.finfo(float).eps
#: a delta_E at or below this is at round-off: its ratio between two runs says nothing of the order
ROUND_OFF_DELTA_E = 1e-12


def common_indices(ta, tb) -> tuple[np.ndarray, np.ndarray]:
    """Indices ``(i, j)`` with ``ta[i] == tb[j]`` to ``SAME_TIME`` (relative, at least absolute
    ``SAME_TIME`` s); both arrays increasing."""
    ta, tb = np.asarray(ta, float), np.asarray(tb, float)
    if not len(ta) or not len(tb):
        return np.empty(0, int), np.empty(0, int)
    j = np.clip(np.searchsorted(tb, ta), 1, len(tb) - 1) if len(tb) > 1 else np.zeros(len(ta), int)
    if len(tb) > 1:
        j = np.where(np.abs(tb[j - 1] - ta) < np.abs(tb[j] - ta), j - 1, j)
    ok = np.abs(tb[j] - ta) <= SAME_TIME * np.maximum(1.0, np.abs(ta))
    return np.flatnonzero(ok), j[ok]


def coordinate_difference(a, b) -> dict:
    """``{coordinate: max |q_a - q_b|}`` over the output times two runs share (units of ``q``);
    ``inf`` where a value is not finite, NaN when they share no time."""
    i, j = common_indices(a.t, b.t)
    if not len(i):
        return {nm: math.nan for nm in a.names}
    with np.errstate(invalid="ignore"):
        d = np.abs(np.asarray(a.q)[i] - np.asarray(b.q)[j])
    return {nm: (float(np.max(d[:, k])) if np.all(np.isfinite(d[:, k])) else math.inf)
            for k, nm in enumerate(a.names)}


def events_agree(a, b, tol: float | None = None) -> bool:
    """Same switch sequence (contact and kind, in order) with each pair of times within ``tol`` [s]
    (default: one step of ``a``, the coarser run: its ``h``, or for an adaptive run the longer of
    the two steps beside the event)."""
    if [(e["contact"], e["kind"]) for e in a.events] != [(e["contact"], e["kind"]) for e in b.events]:
        return False
    st = np.asarray(a.step_t, float)
    for ea, eb in zip(a.events, b.events):
        w = tol
        if w is None:
            w = a.stats.get("h")
        if w is None:
            k = int(np.clip(np.searchsorted(st, ea["t"]), 1, max(len(st) - 1, 1)))
            w = float(np.max(np.diff(st[max(k - 1, 0):k + 2]), initial=0.0))
        if abs(ea["t"] - eb["t"]) > w * (1 + 1e-9):
            return False
    return True


@dataclass
class ErrorEstimate:
    """The result of :func:`estimate` (see the module docstring for the quantities)."""

    err_est: float
    err_est_by_coord: dict
    events_agree: bool
    delta_E_ratio: float
    refined: dict
    run: object = field(repr=False)
    fine: object = field(repr=False)

    def summary(self) -> dict:
        """The keys :class:`harness.simulate.Run` adds to ``summary.json``."""
        return {"err_est": self.err_est, "err_est_by_coord": self.err_est_by_coord,
                "events_agree": self.events_agree, "delta_E_ratio": self.delta_E_ratio,
                "err_est_refined_run": self.refined}

    def line(self) -> str:
        """The summary line's part: ``err_est=... (per coordinate) events_agree=... delta_E_ratio=...``."""
        by = ", ".join(f"{k} {v['value']:.2e} {v['unit']}" for k, v in self.err_est_by_coord.items())
        return (f"err_est={self.err_est:.3e} ({by}; against {self.refined['what']}) "
                f"events_agree={self.events_agree} delta_E_ratio={self.delta_E_ratio:.3g}")

    def warnings(self) -> list[str]:
        """Why ``err_est`` may not bound the error: the switches change with the refinement, or
        ``delta_E`` falls by less than ``2^(p-1)`` when a fixed step of a method of order ``p`` is
        halved (not in the asymptotic range; runs at round-off, ``delta_E <= ROUND_OFF_DELTA_E``,
        are not judged)."""
        out = []
        if not self.events_agree:
            nf, nc = self.refined["n_events"], len(self.run.events)
            out.append(f"the contact switches change with the refinement ({nc} against {nf} at "
                       f"{self.refined['what']}): the run has not converged in its switch sequence "
                       f"and err_est is no error bound (docs/limits.md)")
        p = self.refined.get("order")
        if (self.refined["h"] is not None and p and self.run.delta_E > ROUND_OFF_DELTA_E
                and self.delta_E_ratio < (1 / H_FACTOR) ** (p - 1)):
            out.append(f"delta_E falls only {self.delta_E_ratio:.3g}x at {self.refined['what']} "
                       f"(order {p} expects about {(1 / H_FACTOR) ** p:g}x): h is not in the "
                       f"asymptotic range and err_est may under-estimate the error (docs/limits.md)")
        return out


def refined_settings(solver, h) -> dict:
    """The finer run of a run with ``solver`` (its spec, tolerances included) and step ``h`` [s]:
    ``solver``, ``h`` (``h * H_FACTOR`` for a fixed-step solver; None for an adaptive one, whose
    tolerance settings are multiplied by ``TOL_FACTOR``), ``what`` (a phrase) and the solver's
    ``order``.  A tolerance the finer run could not honour is bad input."""
    from solvers import make_solver
    from solvers.base import SettingsError

    try:
        slv = make_solver(solver)
        if not slv.adaptive:
            return {"solver": slv.spec, "h": h * H_FACTOR, "what": f"h = {h * H_FACTOR:g} s",
                    "order": slv.order}
        # the tolerances the solver declares (solvers.base.Param.tolerance)
        tight = {k: slv.settings[k] * TOL_FACTOR for k in slv.tolerance_settings()
                 if isinstance(slv.settings.get(k), (int, float))}
        if not tight:
            raise InputError(f"--error-estimate: adaptive solver {slv.name} declares no tolerance "
                             f"setting to tighten (Param(..., tolerance='relative'))")
        if "rtol" in tight and tight["rtol"] < RTOL_FLOOR:
            raise InputError(f"--error-estimate: {slv.name} rtol = {slv.settings['rtol']:g} / "
                             f"{1 / TOL_FACTOR:g} = {tight['rtol']:.3g} is below the {RTOL_FLOOR:.3g} "
                             f"solve_ivp honours; use rtol >= {RTOL_FLOOR / TOL_FACTOR:.3g}")
        fine = slv.scaled_tolerances(TOL_FACTOR)
    except SettingsError as exc:
        raise InputError(f"--error-estimate: {exc}") from None
    what = ", ".join(f"{k} = {v:.3g}" for k, v in tight.items())
    return {"solver": fine.spec, "h": None, "what": what, "order": slv.order}


def estimate(case, solver="rk4", h=None, t_end=None, params=None, output_dt=None, rtol=None,
             atol=None, breakpoint_aware=False, land_on_events=False, backend="auto",
             coarse=None) -> ErrorEstimate:
    """Run ``case`` (the arguments of :func:`harness.simulate.run`) and estimate its error by a
    finer run; ``coarse``: the run already made with these arguments (not repeated, except an
    adaptive run without ``output_dt``, which is repeated on the comparison grid).

    The run gets the estimate in ``Run.error_estimate`` (summary line, ``summary.json``) and, when
    it may not bound the error, a warning (:meth:`ErrorEstimate.warnings`).  Bad input (a
    refinement the solver cannot take, an output grid the finer run cannot write) raises
    :class:`InputError`.
    """
    from solvers import make_solver
    from solvers.base import SettingsError

    from .simulate import run

    case_obj = get_case(case) if isinstance(case, str) else case
    if isinstance(case_obj, type) and issubclass(case_obj, Case):
        case_obj = case_obj()
    try:
        adaptive = make_solver(solver).adaptive if isinstance(solver, str) else solver.adaptive
    except SettingsError as exc:
        raise InputError(str(exc)) from None
    if adaptive and output_dt is None:
        # adaptive runs share no step points: compare them on an output grid
        output_dt, coarse = case_obj.h, None
    setup = case_obj.setup(params)
    kw = dict(params=params, output_dt=output_dt, breakpoint_aware=breakpoint_aware,
              land_on_events=land_on_events, backend=backend, setup=setup)
    if coarse is None:
        coarse = run(case_obj, solver, h=h, t_end=t_end, rtol=rtol, atol=atol, **kw)
    h_used = coarse.stats.get("h")
    ref = refined_settings(coarse.solver, h_used)
    t_fine = coarse.t_end
    if h_used is not None:
        # the coarse grid ends at N h (N = round(t_end / h)); the finer run ends there too
        t_fine = round(coarse.t_end / h_used) * h_used
    try:
        fine = run(case_obj, ref["solver"], h=ref["h"], t_end=t_fine, **kw)
    except InputError as exc:
        raise InputError(f"--error-estimate: the finer run ({ref['what']}): {exc}") from None
    units = coordinate_units(setup.problem.model)
    diff = coordinate_difference(coarse, fine)
    n_common = len(common_indices(coarse.t, fine.t)[0])
    vals = list(diff.values())
    if coarse.status in ("diverged", "failed") or fine.status in ("diverged", "failed") \
            or any(v == math.inf for v in vals):
        err = math.inf
    elif n_common < 2:
        err = math.nan                    # only t = 0 in common: nothing was compared
    else:
        err = max(vals)
    refined = {"what": ref["what"], "solver": fine.solver, "h": ref["h"], "order": ref["order"],
               "status": fine.status, "t_stop": fine.t_stop, "delta_E": fine.delta_E,
               "n_events": len(fine.events), "n_rhs": fine.stats["n_rhs"], "n_common_times": n_common}
    est = ErrorEstimate(err_est=err, err_est_by_coord={k: {"value": v, "unit": units.get(k, "m")}
                                                       for k, v in diff.items()},
                        events_agree=events_agree(coarse, fine),
                        delta_E_ratio=coarse.delta_E / fine.delta_E if fine.delta_E > 0 else math.inf,
                        refined=refined, run=coarse, fine=fine)
    coarse.error_estimate = est
    coarse.warnings = list(coarse.warnings) + est.warnings()
    return est
