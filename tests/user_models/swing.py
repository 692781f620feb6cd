"""Models written the way a user writes them (not built-in cases), for tests/test_own_models.py.

``Swing``: a bob of mass ``m0 - mu t`` on a rod of length ``l`` from a fixed pivot; ``theta`` [rad]
from the downward vertical.  ``Capsizing``: the same swing given enough speed to pass the top;
its stop condition ``theta = pi/2`` has a status of its own, ``capsized``, which ends the run as the
case intends (``finished=True``).  ``NoPlan`` declares nothing but the model (a generic report).
"""
import math

import sympy as sp

from harness.case import Case
from harness.laws import Linear
from harness.model import Model


class Swing(Case):
    name = "swing"
    description = "a bob of decreasing mass on a rod (user model)"
    params = {"l": 2.0, "m0": 10.0, "mu": 0.5, "theta0": 0.3, "omega0": 0.0}
    param_info = {"l": ("m", "rod length"), "m0": ("kg", "initial mass"),
                  "mu": ("kg/s", "mass loss rate"), "theta0": ("rad", "initial angle"),
                  "omega0": ("rad/s", "initial angular velocity")}
    t_end, h = 5.0, 0.01

    def build_model(self, p):
        m = Model("swing")
        th, = m.coordinates("theta")
        m.add_body("bob", Linear(p["m0"], -p["mu"]), (p["l"] * sp.sin(th), -p["l"] * sp.cos(th)))
        self.add_stop(m, th)
        return m

    def add_stop(self, m, th):
        pass

    def initial_state(self, problem, p):
        return [p["theta0"]], [p["omega0"]]


class Capsizing(Swing):
    name = "capsizing"
    description = "the swing thrown over the horizontal: stops with status 'capsized'"
    params = dict(Swing.params, omega0=4.0)

    def add_stop(self, m, th):
        m.stop_when("over", th - math.pi / 2, status="capsized")


class NoPlan(Case):
    """No name, no sweep defaults, no report plan: everything generic."""

    params = {}
    t_end, h = 2.0, 0.01

    def build_model(self, p):
        m = Model("noplan")
        x, = m.coordinates("x")
        m.add_body("mass", Linear(2.0, -0.1), (x, 0))
        m.add_spring("spring", x, 50.0)
        return m

    def initial_state(self, problem, p):
        return [0.1], [0.0]


class NotACase:
    pass
