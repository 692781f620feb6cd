"""The finished sweep (:class:`Sweep`): one table row per run (oracle, error against the reference,
damping against theory), fitted orders, work-precision; written as one output set."""
from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from ..damping import measure
from ..orders import fit_order, observed_orders

_EPS = float(np.finfo(float).eps)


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
    #: statuses that mean a run ended as the case intends (``Problem.finished_statuses``)
    finished: tuple = ("ok",)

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
        from ..io import summary_json, write_files_atomically

        out = Path(out_dir)
        files = {
            "convergence.csv": self.table.to_csv(index=False, float_format="%.12g"),
            "orders.csv": self.orders.to_csv(index=False, float_format="%.12g"),
            "work_precision.csv": self.work_precision.to_csv(index=False, float_format="%.12g"),
            "reference.json": summary_json(self.reference),
            "sweep.json": summary_json(self.meta),
        }
        return write_files_atomically(out, files, "sweep")


#: the files of a sweep's output set
SWEEP_FILES = ("convergence.csv", "orders.csv", "work_precision.csv", "reference.json", "sweep.json")


def check_out(out) -> Path:
    """``sweep --out`` checked before the work (:func:`harness.outputs.check_target`)."""
    from ..outputs import check_target

    return check_target(out, files=SWEEP_FILES, kind="sweep")


def table_row(case, p, task, res, ref, damp, omega, setup, dflt) -> dict:
    nan = math.nan
    h = task.run.h
    row = {"case": case.name, "solver": task.solver, "h": h if h is not None else nan,
           "tol": task.tol if task.tol is not None else nan, "status": res.get("status", "error")}
    for k in ("delta_E", "delta_K", "delta_P", "max_abs_C"):
        row[k] = res.get(k, nan)
    row.update(err_ref=nan, amp_ratio=nan, amp_decay=nan, period_err=nan)
    for k in ("n_rhs", "n_jac", "n_steps", "n_rejected", "n_events"):
        row[k] = res.get(k, 0)
    row["wall_s"] = res.get("wall_s", nan)
    row["t_last"] = res.get("t_stop", nan)
    row["h_min"], row["h_max"] = res.get("h_min", nan), res.get("h_max", nan)
    row["h_mean"] = (row["t_last"] / row["n_steps"]) if row["n_steps"] else nan
    if task.tol is not None:
        from solvers import make_solver

        slv = make_solver(task.run.solver)
        rel, abs_ = slv.tolerance("relative"), slv.tolerance("absolute")
        row["rtol"], row["atol"] = (rel[1] if rel else nan), (abs_[1] if abs_ else nan)
    row["message"] = res.get("message", "")
    # the run's stepping warnings (fixed steps across unlanded contact switches or law breakpoints:
    # its order is then not the method's)
    row["warnings"] = " | ".join(res.get("warnings", []))
    t, q = res.get("t"), res.get("q")
    finished = setup.problem.finished_statuses
    ok_ref = ref.status in finished
    if t is not None and len(t) and ok_ref and row["status"] in finished + ("diverged", "failed"):
        t_common = min(float(t[-1]), ref.t_stop)
        m = t <= t_common + 1e-9
        tc, qc = t[m], q[m]
        qr = ref.at(tc)
        with np.errstate(invalid="ignore"):
            err = np.abs(qc - qr)
        row["err_ref"] = float(np.max(err)) if np.all(np.isfinite(err)) else math.inf
        if row["status"] not in finished:
            row["err_ref"] = math.inf
        if damp is not None and row["status"] in finished:
            i = setup.problem.names.index(damp.coordinate)
            row.update(measure(damp, tc, qc[:, i], qr[:, i], float(tc[-1])))
        row["t_common"] = float(t_common)
    if omega is not None and h is not None:
        from solvers import make_solver

        t_amp = row.get("t_common", row["t_last"])     # the amplitude is compared at this time
        n_steps = int(round(t_amp / h)) if t_amp == t_amp else 0
        row.update(_theory(make_solver(task.run.solver), omega, h, n_steps,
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


def fitted_orders(table, objs, refs, setup):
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
            fin = np.array([s in setup.problem.finished_statuses for s in table["status"].values[sel]])
            e = np.where(fin, e, math.nan)
            ords, notes = observed_orders(x, e, fl[sel])
            table.loc[table.index[sel], col] = ords
            if qty == "err_ref":
                table.loc[table.index[sel], "order_note"] = notes
            fit = fit_order(x, e, fl[sel])
            warned = [bool(w) for w in table["warnings"].values[sel]] if "warnings" in table else []
            recs.append({"solver": o.spec, "quantity": qty, "versus": var, "order": fit.order,
                         "declared_order": float(o.order) if not o.adaptive else 1.0,
                         "n_points": fit.n, "x_min": fit.x_min, "x_max": fit.x_max,
                         "constant": fit.constant,
                         "n_round_off": int(sum(1 for nt in notes if nt == "round-off")),
                         "n_warned": int(sum(warned)),
                         "note": (f"{sum(warned)} of {len(warned)} runs step across unlanded contact "
                                  f"switches or law breakpoints: not the method's order (sweep "
                                  f"--land-on-events / --breakpoint-aware)") if any(warned) else ""})
    return pd.DataFrame(recs)


_FIRST = ["case", "solver", "h", "tol", "status", "delta_E", "delta_K", "max_abs_C", "err_ref", "order",
          "order_note", "order_dE", "amp_ratio", "amp_decay", "period_err", "Omega", "rho", "xi_bar",
          "period_err_theory", "amp_ratio_theory", "amp_start_theory", "rho_meas", "n_rhs", "n_jac",
          "n_steps", "wall_s"]


def column_order(table):
    first = [c for c in _FIRST if c in table.columns]
    return table[first + [c for c in table.columns if c not in first]]

