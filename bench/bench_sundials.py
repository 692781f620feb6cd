"""Work-precision benchmark: the SUNDIALS solvers against the ``solve_ivp`` family, same process.

For each case and solver the tolerance is tightened along a grid (``rtol`` from 1e-5 down, in
half-decades, ``atol = 1e-3 rtol`` as in the default sweeps) until ``delta_E`` falls below each
target (1e-8, 1e-10); the loosest tolerance of the grid that reaches a target is reported with its
RHS evaluations (machine-independent), its wall time (best of 3 runs) and the ratio of both to DOP853's (the
baseline, measured in the same process).  A solver that does not reach a target by ``rtol = 1e-13``
shows ``-``.

    python bench/bench_sundials.py [CASE[:KEY=VALUE,...] ...] [--quick] [--csv FILE]

Default cases: ``crane`` (run V) and ``excavator:example=B`` (law breakpoints).  ``--quick``: decade
steps of the tolerance.  RHS evaluations count ``F`` for the first-order solvers and the residual's
``M, r`` for IDA (plus the difference quotients of its ``Z`` rows, see solvers/sundials.py).
"""
from __future__ import annotations

import os
import sys

sys.path.insert(0, os.path.dirname(os.path.dirname(os.path.abspath(__file__))))

from harness.simulate import run  # noqa: E402
from solvers import unavailable  # noqa: E402

SOLVERS = ("DOP853", "Radau", "BDF", "LSODA", "cvode-bdf", "cvode-adams", "ida")
TARGETS = (1e-8, 1e-10)
CASES = ("crane", "excavator:example=B")
#: runs per reported point (its wall time is the best of them)
REPEAT = 3


def parse_case(text):
    name, _, rest = text.partition(":")
    params = dict(kv.split("=", 1) for kv in rest.split(",") if kv)
    return name, params


def tolerance_grid(quick):
    step = 1.0 if quick else 0.5
    k, out = 5.0, []
    while k <= 13.0 + 1e-9:
        out.append(float(f"{10 ** -k:.3g}"))
        k += step
    return out


def work_to_reach(case, params, solver, grid):
    """``{target: (rtol, delta_E, n_rhs, wall_s)}`` of the loosest grid tolerance reaching it; the
    wall time is the best of :data:`REPEAT` runs."""
    def spec(tol):
        return f"{solver}:rtol={tol:g}:atol={tol * 1e-3:g}"

    run(case, spec(grid[0]), params=params, t_end=0.1)      # warm-up: imports, compiled kernels
    found = {}
    for tol in grid:
        r = run(case, spec(tol), params=params)
        for tgt in TARGETS:
            if tgt not in found and r.status in ("ok", "tipped") and r.delta_E <= tgt:
                wall = min([r.stats["wall_s"]] + [run(case, spec(tol), params=params).stats["wall_s"]
                                                  for _ in range(REPEAT - 1)])
                found[tgt] = (tol, r.delta_E, r.stats["n_rhs"], wall)
        if len(found) == len(TARGETS):
            break
    return found


def main(argv):
    quick = "--quick" in argv
    csv = argv[argv.index("--csv") + 1] if "--csv" in argv else None
    names = [a for a in argv if not a.startswith("--") and a != csv] or list(CASES)
    grid = tolerance_grid(quick)
    rows = []
    for text in names:
        case, params = parse_case(text)
        run(case, "DOP853:rtol=1e-6", params=params)          # warm-up: generated code, caches
        res = {s: work_to_reach(case, params, s, grid) for s in SOLVERS if not unavailable(s)}
        base = res["DOP853"]
        print(f"\n{text}")
        print(f"{'solver':12s}" + "".join(f" | dE<={t:.0e}: {'rtol':>7s} {'n_rhs':>8s} {'x':>5s} "
                                          f"{'wall[s]':>8s} {'x':>5s}" for t in TARGETS))
        for s, found in res.items():
            line = f"{s:12s}"
            for tgt in TARGETS:
                if tgt in found:
                    tol, dE, nrhs, wall = found[tgt]
                    b = base.get(tgt)
                    rx = f"{nrhs / b[2]:5.2f}" if b else "    -"
                    wx = f"{wall / b[3]:5.2f}" if b else "    -"
                    line += f" | {'':10s} {tol:7.0e} {nrhs:8d} {rx} {wall:8.2f} {wx}"
                    rows.append(dict(case=text, solver=s, target=tgt, rtol=tol, delta_E=dE,
                                     n_rhs=nrhs, wall_s=wall))
                else:
                    line += f" | {'':10s} {'-':>7s} {'-':>8s} {'-':>5s} {'-':>8s} {'-':>5s}"
            print(line, flush=True)
    if csv:
        import pandas as pd

        pd.DataFrame(rows).to_csv(csv, index=False)


if __name__ == "__main__":
    main(sys.argv[1:])
