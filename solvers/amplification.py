"""Linear stability theory of the fixed-step schemes: amplification matrices and what follows from them.

For the undamped single-degree-of-freedom oscillator ``x'' + w^2 x = 0`` a one-step scheme with step
``h`` maps its state linearly, ``X_{n+1} = A(Omega) X_n`` with ``Omega = w h``.  The Newmark family
carries ``X = [x, h x', h^2 a]`` (``a`` the algorithmic acceleration), RK4 carries ``X = [x, x'/w]``.
From the eigenvalues of ``A`` (principal pair ``lambda = exp(Omega_bar (-xi_bar +- i))``):

* :func:`spectral_radius` ``rho = max |lambda|`` (all eigenvalues, spurious ones included),
* :func:`damping_ratio` ``xi_bar = -ln|lambda| / Omega_bar`` (algorithmic damping ratio),
* :func:`period_error` ``T_bar / T - 1 = Omega / Omega_bar - 1`` (relative period elongation),

with ``Omega_bar = arg(lambda)`` of the principal (complex) pair.  Where the principal roots are real
(beyond the bifurcation of an over-damped scheme, or an unstable one) ``xi_bar`` and the period error
are NaN.

This module is written from each scheme's own defining equations, independently of the steppers in
:mod:`solvers.newmark`, so that the steppers can be tested against it.

Conventions (Chung & Hulbert 1993): the generalized-alpha balance is
``M a_{n+1-alpha_m} + K x_{n+1-alpha_f} = 0`` with ``x_{n+1-alpha} = (1 - alpha) x_{n+1} + alpha x_n``;
HHT-alpha (Hilber, Hughes & Taylor 1977) is written in its own form
``M a_{n+1} + (1 + alpha) K x_{n+1} - alpha K x_n = 0`` with ``alpha in [-1/3, 0]``.

References
----------
N. M. Newmark, A method of computation for structural dynamics, J. Eng. Mech. Div. ASCE 85 (1959).
H. M. Hilber, T. J. R. Hughes, R. L. Taylor, Improved numerical dissipation for time integration
algorithms in structural dynamics, Earthq. Eng. Struct. Dyn. 5 (1977) 283-292.
J. Chung, G. M. Hulbert, A time integration algorithm for structural dynamics with improved numerical
dissipation: the generalized-alpha method, J. Appl. Mech. 60 (1993) 371-375.
"""
from __future__ import annotations

import math

import numpy as np

#: scheme names understood by :func:`amplification_matrix` and their parameters (defaults)
SCHEMES = {
    "newmark": {"beta": 0.25, "gamma": 0.5},
    "newmark-avg": {},
    "newmark-linear": {},
    "newmark-damped": {"gamma": 0.6},
    "hht": {"alpha": -0.05},
    "genalpha": {"rho_inf": 0.8},
    "rk4": {},
}


def rk4_amplification_factor(z):
    """RK4's stability function ``R(z) = 1 + z + z^2/2 + z^3/6 + z^4/24`` (``z = h lambda``, complex)."""
    return 1.0 + z + z**2 / 2.0 + z**3 / 6.0 + z**4 / 24.0


def _newmark_matrix(Omega, beta, gamma):
    # x1 = x0 + h v0 + h^2 ((1/2 - beta) a0 + beta a1);  v1 = v0 + h ((1 - gamma) a0 + gamma a1);
    # a1 + w^2 x1 = 0.  In X = [x, h v, h^2 a]:
    W = Omega**2
    L = np.array([[1.0, 0.0, -beta],
                  [0.0, 1.0, -gamma],
                  [W, 0.0, 1.0]])
    R = np.array([[1.0, 1.0, 0.5 - beta],
                  [0.0, 1.0, 1.0 - gamma],
                  [0.0, 0.0, 0.0]])
    return np.linalg.solve(L, R)


def _hht_matrix(Omega, alpha):
    # Hilber's form: a1 + (1 + alpha) w^2 x1 - alpha w^2 x0 = 0, beta = (1 - alpha)^2 / 4,
    # gamma = (1 - 2 alpha) / 2.
    beta = (1.0 - alpha) ** 2 / 4.0
    gamma = (1.0 - 2.0 * alpha) / 2.0
    W = Omega**2
    L = np.array([[1.0, 0.0, -beta],
                  [0.0, 1.0, -gamma],
                  [(1.0 + alpha) * W, 0.0, 1.0]])
    R = np.array([[1.0, 1.0, 0.5 - beta],
                  [0.0, 1.0, 1.0 - gamma],
                  [alpha * W, 0.0, 0.0]])
    return np.linalg.solve(L, R)


def _genalpha_matrix(Omega, rho_inf):
    # Chung & Hulbert, eqs. (25), (26) of their paper for the optimal parameters:
    am = (2.0 * rho_inf - 1.0) / (rho_inf + 1.0)
    af = rho_inf / (rho_inf + 1.0)
    gamma = 0.5 - am + af
    beta = 0.25 * (1.0 - am + af) ** 2
    W = Omega**2
    # (1 - am) a1 + am a0 + w^2 ((1 - af) x1 + af x0) = 0
    L = np.array([[1.0, 0.0, -beta],
                  [0.0, 1.0, -gamma],
                  [(1.0 - af) * W, 0.0, 1.0 - am]])
    R = np.array([[1.0, 1.0, 0.5 - beta],
                  [0.0, 1.0, 1.0 - gamma],
                  [-af * W, 0.0, -am]])
    return np.linalg.solve(L, R)


def _rk4_matrix(Omega):
    # y' = w [[0, 1], [-1, 0]] y for y = [x, x'/w]; one step is the matrix polynomial R(h A).
    Z = Omega * np.array([[0.0, 1.0], [-1.0, 0.0]])
    I = np.eye(2)
    Z2 = Z @ Z
    return I + Z + Z2 / 2.0 + Z2 @ Z / 6.0 + Z2 @ Z2 / 24.0


def amplification_matrix(scheme: str, Omega: float, **params) -> np.ndarray:
    """The one-step matrix ``A(Omega)`` of ``scheme`` on ``x'' + w^2 x = 0``, ``Omega = w h``.

    Parameters
    ----------
    scheme : ``newmark`` (``beta``, ``gamma``), ``newmark-avg`` (1/4, 1/2), ``newmark-linear``
        (1/6, 1/2), ``newmark-damped`` (``gamma``, ``beta = (gamma + 1/2)^2 / 4``), ``hht``
        (``alpha``), ``genalpha`` (``rho_inf``) or ``rk4``.
    Omega : dimensionless step ``w h`` (> 0).
    params : the scheme's parameters (defaults in :data:`SCHEMES`).

    Returns
    -------
    ndarray (3, 3) on ``[x, h x', h^2 a]`` for the Newmark family, (2, 2) on ``[x, x'/w]`` for RK4.
    """
    if scheme not in SCHEMES:
        raise ValueError(f"unknown scheme {scheme!r} (valid: {', '.join(SCHEMES)})")
    unknown = set(params) - set(SCHEMES[scheme])
    if unknown:
        raise ValueError(f"scheme {scheme!r} has no parameter {sorted(unknown)[0]!r}")
    p = {**SCHEMES[scheme], **params}
    if scheme == "newmark":
        return _newmark_matrix(Omega, p["beta"], p["gamma"])
    if scheme == "newmark-avg":
        return _newmark_matrix(Omega, 0.25, 0.5)
    if scheme == "newmark-linear":
        return _newmark_matrix(Omega, 1.0 / 6.0, 0.5)
    if scheme == "newmark-damped":
        g = p["gamma"]
        return _newmark_matrix(Omega, (g + 0.5) ** 2 / 4.0, g)
    if scheme == "hht":
        return _hht_matrix(Omega, p["alpha"])
    if scheme == "genalpha":
        return _genalpha_matrix(Omega, p["rho_inf"])
    return _rk4_matrix(Omega)


def _eigs(scheme, Omega, params):
    return np.linalg.eigvals(amplification_matrix(scheme, Omega, **params))


def principal_root(eigenvalues) -> complex | None:
    """The principal root: of the complex-conjugate pairs, the one with the largest modulus
    (``Im > 0`` member); None if all roots are real."""
    lam = np.asarray(eigenvalues, complex)
    cplx = [z for z in lam if z.imag > 1e-13 * max(1.0, abs(z))]
    if not cplx:
        return None
    return max(cplx, key=abs)


def spectral_radius(scheme: str, Omega: float, **params) -> float:
    """``rho(A) = max |lambda_i|`` (dimensionless); ``> 1`` means unstable at this ``Omega``."""
    return float(np.max(np.abs(_eigs(scheme, Omega, params))))


def damping_ratio(scheme: str, Omega: float, **params) -> float:
    """Algorithmic damping ratio ``xi_bar = -ln|lambda| / arg(lambda)`` of the principal root."""
    return damping_ratio_of(principal_root(_eigs(scheme, Omega, params)))


def period_error(scheme: str, Omega: float, **params) -> float:
    """Relative period error ``T_bar/T - 1 = Omega / arg(lambda) - 1`` of the principal root."""
    return period_error_of(principal_root(_eigs(scheme, Omega, params)), Omega)


def damping_ratio_of(lam) -> float:
    """``xi_bar`` of a principal root ``lambda`` (NaN for None)."""
    if lam is None:
        return math.nan
    return float(-math.log(abs(lam)) / math.atan2(lam.imag, lam.real))


def period_error_of(lam, Omega: float) -> float:
    """``Omega / arg(lambda) - 1`` of a principal root ``lambda`` (NaN for None)."""
    if lam is None:
        return math.nan
    return float(Omega / math.atan2(lam.imag, lam.real) - 1.0)


def theory_columns(scheme: str, Omega: float, **params) -> dict:
    """``{'rho', 'xi_bar', 'period_err', 'amp_ratio'}`` at ``Omega`` (``amp_ratio = |lambda|`` per
    step of the principal root), for convergence tables."""
    lam = principal_root(_eigs(scheme, Omega, params))
    return {"rho": spectral_radius(scheme, Omega, **params),
            "xi_bar": damping_ratio_of(lam),
            "period_err": period_error_of(lam, Omega),
            "amp_ratio": abs(lam) if lam is not None else math.nan}
