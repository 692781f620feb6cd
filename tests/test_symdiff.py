"""The memoised differentiator against sympy.diff on the generator's kind of expressions."""
import sympy as sp
from hypothesis import given, strategies as st

from harness.symdiff import Differentiator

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


@given(exprs)
def test_matches_sympy_diff(e):
    D = Differentiator()
    for x in X:
        assert sp.simplify(D.diff(e, x) - sp.diff(e, x)) == 0


def test_a_wrong_rule_would_be_seen():
    e = sp.sin(X[0]) * X[1]
    assert sp.simplify(sp.cos(X[0]) - sp.diff(e, X[0])) != 0   # the comparison can fail
    assert sp.simplify(Differentiator().diff(e, X[0]) - sp.cos(X[0]) * X[1]) == 0
