"""Case ``pendulum``: a particle of mass ``m(t) = m0 - mu t`` on a massless rod of length ``l``.

The pivot moves horizontally, ``y_p(t) = a sin(Omega t)`` (a prescribed coordinate), at height 0;
``theta`` is measured from the downward vertical, counter-clockwise positive.  The particle is at
``(y_p + l sin theta, -l cos theta)`` [m].  ``T`` has all of ``T0, T1, T2`` non-zero and
``dV/dt = m' g z != 0``, so every term of the checking function is exercised.
"""
from __future__ import annotations

import sympy as sp

from harness.case import Case, InputError, SweepDefaults, register_case
from harness.damping import DampingSpec
from harness.laws import Linear, Smooth
from harness.model import Model, t


@register_case
class Pendulum(Case):
    name = "pendulum"
    description = "particle of mass m0 - mu t on a rod, pivot driven a sin(Omega t); T0, T1, T2 and dV/dt all non-zero"
    params = {"m0": 10.0, "mu": 0.5, "l": 2.0, "a": 0.1, "Omega": 3.0, "theta0": 0.3,
              "theta0_dot": 0.0, "t_end": 10.0}
    param_info = {
        "m0": ("kg", "initial mass m(0) of the particle"),
        "mu": ("kg/s", "mass loss rate: m = m0 - mu t"),
        "l": ("m", "rod length, pivot to particle"),
        "a": ("m", "amplitude of the horizontal pivot motion y_p = a sin(Omega t)"),
        "Omega": ("rad/s", "angular frequency of the pivot motion"),
        "theta0": ("rad", "initial rod angle from the downward vertical, counter-clockwise positive"),
        "theta0_dot": ("rad/s", "initial angular velocity theta'(0)"),
        "t_end": ("s", "end time of the run"),
    }
    state_params = ("theta0", "theta0_dot", "t_end")
    t_end = 10.0
    h = 0.01
    order = 20
    sweep = SweepDefaults(
        solvers=("rk4", "newmark-avg", "hht", "DOP853"),
        hs=(0.04, 0.02, 0.01, 0.005),
        damping=DampingSpec("theta", window=("last", 0.3), detrend=None, method="peak"))
    report = dict(
        title="Pendulum of decreasing mass on a moving pivot",
        params={}, h_good=0.01, h_bad=0.3, units={"theta": "rad"},
        zoom=dict(params={}, h=0.3, window=(0.0, 3.0),
                  what="the solver's steps (the laws are smooth: no discontinuity instant)"),
    )

    def check_params(self, p):
        if p["m0"] <= 0 or p["l"] <= 0:
            raise InputError("pendulum: m0 [kg] and l [m] must be > 0")

    def build_model(self, p):
        m = Model("pendulum")
        th, = m.coordinates("theta")
        yp = m.prescribed("y_p", Smooth(p["a"] * sp.sin(p["Omega"] * t), t,
                                        label=f"{p['a']:g} sin({p['Omega']:g} t) m"))
        m.add_body("bob", Linear(p["m0"], -p["mu"]),
                   (yp + p["l"] * sp.sin(th), -p["l"] * sp.cos(th)))
        return m

    def initial_state(self, problem, p):
        return [p["theta0"]], [p["theta0_dot"]]
