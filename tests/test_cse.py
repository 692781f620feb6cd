"""The generator's common sub-expressions (:mod:`harness.cse`) against exact arithmetic and against
sympy's own ``cse``: every printed value equals the expression's value to round-off, shared parts are
computed once, and the code is no larger than sympy's."""
from __future__ import annotations

import ast
import math
import os
import sys

import mpmath
import pytest
import sympy as sp
from hypothesis import given, settings, strategies as st

from harness.cse import cse_lines

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, os.path.join(os.path.dirname(HERE), "bench"))
from code_size import operations  # noqa: E402

X = sp.symbols("x0:4")
NAMES = {s: f"s_{s.name}" for s in X}


def evaluate(exprs, point, **kw):
    """The values of ``exprs`` from the printed code at ``point`` (symbol -> float)."""
    lines, res = cse_lines(exprs, NAMES, **kw)
    ns = {"math": math, **{NAMES[s]: v for s, v in point.items()}}
    exec("\n".join(lines), ns)
    return [ns[r] for r in res], lines


def exact(e, point):
    """``(value, scale)`` of ``e`` at ``point`` in 50-digit arithmetic; ``scale`` is the value with
    every term and factor taken by magnitude, the size of the round-off a float evaluation makes."""
    mp = mpmath.mp
    mp.dps = 50
    memo: dict = {}

    def ev(node):
        # iterative post-order: both the value and the magnitude bound of each node
        stack = [(node, False)]
        while stack:
            n, ready = stack.pop()
            if n in memo:
                continue
            if not ready and n.args:
                stack.append((n, True))
                stack.extend((a, False) for a in n.args)
                continue
            if n.is_Symbol:
                v = mp.mpf(point[n])
                memo[n] = (v, abs(v))
            elif n.is_Number:
                v = mp.mpf(sp.Float(n, 50))
                memo[n] = (v, abs(v))
            else:
                vals = [memo[a] for a in n.args]
                if n.is_Add:
                    memo[n] = (mp.fsum(v for v, _ in vals), mp.fsum(m for _, m in vals))
                elif n.is_Mul:
                    memo[n] = (mp.fprod(v for v, _ in vals), mp.fprod(m for _, m in vals))
                elif n.is_Pow:
                    (b, bm), (p, _) = vals
                    v = b ** p
                    # a base known to bm * eps: a positive integer power to bm^p, any other power
                    # to |b^p| times |p| times the base's relative error
                    big = bm ** p if p > 0 and p == int(p) else abs(v) * max(1, abs(p) * bm / abs(b))
                    memo[n] = (v, big)
                else:
                    f = {sp.sin: mp.sin, sp.cos: mp.cos, sp.exp: mp.exp, sp.Abs: abs, sp.tanh: mp.tanh,
                         sp.atan2: mp.atan2}[n.func]
                    v = f(*[v for v, _ in vals])
                    memo[n] = (v, max(abs(v), max(m for _, m in vals)))
        return memo[node]

    return ev(sp.sympify(e))


def _agrees(got, e, point, ulps=64):
    v, scale = exact(e, point)
    return abs(got - float(v)) <= ulps * 2.2e-16 * float(scale) + 1e-300


# -- random expressions -----------------------------------------------------------------------------
_leaf = st.one_of(st.sampled_from(X),
                  st.sampled_from([sp.Float(1.0), sp.Float(-1.0), sp.Float(2.5), sp.Float(-16.0),
                                   sp.Integer(2), sp.Integer(-3), sp.Rational(1, 2), sp.Rational(-3, 7)]))


def _combine(children):
    return st.one_of(
        st.lists(children, min_size=2, max_size=4).map(lambda a: sp.Add(*a)),
        st.lists(children, min_size=2, max_size=3).map(lambda a: sp.Mul(*a)),
        children.map(lambda a: -a),
        children.map(lambda a: a ** 2),
        children.map(lambda a: a ** 3),
        children.map(sp.sin),
        children.map(sp.cos),
        children.map(lambda a: 1 / (2 + a ** 2)),
        children.map(lambda a: sp.sqrt(1 + a ** 2)),
        children.map(lambda a: (3 + a ** 2) ** sp.Rational(3, 2)),
    )


expressions = st.recursive(_leaf, _combine, max_leaves=12)


@settings(max_examples=150, deadline=None)
@given(st.lists(expressions, min_size=1, max_size=5),
       st.lists(st.floats(-2.0, 2.0, allow_nan=False), min_size=4, max_size=4))
def test_printed_values_equal_the_expressions_to_round_off(exprs, xs):
    point = dict(zip(X, xs))
    got, lines = evaluate(exprs, point)
    for g, e in zip(got, exprs):
        assert _agrees(g, e, point), (e, g, float(exact(e, point)[0]), lines)


def test_a_wrong_sign_is_caught():
    """The check above fails on a sum printed with one sign flipped (the seeded error)."""
    e = X[0] - X[1] * X[2]
    point = dict(zip(X, (0.3, 0.7, 1.9, 0.0)))
    (good,), lines = evaluate([e], point)
    assert _agrees(good, e, point)
    assert not _agrees(good, X[0] + X[1] * X[2], point)


def test_other_functions_go_through_the_code_printer():
    x, y = X[:2]
    exprs = [sp.exp(x) * sp.Abs(y), sp.tanh(x + y), sp.atan2(y, x + 2), x ** -2, (1 + x ** 2) ** sp.Rational(-3, 2)]
    point = dict(zip(X, (0.4, -1.3, 0.0, 0.0)))
    got, _ = evaluate(exprs, point)
    for g, e in zip(got, exprs):
        assert _agrees(g, e, point), e


# -- sharing --------------------------------------------------------------------------------------
def _statements(lines):
    return [ln.split(" = ", 1)[1] for ln in lines]


def test_a_product_under_different_coefficients_is_computed_once():
    s, c = sp.sin(X[0]), sp.cos(X[1])
    exprs = [sp.Float(16.0) * s * c * X[2], sp.Float(-1.0) * s * c * X[3], sp.Float(3.0) * s * c]
    _, lines = evaluate(exprs, dict(zip(X, (0.1, 0.2, 0.3, 0.4))))
    body = "\n".join(lines)
    assert body.count("math.sin(") == 1 and body.count("math.cos(") == 1
    assert sum(st_.count("*") for st_ in _statements(lines)) <= 6   # s*c once, then one product each


def test_a_sum_and_its_negation_share_one_node():
    """sympy distributes a sign over a sum's terms: ``-(a + b - c)`` is stored as ``-a - b + c``."""
    a = X[0] * X[1] + 2.5 * X[2] - X[3]
    _, lines = evaluate([a * X[0], -a * X[1], sp.expand(-a)], dict(zip(X, (0.1, 0.2, 0.3, 0.4))))
    assert sum(st_.count(" + ") + st_.count(" - ") for st_ in _statements(lines)) == 2


def test_partial_sums_of_a_chain_are_shared():
    """The velocities of a chain's links are partial sums ``v_k = sum_{i<=k} w_i``: written once
    each, the code grows linearly with the chain, not quadratically."""
    n = 40
    w = sp.symbols(f"w0:{n}")
    names = {s: s.name for s in w}
    lines, _ = cse_lines([sp.Add(*w[:k + 1]) * w[k] for k in range(1, n)], names)
    assert operations(lines) <= 3 * n


def test_no_recursion_limit():
    x = X[0]
    e = x
    for k in range(5000):
        e = sp.sin(e) + sp.Float(k % 7 + 1.0) * x
    got, _ = evaluate([e], {x: 0.25, X[1]: 0.0, X[2]: 0.0, X[3]: 0.0})
    ref = 0.25
    for k in range(5000):
        ref = math.sin(ref) + (k % 7 + 1.0) * 0.25
    assert got[0] == pytest.approx(ref, rel=1e-12)


def test_results_repeat_no_work():
    """An expression asked for twice (``M_ij = M_ji``) is computed once; a symbol not in ``names``
    is printed by its own name."""
    y = sp.Symbol("y")
    e = sp.sin(X[0]) * X[1] + y
    lines, res = cse_lines([e, e, y], NAMES, prefix="c_", out="o_")
    assert res == ["o_0", "o_1", "o_2"]
    assert "\n".join(lines).count("math.sin(") == 1
    assert lines[-1] == "o_2 = y"


# -- against sympy's cse on the models ---------------------------------------------------------------
@pytest.mark.parametrize("spec, params", [("cases/chain.py:ChainOnCart", {"links": 6}), ("excavator", {}),
                                          ("crane", {}), ("random-tree", {"seed": 3, "bodies": 10})])
def test_model_code_is_as_small_as_sympys(spec, params):
    from harness.case import get_case
    from harness.codegen import pyname
    from harness.cse import printer

    spec = os.path.join(os.path.dirname(HERE), spec) if spec.endswith("ChainOnCart") else spec
    eq = get_case(spec).setup(params).problem.eq
    S = eq.S
    ex = list(eq.M) + list(eq.r) + [eq.ZT0] + list(eq.ZT_coef) + [eq.Z_rate]
    names = {s: pyname(s) for s in S.state + S.qdd + S.laws_all + S.J}
    ours, _ = cse_lines(ex, names)
    repl, red = sp.cse(ex, order="none")
    sub = {s: sp.Symbol(n) for s, n in names.items()}
    theirs = [printer.doprint(e.xreplace(sub)) for _, e in repl] + [printer.doprint(sp.sympify(e).xreplace(sub))
                                                                   for e in red]
    assert operations(ours) <= 1.10 * operations(theirs)
    # and the same values, at a state away from any symmetry
    ns = {"math": math, "t": 0.3, **{n: 0.1 + 0.37 * k for k, n in enumerate(names.values())}}
    exec("\n".join(ours), ns)
    pt = {s: ns[n] for s, n in names.items()}
    pt.update({s: 0.3 for e in ex for s in sp.sympify(e).free_symbols if s.name == "t"})
    for k, e in enumerate(ex):
        assert _agrees(ns[f"c_out{k}"], e, pt, ulps=1024), k
