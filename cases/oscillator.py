"""Case ``oscillator``: ``d/dt(m x') + k x = 0`` with ``m(t) = m0 - mu t``; exact in Bessel functions.

With ``s = m(t)`` the equation becomes ``mu^2 d/ds(s dx/ds) + k x = 0``, solved by
``x = A J0(xi) + B Y0(xi)``, ``xi = 2 sqrt(k s) / |mu|``, and ``x' = sign(mu) sqrt(k/s) (A J1 + B Y1)``.
``mu = 0`` is the constant-mass oscillator (energy conserved).  Variant ``law=kinked``: the mass rate
changes from ``-mu`` to ``-mu2`` at ``t_kink`` (a jump in ``m'``: a breakpoint); the exact solution is
continued piecewise (``m`` and ``x'`` are continuous at the kink).
"""
from __future__ import annotations

import math

import numpy as np
from scipy.special import j0, j1, y0, y1

from harness.case import Case, InputError, SweepDefaults, register_case
from harness.damping import DampingSpec
from harness.laws import Linear, PiecewisePolynomial
from harness.model import Model


def _piece_exact(m_a, mu, k, x_a, v_a, tau):
    """State after time ``tau`` on a piece ``m = m_a - mu tau`` from ``(x_a, v_a)``."""
    tau = np.asarray(tau, float)
    if mu == 0.0:
        w = math.sqrt(k / m_a)
        return (x_a * np.cos(w * tau) + v_a / w * np.sin(w * tau),
                -x_a * w * np.sin(w * tau) + v_a * np.cos(w * tau))
    c = 2.0 * math.sqrt(k) / abs(mu)
    sg = math.copysign(1.0, mu)
    s_a = m_a
    xi_a = c * math.sqrt(s_a)
    r = math.sqrt(k / s_a)
    Amat = np.array([[j0(xi_a), y0(xi_a)], [sg * r * j1(xi_a), sg * r * y1(xi_a)]])
    A, B = np.linalg.solve(Amat, [x_a, v_a])
    s = m_a - mu * tau
    xi = c * np.sqrt(s)
    x = A * j0(xi) + B * y0(xi)
    v = sg * np.sqrt(k / s) * (A * j1(xi) + B * y1(xi))
    return x, v


@register_case
class Oscillator(Case):
    name = "oscillator"
    description = "d/dt(m x') + k x = 0, m = m0 - mu t (exact: Bessel J0, Y0); law=kinked adds a jump in m'"
    params = {"m0": 1.0, "mu": 0.05, "k": 100.0, "x0": 0.1, "v0": 0.0, "t_end": 10.0,
              "law": "linear", "t_kink": 5.0, "mu2": 0.0}
    choices = {"law": ("linear", "kinked")}
    param_info = {
        "m0": ("kg", "initial mass m(0)"),
        "mu": ("kg/s", "mass loss rate: m = m0 - mu t (law=kinked: until t_kink); 0 = constant mass"),
        "k": ("N/m", "spring stiffness"),
        "x0": ("m", "initial displacement x(0)"),
        "v0": ("m/s", "initial velocity x'(0)"),
        "t_end": ("s", "end time of the run"),
        "law": ("", "linear | kinked: the mass law (kinked: the rate changes from -mu to -mu2 at t_kink)"),
        "t_kink": ("s", "time of the jump in m' (law=kinked only)"),
        "mu2": ("kg/s", "mass loss rate after t_kink (law=kinked only)"),
    }
    state_params = ("x0", "v0", "t_end")
    t_end = 10.0
    h = 0.01
    order = 10
    sweep = SweepDefaults(
        solvers=("rk4", "newmark-avg", "newmark-linear", "newmark-damped", "hht", "genalpha",
                 "DOP853"),
        hs=(0.08, 0.04, 0.02, 0.01, 0.005),
        tols=(1e-5, 1e-6, 1e-7, 1e-8, 1e-9),
        damping=DampingSpec("x", window=("last", 0.3), method="fit"),
        linear_omega=lambda p: (math.sqrt(p["k"] / p["m0"]) if p["mu"] == 0 and
                                (p["law"] == "linear" or p["mu2"] == 0) else None),
        # 2 s, not the case's 10 s: a damped scheme's error saturates once the amplitude is gone,
        # so its asymptotic range needs (gamma - 1/2) w^2 h t_end << 1 (newmark-damped: h << 0.02 s
        # at 10 s)
        params={"t_end": 2.0})
    report = dict(
        title="Oscillator with decreasing mass (exact Bessel solution)",
        params={}, h_good=0.01, h_bad=0.06, units={"x": "m"},
        exact=True,
        sweeps=[dict(params={}),
                dict(params={"mu": 0.0}, show=("damping",))],
        zoom=dict(params={"law": "kinked", "t_kink": 5.0, "mu2": 0.1}, h=0.05, window=(4.0, 6.0),
                  what="the jump of m' at t = 5 s (law=kinked: the mass rate changes from -0.05 to "
                       "-0.1 kg/s)"),
    )

    def check_params(self, p):
        if p["m0"] <= 0:
            raise InputError(f"oscillator: m0={p['m0']:g} kg must be > 0")
        if p["k"] <= 0:
            raise InputError(f"oscillator: k={p['k']:g} N/m must be > 0")

    def mass_law(self, p):
        if p["law"] == "linear":
            return Linear(p["m0"], -p["mu"])
        tk = p["t_kink"]
        mk = p["m0"] - p["mu"] * tk
        return PiecewisePolynomial([tk], [[p["m0"], -p["mu"]], [mk, -p["mu2"]]], origins=[0.0, tk],
                                   label=f"m0 - mu t, rate -mu2 from t = {tk:g} s")

    def build_model(self, p):
        m = Model("oscillator")
        x, = m.coordinates("x")
        m.add_body("mass", self.mass_law(p), (x, 0))
        m.add_spring("k", x, p["k"])
        return m

    def initial_state(self, problem, p):
        return [p["x0"]], [p["v0"]]

    def exact(self, p):
        """``t -> (x, x')`` exact (piecewise for the kinked law)."""
        k = p["k"]

        def sol(t):
            t = np.asarray(t, float)
            if p["law"] == "linear":
                return _piece_exact(p["m0"], p["mu"], k, p["x0"], p["v0"], t)
            tk = p["t_kink"]
            x1, v1 = _piece_exact(p["m0"], p["mu"], k, p["x0"], p["v0"], np.minimum(t, tk))
            xk, vk = _piece_exact(p["m0"], p["mu"], k, p["x0"], p["v0"], tk)
            x2, v2 = _piece_exact(p["m0"] - p["mu"] * tk, p["mu2"], k, float(xk), float(vk),
                                  np.maximum(t - tk, 0.0))
            return np.where(t <= tk, x1, x2), np.where(t <= tk, v1, v2)
        return sol

