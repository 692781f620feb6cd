"""Small models used by several tests (not a case: no registry entry)."""
import sympy as sp

from harness.laws import Linear, PiecewiseLinear, Smooth
from harness.model import Model, t


def rich_model(mass_flow="paper"):
    """Two links on a driven, rotating pivot; a sliding mass centre; every element kind.

    q = [a, b] (link angles), prescribed pivot height ``zp(t)`` and angle offset ``psi(t)``;
    body 1 has a piecewise-linear mass and a mass centre moving along it (``s(t)``); body 2 a
    smooth mass law; a unilateral ground spring under the tip, a gated damper, a linear spring,
    a point force and a generalized force.
    """
    m = Model("rich", mass_flow=mass_flow)
    a, b = m.coordinates("a b")
    ad, bd = m.qd
    zp = m.prescribed("zp", Smooth(0.8 + 0.1 * sp.sin(2 * t), t))
    psi = m.prescribed("psi", Smooth(0.05 * t**2, t))
    s = m.law("s", Linear(0.4, 0.03))
    l1 = 1.0
    th1 = a + psi
    m.add_body("link1", PiecewiseLinear([0.0, 1.0, 3.0], [5.0, 4.0, 3.5]),
               (s * sp.sin(th1), zp - s * sp.cos(th1)), inertia=Linear(0.4, -0.02), angle=th1)
    tip = (l1 * sp.sin(th1), zp - l1 * sp.cos(th1))
    m.add_body("link2", Smooth(2.0 + 0.3 * sp.cos(t), t),
               (tip[0] + 0.5 * sp.sin(b), tip[1] - 0.5 * sp.cos(b)), inertia=0.1, angle=b)
    end = (tip[0] + sp.sin(b), tip[1] - sp.cos(b))
    m.add_spring("ground", -end[1], 5.0e3, unilateral=True)
    m.add_damper("ground_d", -end[1], 40.0, gate="ground")
    m.add_spring("torsion", b - a, 30.0)
    m.add_point_force("push", end, (3.0 * sp.cos(t), 0.0))
    m.add_generalized_force([-0.5 * ad, 0])
    return m
