"""The exact test systems: RK4 and DOP853 against the Bessel solution of the oscillator."""
import numpy as np
import pytest

from harness.case import get_case
from harness.simulate import run

OSC = get_case("oscillator")


def _fit_order(hs, errs):
    return np.polyfit(np.log(hs), np.log(errs), 1)[0]


def test_bessel_solution_solves_the_equation():
    """Independent check of the reference: d/dt(m x') + k x = 0 by central differences."""
    p = OSC.resolve({})
    sol = OSC.exact(p)
    t = np.linspace(0.5, 9.5, 50)
    e = 1e-3
    x, v = sol(t)
    m = lambda s: p["m0"] - p["mu"] * s
    mom = lambda s: m(s) * sol(s)[1]

    def d(f):  # fourth-order central difference
        return (-f(t + 2 * e) + 8 * f(t + e) - 8 * f(t - e) + f(t - 2 * e)) / (12 * e)

    assert np.max(np.abs(d(mom) + p["k"] * x)) < 1e-7 * np.max(np.abs(p["k"] * x))
    assert np.max(np.abs(d(lambda s: sol(s)[0]) - v)) < 1e-7 * np.max(np.abs(v))
    assert sol(0.0)[0] == pytest.approx(p["x0"], abs=1e-14)
    assert sol(0.0)[1] == pytest.approx(p["v0"], abs=1e-14)


def test_constant_mass_limit_is_cosine():
    p = OSC.resolve({"mu": 0})
    t = np.linspace(0, 10, 11)
    assert np.allclose(OSC.exact(p)(t)[0], 0.1 * np.cos(10 * t), atol=1e-14)


def test_rk4_converges_with_order_four():
    hs = [0.02, 0.01, 0.005]
    errs = []
    for h in hs:
        r = run("oscillator", "rk4", h=h)
        x, _ = OSC.exact(r.params)(r.t)
        errs.append(np.max(np.abs(r.q[:, 0] - x)))
    order = _fit_order(hs, errs)
    assert 3.8 <= order <= 4.2, (order, errs)


def test_dop853_matches_bessel_and_checking_function():
    r = run("oscillator", "DOP853:rtol=1e-10:atol=1e-12")
    x, _ = OSC.exact(r.params)(r.t)
    assert np.max(np.abs(r.q[:, 0] - x)) < 1e-8
    assert r.delta_E < 1e-8


def test_kinked_mass_law_exact_solution_and_breakpoint():
    p = OSC.resolve({"law": "kinked", "mu2": 0.1})
    r = run("oscillator", "DOP853:rtol=1e-11:atol=1e-13", params={"law": "kinked", "mu2": 0.1})
    x, _ = OSC.exact(p)(r.t)
    assert np.max(np.abs(r.q[:, 0] - x)) < 1e-8
    assert r.delta_E < 1e-9
    assert get_case("oscillator").setup(p).problem.breakpoints(0, 10) == [5.0]
