"""The n-link pendulum on a cart: PyDy's standard scaling model, written with the Model API.

A cart (a particle of mass ``m_0`` [kg]) slides along the ground's ``y`` axis (coordinate ``x``
[m]); a chain of ``n`` massless links of length ``l`` [m] hangs on it, each carrying a particle of
mass ``m_k`` at its far end.  The link angles ``q_k`` [rad] are absolute, measured from the ``+y``
axis counter-clockwise, so particle ``k`` sits at

    ``(x + l sum_{j<=k} cos q_j,  l sum_{j<=k} sin q_j)``  [m]

(``z`` up, gravity ``-z``): exactly ``pydy.models.n_link_pendulum_on_cart(n, cart_force=False)``
with ``x = q0`` and ``q_k = q{k}``, which ``bench/bench_scaling.py`` and
``tests/test_chain.py`` compare against.  No law, no spring, no contact: a pure body-count model.

The case is not registered (it would add a row to every case listing); name it as
``cases/chain.py:ChainOnCart``, e.g. ``python -m harness run cases/chain.py:ChainOnCart --set links=8``.
"""
from __future__ import annotations

import math

import sympy as sp

from harness.case import Case, InputError
from harness.model import Model

#: the largest chain the case accepts (generation grows about as n^1.5; 64 links take seconds)
MAX_LINKS = 64


def chain_model(n: int, m_cart: float = 1.0, m_link: float = 1.0, l: float = 1.0) -> Model:
    """The Model of an ``n``-link pendulum on a cart (module docstring); coordinates ``x, q1..qn``."""
    m = Model(f"chain-{n}")
    x, *qs = m.coordinates(["x"] + [f"q{k}" for k in range(1, n + 1)])
    m.add_body("cart", m_cart, (x, 0))
    py, pz = x, sp.S.Zero
    for k, q in enumerate(qs, start=1):
        py, pz = py + l * sp.cos(q), pz + l * sp.sin(q)
        m.add_body(f"p{k}", m_link, (py, pz))
    return m


def chain_initial_state(n: int, angle: float = 0.0, spread: float = 0.1):
    """``(q0, q'0)``: the cart at rest at 0, link ``k`` at ``angle + spread sin(k)`` [rad] at rest."""
    return [0.0] + [angle + spread * math.sin(k) for k in range(1, n + 1)], [0.0] * (n + 1)


class ChainOnCart(Case):
    name = "chain"
    description = "n-link pendulum on a cart (PyDy's n_link_pendulum_on_cart): particles on massless links"
    params = {"links": 4, "m_cart": 1.0, "m_link": 1.0, "l": 1.0, "angle": -math.pi / 2, "spread": 0.1,
              "t_end": 5.0}
    param_info = {
        "links": ("", f"number of links n, 1..{MAX_LINKS} (n + 1 coordinates)"),
        "m_cart": ("kg", "mass of the cart"),
        "m_link": ("kg", "mass of the particle at the end of each link"),
        "l": ("m", "length of each link"),
        "angle": ("rad", "initial angle of every link from the +y axis (-pi/2: hanging down)"),
        "spread": ("rad", "initial angle of link k is angle + spread sin(k)"),
        "t_end": ("s", "end time of the run"),
    }
    state_params = ("angle", "spread", "t_end")
    t_end = 5.0
    h = 0.002

    def check_params(self, p):
        if not 1 <= p["links"] <= MAX_LINKS:
            raise InputError(f"chain: links={p['links']} must be 1..{MAX_LINKS}")
        if min(p["m_cart"], p["m_link"], p["l"]) <= 0:
            raise InputError("chain: m_cart [kg], m_link [kg] and l [m] must be > 0")

    def build_model(self, p):
        return chain_model(p["links"], p["m_cart"], p["m_link"], p["l"])

    def initial_state(self, problem, p):
        return chain_initial_state(p["links"], p["angle"], p["spread"])
