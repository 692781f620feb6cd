"""Case ``rocket``: a rocket on an inclined straight flight, its mass burnt and thrown back at an
exhaust speed (docs/cases/rocket.md).

A particle in the plane (``y`` horizontal, ``z`` up) whose axis is tilted by ``incline`` from the
vertical towards ``+y`` (a fixed attitude: no pitch degree of freedom).  The mass falls linearly from
``m0`` to ``m_dry`` during ``[0, t_burn]`` and stays there; the burnt mass leaves through the tail
at ``c`` [m/s] relative to the rocket (``flow=ejection``, Meshchersky: thrust ``-m' c`` along the
axis).  ``flow=paper`` and ``flow=comoving`` are the two zero-velocity readings, for contrast.
Closed form (Tsiolkovsky with gravity) for ``ejection`` and ``comoving``: :meth:`Rocket.exact`.
"""
from __future__ import annotations

import math

import numpy as np
import sympy as sp

from harness.case import Case, InputError, SweepDefaults, register_case
from harness.laws import PiecewisePolynomial
from harness.model import G_ACC, Ejection, Model

FLOWS = ("ejection", "paper", "comoving")


@register_case
class Rocket(Case):
    name = "rocket"
    description = ("rocket on an inclined straight flight burning its propellant (Ejection: exhaust "
                   "speed c), with gravity; closed form by Tsiolkovsky")
    params = {"m0": 1.5, "m_dry": 1.0, "t_burn": 2.0, "c": 800.0, "incline": 10.0, "v0": 5.0,
              "flow": "ejection", "t_end": 10.0}
    choices = {"flow": FLOWS}
    param_info = {
        "m0": ("kg", "mass at lift-off, propellant included"),
        "m_dry": ("kg", "mass after burn-out (m0 - m_dry is burnt at a constant rate)"),
        "t_burn": ("s", "burn time: the mass falls linearly from m0 to m_dry over [0, t_burn]"),
        "c": ("m/s", "exhaust speed relative to the rocket, out of its tail (flow=ejection)"),
        "incline": ("deg", "tilt of the rocket's axis from the vertical towards +y"),
        "v0": ("m/s", "initial speed along the axis (leaving the launch rail)"),
        "flow": ("", "ejection | paper | comoving: the burnt mass leaves at c through the tail, or "
                     "ends at rest in the ground frame, or leaves with the rocket's velocity"),
        "t_end": ("s", "end time of the run"),
    }
    state_params = ("v0", "t_end")
    t_end, h = 10.0, 0.01
    order = 15
    sweep = SweepDefaults(solvers=("rk4", "newmark-avg", "DOP853"), hs=(0.04, 0.02, 0.01, 0.005),
                          tols=(1e-6, 1e-8, 1e-10))
    report = dict(title="Rocket: mass that leaves with a velocity (Tsiolkovsky with gravity)",
                  params={}, h_good=0.01, h_bad=0.2, units={"y": "m", "z": "m"}, exact=True,
                  # the plain sweep shows the burn-out on the step grid (first order); the split
                  # one the methods' orders
                  sweeps=[dict(params={}), dict(params={}, breakpoint_aware=True,
                                                show=("convergence",))],
                  zoom=dict(params={}, h=0.2, window=(1.0, 3.0),
                            what="burn-out at t_burn = 2 s (m' jumps from -0.25 kg/s to 0)"))

    def check_params(self, p):
        if not 0 < p["m_dry"] < p["m0"]:
            raise InputError(f"rocket: need 0 < m_dry < m0, got m_dry={p['m_dry']:g} kg, "
                             f"m0={p['m0']:g} kg")
        for key in ("t_burn", "c"):
            if p[key] <= 0:
                raise InputError(f"rocket: {key}={p[key]:g} {self.param_unit(key)} must be > 0")
        if not -90.0 < p["incline"] < 90.0:
            raise InputError(f"rocket: incline={p['incline']:g} deg must be in (-90, 90)")

    @staticmethod
    def axis(p) -> tuple:
        """The unit vector ``(e_y, e_z)`` of the rocket's axis."""
        d = math.radians(p["incline"])
        return math.sin(d), math.cos(d)

    def mass_law(self, p):
        mu = (p["m0"] - p["m_dry"]) / p["t_burn"]
        return PiecewisePolynomial([p["t_burn"]], [[p["m0"], -mu], [p["m_dry"], 0.0]],
                                   origins=[0.0, p["t_burn"]],
                                   label=f"{p['m0']:g} - {mu:g} t kg until t = {p['t_burn']:g} s, "
                                         f"then {p['m_dry']:g} kg")

    def build_model(self, p):
        flow = Ejection((0.0, -p["c"])) if p["flow"] == "ejection" else p["flow"]
        m = Model("rocket", mass_flow=flow)
        y, z = m.coordinates("y z")
        # body axes: the rocket's z axis along its axis, turned by -incline about x
        m.add_body("rocket", self.mass_law(p), (y, z), angle=-sp.pi * sp.Rational(p["incline"]) / 180)
        m.add_output("speed", sp.sqrt(m.qd[0] ** 2 + m.qd[1] ** 2))
        return m

    def initial_state(self, problem, p):
        ey, ez = self.axis(p)
        return [0.0, 0.0], [p["v0"] * ey, p["v0"] * ez]

    def exact(self, p):
        """``t -> (q, q')`` for ``flow=ejection`` (Tsiolkovsky: ``v = v0 + c ln(m0/m)`` along the
        axis, ``- g t`` vertically, then a ballistic coast) and ``flow=comoving`` (``c = 0``);
        None for ``paper``."""
        if p["flow"] == "paper":
            return None
        c = p["c"] if p["flow"] == "ejection" else 0.0
        m0, tb = p["m0"], p["t_burn"]
        mu = (m0 - p["m_dry"]) / tb
        e = np.array(self.axis(p))
        g = G_ACC

        def burn(t):
            m = m0 - mu * t
            s = p["v0"] * t + c * (t - m / mu * np.log(m0 / m))      # along the axis
            v = p["v0"] + c * np.log(m0 / m)
            return s, v

        def sol(t):
            t = np.asarray(t, float)
            tt = np.minimum(t, tb)
            s, v = burn(tt)
            dt = t - tt
            s = s + v * dt
            q = np.stack([s * e[0], s * e[1] - 0.5 * g * t ** 2], axis=-1)
            qd = np.stack([v * e[0], v * e[1] - g * t], axis=-1)
            return q, qd
        return sol
