"""An independent trajectory of ``examples/double_pendulum.py``: sympy.physics.mechanics' KanesMethod
and scipy's DOP853, for ``tests/test_check.py``.

sympy's KanesMethod forms a particle's inertia force as ``-(m' v + m a) = -d(m v)/dt`` (sympy >= 1.13,
``kane.py``): the paper's law ``d(m v)/dt = F``.  The comoving law ``m dv/dt = F`` is
``d(m v)/dt = F + m' v``, i.e. the extra applied force ``+m2' v2`` on the lower bob.

    python tests/kane_double_pendulum.py [--rtol 1e-12] [--mass-flow paper|comoving] [--out FILE.csv]

writes ``t, theta1, theta2, theta1_dot, theta2_dot`` on a 1 ms grid (full precision).
"""
from __future__ import annotations

import argparse
from functools import lru_cache

import numpy as np
import sympy as sp
from scipy.integrate import solve_ivp
from sympy.physics.mechanics import KanesMethod, Particle, Point, ReferenceFrame, dynamicsymbols

G = 9.81
PARAMS = {"m1": 1.0, "m2_0": 2.0, "mu": 0.1, "l1": 1.0, "l2": 1.0, "theta1_0": 0.5, "theta2_0": -0.3}


@lru_cache(maxsize=None)
def _rhs(mass_flow: str):
    p = PARAMS
    t = sp.Symbol("t")
    q1, q2, u1, u2 = dynamicsymbols("q1 q2 u1 u2")
    N = ReferenceFrame("N")
    O = Point("O")
    O.set_vel(N, 0)
    P1 = O.locatenew("P1", p["l1"] * (sp.sin(q1) * N.x - sp.cos(q1) * N.y))
    P2 = P1.locatenew("P2", p["l2"] * (sp.sin(q2) * N.x - sp.cos(q2) * N.y))
    P1.set_vel(N, P1.pos_from(O).dt(N).subs({q1.diff(): u1}))
    P2.set_vel(N, P2.pos_from(O).dt(N).subs({q1.diff(): u1, q2.diff(): u2}))
    m2 = p["m2_0"] - p["mu"] * dynamicsymbols._t
    loads = [(P1, -p["m1"] * G * N.y), (P2, -m2 * G * N.y)]
    if mass_flow == "comoving":
        loads.append((P2, sp.diff(m2, dynamicsymbols._t) * P2.vel(N)))
    km = KanesMethod(N, q_ind=[q1, q2], u_ind=[u1, u2], kd_eqs=[q1.diff() - u1, q2.diff() - u2])
    km.kanes_equations([Particle("b1", P1, p["m1"]), Particle("b2", P2, m2)], loads)
    M = km.mass_matrix_full.subs(dynamicsymbols._t, t)
    F = km.forcing_full.subs(dynamicsymbols._t, t)
    xs = sp.symbols("x0:4")
    sub = dict(zip([q1, q2, u1, u2], xs))
    fM = sp.lambdify((t, xs), M.subs(sub), "numpy")
    fF = sp.lambdify((t, xs), F.subs(sub), "numpy")
    return lambda tt, x: np.linalg.solve(np.asarray(fM(tt, x), float),
                                         np.asarray(fF(tt, x), float).ravel())


def trajectory(rtol=1e-12, mass_flow="paper", t_end=10.0, dt=1e-3, x0=None):
    """``{t, theta1, theta2, theta1_dot, theta2_dot}`` arrays on ``t = k dt`` (DOP853, ``atol =
    rtol * 1e-2``), from ``x0 = [theta1, theta2, theta1', theta2']`` (default the case's state)."""
    x0 = [PARAMS["theta1_0"], PARAMS["theta2_0"], 0.0, 0.0] if x0 is None else list(x0)
    te = np.arange(0.0, t_end + 0.5 * dt, dt)
    sol = solve_ivp(_rhs(mass_flow), (0.0, te[-1]), x0, method="DOP853", t_eval=te,
                    rtol=rtol, atol=rtol * 1e-2)
    assert sol.success, sol.message
    return {"t": sol.t, "theta1": sol.y[0], "theta2": sol.y[1],
            "theta1_dot": sol.y[2], "theta2_dot": sol.y[3]}


if __name__ == "__main__":
    import pandas as pd

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--rtol", type=float, default=1e-12)
    ap.add_argument("--mass-flow", default="paper", choices=("paper", "comoving"))
    ap.add_argument("--out", default="double_pendulum_kane.csv")
    a = ap.parse_args()
    pd.DataFrame(trajectory(a.rtol, a.mass_flow)).to_csv(a.out, index=False, float_format="%.17g")
    print(f"wrote {a.out}")
