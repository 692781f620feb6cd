"""Benchmark: equation generation for random 6-body trees, stage by stage (not a test).

    python bench/bench_generation.py [--seeds 0,4,11] [--bodies 6] [--profile]

For each tree: ``build`` (model from the spec), the stages of :func:`harness.nielsen.derive`
(``energies``; ``Tdot`` and ``dTdot/dq'``; ``split`` = M and r by differentiation in q''; ``rates`` =
Z_T', Z' and their split), the whole ``derive`` and ``codegen`` (``compile_model`` given the
derived equations: cse, printing, exec).  The disk cache of generated code is switched off, so
every number is a real generation.  The baseline, measured in the same process, is the 1-body
``pendulum`` case; the last column is the ratio of a tree's total to it.  ``cold`` is the first
tree in the process (sympy's caches empty).  ``--profile`` prints the top functions of one tree.
"""
from __future__ import annotations

import argparse
import cProfile
import os
import pstats
import sys
import time

os.environ["HARNESS_CODE_CACHE"] = "off"  # no disk cache: every number is a real generation
os.environ["HARNESS_CACHE_DIR"] = "off"  # (the variable's earlier name)
sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), ".."))

import sympy as sp  # noqa: E402

from cases.random_tree import build_model, random_spec  # noqa: E402
from harness import nielsen, problem  # noqa: E402
from harness.case import get_case  # noqa: E402


def stages(model):
    """Seconds of each derive stage (re-done here step by step as derive does them)."""
    out = {}
    t0 = time.perf_counter()
    S = nielsen.make_symbols(model)
    en = nielsen.energies(model, S)
    t1 = time.perf_counter()
    dT_dq = nielsen.gradient(en.T, S.q)
    Tdot = nielsen.total_derivative(en.T, S)
    dTdot = nielsen.gradient(Tdot, S.qd)
    t2 = time.perf_counter()
    lhs = [a - 2 * b for a, b in zip(dTdot, dT_dq)]
    nielsen._split_linear(lhs, S.qdd)
    t3 = time.perf_counter()
    ZT = sum((v * d for v, d in zip(S.qd, dTdot)), sp.S.Zero) - Tdot
    nielsen._split_linear([ZT], S.qdd)
    t4 = time.perf_counter()
    out.update(energies=t1 - t0, nielsen_lhs=t2 - t1, split_M_r=t3 - t2, rates=t4 - t3)
    out["ops_T"] = sp.count_ops(en.T)
    out["ops_lhs"] = sum(sp.count_ops(e) for e in lhs)
    return out


def generate(model_factory):
    """``(build, derive, codegen, stage dict)`` seconds for one model."""
    t0 = time.perf_counter()
    model = model_factory()
    t1 = time.perf_counter()
    eq = nielsen.derive(model)
    t2 = time.perf_counter()
    real = problem.derive
    problem.derive = lambda *a, **k: eq  # codegen only: hand compile_model the derived equations
    try:
        problem.compile_model(model)
    finally:
        problem.derive = real
    t3 = time.perf_counter()
    st = stages(model_factory())
    return t1 - t0, t2 - t1, t3 - t2, st


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", default="0,4,11,23,42")
    ap.add_argument("--bodies", type=int, default=6)
    ap.add_argument("--profile", action="store_true")
    a = ap.parse_args(argv)
    seeds = [int(s) for s in a.seeds.split(",")]

    rows = []
    for k, s in enumerate(seeds):
        spec = random_spec(s, bodies=a.bodies)
        b, d, c, st = generate(lambda: build_model(spec))
        rows.append((s, spec, b, d, c, st, k == 0))
    pend = get_case("pendulum")
    p = pend.resolve({})
    pb, pd_, pc, _ = generate(lambda: pend.build_model(p))
    base = pb + pd_ + pc
    print(f"baseline pendulum (1 body, 1 coordinate): build {pb:.3f} s, derive {pd_:.3f} s, "
          f"codegen {pc:.3f} s, total {base:.3f} s")
    hdr = (f"{'seed':>5} {'n_q':>3} {'base':>4} {'ops T':>6} {'ops lhs':>7} {'build':>6} {'derive':>7} "
           f"{'codegen':>7} {'total':>6} | {'energ':>6} {'Tdot':>6} {'split':>6} {'rates':>6} | {'x pend':>6}")
    print(hdr)
    for s, spec, b, d, c, st, cold in rows:
        tot = b + d + c
        print(f"{s:>5} {len(build_model(spec).q):>3} {str(spec.base is not None)[0]:>4} {st['ops_T']:>6} "
              f"{st['ops_lhs']:>7} {b:6.2f} {d:7.2f} {c:7.2f} {tot:6.2f} | {st['energies']:6.2f} "
              f"{st['nielsen_lhs']:6.2f} {st['split_M_r']:6.2f} {st['rates']:6.2f} | {tot / base:6.0f}"
              f"{'  (cold)' if cold else ''}")
    tots = [b + d + c for _, _, b, d, c, _, _ in rows]
    print(f"6-body trees: median total {sorted(tots)[len(tots) // 2]:.2f} s, max {max(tots):.2f} s "
          f"(target: well under 1 s)")
    if a.profile:
        spec = random_spec(seeds[0], bodies=a.bodies)
        prof = cProfile.Profile()
        prof.enable()
        problem.compile_model(build_model(spec))
        prof.disable()
        pstats.Stats(prof).sort_stats("tottime").print_stats(15)


if __name__ == "__main__":
    main()
