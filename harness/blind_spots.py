"""What ``C`` cannot see in a run, said by the run itself: warnings for fixed steps taken across
contact switches and law breakpoints, and the measurement behind them (``docs/limits.md``).

A bilinear contact force is continuous at ``u = 0``, so a switch taken at the wrong instant costs
almost no energy: ``C`` is insensitive to switch timing to first order, and a plain fixed-step run
that mistimes (or miscounts) its switches can still show a small ``delta_E``.  At a law breakpoint
(a jump of ``m'`` or ``p''``) a plain fixed step evaluates a stage with the wrong law piece and loses
its order.  Both are known from what the run records: its events (``located`` False for a switch
found between step points) and the breakpoints against its stepping mode.
"""
from __future__ import annotations

import math
from typing import Callable


#: where the blind spots are measured and their remedies explained
DOC = "docs/limits.md"


def stepping_warnings(events, stats: dict, t_stop: float,
                      breakpoints: Callable[[float, float], list]) -> list[str]:
    """Warnings for a finished run (its ``events``, ``stats`` and end time ``t_stop`` [s], as in
    :class:`harness.simulate.Run`) whose fixed steps crossed contact switches or law breakpoints
    without landing on them.

    ``breakpoints(t0, t1)``: the model's law breakpoints strictly inside ``(t0, t1)`` [s].
    A switch counts when the run recorded it between step points (``located`` False: a plain
    fixed-step run); a breakpoint in ``(0, t_stop]`` counts for a fixed-step run that neither split
    its steps there (``breakpoint_aware``) nor landed (``land_on_events``): a stage on or across
    the breakpoint takes the other law piece.  Adaptive runs locate both and get no warning.
    """
    out = []
    n_sw = sum(1 for e in events if not e.get("located", True))
    if n_sw:
        out.append(f"{n_sw} contact switch(es) fall inside fixed steps, not located: C cannot see a "
                   f"mistimed switch at a continuous-force contact ({DOC}); use --land-on-events or "
                   f"an adaptive solver (--error-estimate measures the error)")
    fixed = stats.get("h") is not None
    split = stats.get("breakpoint_aware") or stats.get("land_on_events")
    if fixed and not split:
        t1 = t_stop + 1e-9 * max(1.0, abs(t_stop))
        n_bp = len(breakpoints(0.0, t1))
        if n_bp:
            out.append(f"{n_bp} law breakpoint(s) (jumps of m', p'') stepped across without splitting "
                       f"the step: the method loses its order there ({DOC}); use --breakpoint-aware, "
                       f"--land-on-events or an adaptive solver")
    return out


def switch_timing(case, hs, params=None, reference: str = "DOP853:rtol=1e-12:atol=1e-14",
                  runner=None, t_end=None, with_estimate: bool = False):
    """The switch-timing blind spot measured: plain and landed RK4 at each ``h`` [s] against a
    tight adaptive ``reference`` run (events located, restarted at breakpoints).

    ``runner(solver, h, params, **kw) -> Run`` makes the runs (default :func:`harness.simulate.run`
    on ``case``; the report passes its cached one).  Returns a DataFrame, one row per (h, landing):
    ``h``, ``landing`` (plain | land-on-events), ``switches`` (contact events), ``delta_E``,
    ``err_<coordinate>`` (max over the common times, unit in ``df.attrs["units"]``), ``err_max``,
    ``warned`` (the run carries the stepping warning) and, ``with_estimate``, ``err_est`` and
    ``events_agree`` of :func:`harness.error_estimate.estimate`.  The reference is written on the
    grid ``min(hs)``, which holds every ``t_n = n h``; a landed run's extra points are not compared.
    """
    import pandas as pd

    from .case import get_case
    from .error_estimate import coordinate_difference, coordinate_units, estimate

    case_obj = get_case(case) if isinstance(case, str) else case
    if runner is None:
        from .simulate import run as _run

        def runner(solver, h, p, **kw):
            return _run(case_obj, solver, h=h, params=p, t_end=t_end, **kw)
    hs = sorted(hs, reverse=True)
    ref = runner(reference, None, params, output_dt=min(hs))
    rows = []
    for h in hs:
        for landing in ("plain", "land-on-events"):
            landed = landing != "plain"
            r = runner("rk4", h, params, land_on_events=landed)
            diff = coordinate_difference(r, ref)
            row = {"h": h, "landing": landing, "switches": len(r.events), "delta_E": r.delta_E}
            row.update({f"err_{k}": v for k, v in diff.items()})
            row["err_max"] = max(diff.values()) if diff else math.nan
            row["warned"] = any(w.startswith(f"{len(r.events)} contact switch") for w in r.warnings)
            if with_estimate:
                est = estimate(case_obj, "rk4", h=h, params=params, t_end=t_end,
                               land_on_events=landed, coarse=r)
                row.update(err_est=est.err_est, events_agree=est.events_agree)
            rows.append(row)
    df = pd.DataFrame(rows)
    df.attrs["units"] = coordinate_units(case_obj.setup(params).problem.model)
    df.attrs["reference"] = {"solver": ref.solver, "switches": len(ref.events),
                             "delta_E": ref.delta_E, "grid_dt": min(hs)}
    return df


def format_switch_timing(df, coords=None) -> str:
    """The table of :func:`switch_timing` as Markdown (the form of ``docs/limits.md``);
    ``coords``: the coordinates shown (default all)."""
    units = df.attrs.get("units", {})
    coords = coords or [c[4:] for c in df.columns if c.startswith("err_") and c not in ("err_max", "err_est")]
    head = ["h [s]", "landing", "switches", "delta_E"]
    head += [f"max error {c} [{units.get(c, '')}]" for c in coords]
    extra = [c for c in ("err_est", "events_agree") if c in df.columns]
    head += [{"err_est": "err_est (h/2)", "events_agree": "events_agree"}[c] for c in extra]
    lines = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    for _, r in df.iterrows():
        cells = [f"{r['h']:g}", r["landing"], str(int(r["switches"])), f"{r['delta_E']:.2g}"]
        cells += [f"{r['err_' + c]:.2g}" for c in coords]
        cells += [f"{r[c]:.2g}" if c == "err_est" else str(bool(r[c])).lower() for c in extra]
        lines.append("| " + " | ".join(cells) + " |")
    return "\n".join(lines)
