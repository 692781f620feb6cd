"""Nielsen's form against Lagrange's, and the checking-function identity C' = 0, at random states."""
import numpy as np
import pytest

from harness.case import get_case
from harness import mutation
from harness.nielsen import derive
from harness.problem import compile_model

from testmodels import rich_model


def seeded(model, name):
    """``model``'s problem with mutation ``name`` in its equations of motion."""
    return mutation.compile_equations(model, mutation.mutate_equations(derive(model), model, name))


def _random_states(problem, rng, k=20):
    n = problem.n
    for _ in range(k):
        t = rng.uniform(0.0, 2.5)
        q = rng.uniform(-1.0, 1.0, n)
        v = rng.uniform(-2.0, 2.0, n)
        J = [float(rng.integers(0, 2)) for _ in problem.contact_names]
        yield t, q, v, J


def _models():
    return {
        "oscillator": get_case("oscillator").build_model(get_case("oscillator").resolve({})),
        "pendulum": get_case("pendulum").build_model(get_case("pendulum").resolve({})),
        "rich": rich_model(),
        "rich-comoving": rich_model("comoving"),
    }


@pytest.mark.parametrize("name", ["oscillator", "pendulum", "rich", "rich-comoving"])
def test_nielsen_equals_lagrange(name):
    model = _models()[name]
    pn = compile_model(model, form="nielsen")
    pl = compile_model(model, form="lagrange")
    assert (pn.eq.form, pl.eq.form) == ("nielsen", "lagrange")  # not one form's code twice (cache)
    rng = np.random.default_rng(1)
    for t, q, v, J in _random_states(pn, rng):
        lv = pn.law_values(t)
        Mn, rn = pn.mass_matrix_and_rhs(t, q, v, lv, J)
        Ml, rl = pl.mass_matrix_and_rhs(t, q, v, lv, J)
        assert np.max(np.abs(Mn - Ml)) <= 1e-12 * np.max(np.abs(Ml))
        assert np.max(np.abs(rn - rl)) <= 1e-12 * max(np.max(np.abs(rl)), 1.0)


def test_seeded_factor_breaks_nielsen_lagrange_agreement():
    """The comparison can fail: a factor 1 instead of 2 in Nielsen's equation is seen."""
    model = rich_model()
    pn = seeded(model, "nielsen_factor_1")
    pl = compile_model(model, form="lagrange")
    t, q, v = 0.7, np.array([0.3, -0.4]), np.array([1.1, -0.8])
    lv = pn.law_values(t)
    _, rn = pn.mass_matrix_and_rhs(t, q, v, lv, [1.0])
    _, rl = pl.mass_matrix_and_rhs(t, q, v, lv, [1.0])
    assert np.max(np.abs(rn - rl)) > 1e-6 * np.max(np.abs(rl))  # clean: <= 1e-12


def _C_rate_residual(problem, t, y, J, eps=1e-5):
    """``E' + Z_T' + Z'`` with ``E'`` by a fourth-order central difference along the flow.

    The states at ``t +- eps``, ``t +- 2 eps`` come from one RK4 step each (local error O(eps^5)),
    so the difference is O(eps^4) accurate even on a stiff contact spring.
    """
    F = lambda s, yy: problem.rhs(s, yy, J)
    n = problem.n

    def flow(h):
        k1 = F(t, y)
        k2 = F(t + h / 2, y + h / 2 * k1)
        k3 = F(t + h / 2, y + h / 2 * k2)
        k4 = F(t + h, y + h * k3)
        return y + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)

    def E(h):
        yy = flow(h)
        out = problem.post(t + h, yy, [0.0] * n, problem.law_values(t + h), J)
        return out[0] + out[1]

    dE = (-E(2 * eps) + 8 * E(eps) - 8 * E(-eps) + E(-2 * eps)) / (12 * eps)
    f0 = F(t, y)
    return dE + f0[2 * n] + f0[2 * n + 1], abs(dE) + abs(f0[2 * n]) + abs(f0[2 * n + 1])


@pytest.mark.parametrize("name", ["pendulum", "rich", "rich-comoving"])
def test_checking_function_rate_vanishes(name):
    """C' = E' + Z_T' + Z' = 0 at any state, for the equations' own q'' (method.md)."""
    problem = compile_model(_models()[name])
    rng = np.random.default_rng(2)
    for t, q, v, J in _random_states(problem, rng, k=10):
        if any(abs(b - t) < 1e-3 for b in problem.breakpoints(0, 3)):
            continue  # the difference stencil must not straddle a jump of m'
        y = np.concatenate([q, v, [0.0, 0.0]])
        res, scale = _C_rate_residual(problem, t, y, J)
        assert abs(res) < 1e-9 * scale


def test_checking_function_rate_sees_a_seeded_error():
    problem = seeded(rich_model(), "drop_mass_rate")
    y = np.array([0.3, -0.4, 1.1, -0.8, 0.0, 0.0])
    res, scale = _C_rate_residual(problem, 0.5, y, [1.0])
    assert abs(res) > 1e-6 * scale  # clean: < 1e-9 (test above)


def test_numbers_are_exact_until_the_code_rounds_them_once():
    """Three particles on one coordinate: ``M = 0.33 + 0.73 + 1.47``.  Added in floating point (in
    either order) that is 2.5300000000000002; the exact sum of the three doubles rounds to 2.53.
    :func:`harness.nielsen.exact_numbers` keeps every value (the Rational equal to each float) and
    the generated code prints the exact coefficient rounded once (``fractions.Fraction`` is the
    reference).  The equations hold no floats."""
    from fractions import Fraction

    import sympy as sp

    from harness.model import Model
    from harness.nielsen import exact_numbers

    masses = (0.33, 0.73, 1.47)
    assert masses[0] + masses[1] + masses[2] != float(sum(map(Fraction, masses)))
    m = Model("three", g=9.81)
    (x,) = m.coordinates(["x"])
    for k, mk in enumerate(masses):
        m.add_body(f"b{k}", mk, (x, 0.1 * k))
    ex = exact_numbers(m)
    assert all(Fraction(b.mass.p, b.mass.q) == Fraction(mk) for b, mk in zip(ex.bodies, masses))
    assert ex.g == sp.Rational(9.81) and float(ex.g) == 9.81 and m.g == 9.81   # the model untouched
    eq = derive(m)
    assert not set().union(*(sp.sympify(e).atoms(sp.Float) for e in [*eq.M, *eq.r, eq.ZT0, eq.Z_rate]))
    p = compile_model(m)
    M = p.mass_matrix_and_rhs(0.0, [0.0], [0.0])[0][0, 0]
    assert M == float(sum(map(Fraction, masses))) == 2.53
