"""The linear theory (solvers/amplification.py) against closed forms and published values."""
import math

import numpy as np
import pytest

from solvers import amplification as A

OMEGAS = (0.1, 0.5, 1.0, 2.0)


@pytest.mark.parametrize("Omega", OMEGAS + (5.0, 50.0))
def test_average_acceleration_closed_form(Omega):
    # trapezoidal rule: |lambda| = 1, arg(lambda) = 2 arctan(Omega / 2)
    assert A.spectral_radius("newmark-avg", Omega) == pytest.approx(1.0, abs=1e-13)
    assert abs(A.damping_ratio("newmark-avg", Omega)) < 1e-13
    assert A.period_error("newmark-avg", Omega) == pytest.approx(
        Omega / (2 * math.atan(Omega / 2)) - 1, rel=1e-12)


def test_average_acceleration_period_error_small_omega():
    for Om in (0.1, 0.05, 0.02):
        assert A.period_error("newmark-avg", Om) == pytest.approx(Om**2 / 12, rel=Om**2)


def test_period_error_check_discriminates():
    # seeded failure: linear acceleration has Omega^2/24, the Omega^2/12 check rejects it
    Om = 0.05
    assert A.period_error("newmark-linear", Om) == pytest.approx(Om**2 / 24, rel=0.01)
    assert A.period_error("newmark-linear", Om) != pytest.approx(Om**2 / 12, rel=0.1)


@pytest.mark.parametrize("rho_inf", [0.0, 0.3, 0.5, 0.8, 1.0])
def test_genalpha_spectral_radius_tends_to_rho_inf(rho_inf):
    # Chung-Hulbert's parameters make -rho_inf a triple root at Omega = inf: the roots split as
    # Omega^(-2/3) (and round-off as eps^(1/3)), hence the tolerance at Omega = 1e8
    assert A.spectral_radius("genalpha", 1e8, rho_inf=rho_inf) == pytest.approx(rho_inf, abs=2e-5)
    # and it is not the radius of a neighbouring parameter (the check can fail)
    other = 0.5 * rho_inf + 0.25
    assert abs(A.spectral_radius("genalpha", 1e8, rho_inf=other) - rho_inf) > 0.05 or other == rho_inf


@pytest.mark.parametrize("alpha", [-1 / 3, -0.1, -0.05, 0.0])
def test_hht_spectral_radius_at_infinity(alpha):
    # Hilber, Hughes & Taylor (1977): rho_inf = (1 + alpha) / (1 - alpha)
    # (alpha = -1/3 is generalized-alpha's triple root at rho_inf = 1/2: tolerance as above)
    assert A.spectral_radius("hht", 1e8, alpha=alpha) == pytest.approx((1 + alpha) / (1 - alpha),
                                                                        abs=2e-5)


def test_hht_equals_genalpha_with_alpha_m_zero():
    # HHT written in Hilber's form equals the Chung-Hulbert form with alpha_f = -alpha, alpha_m = 0;
    # both are compared here through their defining equations, not through the stepper
    # generalized-alpha has alpha_m = 0 only at rho_inf = 1/2, where alpha_f = 1/3: HHT's alpha = -1/3
    for Om in OMEGAS:
        Ag = A.amplification_matrix("genalpha", Om, rho_inf=0.5)
        Ah = A.amplification_matrix("hht", Om, alpha=-1 / 3)
        np.testing.assert_allclose(Ag, Ah, atol=1e-14)


def test_linear_acceleration_stability_limit():
    lim = 2 * math.sqrt(3)
    assert A.spectral_radius("newmark-linear", lim * (1 - 1e-6)) <= 1 + 1e-9
    assert A.spectral_radius("newmark-linear", lim * (1 + 1e-3)) > 1 + 1e-3
    # average acceleration is unconditionally stable (seeded contrast)
    assert A.spectral_radius("newmark-avg", lim * 10) <= 1 + 1e-12


@pytest.mark.parametrize("gamma", [0.55, 0.6, 0.8])
def test_damped_newmark_small_omega_damping(gamma):
    # xi_bar ~ (gamma - 1/2) Omega / 2 for small Omega
    Om = 0.01
    assert A.damping_ratio("newmark-damped", Om, gamma=gamma) == pytest.approx((gamma - 0.5) * Om / 2,
                                                                                rel=1e-2)


def test_rk4_factor_and_matrix():
    for Om in OMEGAS:
        R = A.rk4_amplification_factor(1j * Om)
        # |R(i Omega)|^2 = 1 - Omega^6/72 + Omega^8/576 (exact for the quartic)
        assert abs(R) ** 2 == pytest.approx(1 - Om**6 / 72 + Om**8 / 576, rel=1e-14)
        lam = A.principal_root(np.linalg.eigvals(A.amplification_matrix("rk4", Om)))
        assert abs(lam - R) < 1e-13
    assert A.rk4_amplification_factor(-1.0) == pytest.approx(1 - 1 + 0.5 - 1 / 6 + 1 / 24)
    # RK4's stability limit on the imaginary axis is 2 sqrt(2)
    assert A.spectral_radius("rk4", 2 * math.sqrt(2) * (1 - 1e-6)) <= 1.0
    assert A.spectral_radius("rk4", 2 * math.sqrt(2) * (1 + 1e-3)) > 1.0


def test_real_roots_give_nan():
    # linear acceleration beyond its stability limit: all roots real, no oscillation to measure
    assert math.isnan(A.damping_ratio("newmark-linear", 4.0))
    assert math.isnan(A.period_error("newmark-linear", 4.0))
    cols = A.theory_columns("genalpha", 1.0)
    assert set(cols) == {"rho", "xi_bar", "period_err", "amp_ratio"}


def test_unknown_scheme_or_parameter():
    with pytest.raises(ValueError, match="unknown scheme"):
        A.amplification_matrix("leapfrog", 0.1)
    with pytest.raises(ValueError, match="no parameter"):
        A.amplification_matrix("hht", 0.1, rho_inf=0.5)
