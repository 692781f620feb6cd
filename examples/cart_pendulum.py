"""A pendulum on a cart, constant mass, as a harness case: the model of ``examples/exudyn_check.py``.

Ground frame ``y`` right, ``z`` up, datum ``z = 0`` at the rail.  The cart (a particle of mass ``m1``
[kg]) moves on the rail at ``(x, 0)`` [m], held by a spring of stiffness ``k`` [N/m] to ``x = 0``.  A
uniform bar of mass ``m2`` [kg] and length ``L`` [m] hangs from a pin on the cart; ``theta`` [rad] is
its angle from the downward vertical (counter-clockwise positive), so its mass centre is at
``(x + L/2 sin theta, -L/2 cos theta)`` and its central inertia ``m2 L^2 / 12`` [kg m^2].

Name it as ``examples/cart_pendulum.py:CartPendulum``.
"""
from __future__ import annotations

import sympy as sp

from harness.case import Case, InputError
from harness.model import Model


class CartPendulum(Case):
    name = "cart-pendulum"
    description = "uniform bar pinned to a cart on a spring (constant mass; Exudyn's twin)"
    params = {"m1": 2.0, "k": 200.0, "m2": 1.0, "L": 1.0, "x0": 0.0, "theta0": 0.5, "t_end": 10.0}
    param_info = {
        "m1": ("kg", "cart mass"),
        "k": ("N/m", "stiffness of the spring holding the cart at x = 0"),
        "m2": ("kg", "bar mass"),
        "L": ("m", "bar length (pin at one end)"),
        "x0": ("m", "initial cart position"),
        "theta0": ("rad", "initial bar angle from the downward vertical"),
        "t_end": ("s", "end time of the run"),
    }
    state_params = ("x0", "theta0", "t_end")
    t_end = 10.0
    h = 0.01

    def check_params(self, p):
        if min(p["m1"], p["m2"], p["L"], p["k"]) <= 0:
            raise InputError("cart-pendulum: m1, m2 [kg], L [m] and k [N/m] must be > 0")

    def build_model(self, p):
        m = Model("cart-pendulum")
        x, th = m.coordinates("x theta")
        s = p["L"] / 2
        m.add_body("cart", p["m1"], (x, 0))
        m.add_body("bar", p["m2"], (x + s * sp.sin(th), -s * sp.cos(th)),
                   inertia=p["m2"] * p["L"] ** 2 / 12, angle=th)
        m.add_spring("rail_spring", x, p["k"])
        return m

    def initial_state(self, problem, p):
        return [p["x0"], p["theta0"]], [0.0, 0.0]
