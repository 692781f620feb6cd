"""The recursive generator (harness.recursive) against Nielsen's generator and Pinocchio's ``aba``.

Ratios are taken in one process (or between subprocesses started by it, one after the other), so
that they compare like with like on a shared machine:

* **cold first result**: ``python -m harness run examples/long_chain.py:LongChain`` with a 10 s
  RK4 run at h = 1 ms, from an empty code cache (generation, compilation, run, output files): the
  64-link chain on the recursive generator against the 2-link chain on Nielsen's; also the
  recursive kernels' one-time compilation (an empty ``NUMBA_CACHE_DIR``) and peak memory;
* **per RHS**: the compiled ``kernels.rhs`` (q'' by the articulated-body algorithm and the oracle's
  rates ``Z_T', Z'``) inside a numba loop and ``RecursiveProblem.rhs`` from Python, at 16, 32, 64,
  128 links, against Nielsen's compiled RHS inside its RK4 loop (the 16-link chain on a cart,
  ``bench_scaling``'s model: its generation and JIT take about a minute, ``--no-nielsen`` skips it)
  and Pinocchio's ``aba`` on the same chain from Python (``pin`` from the engines extra).

Run: ``python bench/bench_recursive.py`` (about 3 minutes).  Figures are CPU seconds of the
process (``time.process_time``) or of the child (``resource``), median of 5.
"""
from __future__ import annotations

import argparse
import os
import resource
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "examples"))
sys.path.insert(0, str(ROOT / "bench"))

clock = time.process_time


def us_per_call(fn, budget_s=0.05, reps=5) -> float:
    t0 = clock()
    fn()
    one = max(clock() - t0, 1e-7)
    number = max(5, min(20000, int(budget_s / one)))
    out = []
    for _ in range(reps):
        t0 = clock()
        for _ in range(number):
            fn()
        out.append(clock() - t0)
    return statistics.median(out) / number * 1e6


def child(args, env) -> tuple[float, float]:
    """``(CPU s, peak MB)`` of one ``python -m harness`` child."""
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    subprocess.run([sys.executable, "-m", "harness", *args], check=True, env=env, cwd=ROOT,
                   stdout=subprocess.DEVNULL)
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    cpu = (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)
    return cpu, after.ru_maxrss / 1024.0


def cold_first_results():
    case = "examples/long_chain.py:LongChain"
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        def env(code, numba=None):
            e = dict(os.environ, HARNESS_CODE_CACHE=code)
            if numba:
                e["NUMBA_CACHE_DIR"] = numba
            return e

        def run(links, gen, code, numba=None):
            out = os.path.join(tmp, f"out-{links}-{gen}-{len(rows)}")
            return child(["run", case, "--set", f"links={links}", "--generator", gen, "--solver", "rk4",
                          "--h", "1e-3", "--t-end", "10", "--quiet", "--out", out],
                         env(os.path.join(tmp, f"code{len(rows)}"), numba))
        rows.append(("2 links, nielsen, empty code cache", *run(2, "nielsen", None)))
        rows.append(("64 links, recursive, kernels cached", *run(64, "recursive", None)))
        rows.append(("64 links, recursive, kernels compiled (empty NUMBA_CACHE_DIR)",
                     *run(64, "recursive", None, os.path.join(tmp, "numba"))))
    base = rows[0][1]
    print("cold first result: generation + compilation + a 10 s RK4 run (h = 1 ms) + output files")
    for name, cpu, mb in rows:
        print(f"  {name:62s} {cpu:7.1f} s CPU  {cpu / base:5.2f}x  peak {mb:6.0f} MB")
    return rows


def per_rhs(links=(16, 32, 64, 128), nielsen=True):
    from numba import njit

    from harness.recursive import RecursiveProblem
    from harness.recursive import kernels as K
    from long_chain import chain_tree

    @njit
    def loop(data, y, lv, J, out, N):
        for _ in range(N):
            K.rhs(data, y, lv, J, False, out)

    rows = {}
    for n in links:
        tree = chain_tree(n, stiffness=2.0, damping=0.01)
        p = RecursiveProblem(tree)
        y = np.concatenate([0.3 * np.sin(np.arange(1, n + 1)), 0.1 * np.ones(n), [0.0, 0.0]])
        out, lv, J = np.empty(2 * n + 2), np.zeros(0), np.zeros(0)
        loop(p.data, y, lv, J, out, 1)
        N = 2000
        compiled = us_per_call(lambda: loop(p.data, y, lv, J, out, N), reps=5) / N
        python = us_per_call(lambda: p.rhs(0.0, y))
        rows[n] = {"compiled": compiled, "python": python, "pinocchio": pinocchio_aba_us(n)}
    ref = nielsen_chain_us(16) if nielsen else None
    print("per RHS [us]: recursive (q'' and the oracle's rates) against Nielsen's compiled RHS "
          "(16-link chain) and Pinocchio's aba (q'' only) from Python")
    print(f"  {'links':>5s} {'compiled':>9s} {'from Python':>12s} {'pin.aba':>8s} "
          f"{'vs Nielsen 16':>14s} {'vs pin.aba':>11s} {'growth':>7s}")
    for n, r in rows.items():
        vsn = f"{r['compiled'] / ref:13.2f}x" if ref else "            -"
        vsp = f"{r['python'] / r['pinocchio']:10.2f}x" if r["pinocchio"] else "          -"
        pin_txt = f"{r['pinocchio']:8.1f}" if r["pinocchio"] else "       -"
        print(f"  {n:5d} {r['compiled']:9.1f} {r['python']:12.1f} {pin_txt} {vsn} {vsp} "
              f"{r['compiled'] / rows[links[0]]['compiled']:6.2f}x")
    if ref:
        print(f"  Nielsen's compiled RHS of the 16-link chain on a cart: {ref:.2f} us")
    return rows, ref


def pinocchio_aba_us(n) -> float | None:
    """``pin.aba`` from Python on the chain of :func:`long_chain.chain_tree` (no spring terms)."""
    try:
        import pinocchio as pin
    except ImportError:
        return None
    model = pin.Model()
    parent, length, m = 0, 0.5, 1.0
    I = m * length ** 2 / 12.0
    for k in range(n):
        joint = pin.JointModelRX() if k % 2 == 0 else pin.JointModelRY()
        place = pin.SE3(np.eye(3), np.array([0.0, 0.0, 0.0 if k == 0 else -length]))
        parent = model.addJoint(parent, joint, place, f"q{k}")
        model.appendBodyToJoint(parent, pin.Inertia(m, np.array([0, 0, -0.5 * length]),
                                                    np.diag([I, I, 1e-3 * I])), pin.SE3.Identity())
    data = model.createData()
    q, v, tau = 0.3 * np.sin(np.arange(1, n + 1)), 0.1 * np.ones(n), np.zeros(n)
    return us_per_call(lambda: pin.aba(model, data, q, v, tau))


def nielsen_chain_us(n) -> float | None:
    """Nielsen's compiled RHS inside its RK4 loop, ``bench_scaling``'s chain on a cart."""
    try:
        import bench_scaling as bs
        from cases.chain import chain_initial_state, chain_model
    except ImportError:
        return None
    pr, *_ = bs.generate_ours(lambda: chain_model(n))
    q0, qd0 = chain_initial_state(n)
    _, us = bs.compiled_ours(pr, bs.state_ours(pr, np.array(q0), np.array(qd0)))
    return us


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--no-nielsen", action="store_true", help="skip Nielsen's 16-link chain")
    ap.add_argument("--no-cold", action="store_true", help="skip the cold first results")
    a = ap.parse_args(argv)
    if not a.no_cold:
        cold_first_results()
    per_rhs(nielsen=not a.no_nielsen)


if __name__ == "__main__":
    main()
