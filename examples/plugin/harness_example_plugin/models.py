"""``trolley``: a trolley on a horizontal rail (coordinate ``y`` [m]) held by a spring, carrying a
swinging load whose mass drains, ``m(t) = m0 - mu t`` (angle ``phi`` [rad] from the downward
vertical).  A plugin's case is an ordinary :class:`harness.case.Case`."""
import sympy as sp

from harness.case import Case, SweepDefaults
from harness.laws import Linear
from harness.model import Model


class Trolley(Case):
    description = "trolley on a spring rail with a draining swinging load (plugin example)"
    params = {"M": 50.0, "k": 2000.0, "m0": 20.0, "mu": 1.0, "l": 1.5, "phi0": 0.4}
    param_info = {"M": ("kg", "trolley mass"), "k": ("N/m", "rail spring stiffness"),
                  "m0": ("kg", "initial load mass"), "mu": ("kg/s", "load mass loss rate"),
                  "l": ("m", "rope length"), "phi0": ("rad", "initial rope angle")}
    t_end, h = 5.0, 0.005
    sweep = SweepDefaults(solvers=("rk4", "midpoint", "DOP853"), hs=(0.02, 0.01, 0.005),
                          tols=(1e-6, 1e-8))

    def build_model(self, p):
        m = Model("trolley")
        y, phi = m.coordinates("y phi")
        m.add_body("trolley", p["M"], (y, 0))
        m.add_body("load", Linear(p["m0"], -p["mu"]),
                   (y + p["l"] * sp.sin(phi), -p["l"] * sp.cos(phi)))
        m.add_spring("rail", y, p["k"])
        return m

    def initial_state(self, problem, p):
        return [0.0, p["phi0"]], [0.0, 0.0]
