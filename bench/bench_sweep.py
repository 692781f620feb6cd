"""Benchmark of the sweep's parallel execution: the default sweep of each case with 1 and 2 jobs.

The reference of each case is computed (or loaded from the cache) once before timing, so both
timings cover the same runs only.  Prints per case the number of runs, the wall time with
``jobs=1`` and ``jobs=2`` and the speed-up ``t(jobs=1) / t(jobs=2)`` (baseline: jobs=1, measured in
the same process), and checks that the two tables agree apart from ``wall_s``.

    python bench/bench_sweep.py [CASE ...] [--quick]

``--quick`` thins each default h and tolerance list to its three largest values.
"""
from __future__ import annotations

import os
import sys
import time

sys.path.insert(0, os.path.dirname(os.path.dirname(os.path.abspath(__file__))))

from harness import sweep as S  # noqa: E402
from harness.case import get_case  # noqa: E402


def main(argv):
    quick = "--quick" in argv
    names = [a for a in argv if not a.startswith("--")] or list(S.DEFAULT_SWEEPS)
    print(f"{'case':12s} {'runs':>5s} {'jobs=1 [s]':>11s} {'jobs=2 [s]':>11s} {'ratio':>6s}  identical")
    for name in names:
        case = get_case(name)
        d = S.defaults_for(case)
        hs = sorted(d.hs, reverse=True)[:3] if quick else list(d.hs)
        tols = sorted(d.tols, reverse=True)[:3] if quick else list(d.tols)
        S.sweep(name, ["rk4"], hs, jobs=1)      # warm-up: the reference of this grid, generated code
        times, tables = {}, {}
        for jobs in (1, 2):
            t0 = time.perf_counter()
            sw = S.sweep(name, list(d.solvers), hs, tols=tols, jobs=jobs)
            times[jobs] = time.perf_counter() - t0
            tables[jobs] = sw.table.drop(columns="wall_s")
        same = tables[1].equals(tables[2])
        print(f"{name:12s} {len(tables[1]):5d} {times[1]:11.2f} {times[2]:11.2f} "
              f"{times[1] / times[2]:6.2f}  {same}")


if __name__ == "__main__":
    main(sys.argv[1:])
