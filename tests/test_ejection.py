"""The Ejection mass-flow law (mass that leaves with a velocity relative to the body): closed forms
(Tsiolkovsky's sled, the vertical and inclined rocket with gravity, a disc spun down by mass thrown
off its rim), an independent derivation with sympy.physics.mechanics KanesMethod (thrust as loads),
its relation to ``comoving``, the oracle judging under the law and flagging the wrong one, the code
cache key, both backends, and bad input."""
from __future__ import annotations

import math
import subprocess
import sys

import numpy as np
import pandas as pd
import pytest
import sympy as sp

from harness import nielsen
from harness.cache import model_key_text
from harness.case import Case, get_case
from harness.errors import ModelError
from harness.laws import Linear
from harness.model import Ejection, Model
from harness.simulate import run
from harness.spatial import GROUND, rot_z, rot_x

TIGHT = "DOP853:rtol=1e-12:atol=1e-12"


def _rel(a, b):
    return float(np.max(np.abs(np.asarray(a) - b)) / np.max(np.abs(b)))


class Sled(Case):
    """Tsiolkovsky's sled: a frictionless horizontal track, m = m0 - mu t, exhaust c backwards."""

    name = "sled"
    params = {"m0": 10.0, "mu": 1.0, "c": 50.0, "v0": 2.0}
    t_end, h = 5.0, 0.01

    def build_model(self, p):
        m = Model("sled")
        y, = m.coordinates("y")
        m.add_body("sled", Linear(p["m0"], -p["mu"]), (y, 0.0), mass_flow=Ejection((-p["c"], 0.0)))
        return m

    def initial_state(self, problem, p):
        return [0.0], [p["v0"]]


def test_tsiolkovsky_sled_to_round_off():
    p = Sled().resolve({})
    r = run(Sled(), TIGHT)
    m = p["m0"] - p["mu"] * r.t
    v = p["v0"] + p["c"] * np.log(p["m0"] / m)
    y = p["v0"] * r.t + p["c"] * (r.t - m / p["mu"] * np.log(p["m0"] / m))
    assert _rel(r.qd[:, 0], v) < 1e-9 and _rel(r.q[:, 0], y) < 1e-9
    assert r.delta_E <= 1e-10
    # the paper's law on the same sled: no thrust, d(m v)/dt = 0, so m v stays m0 v0
    class PaperSled(Sled):
        def build_model(self, p):
            m = super().build_model(p)
            m.bodies[0].mass_flow = "paper"
            return m
    rp = run(PaperSled(), TIGHT)
    mp = p["m0"] - p["mu"] * rp.t
    assert _rel(rp.qd[:, 0] * mp, p["m0"] * p["v0"] * np.ones_like(mp)) < 1e-9
    assert rp.qd[-1, 0] < 0.5 * r.qd[-1, 0]


@pytest.mark.parametrize("incline", [0.0, 25.0])
def test_rocket_with_gravity_matches_tsiolkovsky_through_burn_out(incline):
    case = get_case("rocket")
    p = case.resolve({"incline": incline})
    r = run(case, TIGHT, params={"incline": incline})
    q, qd = case.exact(p)(r.t)
    assert r.status == "ok" and _rel(r.q, q) < 1e-9 and _rel(r.qd, qd) < 1e-9
    assert r.delta_E <= 1e-10
    vb = p["v0"] + p["c"] * math.log(p["m0"] / p["m_dry"])   # the burn-out speed along the axis
    k = np.searchsorted(r.t, p["t_burn"])
    ez = math.cos(math.radians(incline))
    assert abs(r.qd[k, 1] - (vb * ez - 9.81 * r.t[k])) < 0.05 * vb  # (a step past burn-out)


class SpunDisc(Case):
    """A disc on a fixed axle losing mass from its rim, thrown off tangentially at u relative to the
    rim.  Rim shedding: I = I0 + (m - m0) R^2.  Angular momentum: I w' = m' R u, so
    w = w0 + (u / R) ln(I / I0)."""

    name = "spun-disc"
    params = {"m0": 4.0, "mu": 0.5, "R": 0.5, "u": 2.0, "w0": 10.0, "spatial": 0}
    t_end, h = 3.0, 0.01

    def build_model(self, p):
        m = Model("spun-disc", g=0.0)
        th, = m.coordinates("theta")
        mass = m.law("m_disc", Linear(p["m0"], -p["mu"]))
        I0 = 0.5 * p["m0"] * p["R"] ** 2
        inertia = I0 + (mass - p["m0"]) * p["R"] ** 2
        if p["spatial"]:
            # spinning about z; the nozzle at body point (R, 0, 0), throwing along body +y
            # (the direction of the rim's motion)
            m.add_body("disc", mass, (0, 0, 0), inertia=(inertia / 2, inertia / 2, inertia),
                       rotation=rot_z(th), mass_flow=Ejection((0, p["u"], 0), (p["R"], 0, 0)))
        else:
            # spinning about x; the nozzle at body point (y, z) = (R, 0), rim moving along +z
            m.add_body("disc", mass, (0, 0), inertia=inertia, angle=th,
                       mass_flow=Ejection((0, p["u"]), (p["R"], 0)))
        return m

    def initial_state(self, problem, p):
        return [0.0], [p["w0"]]


@pytest.mark.parametrize("spatial", [0, 1])
def test_disc_spun_down_by_mass_thrown_off_its_rim(spatial):
    p = SpunDisc().resolve({"spatial": spatial})
    r = run(SpunDisc(), TIGHT, params={"spatial": spatial})
    m = p["m0"] - p["mu"] * r.t
    I0 = 0.5 * p["m0"] * p["R"] ** 2
    I = I0 + (m - p["m0"]) * p["R"] ** 2
    w = p["w0"] + p["u"] / p["R"] * np.log(I / I0)
    assert _rel(r.qd[:, 0], w) < 1e-9 and r.delta_E <= 1e-10
    # the same disc under comoving keeps its spin: I w' = 0 (the jet's moment is what slows it)
    class Plain(SpunDisc):
        def build_model(self, p):
            m = super().build_model(p)
            m.bodies[0].mass_flow = "comoving"
            return m
    rc = run(Plain(), TIGHT, params={"spatial": spatial})
    assert np.allclose(rc.qd[:, 0], p["w0"], rtol=1e-10, atol=0)


def _accelerations(model, vals):
    eq = nielsen.derive(model)
    M = np.array(eq.M.xreplace(vals).evalf(), float)
    return np.linalg.solve(M, np.array([float(x.xreplace(vals)) for x in eq.r])), eq.S


def _states(S, seed):
    rng = np.random.default_rng(seed)
    return {s: rng.uniform(-1, 1) for s in S.q + S.qd + S.law + S.law_d + S.law_dd + [S.t]}


def _swinging_top(flow, inertia_rate=False):
    m = Model("top", mass_flow=flow)
    psi, th, phi, x = m.coordinates("psi theta phi x")
    mass = m.law("m1", Linear(3.0, -0.2))
    I3 = m.law("I3", Linear(0.5, -0.05)) if inertia_rate else 0.5
    R = rot_z(psi) * rot_x(th) * rot_z(phi)
    c = GROUND.frame(R, (x, 0, 1)).point((0.1, 0, 0.4))
    m.add_body("top", mass, c, inertia=(0.3, 0.35, I3), rotation=R)
    m.add_spring("s", x, 20.0)
    return m


def test_ejection_with_zero_velocity_equals_comoving_where_the_readings_agree():
    """Planar particle and spatial body of constant inertia: Ejection(0) = comoving to round-off.
    With an inertia that changes although the mass leaves at the mass centre, the two readings
    differ by exactly (dI/dt) w (the rotation Ejection takes from the paper's law)."""
    from cases.pendulum import Pendulum

    pend = Pendulum().build_model(Pendulum().resolve({}))
    vals = _states(nielsen.make_symbols(pend), 1)
    pend.mass_flow = "comoving"
    a_c, _ = _accelerations(pend, vals)
    pend.mass_flow = Ejection((0, 0))
    a_e, _ = _accelerations(pend, vals)
    assert np.linalg.norm(a_e - a_c) <= 1e-14 * np.linalg.norm(a_c)
    for rate in (False, True):
        vals = _states(nielsen.make_symbols(_swinging_top("comoving", rate)), 2)
        a_c, _ = _accelerations(_swinging_top("comoving", rate), vals)
        a_e, _ = _accelerations(_swinging_top(Ejection((0, 0, 0)), rate), vals)
        if not rate:
            assert np.linalg.norm(a_e - a_c) <= 1e-13 * np.linalg.norm(a_c)
        else:
            assert np.linalg.norm(a_e - a_c) > 1e-4 * np.linalg.norm(a_c)
            # translation as comoving, rotation as paper: the comoving flow force of the
            # translation only, f = m' (dr/dq)^T v, gives Ejection(0)
            model = _swinging_top("paper", rate)
            S = nielsen.make_symbols(model)
            b = model.bodies[0]
            v = [nielsen.total_derivative(c, S) for c in b.position]
            md = nielsen.total_derivative(b.mass, S)
            f = [md * sum(sp.diff(c, q) * vc for c, vc in zip(b.position, v)) for q in S.q]
            model.add_generalized_force(f)
            a_t, _ = _accelerations(model, vals)
            assert np.linalg.norm(a_e - a_t) <= 1e-13 * np.linalg.norm(a_t)


def _kane_free_body(u, p_off):
    """A free rigid body (x, y, z; z-x-z angles) with m(t), I(t) and the thrust of mass leaving at
    body point ``p_off`` with body-axes velocity ``u``, written as loads in KanesMethod."""
    import sympy.physics.mechanics as me

    tt = me.dynamicsymbols._t
    qs = me.dynamicsymbols("x y z psi theta phi")
    us = me.dynamicsymbols("ux uy uz upsi utheta uphi")
    N = me.ReferenceFrame("N")
    B = N.orientnew("B", "Body", qs[3:], "ZXZ")
    O = me.Point("O")
    O.set_vel(N, 0)
    C = O.locatenew("C", qs[0] * N.x + qs[1] * N.y + qs[2] * N.z)
    C.set_vel(N, C.pos_from(O).dt(N))
    mass = 3.0 - 0.2 * tt
    Ib = [0.3 - 0.01 * tt, 0.35, 0.5 - 0.03 * tt]
    body = me.RigidBody("b", C, B, mass, (me.inertia(B, *Ib, ixy=0.02 + 0.001 * tt), C))
    md = sp.diff(mass, tt)
    pv = p_off[0] * B.x + p_off[1] * B.y + p_off[2] * B.z
    uv = u[0] * B.x + u[1] * B.y + u[2] * B.z
    w = B.ang_vel_in(N)
    rel = uv + w.cross(pv)
    loads = [(C, -mass * 9.81 * N.z + md * (C.vel(N) + rel)), (B, md * pv.cross(rel))]
    kde = [qd - ui for qd, ui in zip([sp.diff(q, tt) for q in qs], us)]
    km = me.KanesMethod(N, q_ind=qs, u_ind=us, kd_eqs=kde)
    fr, frstar = km.kanes_equations([body], loads)
    return qs, us, km.mass_matrix, km.forcing, tt


def test_ejection_equals_kane_with_the_thrust_as_loads():
    """Independent: KanesMethod with m(t), I(t) inside the rigid body (which forms d(m v)/dt and
    d(I w)/dt: the paper's law) and the crossing mass's momentum m' w and its moment
    m' p x (u + w x p) as loads; accelerations at random states to 1e-12."""
    u_num, p_num = (1.5, -40.0, 3.0), (0.1, -0.2, -0.6)
    qs, us, MM, FF, tt = _kane_free_body(u_num, p_num)

    m = Model("free", mass_flow=Ejection(u_num, p_num))
    x, y, z, psi, th, phi = m.coordinates("x y z psi theta phi")
    from harness.model import t as th_t
    R = rot_z(psi) * rot_x(th) * rot_z(phi)
    I = sp.Matrix([[0.3 - 0.01 * th_t, 0.02 + 0.001 * th_t, 0], [0.02 + 0.001 * th_t, 0.35, 0],
                   [0, 0, 0.5 - 0.03 * th_t]])
    m.add_body("b", 3.0 - 0.2 * th_t, (x, y, z), inertia=I, rotation=R)
    eq = nielsen.derive(m)
    S = eq.S
    rng = np.random.default_rng(5)
    for _ in range(3):
        qv, uv, tv = rng.uniform(-1, 1, 6), rng.uniform(-1, 1, 6), rng.uniform(0, 2)
        qv[4] = 0.4 + 0.5 * rng.random()  # away from gimbal lock
        sub_k = {**dict(zip(qs, qv)), **dict(zip(us, uv)), tt: tv}
        Mk = np.array(MM.xreplace(sub_k).evalf(), float)
        ak = np.linalg.solve(Mk, np.array(FF.xreplace(sub_k).evalf(), float).ravel())
        sub_h = {**dict(zip(S.q, qv)), **dict(zip(S.qd, uv)), S.t: tv}
        Mh = np.array(eq.M.xreplace(sub_h).evalf(), float)
        ah = np.linalg.solve(Mh, np.array([float(e.xreplace(sub_h)) for e in eq.r]))
        assert np.linalg.norm(ah - ak) <= 1e-12 * np.linalg.norm(ak), (ah, ak)
    # the seeded twin: the jet's moment left out of the loads is far off
    qs2, us2, MM2, FF2, tt2 = _kane_free_body(u_num, (0, 0, 0))
    sub_k = {**dict(zip(qs2, qv)), **dict(zip(us2, uv)), tt2: tv}
    a2 = np.linalg.solve(np.array(MM2.xreplace(sub_k).evalf(), float),
                         np.array(FF2.xreplace(sub_k).evalf(), float).ravel())
    assert np.linalg.norm(ah - a2) > 1e-3 * np.linalg.norm(ah)


def test_the_oracle_passes_the_closed_form_under_its_law_and_flags_paper(tmp_path):
    case = get_case("rocket")
    p = case.resolve({})
    t = np.linspace(0.0, 6.0, 6001)
    q, qd = case.exact(p)(t)
    f = tmp_path / "rocket.csv"
    pd.DataFrame({"t": t, "y": q[:, 0], "z": q[:, 1], "y_dot": qd[:, 0], "z_dot": qd[:, 1]}
                 ).to_csv(f, index=False, float_format="%.17g")
    from harness.trajectory_check import check

    own = check(str(f), "rocket", max_delta_E=1e-6)
    wrong = check(str(f), "rocket", params={"flow": "paper"}, max_delta_E=1e-6)
    assert own.passed and own.delta_E < 1e-8, own.summary_line()
    assert not wrong.passed and wrong.delta_E > 1e3 * own.delta_E, wrong.summary_line()
    cli = subprocess.run([sys.executable, "-m", "harness", "check", str(f), "--case", "rocket",
                          "--set", "flow=paper", "--max-delta-E", "1e-6", "--out", str(tmp_path / "c")],
                         capture_output=True, text=True)
    assert cli.returncode == 1 and "delta_E" in cli.stdout, cli.stdout + cli.stderr


def test_cache_key_follows_the_law_and_refuses_a_law_without_a_text():
    def model(flow):
        m = Model("k")
        y, = m.coordinates("y")
        m.add_body("b", Linear(2.0, -0.1), (y, 0.0), mass_flow=flow)
        return m

    k1, k2 = model_key_text(model(Ejection((-3.0, 0.0)))), model_key_text(model(Ejection((-3.0, 0.0))))
    assert k1 == k2 and k1 != model_key_text(model(Ejection((-4.0, 0.0))))
    assert k1 != model_key_text(model(Ejection((-3.0, 0.0), (0.0, 0.1))))
    assert model_key_text(model("comoving")) != k1

    class Nozzle(Ejection):  # a user's law: its text is not known to be canonical
        pass
    assert model_key_text(model(Nozzle((-3.0, 0.0)))) is None


def test_both_backends_are_bit_identical_on_the_rocket():
    case = get_case("rocket")
    a = run(case, "rk4", backend="python", params={"incline": 25.0})
    b = run(case, "rk4", backend="numba", params={"incline": 25.0})
    assert np.array_equal(a.q, b.q) and np.array_equal(a.qd, b.qd)
    assert a.delta_E == b.delta_E


@pytest.mark.parametrize("build, message", [
    (lambda m: m.add_body("b", 1.0, (m.q[0], 0), mass_flow=Ejection((1, 2, 3))),
     r"body 'b': Ejection velocity and point need 2 components \(\(y, z\), body axes\), got 3"),
    (lambda m: Ejection((1, 2), (0, 0, 0)), r"Ejection: velocity \(and point\) need 2 components"),
    (lambda m: m.add_body("b", 1.0, (m.q[0], 0), mass_flow="jet"),
     r"body 'b': mass_flow must be one of paper, comoving or a harness.model.Ejection"),
    (lambda m: (m.add_body("b", 1.0, (m.q[0], 0), mass_flow=Ejection((sp.Symbol("w"), 0))),
                m.validate()), r"body 'b': Ejection uses unknown symbols \['w'\]"),
])
def test_bad_ejection_input_is_one_line(build, message):
    m = Model("bad")
    m.coordinates("y")
    with pytest.raises(ModelError, match=message) as exc:
        build(m)
    assert "\n" not in str(exc.value)
