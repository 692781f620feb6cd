"""The memoised differentiator against sympy.diff on the generator's kind of expressions; the DAG text
of expressions (the disk cache's key) against srepr."""
import sympy as sp
from hypothesis import given, strategies as st

from harness.symdiff import Differentiator, ExpressionText, Replacer

X = sp.symbols("x y z")


def _expr(draw, depth):
    if depth == 0:
        return draw(st.sampled_from(list(X) + [sp.Integer(2), sp.Rational(1, 3), sp.Float(0.7)]))
    kind = draw(st.integers(0, 6))
    a = _expr(draw, depth - 1)
    b = _expr(draw, depth - 1)
    return [a + b, a * b, sp.sin(a), sp.cos(a), a ** 2, a ** b if depth < 2 else a * b - a,
            sp.sqrt(a ** 2 + 1)][kind]


exprs = st.composite(lambda draw: _expr(draw, draw(st.integers(1, 4))))()


def _same(a, b) -> bool:
    """``a == b`` as functions: symbolically where simplify can tell (it cannot always: without
    positivity ``y * y**(2 z - 1)`` and ``y**(2 z)`` are not merged), else at random points."""
    d = sp.simplify(a - b)
    if d == 0:
        return True
    rng = __import__("random").Random(0)
    for _ in range(5):
        pt = {s: rng.uniform(0.3, 2.0) for s in X}
        va, vb = complex(sp.N(a.subs(pt))), complex(sp.N(b.subs(pt)))
        if abs(va - vb) > 1e-9 * max(1.0, abs(vb)):
            return False
    return True


@given(exprs)
def test_matches_sympy_diff(e):
    D = Differentiator()
    for x in X:
        assert _same(D.diff(e, x), sp.diff(e, x))


def test_equal_powers_simplify_cannot_merge():
    """The falsifying example Hypothesis once found: symdiff is right, simplify alone cannot say so."""
    x, y, z = X
    e = (y ** (2 * z) * sp.sin(y ** 2) - y ** (2 * z)) * (6 * x + y + 2)
    assert sp.simplify(Differentiator().diff(e, y) - sp.diff(e, y)) != 0
    assert _same(Differentiator().diff(e, y), sp.diff(e, y))
    assert not _same(Differentiator().diff(e, y), sp.diff(e, y) * (1 + 1e-6))


def test_a_wrong_rule_would_be_seen():
    e = sp.sin(X[0]) * X[1]
    assert sp.simplify(sp.cos(X[0]) - sp.diff(e, X[0])) != 0   # the comparison can fail
    assert sp.simplify(Differentiator().diff(e, X[0]) - sp.cos(X[0]) * X[1]) == 0



@given(exprs)
def test_replacer_matches_xreplace(e):
    """The memoised replacement (used to split Nielsen's equations into M q'' and the rest, and to
    fold constant laws into the generated code) gives the very expression ``xreplace`` gives."""
    for mapping in ({X[0]: 0}, {X[0]: 0, X[2]: 0}, {X[1]: sp.Float(1.5), X[2]: 0}):
        assert Replacer(mapping)(e) == e.xreplace(mapping)


def test_replacer_reuses_shared_subexpressions():
    x, y = X[:2]
    shared = sp.sin(y) * (x + y) ** 3
    at_zero = Replacer({x: 0})
    assert at_zero(shared + x) == sp.sin(y) * y ** 3 and at_zero(2 * shared) == 2 * sp.sin(y) * y ** 3
    assert shared in at_zero._memo               # rebuilt once, for both expressions
    assert at_zero(sp.cos(y)) is not None and sp.cos(y) not in at_zero._memo  # free of x: as it is


def _text(*exprs):
    W = ExpressionText()
    refs = [W(e) for e in exprs]
    return " ".join(refs) + "\n" + W.text()


@given(exprs, exprs)
def test_expression_text_is_equal_iff_srepr_is(a, b):
    """The key text tells expressions apart exactly as ``srepr`` does (built separately, an equal
    expression gets the same text; a different one, e.g. 1.0 for 1 or another assumption, not)."""
    assert (_text(a) == _text(b)) == (sp.srepr(a) == sp.srepr(b))
    # rebuilt from its srepr (separately built objects): sympy may evaluate the rebuilt one into
    # another tree (-1/3**x + 0.644/3**x becomes one term), and the text follows srepr there too
    c = sp.sympify(sp.srepr(a))
    assert (_text(a) == _text(c)) == (sp.srepr(a) == sp.srepr(c))


def test_expression_text_separates_what_sympy_hashes_alike():
    x, y = X[:2]
    assert hash(sp.Float(1.0)) == hash(sp.Integer(1))  # why nodes are keyed by text, not by value
    assert len({_text(x + 1), _text(x + sp.Float(1.0)), _text(sp.Symbol("x", real=True) + 1),
                _text(x + y), _text([x, 1]), _text((x, sp.Float(1.0)))}) == 6


def test_expression_text_grows_with_the_dag_and_has_no_depth_limit():
    """A shared sub-expression is defined once (its tree doubles with each level, srepr's text with
    it), and an expression nested deeper than Python's recursion limit still gets its text, where
    srepr fails."""
    import sys

    x, y = X[:2]
    e = x
    for _ in range(40):
        e = sp.sin(e) * sp.cos(e)   # tree of 2^40 nodes, DAG of ~120
    W = ExpressionText()
    W(e)
    assert len(W.lines) < 200
    deep = x
    for k in range(sys.getrecursionlimit() + 100):
        deep = sp.sin(deep + y) if k % 2 else sp.cos(deep)
    W(deep)
    assert len(W.lines) > sys.getrecursionlimit()
    try:
        sp.srepr(deep)
    except RecursionError:
        pass
    else:  # pragma: no cover (the reason for the class; if srepr learns depth, the test says so)
        raise AssertionError("srepr printed an expression deeper than the recursion limit")
