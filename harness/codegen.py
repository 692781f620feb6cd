"""Numeric code from sympy expressions: one common-subexpression block, straight-line Python on floats.

Why not ``lambdify``: a scalar right-hand side is dominated by call and array overhead; straight-line
code with ``math`` functions on Python floats, the small SPD solve written out, and one block of
common sub-expressions (:mod:`harness.cse`) for everything a step needs is several times faster
(issue 9 measured it).
"""
from __future__ import annotations

import math
from typing import Sequence

import sympy as sp

from .cse import cse_lines


def pyname(sym: sp.Symbol) -> str:
    return "s_" + "".join(ch if ch.isalnum() else "_" for ch in sym.name)


def emit_block(args: Sequence[Sequence[sp.Symbol]], arg_names: Sequence[str],
               exprs: Sequence[sp.Expr]) -> tuple[list[str], list[str], dict]:
    """Statements computing ``exprs`` from the unpacked argument vectors.

    Returns ``(lines, result_names, subs)``: the code lines (without indentation), the names holding
    each expression's value, and the symbol -> Python name map used.
    """
    names: dict = {}
    lines: list[str] = []
    for group, gname in zip(args, arg_names):
        if len(group) == 0:
            continue
        pyn = [pyname(s) for s in group]
        for s, n in zip(group, pyn):
            names[s] = n
        lines.append(", ".join(pyn) + ("," if len(pyn) == 1 else "") + f" = {gname}")
    body, results = cse_lines(exprs, names, "c_", out="out_")
    lines += body
    return lines, results, names


def elimination_order(n: int, zero=None) -> list[int]:
    """A fill-reducing order of the unknowns for the Cholesky factorisation of an ``n x n`` matrix
    whose entries ``zero[i * n + j]`` are structurally zero: greedy minimum degree (ties to the
    lowest index), which for a tree-structured mass matrix (``M_ij != 0`` only for a body and its
    ancestors) eliminates leaves first and creates no fill-in (branch-induced sparsity).  A dense
    matrix keeps the identity order."""
    if zero is None or not any(zero):
        return list(range(n))
    adj = {i: {j for j in range(n) if j != i and not (zero[i * n + j] and zero[j * n + i])} for i in range(n)}
    order = []
    while adj:
        v = min(adj, key=lambda k: (len(adj[k]), k))
        nb = adj.pop(v)
        for a in nb:
            adj[a].discard(v)
            adj[a] |= nb - {a}
        order.append(v)
    return order


def emit_spd_solve(n: int, m_names: Sequence[str], r_names: Sequence[str], x_prefix: str = "a_",
                   zero: Sequence[bool] | None = None) -> list[str]:
    """Unrolled Cholesky solve of ``M x = r`` for symmetric positive definite ``M`` (row-major names).

    ``zero`` (row-major flags) marks structurally zero entries of ``M``: the unknowns are then
    eliminated in :func:`elimination_order` and every product with a structurally zero factor is
    left out (``L`` and the substitutions below are written in that order; ``x`` keeps its names).
    The mass matrix of a proper model is SPD; a non-positive pivot raises ``ValueError`` (math
    domain error) which the driver reports as a singular mass matrix.
    """
    perm = elimination_order(n, zero)
    nz = [[zero is None or not zero[perm[i] * n + perm[j]] for j in range(n)] for i in range(n)]
    for j in range(n):  # fill-in: L_ij != 0 if M_ij != 0 or L_ik L_jk != 0 for some k < j
        for i in range(j + 1, n):
            nz[i][j] = nz[j][i] = nz[i][j] or any(nz[i][k] and nz[j][k] for k in range(j))

    def m(i, j):
        k = perm[i] * n + perm[j]
        return "0.0" if zero is not None and zero[k] else m_names[k]

    lines = []
    for j in range(n):
        terms = " - ".join([m(j, j)] + [f"L_{j}_{k}*L_{j}_{k}" for k in range(j) if nz[j][k]])
        lines.append(f"L_{j}_{j} = math.sqrt({terms})")
        lines.append(f"iL_{j} = 1.0/L_{j}_{j}")
        for i in range(j + 1, n):
            if nz[i][j]:
                terms = " - ".join([m(i, j)] + [f"L_{i}_{k}*L_{j}_{k}" for k in range(j) if nz[i][k] and nz[j][k]])
                lines.append(f"L_{i}_{j} = ({terms})*iL_{j}")
    for i in range(n):
        terms = " - ".join([r_names[perm[i]]] + [f"L_{i}_{k}*w_{k}" for k in range(i) if nz[i][k]])
        lines.append(f"w_{i} = ({terms})*iL_{i}")
    for i in reversed(range(n)):
        terms = " - ".join([f"w_{i}"] + [f"L_{k}_{i}*{x_prefix}{perm[k]}" for k in range(i + 1, n) if nz[k][i]])
        lines.append(f"{x_prefix}{perm[i]} = ({terms})*iL_{i}")
    return lines


def compile_source(src: str, fname: str, label: str):
    """Compile generated source and return the function ``fname`` from it."""
    ns = {"math": math}
    code = compile(src, f"<generated {label}>", "exec")
    exec(code, ns)
    fn = ns[fname]
    fn.__source__ = src
    return fn


def make_function(fname: str, args: Sequence[Sequence[sp.Symbol]], arg_names: Sequence[str],
                  exprs: Sequence[sp.Expr], label: str = "") -> callable:
    """A function ``fname(*arg_names) -> tuple of floats`` evaluating ``exprs``."""
    lines, results, _ = emit_block(args, arg_names, exprs)
    body = "\n    ".join(lines + [f"return ({', '.join(results)}{',' if len(results) == 1 else ''})"])
    src = f"def {fname}({', '.join(arg_names)}):\n    {body}\n"
    return compile_source(src, fname, label or fname)
