"""Small models used by several tests (not a case: no registry entry)."""
import math

import sympy as sp

from harness.case import Case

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


#: a one-check gate config on a short oscillator run (t_end = 1 s, 20 RK4 steps); ``{bound}`` is the
#: delta_E bound (tests of harness.gate and of the report's gate header)
GATE_CHECK = """
[[tool.harness.gate.check]]
case = "oscillator"
solver = "rk4"
h = 0.05
t_end = 1.0
delta_E_max = {bound}
"""


class BouncingBall(Case):
    """A 1 kg ball started at ``z0`` with ``v0`` onto a bilinear ground spring ``k`` [N/m]; the run
    stops (status ``escaped``) if the ball rises above ``z_stop`` [m]."""

    name = "ball"
    params = {"k": 1e4, "z0": 0.5, "v0": 0.0, "z_stop": 0.6, "t_end": 1.0}
    state_params = ("z0", "v0", "t_end")
    t_end = 1.0
    h = 1e-3

    def build_model(self, p):
        m = Model("ball")
        z, = m.coordinates("z")
        m.add_body("ball", 1.0, (0, z))
        m.add_spring("ground", -z, p["k"], unilateral=True)
        m.stop_when("high", z - p["z_stop"], "escaped")
        return m

    def initial_state(self, problem, p):
        return [p["z0"]], [p["v0"]]


def bounce_times(k=1e4, z0=0.5, g=9.81):
    """Exact closing, opening and next closing times [s] of the ball dropped from rest at ``z0``."""
    w = math.sqrt(k)
    v = math.sqrt(2 * g * z0)
    t1 = math.sqrt(2 * z0 / g)
    t2 = t1 + (math.pi + 2 * math.atan(g / (w * v))) / w
    return [t1, t2, t2 + 2 * v / g]


class SingularMass(Case):
    """A coordinate that moves no mass (``y``): the mass matrix is singular at t = 0."""

    name, params, t_end, h = "singular", {}, 0.1, 0.01

    def build_model(self, p):
        m = Model("singular")
        x, _ = m.coordinates("x y")
        m.add_body("a", 1.0, (x, 0))
        m.add_spring("k", x, 10.0)
        return m

    def initial_state(self, problem, p):
        return [0.1, 0.0], [0.0, 0.0]


class BumperCart(Case):
    """A cart whose mass drains, ``m = m0 - mu t`` [kg], on a rail spring ``k`` [N/m] to ``x = 0``,
    with a unilateral bumper of stiffness ``c_b`` [N/m] beyond ``x = x_b`` [m] (in contact while
    ``x > x_b``) and, with ``d_b > 0``, a damper [N s/m] gated by it.  Started at rest at ``x0``
    [m], the cart hits the bumper once a swing (every 0.41 s at the defaults, 12 contacts in 5 s)
    for about ``pi sqrt(m / (k + c_b))`` = 31 ms: three samples of a 10 ms export (issue 32 item 8)."""

    name = "bumper-cart"
    params = {"m0": 4.0, "mu": 0.05, "k": 400.0, "c_b": 4.0e4, "d_b": 0.0, "x_b": 0.1, "x0": -0.3,
              "t_end": 5.0}
    state_params = ("x0", "t_end")
    t_end = 5.0
    h = 1e-3

    def build_model(self, p):
        m = Model("bumper-cart")
        x, = m.coordinates("x")
        m.add_body("cart", Linear(p["m0"], -p["mu"]), (x, 0))
        m.add_spring("rail", x, p["k"])
        m.add_spring("bumper", x - p["x_b"], p["c_b"], unilateral=True)
        if p["d_b"]:
            m.add_damper("bumper_d", x - p["x_b"], p["d_b"], gate="bumper")
        return m

    def initial_state(self, problem, p):
        return [p["x0"]], [0.0]


class BranchedTree(Case):
    """A branched planar tree of three particles [kg] on massless links 1 m long: ``arm`` (1 kg, at
    the middle of a link pinned at the origin, angle ``a`` from the downward vertical) and, pinned at
    that link's tip, ``left`` (2 kg, angle ``b``) and then ``right`` (3 kg, angle ``c``), each at the
    middle of its link.  Declared in that order, ``right`` hangs on ``arm``, not on ``left``."""

    name = "branched-tree"
    params = {}
    t_end, h = 1.0, 0.01

    def build_model(self, p):
        m = Model("branched-tree")
        a, b, c = m.coordinates("a b c")
        tip = (sp.sin(a), -sp.cos(a))
        m.add_body("arm", 1.0, (0.5 * sp.sin(a), -0.5 * sp.cos(a)))
        m.add_body("left", 2.0, (tip[0] + 0.5 * sp.sin(b), tip[1] - 0.5 * sp.cos(b)))
        m.add_body("right", 3.0, (tip[0] + 0.5 * sp.sin(c), tip[1] - 0.5 * sp.cos(c)))
        return m

    def initial_state(self, problem, p):
        return [0.3, -0.6, 0.9], [0.0, 0.0, 0.0]
