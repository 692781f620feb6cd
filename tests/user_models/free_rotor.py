"""A free rotor whose inertia changes while it spins (a user model, spatial).

A rigid rotor turns about its mass centre, which is held at ``(0, 0, h)`` [m] by a frictionless
spherical bearing (the centre is fixed, every rotation is free).  Its body axes
``1, 2, 3`` are principal axes; the principal moments change with time, ``I_1 = I1_0 - i_rate t``
(a linear law: material wound off a drum) and ``I_3 = I3_0 (1 + eps sin(nu t))`` (a smooth law:
a mass sliding to and fro in the rotor), ``I_2 = I2_0`` constant [kg m^2].  The mass is ``m``
[kg]; the potential-energy datum is the centre's height, so ``V = 0``.

Coordinates: the Euler angles ``psi, theta, phi`` [rad] of the z-x-z sequence, ``R =
rot_z(psi) rot_x(theta) rot_z(phi)`` (body axes -> ground axes; ground x, y horizontal, z up);
``theta`` is the nutation angle between body axis 3 and ground z (the description is singular at
``theta = 0, pi``: the run stops with status ``gimbal`` when ``sin(theta)`` falls below 0.05).

Mass-flow law ``comoving``: the moving material keeps the rotor's angular velocity, so Euler's
equations hold with the current inertia, ``I w' + w x (I w) = M`` (body axes).  Applied torque
[N m], ground axes: ``(0, T0 sin(nu_T t), T0)`` (``T0 = 0``: torque-free).

Outputs: ``tip_x, tip_y, tip_z`` [m], the point at ``a`` [m] along body axis 3 from the mass centre
(the report's schematic draws it); ``w1, w2, w3`` [rad/s], the body-axes angular velocity.
"""
import sympy as sp

from harness.case import Case, InputError, SweepDefaults
from harness.laws import Constant, Linear, Smooth
from harness.model import Model, t
from harness.spatial import GROUND, rot_x, rot_z


class FreeRotor(Case):
    name = "free-rotor"
    description = "a free rotor with time-varying principal moments and a small torque (user model)"
    params = {"m": 20.0, "h": 1.5, "a": 0.6, "I1_0": 1.2, "i_rate": 0.05, "I2_0": 0.9,
              "I3_0": 0.5, "eps": 0.2, "nu": 3.0, "T0": 0.05, "nu_T": 1.3,
              "psi0": 0.0, "theta0": 1.0, "phi0": 0.3,
              "psi_dot0": 0.5, "theta_dot0": 0.2, "phi_dot0": 4.0, "t_end": 4.0}
    param_info = {
        "m": ("kg", "rotor mass"), "h": ("m", "height of the fixed mass centre"),
        "a": ("m", "distance of the drawn point 'tip' along body axis 3"),
        "I1_0": ("kg m^2", "principal moment about body axis 1 at t = 0"),
        "i_rate": ("kg m^2/s", "rate of loss of I_1, I_1 = I1_0 - i_rate t"),
        "I2_0": ("kg m^2", "principal moment about body axis 2 (constant)"),
        "I3_0": ("kg m^2", "mean principal moment about body axis 3"),
        "eps": ("", "relative amplitude of I_3, I_3 = I3_0 (1 + eps sin(nu t))"),
        "nu": ("rad/s", "circular frequency of I_3"),
        "T0": ("N m", "torque amplitude, torque (0, T0 sin(nu_T t), T0) in ground axes"),
        "nu_T": ("rad/s", "circular frequency of the torque's y component"),
        "psi0": ("rad", "initial precession angle"), "theta0": ("rad", "initial nutation angle"),
        "phi0": ("rad", "initial spin angle"), "psi_dot0": ("rad/s", "initial precession rate"),
        "theta_dot0": ("rad/s", "initial nutation rate"), "phi_dot0": ("rad/s", "initial spin rate"),
        "t_end": ("s", "end time of the run"),
    }
    state_params = ("psi0", "theta0", "phi0", "psi_dot0", "theta_dot0", "phi_dot0", "t_end")
    t_end, h = 4.0, 0.002
    sweep = SweepDefaults(solvers=("rk4", "DOP853"), hs=(0.004, 0.002, 0.001), tols=(1e-6, 1e-8))
    report = dict(title="Free rotor with time-varying inertia (user example, spatial)",
                  h_good=0.002, h_bad=0.02, points=("tip",), chains=[["rotor", "tip"]])

    def check_params(self, p):
        for key in ("I1_0", "I2_0", "I3_0"):
            if p[key] <= 0:
                raise InputError(f"{self.name}: {key}={p[key]:g} {self.param_unit(key)} must be > 0")
        if not 0 <= p["eps"] < 1:
            raise InputError(f"{self.name}: eps={p['eps']:g} must be in [0, 1)")

    def build_model(self, p):
        m = Model("free-rotor", mass_flow="comoving", datum=p["h"])   # V = 0
        psi, th, ph = m.coordinates("psi theta phi")
        R = rot_z(psi) * rot_x(th) * rot_z(ph)
        centre = GROUND.frame(R, (0, 0, p["h"]))
        inertia = (Linear(p["I1_0"], -p["i_rate"]), Constant(p["I2_0"]),
                   Smooth(p["I3_0"] * (1 + p["eps"] * sp.sin(p["nu"] * t)), t))
        rotor = m.add_body("rotor", p["m"], centre.point((0, 0, 0)), inertia=inertia, rotation=R)
        m.add_torque("drive", rotor.name, (0, p["T0"] * sp.sin(p["nu_T"] * t), p["T0"]))
        for axis, value in zip("xyz", centre.point((0, 0, p["a"]))):
            m.add_output(f"tip_{axis}", value)
        # body-axes angular velocity of the z-x-z sequence [rad/s]
        psd, thd, phd = m.velocities
        m.add_output("w1", psd * sp.sin(th) * sp.sin(ph) + thd * sp.cos(ph))
        m.add_output("w2", psd * sp.sin(th) * sp.cos(ph) - thd * sp.sin(ph))
        m.add_output("w3", psd * sp.cos(th) + phd)
        m.stop_when("gimbal", 0.05 - sp.sin(th), status="gimbal", finished=False)
        return m

    def initial_state(self, problem, p):
        return ([p["psi0"], p["theta0"], p["phi0"]],
                [p["psi_dot0"], p["theta_dot0"], p["phi_dot0"]])
