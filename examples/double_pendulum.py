"""A double pendulum whose lower bob loses mass, ``m2(t) = m2_0 - mu t``, as a harness case.

Two particles on massless rods from a fixed pivot at the origin (the potential-energy datum,
``z = 0``); ``theta1``, ``theta2`` [rad] are the absolute rod angles from the downward vertical,
counter-clockwise positive.  Bob 1 (mass ``m1`` [kg]) is at ``l1 (sin theta1, -cos theta1)``, bob 2 at
bob 1 plus ``l2 (sin theta2, -cos theta2)`` [m].  ``mass_flow`` chooses how the shed mass leaves
(``paper``: at rest, ``d(m v)/dt = F``; ``comoving``: with the bob, ``m dv/dt = F``).

Used by ``tests/test_check.py`` to judge trajectories computed with sympy.physics.mechanics
(``tests/kane_double_pendulum.py``); name it as ``examples/double_pendulum.py:DoublePendulum``.
"""
from __future__ import annotations

import sympy as sp

from harness.case import Case, InputError
from harness.laws import Linear
from harness.model import Model


class DoublePendulum(Case):
    name = "double-pendulum"
    description = "double pendulum, lower bob of mass m2_0 - mu t (mass_flow=paper|comoving)"
    params = {"m1": 1.0, "m2_0": 2.0, "mu": 0.1, "l1": 1.0, "l2": 1.0, "mass_flow": "paper",
              "theta1_0": 0.5, "theta2_0": -0.3, "t_end": 10.0}
    choices = {"mass_flow": ("paper", "comoving")}
    param_info = {
        "m1": ("kg", "mass of the upper bob"),
        "m2_0": ("kg", "initial mass of the lower bob"),
        "mu": ("kg/s", "mass loss rate of the lower bob: m2 = m2_0 - mu t"),
        "l1": ("m", "upper rod length"),
        "l2": ("m", "lower rod length"),
        "mass_flow": ("", "paper | comoving: the shed mass leaves at rest or with the bob"),
        "theta1_0": ("rad", "initial angle of the upper rod from the downward vertical"),
        "theta2_0": ("rad", "initial angle of the lower rod from the downward vertical"),
        "t_end": ("s", "end time of the run"),
    }
    state_params = ("theta1_0", "theta2_0", "t_end")
    t_end = 10.0
    h = 0.005

    def check_params(self, p):
        if min(p["m1"], p["m2_0"], p["l1"], p["l2"]) <= 0:
            raise InputError("double-pendulum: m1, m2_0 [kg] and l1, l2 [m] must be > 0")

    def build_model(self, p):
        m = Model("double-pendulum", mass_flow=p["mass_flow"])
        th1, th2 = m.coordinates("theta1 theta2")
        y1, z1 = p["l1"] * sp.sin(th1), -p["l1"] * sp.cos(th1)
        m.add_body("bob1", p["m1"], (y1, z1))
        m.add_body("bob2", Linear(p["m2_0"], -p["mu"]),
                   (y1 + p["l2"] * sp.sin(th2), z1 - p["l2"] * sp.cos(th2)))
        return m

    def initial_state(self, problem, p):
        return [p["theta1_0"], p["theta2_0"]], [0.0, 0.0]
