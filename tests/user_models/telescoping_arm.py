"""A telescoping arm on a yawing base whose inner section slides onto an end stop (a user model,
spatial).

Ground axes: x, y horizontal, z up [m].  The base turns about the vertical axis through the origin
by the yaw angle ``phi`` (``R_B = rot_z(phi)``).  At the shoulder, ``h`` above the ground on the
base's axis, a revolute joint about the base's y axis lifts the boom by the elevation ``theta``
(``R_A = rot_z(phi) rot_y(-theta)``: the boom points along its x axis, ``theta > 0`` raises it); a
torsion spring ``k_theta`` [N m/rad] holds it about ``theta_n``.  The inner section slides in the
boom along its x axis by the extension ``s`` (prismatic joint): its mass centre is at ``s + b``
from the shoulder, so it moves with ``s``; a tank at its tip (a particle at ``s + L2``) drains,
``m_tank = m_t0 - mu t``.  Coordinates ``phi, theta`` [rad], ``s`` [m].

End stop: retracting below ``s_min`` compresses a unilateral spring of stiffness ``c_stop`` [N/m]
(deformation ``u = s_min - s``, in contact while ``u > 0``) with a damper ``d_stop`` [N s/m] gated
by it (acting only during contact: its work enters ``Z``).  Mass-flow law ``paper`` (the tank's
contents leave at rest).

Outputs: ``shoulder_*``, ``boom_end_*`` (the boom's outer end) and ``tip_*`` (the inner section's
end) [m] for the schematic, and ``F_stop`` [N], the stop's force on the inner section.
"""
import sympy as sp

from harness.case import Case, InputError, SweepDefaults
from harness.laws import Linear
from harness.model import Model
from harness.spatial import GROUND, rot_y, rot_z


class TelescopingArm(Case):
    name = "telescoping-arm"
    description = "a telescoping arm on a yawing base, its inner section against an end stop (user model)"
    params = {"h": 1.2, "m_base": 150.0, "r_base": 0.4, "L1": 2.0, "m1": 40.0, "L2": 1.8,
              "m2": 25.0, "b": 0.9, "m_t0": 15.0, "mu": 1.5, "k_theta": 3000.0, "theta_n": 0.8,
              "s_min": 0.3, "c_stop": 2.0e5, "d_stop": 300.0, "phi0": 0.0, "theta0": 0.6,
              "s0": 0.6, "phi_dot0": 1.2, "theta_dot0": 0.0, "s_dot0": -0.4, "t_end": 3.0}
    param_info = {
        "h": ("m", "shoulder height"), "m_base": ("kg", "base mass"),
        "r_base": ("m", "base radius (a disc about the yaw axis)"),
        "L1": ("m", "boom length"), "m1": ("kg", "boom mass (a slender rod)"),
        "L2": ("m", "inner section length"), "m2": ("kg", "inner section mass"),
        "b": ("m", "inner section's mass centre from its inner end"),
        "m_t0": ("kg", "tank mass at t = 0"), "mu": ("kg/s", "tank drain rate, m_tank = m_t0 - mu t"),
        "k_theta": ("N m/rad", "shoulder torsion spring"),
        "theta_n": ("rad", "elevation at which the shoulder spring is relaxed"),
        "s_min": ("m", "extension at which the end stop starts to be compressed"),
        "c_stop": ("N/m", "end-stop stiffness (unilateral: acts only in compression)"),
        "d_stop": ("N s/m", "end-stop damping (acts while the stop is in contact)"),
        "phi0": ("rad", "initial yaw"), "theta0": ("rad", "initial elevation"),
        "s0": ("m", "initial extension"), "phi_dot0": ("rad/s", "initial yaw rate"),
        "theta_dot0": ("rad/s", "initial elevation rate"), "s_dot0": ("m/s", "initial extension rate"),
        "t_end": ("s", "end time of the run"),
    }
    state_params = ("phi0", "theta0", "s0", "phi_dot0", "theta_dot0", "s_dot0", "t_end")
    t_end, h = 3.0, 0.001
    sweep = SweepDefaults(solvers=("rk4", "DOP853"), hs=(0.002, 0.001, 0.0005), tols=(1e-6, 1e-8))
    report = dict(title="Telescoping arm against an end stop (user example, spatial)",
                  h_good=0.001, h_bad=0.01, points=("shoulder", "boom_end", "tip"),
                  chains=[["base", "shoulder", "boom", "boom_end"], ["shoulder", "slider", "tip",
                                                                    "tank"]])

    def check_params(self, p):
        for key in ("L1", "m1", "L2", "m2", "m_t0", "c_stop", "m_base", "r_base"):
            if p[key] <= 0:
                raise InputError(f"{self.name}: {key}={p[key]:g} {self.param_unit(key)} must be > 0")

    def build_model(self, p):
        m = Model("telescoping-arm")
        phi, th, s = m.coordinates("phi theta s")
        base = GROUND.frame(rot_z(phi))
        boom = base.frame(rot_y(-th), (0, 0, p["h"]))
        mb, rb = p["m_base"], p["r_base"]
        m.add_body("base", mb, base.point((0, 0, p["h"] / 2)),
                   inertia=(mb * rb**2 / 4, mb * rb**2 / 4, mb * rb**2 / 2), rotation=base.R)
        L1, m1, L2, m2 = p["L1"], p["m1"], p["L2"], p["m2"]
        m.add_body("boom", m1, boom.point((L1 / 2, 0, 0)),
                   inertia=(0.5, m1 * L1**2 / 12, m1 * L1**2 / 12), rotation=boom.R)
        m.add_body("slider", m2, boom.point((s + p["b"], 0, 0)),
                   inertia=(0.2, m2 * L2**2 / 12, m2 * L2**2 / 12), rotation=boom.R)
        m.add_body("tank", Linear(p["m_t0"], -p["mu"]), boom.point((s + L2, 0, 0)))
        m.add_spring("shoulder", th - p["theta_n"], p["k_theta"])
        u = p["s_min"] - s
        m.add_spring("stop", u, p["c_stop"], unilateral=True)
        m.add_damper("stop_d", u, p["d_stop"], gate="stop")
        J = sp.Symbol("J_stop", real=True)            # the stop's contact state, 1 or 0
        s_dot = m.velocities[2]
        m.add_output("F_stop", J * (p["c_stop"] * u - p["d_stop"] * s_dot))
        for name, pt in (("shoulder", boom.origin), ("boom_end", boom.point((L1, 0, 0))),
                         ("tip", boom.point((s + L2, 0, 0)))):
            for axis, value in zip("xyz", pt):
                m.add_output(f"{name}_{axis}", value)
        return m

    def initial_state(self, problem, p):
        return ([p["phi0"], p["theta0"], p["s0"]],
                [p["phi_dot0"], p["theta_dot0"], p["s_dot0"]])
