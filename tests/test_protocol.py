"""The problem protocol (harness/protocol.py): the Nielsen problem implements it, and the modules that
consume a problem (the interpreted evaluator, the compiled backend, the driver, ``harness check``)
read nothing else of it, so that a second generator can stand in.

The boundary is checked on the source: every ``problem.X`` / ``self.problem.X`` / ``p.X`` attribute
read in those modules is a protocol member.  Twins: a seeded read of a private attribute is found,
and a problem missing a member is not a ``NumericProblem``.
"""
from __future__ import annotations

import ast
import inspect
from pathlib import Path

import numpy as np
import pytest

from harness.case import get_case
from harness.protocol import Balance, NumericProblem

ROOT = Path(__file__).resolve().parents[1]
#: the consumers of a problem and the names they give it
CONSUMERS = {"harness/evaluator.py": ("problem", "self.problem"),
             "harness/simulate.py": ("problem",),
             "harness/trajectory_check.py": ("problem",),
             "harness/fast/dispatch.py": ("problem",),
             "harness/fast/compiled.py": ("problem",),
             "harness/fast/postprocess.py": ("problem",)}
#: what the compiled backend reads besides the protocol: the Nielsen equations, from which it
#: generates its Jacobian kernel (a problem without them runs interpreted)
NIELSEN_ONLY = {"eq"}


def members() -> set:
    return {n for n in dir(NumericProblem) if not n.startswith("_")} | set(
        NumericProblem.__annotations__)


def attribute_reads(source: str, names) -> set:
    """The attributes read off the expressions ``names`` (``problem``, ``self.problem``)."""
    out = set()
    for node in ast.walk(ast.parse(source)):
        if isinstance(node, ast.Attribute) and ast.unparse(node.value) in names:
            out.add(node.attr)
    return out


def test_the_nielsen_problem_implements_the_protocol():
    p = get_case("crane").setup({}).problem
    assert isinstance(p, NumericProblem)
    for name in members():
        assert hasattr(p, name), name
        proto = getattr(NumericProblem, name, None)
        if callable(proto) and not isinstance(proto, property):
            want = list(inspect.signature(proto).parameters)
            got = ["self"] + list(inspect.signature(getattr(p, name)).parameters)
            assert got == want, (name, got, want)


@pytest.mark.parametrize("path", sorted(CONSUMERS))
def test_consumers_read_only_the_protocol(path):
    reads = attribute_reads((ROOT / path).read_text(), CONSUMERS[path])
    extra = reads - members() - NIELSEN_ONLY
    assert not extra, f"{path} reads {sorted(extra)} of a problem, outside harness/protocol.py"


def test_twin_a_private_read_is_found():
    src = "def f(problem):\n    return problem._fast['rhs'], problem.n\n"
    assert attribute_reads(src, ("problem",)) - members() == {"_fast"}

    class Half:
        n = 1

    assert not isinstance(Half(), NumericProblem)


def test_balance_terms_are_named_and_match_the_mass_matrix():
    """The named parts of the flat ``eom`` output agree with ``mass_matrix_and_rhs`` and ``rates``
    (computed through other paths) on the crane at its initial state."""
    s = get_case("crane").setup({})
    p, n = s.problem, s.problem.n
    y = list(s.q0) + list(s.qd0) + [0.0, 0.0]
    lv = p.law_values(0.0)
    J = p.contact_state(0.0, y, lv)
    b = p.balance_terms(0.0, y, lv, J)
    assert isinstance(b, Balance) and len(b.M) == n * n and len(b.r) == n == len(b.ZT_coef)
    M, r = p.mass_matrix_and_rhs(0.0, s.q0, s.qd0, lv, J)
    np.testing.assert_array_equal(np.reshape(b.M, (n, n)), M)
    np.testing.assert_array_equal(b.r, r)
    a = np.linalg.solve(M, r)
    zt, z = p.rates(0.0, s.q0, s.qd0, a, lv, J)
    assert zt == pytest.approx(b.ZT0 + float(np.dot(b.ZT_coef, a)), rel=1e-14, abs=1e-12)
    assert z == b.Z_rate
    assert Balance.split(tuple(b.flat()), n) == b
