"""A draining bucket that tumbles on a hanger hung from a fixed hook (a user model, spatial).

Ground axes: x, y horizontal, z up [m]; the hook is fixed at ``(0, 0, H)``.  A rigid hanger (a
slender rod of length ``L_h`` and mass ``m_h``) hangs from the hook by a universal joint: first
about the ground x axis by ``alpha``, then about the hanger's own y axis by ``beta`` (``R_h =
rot_x(alpha) rot_y(beta)``, body -> ground; at ``alpha = beta = 0`` the hanger points straight
down).  At its lower end (the ``pivot``) the bucket hangs on trunnions whose axis is the hanger's
x axis; ``gamma`` is the bucket's tilt about it (``R_b = R_h rot_x(gamma)``).  Coordinates
``alpha, beta, gamma`` [rad].

The bucket drains: its mass ``m_b = m0 - mu t`` [kg] and every entry of its inertia tensor about
its mass centre, in bucket axes, ``I(t) = I0 (m_b(t) / m0)`` [kg m^2], a full symmetric tensor with
products of inertia (an off-centre load), each entry its own linear law; its mass centre sits at
``(e_x, e_y, -d(t))`` in bucket axes from the pivot, ``d = d0 + d_rate t`` [m] (the remaining water
settles lower).  Mass-flow law ``paper`` (the water leaves at rest: ``d(m v)/dt = F``, ``d(I w)/dt
+ w x I w = M``).  No friction: only gravity works.

Outputs (for the report's schematic): ``hook_x, hook_y, hook_z`` and ``pivot_x, pivot_y, pivot_z``
[m].
"""
from harness.case import Case, InputError, SweepDefaults
from harness.laws import Linear
from harness.model import Model
from harness.spatial import GROUND, rot_x, rot_y

#: the bucket's inertia tensor at t = 0, about its mass centre in bucket axes [kg m^2]
I0 = ((4.0, 0.3, -0.2), (0.3, 3.5, 0.15), (-0.2, 0.15, 2.5))


class BucketHanger(Case):
    name = "bucket-hanger"
    description = "a draining bucket tumbling on a hanger with a universal joint (user model)"
    params = {"H": 4.0, "L_h": 1.5, "m_h": 10.0, "m0": 120.0, "mu": 8.0, "e_x": 0.08, "e_y": 0.05,
              "d0": 0.45, "d_rate": 0.02, "alpha0": 0.4, "beta0": -0.3, "gamma0": 0.6,
              "alpha_dot0": 0.0, "beta_dot0": 0.5, "gamma_dot0": -1.0, "t_end": 4.0}
    param_info = {
        "H": ("m", "height of the hook"), "L_h": ("m", "hanger length, hook to pivot"),
        "m_h": ("kg", "hanger mass (a slender rod)"), "m0": ("kg", "bucket mass at t = 0"),
        "mu": ("kg/s", "drain rate, m_b = m0 - mu t"),
        "e_x": ("m", "bucket mass centre offset along the trunnion axis"),
        "e_y": ("m", "bucket mass centre offset across the trunnion axis"),
        "d0": ("m", "depth of the bucket's mass centre below the pivot at t = 0"),
        "d_rate": ("m/s", "rate of that depth, d = d0 + d_rate t"),
        "alpha0": ("rad", "initial angle of the hanger about ground x"),
        "beta0": ("rad", "initial angle of the hanger about its own y"),
        "gamma0": ("rad", "initial tilt of the bucket on its trunnions"),
        "alpha_dot0": ("rad/s", "initial rate of alpha"), "beta_dot0": ("rad/s", "initial rate of beta"),
        "gamma_dot0": ("rad/s", "initial rate of gamma"), "t_end": ("s", "end time of the run"),
    }
    state_params = ("alpha0", "beta0", "gamma0", "alpha_dot0", "beta_dot0", "gamma_dot0", "t_end")
    t_end, h = 4.0, 0.005
    sweep = SweepDefaults(solvers=("rk4", "DOP853"), hs=(0.01, 0.005, 0.0025), tols=(1e-6, 1e-8))
    report = dict(title="Draining bucket on a hanger (user example, spatial)", h_good=0.005,
                  h_bad=0.05, points=("hook", "pivot"),
                  chains=[["hook", "hanger", "pivot", "bucket"]])

    def check_params(self, p):
        for key in ("L_h", "m_h", "m0", "d0"):
            if p[key] <= 0:
                raise InputError(f"{self.name}: {key}={p[key]:g} {self.param_unit(key)} must be > 0")

    def build_model(self, p):
        m = Model("bucket-hanger", mass_flow="paper")
        al, be, ga = m.coordinates("alpha beta gamma")
        hook = GROUND.frame(None, (0, 0, p["H"]))
        hanger = hook.frame(rot_x(al) * rot_y(be))
        bucket = hanger.frame(rot_x(ga), (0, 0, -p["L_h"]))
        L, mh = p["L_h"], p["m_h"]
        m.add_body("hanger", mh, hanger.point((0, 0, -L / 2)),
                   inertia=(mh * L**2 / 12, mh * L**2 / 12, 0.02), rotation=hanger.R)
        scale = -p["mu"] / p["m0"]
        inertia = [[Linear(I0[i][j], I0[i][j] * scale) for j in range(3)] for i in range(3)]
        d = m.law("d_bucket", Linear(p["d0"], p["d_rate"]))
        m.add_body("bucket", Linear(p["m0"], -p["mu"]), bucket.point((p["e_x"], p["e_y"], -d)),
                   inertia=inertia, rotation=bucket.R)
        for name, pt in (("hook", hook.origin), ("pivot", bucket.origin)):
            for axis, value in zip("xyz", pt):
                m.add_output(f"{name}_{axis}", value)
        return m

    def initial_state(self, problem, p):
        return ([p["alpha0"], p["beta0"], p["gamma0"]],
                [p["alpha_dot0"], p["beta_dot0"], p["gamma_dot0"]])
