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
import os
import tempfile
import time

import numpy as np
import sympy as sp

from harness.case import Case, InputError
from harness.model import G_ACC, Model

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


# -- the same machine in PyDy (pip install pydy==0.9.4; bench/bench_scaling.py, tests/test_chain.py)
def pydy_chain(n, generator="lambdify"):
    """``(rhs(x, t), Kane s, codegen s, constant names)`` of PyDy's n-link pendulum on a cart (unit
    masses and lengths, ``g = G_ACC``; times in CPU seconds), state ``x = [q0..qn, u0..un]``;
    ``generator``: PyDy's ``lambdify`` or ``cython`` (needs Cython and a C compiler; builds in a
    temporary folder)."""
    from pydy.models import n_link_pendulum_on_cart

    t0 = time.process_time()
    system = n_link_pendulum_on_cart(n, cart_force=False)
    t1 = time.process_time()
    consts = {c: (G_ACC if c.name == "g" else 1.0) for c in system.constants_symbols}
    system.constants = consts
    cwd = os.getcwd()
    tmp = tempfile.mkdtemp(prefix="pydy-scaling-")
    os.chdir(tmp)  # the cython generator writes its files into the working directory
    try:
        rhs = system.generate_ode_function(generator=generator)
    finally:
        os.chdir(cwd)
    t2 = time.process_time()
    p = np.array([consts[c] for c in system.constants_symbols])
    order = [str(c) for c in system.constants_symbols]
    return (lambda x, t: rhs(x, t, p)), t1 - t0, t2 - t1, order


def chain_trajectory_check(n=16, t_end=5.0, rtol=1e-12, atol=1e-12, m_link=1.0):
    """``(max |x_ours - x_pydy| over a 0.05 s grid, delta_E of our run)``: the chain both ways (PyDy's
    with unit masses and lengths, ours with links of mass ``m_link``), DOP853 with the same
    tolerances, from the same state near the hanging equilibrium (:func:`chain_initial_state`)."""
    from scipy.integrate import solve_ivp

    from harness.simulate import run

    case = ChainOnCart()
    solver = f"DOP853:rtol={rtol:g}:atol={atol:g}"
    r = run(case, solver, t_end=t_end, output_dt=0.05, params={"links": n, "m_link": m_link})
    q0, qd0 = chain_initial_state(n, -math.pi / 2, 0.1)
    F, *_ = pydy_chain(n)
    ts = np.asarray(r.t)
    sol = solve_ivp(lambda t, x: F(x, t).copy(), (0.0, t_end), np.array(q0 + qd0, float),
                    method="DOP853", rtol=rtol, atol=atol, t_eval=ts)
    ours = np.hstack([np.asarray(r.q), np.asarray(r.qd)])
    return float(np.max(np.abs(ours - sol.y.T))), float(r.delta_E)
