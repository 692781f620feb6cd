"""The memoised differentiator against sympy.diff on the generator's kind of expressions."""
import sympy as sp
from hypothesis import given, strategies as st

from harness.symdiff import Differentiator, Replacer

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
