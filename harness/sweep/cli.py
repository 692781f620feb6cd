"""``python -m harness sweep CASE ...``: the command line of the sweep package."""
from __future__ import annotations

import math

from ..case import get_case
from ..progress import add_arguments as add_progress_arguments
from ..progress import wanted
from .analysis import Sweep, check_out
from .driver import sweep
from .reference import CHECK_SOLVER


def add_arguments(p):
    """The ``sweep`` subcommand's options (argparse subparser)."""
    p.add_argument("case", help="a case name (see `cases`), FILE.py:CLASS or module:CLASS")
    p.add_argument("--solvers", help="comma list of NAME[:KEY=VALUE]... (default: the case's)")
    p.add_argument("--h", help="comma list of step sizes [s] for the fixed-step solvers (default: the "
                               "case's list)")
    p.add_argument("--tols", help="comma list of tolerances for the adaptive solvers (each solver's "
                                  "relative tolerance; default: the case's list)")
    p.add_argument("--jobs", type=int, help="parallel runs (default: the number of cores)")
    p.add_argument("--out", help="output folder (default runs/sweep-CASE)")
    p.add_argument("--set", action="append", metavar="KEY=VALUE", help="case parameter")
    p.add_argument("--executor", default="local", help="local (process pool, the default) or dask")
    p.add_argument("--scheduler", help="dask scheduler address, e.g. tcp://10.0.0.1:8786")
    p.add_argument("--breakpoint-aware", action="store_true",
                   help="fixed step: split steps at law breakpoints")
    p.add_argument("--land-on-events", action="store_true",
                   help="fixed step: also cut steps at located contact switches")
    p.add_argument("--cache", help="reference cache folder (default: references/ below the cache root, "
                                   "$HARNESS_CACHE or ~/.cache/harness)")
    p.add_argument("--no-cache", action="store_true", help="recompute the reference, store nothing")
    p.add_argument("--no-check", action="store_true", help="skip the reference's second tight solver")
    add_progress_arguments(p)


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
        note = o.get("note", "") or ""
        lines.append(f"  {o['solver']:16s} {o['quantity']:8s} vs {o['versus']:3s}: "
                     f"{_fmt(o['order'], '.2f')} (declared {o['declared_order']:g}; {o['n_points']} points "
                     f"{_fmt(o['x_min'], '.3g')}..{_fmt(o['x_max'], '.3g')})"
                     + (f" WARNING: {note}" if note else ""))
    warned = {}
    for _, r in sw.table.iterrows():
        for w in filter(None, str(r.get("warnings", "") or "").split(" | ")):
            x = r["h"] if r["h"] == r["h"] else r["tol"]
            warned.setdefault(w, []).append(f"{r['solver']} {x:g}")
    for w, where in warned.items():
        lines.append(f"WARNING ({', '.join(where)}): {w}")
    r = sw.reference
    if r.get("kind") == "exact":
        lines.append(f"reference: exact solution; tight-solver agreement {_fmt(r.get('agreement'))}")
    else:
        lines.append(f"reference: {r.get('solver')} status {r.get('status')} "
                     f"delta_E {_fmt(r.get('delta_E'))}; agreement with {CHECK_SOLVER}: "
                     f"{_fmt(r.get('agreement'))}")
    return "\n".join(lines)


def main(args) -> int:
    from ..argtypes import parse_sets

    params = parse_sets(args.set)
    cache = False if args.no_cache else (args.cache or True)
    out = args.out or f"runs/sweep-{get_case(args.case).name}"
    check_out(out)
    sw = sweep(args.case, solvers=args.solvers, hs=args.h, params=params, tols=args.tols,
               jobs=args.jobs, out=None, progress=wanted(args), executor=args.executor,
               scheduler=args.scheduler, cache=cache, check=not args.no_check,
               breakpoint_aware=args.breakpoint_aware, land_on_events=args.land_on_events)
    sw.write(out)
    print(format_table(sw))
    print(f"wrote {out}/convergence.csv, orders.csv, work_precision.csv, reference.json, sweep.json")
    return 0 if sw.reference.get("kind") == "exact" or sw.reference.get("status") in sw.finished else 1

