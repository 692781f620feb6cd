"""A slewing tower crane whose load, a spherical pendulum, leaks while the jib turns (a user model,
spatial).

Ground axes: x, y horizontal, z up [m]; the mast stands at the origin, the jib at height ``H``.
Prescribed motions: the slewing angle ``psi(t) = psi_max (1 - cos(Omega_s t)) / 2`` [rad] about the
mast (z), and the trolley's distance from the mast along the jib, ``r(t)``: a trapezoidal velocity
profile from ``r0`` (acceleration ``a_r`` [m/s^2] on ``[t1, t2)``, coasting, ``-a_r`` on
``[t3, t4)``; the trolley's acceleration jumps at those four instants, law breakpoints).

Coordinates: the rope angles ``alpha, beta`` [rad] of the load, measured in the jib's frame: the
rope frame is ``R_r = rot_z(psi) rot_x(alpha) rot_y(beta)`` (body -> ground), the rope hangs along
its ``-z`` axis, so ``alpha`` swings the load across the jib (about the jib's axis) and ``beta``
along it.  The rope has the fixed length ``l`` [m]; the load (a grab) hangs rigidly on it and turns
with ``R_r``.

The load leaks: ``m_L = m0 - mu t`` [kg], principal moments ``(1, 1, 0.5) k_L m_L(t)`` [kg m^2] in
rope axes (each a linear law).  Its mass-flow law is ``comoving`` (the sand leaves with the grab's
velocity: ``m a = F``, ``I w' + w x I w = M``; the model's default, ``paper``, applies to the other
bodies, whose masses are constant).  The jib (a body turned by ``psi``) and the trolley (a particle
moved by ``psi`` and ``r``) have prescribed motions: they add to the energies, not to the equations.

The potential-energy datum is the jib's height ``z = H`` (the jib's and the trolley's ``V`` vanish).
Outputs (schematic): ``base_*``, ``top_*`` (the mast), ``tip_*`` (the jib's end) [m].
"""
import sympy as sp

from harness.case import Case, InputError, SweepDefaults
from harness.laws import Linear, Smooth, Trapezoidal
from harness.model import Model, t
from harness.spatial import GROUND, rot_x, rot_y, rot_z


class TowerCrane(Case):
    name = "tower-crane"
    description = "a slewing tower crane with a trolley and a leaking spherical-pendulum load (user model)"
    params = {"H": 20.0, "L_jib": 25.0, "m_jib": 2000.0, "m_trolley": 150.0, "l": 8.0,
              "m0": 800.0, "mu": 40.0, "k_L": 0.15, "psi_max": 1.2, "Omega_s": 0.8, "r0": 8.0,
              "a_r": 0.5, "t1": 0.5, "t2": 2.0, "t3": 4.0, "t4": 5.5, "alpha0": 0.05,
              "beta0": -0.1, "alpha_dot0": 0.0, "beta_dot0": 0.0, "t_end": 7.0}
    param_info = {
        "H": ("m", "height of the jib"), "L_jib": ("m", "jib length"), "m_jib": ("kg", "jib mass"),
        "m_trolley": ("kg", "trolley mass"), "l": ("m", "rope length"),
        "m0": ("kg", "load mass at t = 0"), "mu": ("kg/s", "load leak rate, m_L = m0 - mu t"),
        "k_L": ("m^2", "load inertia per mass, I_L = (1, 1, 0.5) k_L m_L"),
        "psi_max": ("rad", "slewing amplitude, psi = psi_max (1 - cos(Omega_s t)) / 2"),
        "Omega_s": ("rad/s", "slewing circular frequency"),
        "r0": ("m", "trolley distance from the mast at t = 0"),
        "a_r": ("m/s^2", "trolley acceleration of the trapezoidal profile"),
        "t1": ("s", "trolley starts to accelerate"), "t2": ("s", "trolley stops accelerating"),
        "t3": ("s", "trolley starts to brake"), "t4": ("s", "trolley stands"),
        "alpha0": ("rad", "initial rope angle across the jib"),
        "beta0": ("rad", "initial rope angle along the jib"),
        "alpha_dot0": ("rad/s", "initial rate of alpha"), "beta_dot0": ("rad/s", "initial rate of beta"),
        "t_end": ("s", "end time of the run"),
    }
    state_params = ("alpha0", "beta0", "alpha_dot0", "beta_dot0", "t_end")
    t_end, h = 7.0, 0.01
    sweep = SweepDefaults(solvers=("rk4", "DOP853"), hs=(0.02, 0.01, 0.005), tols=(1e-6, 1e-8))
    report = dict(title="Slewing tower crane with a leaking load (user example, spatial)",
                  h_good=0.01, h_bad=0.1, points=("base", "top", "tip"),
                  chains=[["base", "top", "jib", "tip"], ["trolley", "load"]])

    def check_params(self, p):
        for key in ("l", "m0", "m_jib", "m_trolley"):
            if p[key] <= 0:
                raise InputError(f"{self.name}: {key}={p[key]:g} {self.param_unit(key)} must be > 0")
        if not p["t1"] <= p["t2"] <= p["t3"] <= p["t4"]:
            raise InputError(f"{self.name}: the trolley's times must satisfy t1 <= t2 <= t3 <= t4")

    def build_model(self, p):
        m = Model("tower-crane", datum=p["H"])   # V = 0 at the jib's height
        al, be = m.coordinates("alpha beta")
        psi = m.prescribed("psi", Smooth(p["psi_max"] * (1 - sp.cos(p["Omega_s"] * t)) / 2, t))
        r = m.prescribed("r", Trapezoidal(p["r0"], [p["t1"], p["t2"], p["t3"], p["t4"]],
                                          [p["a_r"], 0.0, -p["a_r"], 0.0]))
        jib = GROUND.frame(rot_z(psi), (0, 0, p["H"]))
        rope = jib.frame(rot_x(al) * rot_y(be), (r, 0, 0))
        L, mj = p["L_jib"], p["m_jib"]
        m.add_body("jib", mj, jib.point((L / 2, 0, 0)),
                   inertia=(200.0, mj * L**2 / 12, mj * L**2 / 12), rotation=jib.R)
        m.add_body("trolley", p["m_trolley"], rope.origin)
        mL = Linear(p["m0"], -p["mu"])
        k = p["k_L"]
        inertia = (Linear(k * p["m0"], -k * p["mu"]), Linear(k * p["m0"], -k * p["mu"]),
                   Linear(0.5 * k * p["m0"], -0.5 * k * p["mu"]))
        m.add_body("load", mL, rope.point((0, 0, -p["l"])), inertia=inertia, rotation=rope.R,
                   mass_flow="comoving")
        for name, pt in (("base", (0, 0, 0)), ("top", jib.origin), ("tip", jib.point((L, 0, 0)))):
            for axis, value in zip("xyz", pt):
                m.add_output(f"{name}_{axis}", value)
        return m

    def initial_state(self, problem, p):
        return [p["alpha0"], p["beta0"]], [p["alpha_dot0"], p["beta_dot0"]]
