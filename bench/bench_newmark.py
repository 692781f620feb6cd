"""Benchmark of the Newmark family against fixed-step RK4 on ``pendulum`` (same process).

Per solver: steps per second of the whole driver loop (``harness.simulate.run`` minus nothing: the
time the run reports as ``wall_s``), Newton iterations per step, evaluations per step, ``delta_E``,
and the ratio of its steps per second to RK4's.  Medians of repeats; the problem is compiled once
before timing.  Also ``rk4-energy`` (adaptive) for its steps and evaluations.

    python bench/bench_newmark.py [--h 0.01] [--t-end 10] [--repeat 3]
"""
from __future__ import annotations

import argparse
import os
import statistics
import sys

sys.path.insert(0, os.path.dirname(os.path.dirname(os.path.abspath(__file__))))

from harness.simulate import run  # noqa: E402

SOLVERS = ["rk4", "newmark-avg", "newmark-linear", "newmark-damped", "hht", "genalpha",
           "genalpha:rho_inf=0"]


def measure(solver, h, t_end, repeat):
    walls = []
    for _ in range(repeat):
        r = run("pendulum", solver, h=h, t_end=t_end)
        walls.append(r.stats["wall_s"])
    st = r.stats
    n = st["n_steps"]
    return {"solver": solver, "steps": n, "steps_per_s": n / statistics.median(walls),
            "newton_per_step": st.get("newton_iterations", 0) / max(st.get("newton_steps", 0), 1)
            if "newton_steps" in st else 0.0,
            "rhs_per_step": st["n_rhs"] / n, "jac_per_step": st["n_jac"] / n, "delta_E": r.delta_E,
            "status": r.status}


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--h", type=float, default=0.01)
    ap.add_argument("--t-end", type=float, default=10.0)
    ap.add_argument("--repeat", type=int, default=3)
    a = ap.parse_args(argv)
    run("pendulum", "genalpha", h=a.h, t_end=a.h * 2)  # compile (and the Jacobians) before timing
    rows = [measure(s, a.h, a.t_end, a.repeat) for s in SOLVERS]
    base = rows[0]["steps_per_s"]
    print(f"pendulum, h = {a.h:g} s, t_end = {a.t_end:g} s, median of {a.repeat}")
    print(f"{'solver':22s} {'steps/s':>9s} {'vs rk4':>7s} {'newton/step':>11s} {'rhs/step':>8s} "
          f"{'jac/step':>8s} {'delta_E':>10s}")
    for r in rows:
        print(f"{r['solver']:22s} {r['steps_per_s']:9.0f} {r['steps_per_s'] / base:7.2f} "
              f"{r['newton_per_step']:11.2f} {r['rhs_per_step']:8.2f} {r['jac_per_step']:8.2f} "
              f"{r['delta_E']:10.2e}")
    for eps in (1e-3, 1e-6):
        walls = []
        for _ in range(a.repeat):
            r = run("pendulum", f"rk4-energy:eps={eps:g}", t_end=a.t_end)
            walls.append(r.stats["wall_s"])
        n = r.stats["n_steps"]
        print(f"{'rk4-energy:eps=%g' % eps:22s} {n / statistics.median(walls):9.0f} "
              f"{n / statistics.median(walls) / base:7.2f} {'-':>11s} {r.stats['n_rhs'] / n:8.2f} "
              f"{0.0:8.2f} {r.delta_E:10.2e}   ({n} steps, {r.stats['n_rejected']} rejected)")


if __name__ == "__main__":
    main()
