"""Size of the generated right-hand side of the n-link chain on a cart, as the link count grows.

Counts the operations (arithmetic and calls) on the printed lines of
:class:`harness.fast.source.Blocks`: ``eom_lines`` (M, r and the checking-function rates) and
``solve`` (the unrolled Cholesky), and fits their growth exponents over n = 4..16.  The code a
generator must write is a floor under its generation time and under the interpreted RHS.

    python bench/code_size.py [--links 2,4,8,12,16,24]
"""
from __future__ import annotations

import argparse
import ast
import os
import sys

import numpy as np

sys.path.insert(0, os.path.dirname(os.path.dirname(os.path.abspath(__file__))))


def operations(lines) -> int:
    """Binary and unary operations and calls in ``lines`` (one Python statement each)."""
    count = 0
    for line in lines:
        try:
            tree = ast.parse(line.strip())
        except SyntaxError:  # an indented block header of the guarded solve
            continue
        count += sum(isinstance(node, (ast.BinOp, ast.UnaryOp, ast.Call)) for node in ast.walk(tree))
    return count


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--links", default="2,4,8,12,16,24", help="chain sizes (links)")
    args = ap.parse_args(argv)
    from harness.case import get_case
    from harness.fast.source import Blocks

    case = get_case(os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "cases",
                                 "chain.py") + ":ChainOnCart")
    rows = []
    print(f"{'links':>5} {'M, r, rates':>12} {'solve':>7}")
    for n in (int(x) for x in args.links.split(",")):
        p = case.setup({"links": n}).problem
        B = Blocks(p.eq, p.model)
        rows.append((n, operations(B.eom_lines), operations(B.solve)))
        print(f"{n:>5} {rows[-1][1]:>12} {rows[-1][2]:>7}", flush=True)
    ns = np.array([r[0] for r in rows], float)
    sel = (ns >= 4) & (ns <= 16)
    if sel.sum() >= 2:
        for k, name in ((1, "M, r, rates"), (2, "solve")):
            v = np.array([r[k] for r in rows], float)
            slope = np.polyfit(np.log(ns[sel]), np.log(v[sel]), 1)[0]
            print(f"growth over n = 4..16, {name}: n^{slope:.2f}")


if __name__ == "__main__":
    main()
