import math

import pytest

from harness.laws import (BREAKPOINT_TOL, Constant, Linear, PiecewiseLinear, Smooth, Trapezoidal)
from harness.model import t


def test_piecewise_linear_is_right_continuous_and_knows_its_breakpoints():
    m = PiecewiseLinear([3.5, 4.5], [1400.0, 0.0])
    assert m.breakpoints(0, 6) == [3.5, 4.5]
    assert m.evaluate(3.5) == (1400.0, -1400.0, 0.0)          # new piece at the breakpoint
    assert m.evaluate(3.5 - 2 * BREAKPOINT_TOL)[1] == 0.0     # old piece just before
    assert m.evaluate(3.5 - 0.5 * BREAKPOINT_TOL)[1] == -1400.0  # within the tolerance: on it
    assert m.evaluate(4.0, select=3.0) == (1400.0, 0.0, 0.0)  # one-sided: piece of t = 3 extended


def test_trapezoidal_profile_matches_its_integral():
    b = Trapezoidal(-0.1, [0, 2, 3, 5], [math.pi / 16, 0, -math.pi / 16, 0])
    assert b.value(2) == pytest.approx(-0.1 + math.pi / 8, abs=1e-15)
    assert b.value(3) == pytest.approx(-0.1 + math.pi / 4, abs=1e-15)
    assert b.value(6) == pytest.approx(-0.1 + 3 * math.pi / 8, abs=1e-15)
    assert b.evaluate(2.5)[1] == pytest.approx(math.pi / 8)
    assert [b.evaluate(s)[2] for s in (0, 2, 3, 5)] == pytest.approx([math.pi / 16, 0, -math.pi / 16, 0])
    # velocity is continuous at every breakpoint
    for s in (2, 3, 5):
        assert b.evaluate(s, select=s - 0.1)[1] == pytest.approx(b.evaluate(s)[1], abs=1e-14)


def test_smooth_law_derivatives():
    import sympy as sp

    law = Smooth(0.1 * sp.sin(3 * t), t)
    x, v, a = law.evaluate(0.7)
    assert (x, v, a) == pytest.approx((0.1 * math.sin(2.1), 0.3 * math.cos(2.1), -0.9 * math.sin(2.1)))
    assert law.breakpoints() == []


def test_first_nonpositive():
    assert Linear(1.0, -0.2).first_nonpositive(0, 10) == pytest.approx(5.0, abs=1e-10)
    assert Linear(1.0, -0.05).first_nonpositive(0, 10) is None
    assert Constant(0.0).first_nonpositive(0, 1) == 0.0
    assert PiecewiseLinear([1, 2], [1, -1]).first_nonpositive(0, 3) == pytest.approx(1.5, abs=1e-10)
