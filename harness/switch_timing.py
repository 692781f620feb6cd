"""The switch-timing blind spot of ``C`` measured (``docs/limits.md``, section 1): plain and
landed RK4 runs against a tight adaptive reference, their switch counts, ``delta_E`` and coordinate
errors side by side, and the Markdown table of the page.  The warnings a run carries are
:mod:`harness.blind_spots`.
"""
from __future__ import annotations

import math

import pandas as pd

from .case import get_case
from .error_estimate import coordinate_difference, coordinate_units, estimate
from .settings import SWITCH_TIMING_REFERENCE
from .simulate import run


def switch_timing(case, hs, params=None, reference: str = SWITCH_TIMING_REFERENCE,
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
    case_obj = get_case(case) if isinstance(case, str) else case
    if runner is None:
        def runner(solver, h, p, **kw):
            return run(case_obj, solver, h=h, params=p, t_end=t_end, **kw)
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
