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

import numpy as np

#: where the blind spots are measured and their remedies explained
DOC = "docs/limits.md"


def stepping_warnings(run, breakpoints: Callable[[float, float], list]) -> list[str]:
    """Warnings for a finished :class:`harness.simulate.Run` whose fixed steps crossed contact
    switches or law breakpoints without landing on them.

    ``breakpoints(t0, t1)``: the model's law breakpoints strictly inside ``(t0, t1)`` [s].
    A switch counts when the run recorded it between step points (``located`` False: a plain
    fixed-step run); a breakpoint in ``(0, t_stop]`` counts for a fixed-step run that neither split
    its steps there (``breakpoint_aware``) nor landed (``land_on_events``): a stage on or across
    the breakpoint takes the other law piece.  Adaptive runs locate both and get no warning.
    """
    out = []
    n_sw = sum(1 for e in run.events if not e.get("located", True))
    if n_sw:
        out.append(f"{n_sw} contact switch(es) fall inside fixed steps, not located: C cannot see a "
                   f"mistimed switch at a continuous-force contact ({DOC}); use --land-on-events or "
                   f"an adaptive solver (--error-estimate measures the error)")
    st = run.stats
    fixed = st.get("h") is not None
    split = st.get("breakpoint_aware") or st.get("land_on_events")
    if fixed and not split:
        t1 = run.t_stop + 1e-9 * max(1.0, abs(run.t_stop))
        n_bp = len(breakpoints(0.0, t1))
        if n_bp:
            out.append(f"{n_bp} law breakpoint(s) (jumps of m', p'') stepped across without splitting "
                       f"the step: the method loses its order there ({DOC}); use --breakpoint-aware, "
                       f"--land-on-events or an adaptive solver")
    return out


def switch_timing(case, hs, params=None, reference: str = "DOP853:rtol=1e-12:atol=1e-14",
                  runner=None, t_end=None):
    """The switch-timing blind spot measured: plain and landed RK4 at each ``h`` [s] against a
    tight adaptive ``reference`` run (events located, restarted at breakpoints).

    ``runner(solver, h, params, **kw) -> Run`` makes the runs (default :func:`harness.simulate.run`
    on ``case``; the report passes its cached one).  Returns a DataFrame, one row per (h, landing):
    ``h``, ``landing`` (plain | land-on-events), ``switches`` (contact events), ``delta_E``,
    ``err_<coordinate>`` (max over the common times, in the coordinate's unit), ``err_max``, and
    ``warned`` (the run carries the stepping warning).  The reference is written on the grid
    ``min(hs)``, which holds every ``t_n = n h``; a landed run's extra step points are not compared.
    """
    import pandas as pd

    from .error_estimate import coordinate_difference

    if runner is None:
        from .simulate import run as _run

        runner = lambda solver, h, p, **kw: _run(case, solver, h=h, params=p, t_end=t_end, **kw)  # noqa: E731
    hs = sorted(hs, reverse=True)
    ref = runner(reference, None, params, output_dt=min(hs))
    rows = []
    for h in hs:
        for landing in ("plain", "land-on-events"):
            r = runner("rk4", h, params, land_on_events=landing != "plain")
            diff = coordinate_difference(r, ref)
            row = {"h": h, "landing": landing, "switches": len(r.events), "delta_E": r.delta_E}
            row.update({f"err_{k}": v for k, v in diff.items()})
            row["err_max"] = max(diff.values()) if diff else math.nan
            row["warned"] = any("contact switch" in w for w in r.warnings)
            rows.append(row)
    df = pd.DataFrame(rows)
    df.attrs["reference"] = {"solver": ref.solver, "switches": len(ref.events),
                             "delta_E": ref.delta_E, "grid_dt": min(hs)}
    return df


def format_switch_timing(df) -> str:
    """The table of :func:`switch_timing` as Markdown (the form of ``docs/limits.md``)."""
    errs = [c for c in df.columns if c.startswith("err_") and c != "err_max"]
    head = ["h [s]", "landing", "switches", "delta_E"] + [f"max error {c[4:]}" for c in errs]
    lines = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    for _, r in df.iterrows():
        cells = [f"{r['h']:g}", r["landing"], str(int(r["switches"])), f"{r['delta_E']:.2g}"]
        cells += [f"{r[c]:.2g}" if np.isfinite(r[c]) else str(r[c]) for c in errs]
        lines.append("| " + " | ".join(cells) + " |")
    return "\n".join(lines)
