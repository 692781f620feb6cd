"""Benchmark: generation and evaluation cost as the body count grows, ours next to PyDy (issue 18).

Two model families, n from 1 up:

* ``chain``: the n-link pendulum on a cart, ``pydy.models.n_link_pendulum_on_cart(n,
  cart_force=False)`` against ours built with the Model API (:mod:`cases.chain`, the same machine:
  n + 1 coordinates);
* ``tree``: random body trees of :mod:`cases.random_tree` with n bodies (ours only: time-varying
  masses, prescribed joints and contact pads have no counterpart in PyDy's models).

Everything is measured in one process.  Per model and pipeline:

All times are CPU seconds of this process (``time.process_time``), so that other load on a shared
machine does not enter them.

* ``gen``: generation, cold: sympy's cache and our differentiator's memo emptied first, the disk
  cache of generated code off.  Ours: :func:`harness.problem.compile_model` (derive; cse and printing
  of the blocks; exec of the Python module), with ``derive`` and ``cse+print`` shown apart.  PyDy:
  ``n_link_pendulum_on_cart`` (KanesMethod) plus ``System.generate_ode_function`` (lambdify);
* ``us/RHS``: the interpreted right-hand side ``F(t, y)`` of one state, microseconds, median of
  repeats (ours returns ``q'``, ``q''`` and the checking-function rates; PyDy's ``q'``, ``u'``);
* ``nb us``: ours compiled, microseconds per RHS *in* the compiled RK4 loop (:mod:`harness.fast`):
  wall time of the loop over its RHS count; ``jit``: numba's compile time of the model's module
  (compiled in a fresh folder, numba's own cache cold).  With ``--cython``, PyDy's Cython
  generator: its compile time and us per call;
* ``MB``: peak Python memory of one generation (``tracemalloc``, a separate untimed pass).

Growth exponents are least-squares slopes of ``log(cost)`` on ``log(n)`` over ``--fit`` (default
n = 4..16).  The table is printed and written as CSV (``--csv``, default
``docs/scaling.csv``).  A check line compares a 16-link chain's trajectory with PyDy's
(DOP853, rtol 1e-12, atol 1e-12, 5 s) and prints ``delta_E`` of our run.

    pip install -e .[bench]                     # pydy 0.9.4 (and cython for --cython)
    python bench/bench_scaling.py [--quick] [--links 1,2,4,8,16,32] [--trees 1,4,8,12,16,20]
                                  [--pydy-max 16] [--numba-max 16] [--cython] [--no-memory]
                                  [--csv FILE]
"""
from __future__ import annotations

import argparse
import csv
import math
import os
import statistics
import sys
import time
import tracemalloc

os.environ["HARNESS_CODE_CACHE"] = "off"  # cold generation: no disk cache of generated code
sys.path.insert(0, os.path.dirname(os.path.dirname(os.path.abspath(__file__))))

import numpy as np  # noqa: E402
import sympy as sp  # noqa: E402

from cases.chain import chain_initial_state, chain_model, chain_trajectory_check, pydy_chain  # noqa: E402
from harness import nielsen, problem as problem_mod  # noqa: E402
from harness.fast import source  # noqa: E402



#: every figure is CPU time of this process: the machine may be shared, and wall time then measures
#: the other processes' load as much as ours (numba compiles in-process, so its JIT time counts)
clock = time.process_time


def median_time(fn, reps=5):
    """Median CPU seconds of ``fn()`` over ``reps`` calls."""
    out = []
    for _ in range(reps):
        t0 = clock()
        fn()
        out.append(clock() - t0)
    return statistics.median(out)


def us_per_call(fn, budget_s=0.05, reps=5):
    """Median microseconds per call of ``fn``, about ``budget_s`` per repeat."""
    t0 = clock()
    fn()
    one = max(clock() - t0, 1e-7)
    number = max(5, min(20000, int(budget_s / one)))
    return median_time(lambda: [fn() for _ in range(number)], reps) / number * 1e6


def cold():
    """Empty sympy's cache and the generator's memo: the next generation starts from nothing."""
    sp.core.cache.clear_cache()
    nielsen._D = nielsen.Differentiator()


class _Stage:
    """Wraps ``module.name`` to add its wall time to ``self.s`` (the call itself unchanged)."""

    def __init__(self, module, name):
        self.module, self.name, self.s = module, name, 0.0
        self.real = getattr(module, name)

    def __enter__(self):
        def timed(*a, **k):
            t0 = clock()
            try:
                return self.real(*a, **k)
            finally:
                self.s += clock() - t0
        setattr(self.module, self.name, timed)
        return self

    def __exit__(self, *exc):
        setattr(self.module, self.name, self.real)
        return False


# -- ours ---------------------------------------------------------------------------------------
def generate_ours(build):
    """``(problem, total s, derive s, cse+print s)`` of a cold :func:`compile_model`."""
    cold()
    model = build()
    with _Stage(problem_mod, "derive") as d, _Stage(source, "Blocks") as b:
        t0 = clock()
        pr = problem_mod.compile_model(model)
        total = clock() - t0
    return pr, total, d.s, b.s


def peak_mb(fn):
    """Peak traced Python memory of ``fn()`` [MB] (after :func:`cold`)."""
    cold()
    tracemalloc.start()
    try:
        fn()
        return tracemalloc.get_traced_memory()[1] / 1e6
    finally:
        tracemalloc.stop()


def compiled_ours(pr, y0, t_loop=0.2):
    """``(jit s, us per RHS inside the compiled RK4 loop)``; ``(None, None)`` if numba is missing."""
    try:
        import numba  # noqa: F401
    except ImportError:
        return None, None
    from harness.fast import dispatch, skeleton
    from solvers import make_solver

    solver = make_solver("rk4")
    t0 = clock()
    runner = dispatch.CompiledRunner(pr, solver)   # imports the module and compiles its RK4 loop
    jit = clock() - t0

    def loop(t_end, h=1e-3):
        skeleton.run_loop(pr, runner.loop, runner.kernel, runner.par, y0, h, t_end, False, False,
                          solver.kernel_failure)

    loop(0.01)
    t0 = clock()
    loop(0.01)
    one = clock() - t0
    steps = max(10, int(10 * t_loop / max(one, 1e-6)))
    wall = median_time(lambda: loop(steps * 1e-3), 3)
    return jit, wall / (4 * steps) * 1e6


def state_ours(pr, q0, qd0):
    return np.concatenate([q0, qd0, [0.0, 0.0]])


# -- PyDy ---------------------------------------------------------------------------------------
def pydy_available() -> bool:
    try:
        import pydy  # noqa: F401
    except ImportError:
        return False
    return True


# -- the table ----------------------------------------------------------------------------------
def fit_exponent(ns, vals, lo, hi):
    pts = [(math.log(n), math.log(v)) for n, v in zip(ns, vals) if lo <= n <= hi and v and v > 0]
    if len(pts) < 2:
        return float("nan")
    x, y = np.array(pts).T
    return float(np.polyfit(x, y, 1)[0])


COLUMNS = ["model", "n", "n_q", "gen_s", "derive_s", "cse_print_s", "us_rhs", "nb_us_rhs", "jit_s", "mem_mb",
           "pydy_gen_s", "pydy_kane_s", "pydy_codegen_s", "pydy_us_rhs", "pydy_cython_s", "pydy_cython_us",
           "pydy_mem_mb", "gen_ratio", "rhs_ratio"]


def measure_chain(n, args, reps):
    row = {"model": "chain", "n": n, "n_q": n + 1}
    q0, qd0 = chain_initial_state(n, -math.pi / 2, 0.1)
    pr, row["gen_s"], row["derive_s"], row["cse_print_s"] = generate_ours(lambda: chain_model(n))
    y = state_ours(pr, q0, qd0)
    ys = (y + 1e-3).tolist()
    row["us_rhs"] = us_per_call(lambda: pr.rhs(0.1, ys), reps=reps)
    if not args.no_numba and n <= args.numba_max:
        row["jit_s"], row["nb_us_rhs"] = compiled_ours(pr, y)
    if not args.no_memory:
        row["mem_mb"] = peak_mb(lambda: problem_mod.compile_model(chain_model(n)))
    if args.pydy and n <= args.pydy_max:
        cold()
        F, kane, gen, _ = pydy_chain(n)
        row["pydy_kane_s"], row["pydy_codegen_s"], row["pydy_gen_s"] = kane, gen, kane + gen
        x = np.array(q0 + qd0) + 1e-3
        row["pydy_us_rhs"] = us_per_call(lambda: F(x, 0.1), reps=reps)
        if not args.no_memory:
            row["pydy_mem_mb"] = peak_mb(lambda: pydy_chain(n))
        if args.cython and n <= args.cython_max:
            cold()
            Fc, _, gen_c, _ = pydy_chain(n, "cython")
            row["pydy_cython_s"] = gen_c
            row["pydy_cython_us"] = us_per_call(lambda: Fc(x, 0.1), reps=reps)
        row["gen_ratio"] = row["gen_s"] / row["pydy_gen_s"]
        row["rhs_ratio"] = row["us_rhs"] / row["pydy_us_rhs"]
    return row


def measure_tree(n, args, reps, seed=0):
    from cases.random_tree import RandomTree

    case = RandomTree()
    p = case.resolve({"seed": seed, "bodies": n})
    row = {"model": f"tree s{seed}", "n": n}
    pr, row["gen_s"], row["derive_s"], row["cse_print_s"] = generate_ours(lambda: case.build_model(p))
    row["n_q"] = pr.n
    q0, qd0 = case.initial_state(pr, p)
    y = state_ours(pr, q0, qd0)
    ys = y.tolist()
    row["us_rhs"] = us_per_call(lambda: pr.rhs(0.1, ys), reps=reps)
    if not args.no_numba and n <= args.numba_max:
        row["jit_s"], row["nb_us_rhs"] = compiled_ours(pr, y)
    if not args.no_memory:
        row["mem_mb"] = peak_mb(lambda: problem_mod.compile_model(case.build_model(p)))
    return row


def _fmt(v, spec):
    if v is None or (isinstance(v, float) and not math.isfinite(v)):
        return "-"
    return format(v, spec)


def print_table(rows):
    hdr = (f"{'model':>8} {'n':>3} {'n_q':>3} | {'gen s':>7} {'derive':>7} {'cse+pr':>7} {'us/RHS':>8} "
           f"{'nb us':>6} {'jit s':>6} {'MB':>6} | {'PyDy gen':>8} {'kane':>7} {'lambdfy':>7} {'us/RHS':>8} "
           f"{'MB':>6} | {'gen x':>6} {'RHS x':>6}")
    print(hdr)
    for r in rows:
        g = r.get
        print(f"{g('model'):>8} {g('n'):>3} {g('n_q'):>3} | {_fmt(g('gen_s'), '7.3f')} {_fmt(g('derive_s'), '7.3f')} "
              f"{_fmt(g('cse_print_s'), '7.3f')} {_fmt(g('us_rhs'), '8.1f')} {_fmt(g('nb_us_rhs'), '6.2f')} "
              f"{_fmt(g('jit_s'), '6.2f')} {_fmt(g('mem_mb'), '6.1f')} | {_fmt(g('pydy_gen_s'), '8.3f')} "
              f"{_fmt(g('pydy_kane_s'), '7.3f')} {_fmt(g('pydy_codegen_s'), '7.3f')} "
              f"{_fmt(g('pydy_us_rhs'), '8.1f')} {_fmt(g('pydy_mem_mb'), '6.1f')} | "
              f"{_fmt(g('gen_ratio'), '6.3f')} {_fmt(g('rhs_ratio'), '6.3f')}")
    if any(r.get("pydy_cython_s") for r in rows):
        print("PyDy cython: " + ", ".join(f"n={r['n']}: compile {r['pydy_cython_s']:.1f} s, "
                                          f"{r['pydy_cython_us']:.1f} us/call"
                                          for r in rows if r.get("pydy_cython_s")))


def print_exponents(rows, lo, hi):
    for model in sorted({r["model"] for r in rows}, key=lambda m: (m != "chain", m)):
        rs = [r for r in rows if r["model"] == model]
        ns = [r["n"] for r in rs]
        parts = []
        for key, label in (("gen_s", "gen"), ("us_rhs", "us/RHS"), ("nb_us_rhs", "nb us/RHS"),
                           ("jit_s", "jit"), ("mem_mb", "MB"), ("pydy_gen_s", "PyDy gen"),
                           ("pydy_us_rhs", "PyDy us/RHS")):
            vals = [r.get(key) for r in rs]
            if any(v for v in vals):
                parts.append(f"{label} n^{fit_exponent(ns, vals, lo, hi):.2f}")
        print(f"growth exponents over n = {lo}..{hi}, {model}: " + ", ".join(parts))


def write_csv(rows, path):
    os.makedirs(os.path.dirname(os.path.abspath(path)), exist_ok=True)
    with open(path, "w", newline="") as fh:
        w = csv.DictWriter(fh, COLUMNS)
        w.writeheader()
        for r in rows:
            w.writerow({k: ("" if r.get(k) is None else r.get(k)) for k in COLUMNS})


def _ints(s):
    return [int(x) for x in s.split(",") if x.strip()] if s else []


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="n = 1, 4, 8, 16 chains and 4, 8 trees, fewer repeats")
    ap.add_argument("--links", default="1,2,4,8,12,16,24,32", help="chain sizes (links)")
    ap.add_argument("--trees", default="4,8,12,16,20", help="random-tree sizes (bodies)")
    ap.add_argument("--seed", type=int, default=0, help="seed of the random trees")
    ap.add_argument("--pydy-max", type=int, default=16, help="largest chain given to PyDy")
    ap.add_argument("--no-pydy", dest="pydy", action="store_false", help="skip PyDy")
    ap.add_argument("--cython", action="store_true", help="also PyDy's Cython generator (slow to compile)")
    ap.add_argument("--cython-max", type=int, default=8, help="largest chain given to PyDy's Cython")
    ap.add_argument("--no-numba", action="store_true", help="skip the compiled columns")
    ap.add_argument("--numba-max", type=int, default=16, help="largest n compiled with numba (JIT time grows fast)")
    ap.add_argument("--no-memory", action="store_true", help="skip the memory pass")
    ap.add_argument("--no-check", action="store_true", help="skip the 16-link trajectory check")
    ap.add_argument("--fit", default="4,16", help="n range of the fitted exponents, LO,HI")
    ap.add_argument("--csv", default=os.path.join(os.path.dirname(os.path.dirname(os.path.abspath(__file__))),
                                                  "docs", "scaling.csv"))
    args = ap.parse_args(argv)
    if args.quick:
        args.links, args.trees = "1,4,8,16", "4,8"
    reps = 3 if args.quick else 5
    lo, hi = _ints(args.fit)
    if args.pydy and not pydy_available():
        print("(pydy not installed: pip install -e .[bench]; PyDy columns left empty)")
        args.pydy = False
    rows = []
    for n in _ints(args.links):
        rows.append(measure_chain(n, args, reps))
        print(f"  chain n={n}: gen {rows[-1]['gen_s']:.2f} s", file=sys.stderr, flush=True)
    for n in _ints(args.trees):
        rows.append(measure_tree(n, args, reps, args.seed))
        print(f"  tree n={n}: gen {rows[-1]['gen_s']:.2f} s", file=sys.stderr, flush=True)
    print(f"scaling: cold generation (sympy cache cleared, no disk cache), medians of {reps}; "
          f"x = ours / PyDy in this process")
    print_table(rows)
    print_exponents(rows, lo, hi)
    if args.pydy and not args.no_check:
        dx, dE = chain_trajectory_check()
        print(f"16-link chain, DOP853 rtol=atol=1e-12 over 5 s: max |x_ours - x_PyDy| = {dx:.2e}, "
              f"our delta_E = {dE:.2e}")
    write_csv(rows, args.csv)
    print(f"written: {args.csv}")


if __name__ == "__main__":
    main()
