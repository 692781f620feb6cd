"""The laws' public description (:class:`harness.laws.LawForm`) is what the generated code follows:
a law class of one's own gets generated code by declaring a form, and runs interpreted without one."""
from __future__ import annotations

import numpy as np
import pytest

from harness.case import Case
from harness.laws import LawForm, PiecewisePolynomial, TimeLaw
from harness.model import Model
from harness.problem import compile_model
from harness.simulate import run


class Steps(TimeLaw):
    """A user-defined law: x = 2 + t before 0.3 s, 2.3 + 0.5 (t - 0.3) after (a kink at 0.3 s)."""

    _breaks = (0.3,)

    def __init__(self, slope_after=0.5, declared_slope=None):
        self.slope = slope_after
        self.declared = slope_after if declared_slope is None else declared_slope

    def _piece(self, k, t):
        return (2.0 + t, 1.0, 0.0) if k == 0 else (2.3 + self.slope * (t - 0.3), self.slope, 0.0)

    def form(self):
        return LawForm("piecewise", breaks=self._breaks, coeffs=((2.0, 1.0), (2.3, self.declared)),
                       origins=(0.0, 0.3))


class Undescribed(Steps):
    def form(self):
        return None


def _model(law):
    m = Model("law-form")
    x, = m.coordinates("x")
    mass = m.law("m", law)
    m.add_body("b", mass, (x, 0))
    m.add_spring("k", x, 100.0)
    return m


class LawCase(Case):
    name, params, t_end, h = "law-form", {}, 0.6, 0.01

    def __init__(self, law):
        self.law = law

    def build_model(self, p):
        return _model(self.law)

    def initial_state(self, problem, p):
        return [0.1], [0.0]


def _max_law_error(law):
    """Largest difference of the generated law values from ``law.evaluate``, at and near the kink."""
    p = compile_model(_model(law))
    worst = 0.0
    for t in (0.0, 0.1, 0.3 - 2e-9, 0.3 - 5e-10, 0.3, 0.3 + 1e-9, 0.45, 0.6):
        for sel in (None, 0.1, 0.5):
            got = p.law_values(t, sel)
            x, d1, d2 = law.evaluate(t, sel)
            worst = max(worst, abs(got[0] - x), abs(got[1] - d1), abs(got[2] - d2))
    return p, worst


def test_a_declared_form_is_generated_and_agrees_bit_for_bit():
    p, worst = _max_law_error(Steps())
    assert p.generated is not None and worst == 0.0


def test_a_wrong_form_is_seen():
    """Seeded failure: the form declares another slope than the law evaluates."""
    _, worst = _max_law_error(Steps(declared_slope=0.5000001))
    assert worst > 1e-8


def test_a_law_without_form_runs_interpreted_with_the_same_result():
    a = run(LawCase(Undescribed()), "rk4", backend="python")
    b = run(LawCase(Steps()), "rk4", backend="python")
    assert compile_model(_model(Undescribed())).generated is None
    assert np.allclose(a.step_y, b.step_y, rtol=0, atol=1e-13) and a.status == b.status == "ok"


@pytest.mark.parametrize("law", [PiecewisePolynomial([1.0], [[1.0], [1.0, 2.0]])])
def test_builtin_forms_round_trip(law):
    f = law.form()
    assert f.kind == "piecewise" and f.breaks == (1.0,) and f.coeffs == ((1.0,), (1.0, 2.0))
    assert f.key_text() == "PP([1.0],[(1.0,), (1.0, 2.0)],[0.0, 1.0])"
