"""Benchmark of ``harness check`` (harness/trajectory_check.py): seconds per 10^4 samples.

A 10 s, 1 ms trajectory of the excavator (example B: law breakpoints, three coordinates, two pads)
is computed once with the harness (DOP853, output grid), then judged by :func:`harness.check` on the
interpreted path; the baseline in the same process is one evaluation of the compiled right-hand side
``F(t, y)`` per sample (the least any oracle on the samples must do), so the ratio says what the
checking costs beyond that.  Medians of repeats.

    python bench/bench_check.py [--repeats 3]
"""
from __future__ import annotations

import argparse
import os
import statistics
import sys
import time

import numpy as np

sys.path.insert(0, os.path.dirname(os.path.dirname(os.path.abspath(__file__))))

from harness import check  # noqa: E402
from harness.case import get_case  # noqa: E402
from harness.simulate import run  # noqa: E402


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=3)
    a = ap.parse_args(argv)
    params = {"example": "B", "t_end": 10.0}
    r = run("excavator", "DOP853:rtol=1e-10:atol=1e-12", params=params, output_dt=0.001)
    df = r.to_dataframe()
    n = len(df)
    problem = get_case("excavator").setup(params).problem
    Y = np.column_stack([r.q, r.qd, np.zeros((n, 2))])
    base, ours = [], []
    for _ in range(a.repeats):
        t0 = time.perf_counter()
        for k in range(n):
            problem.rhs(float(r.t[k]), Y[k])
        base.append(time.perf_counter() - t0)
        t0 = time.perf_counter()
        c = check(df, "excavator", params=params)
        ours.append(time.perf_counter() - t0)
    b, o = statistics.median(base), statistics.median(ours)
    print(f"excavator B, {n} samples over {r.t[-1]:g} s: check delta_E={c.delta_E:.3e} "
          f"(run's own {r.delta_E:.3e}), switches={len(c.switches)}")
    print(f"check: {o:.3f} s = {o / n * 1e4:.3f} s per 10^4 samples; one F(t, y) per sample: "
          f"{b / n * 1e4:.3f} s per 10^4; ratio {o / b:.1f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
