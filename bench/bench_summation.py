"""Cost of RK4's compensated summation: ``rk4`` (compensated) against ``rk4:summation=plain`` in the
same process, on both backends (medians of repeats; numba compile and first call excluded).

    python bench/bench_summation.py
"""
from __future__ import annotations

import os
import statistics
import sys

sys.path.insert(0, os.path.dirname(os.path.dirname(os.path.abspath(__file__))))

from harness.case import get_case  # noqa: E402
from harness.simulate import run  # noqa: E402

CASES = [("pendulum", {}, 0.001, 10.0), ("excavator", {"example": "A"}, 0.001, 6.0)]


SOLVERS = ("rk4:summation=plain", "rk4")


def walls(case, setup, h, t_end, backend, reps=9):
    """Median wall time [s] of each solver, the runs interleaved (a load change hits both alike)."""
    for s in SOLVERS:
        run(case, s, h=h, t_end=min(t_end, 10 * h), setup=setup, backend=backend)  # compile / warm
    out = {s: [] for s in SOLVERS}
    for _ in range(reps):
        for s in SOLVERS:
            r = run(case, s, h=h, t_end=t_end, setup=setup, backend=backend)
            out[s].append(r.stats["wall_s"])
    return [statistics.median(out[s]) for s in SOLVERS], r.stats["n_steps"]


def main():
    print(f"{'case':10s} {'backend':8s} {'plain steps/s':>14s} {'compensated':>12s} {'plain/comp time':>16s}")
    for name, params, h, t_end in CASES:
        case = get_case(name)
        setup = case.setup(params)
        for backend in ("python", "numba"):
            (wp, wc), n = walls(case, setup, h, t_end, backend)
            print(f"{name:10s} {backend:8s} {n / wp:14.0f} {n / wc:12.0f} {wp / wc:16.2f}", flush=True)


if __name__ == "__main__":
    main()
