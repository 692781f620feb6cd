"""The spatial model API: what it accepts, what it refuses (one line each), the singular mass
matrix (refused at t = 0, named when a run diverges near one), and Nielsen = Lagrange on a body
with a full, time-varying inertia tensor (both mass-flow laws, and the seeded spatial errors)."""
from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import sympy as sp

from harness import nielsen
from harness.case import Case
from harness.errors import ModelError
from harness.laws import Linear
from harness.model import Model, coordinate_units, t
from harness.simulate import run
from harness.spatial import GROUND, Frame, as_spatial, rot_axis, rot_x, rot_y, rot_z, skew, vee


def _numeric(R, subs):
    return np.array(sp.Matrix(R).xreplace(subs).evalf(), float)


def test_elementary_rotations_are_right_handed_and_compose_in_frames():
    a = 0.3
    # a rotation about z by +a turns the x axis towards y (counter-clockwise seen from +z)
    assert np.allclose(_numeric(rot_z(a), {}) @ [1, 0, 0], [np.cos(a), np.sin(a), 0])
    assert np.allclose(_numeric(rot_x(a), {}) @ [0, 1, 0], [0, np.cos(a), np.sin(a)])
    assert np.allclose(_numeric(rot_y(a), {}) @ [0, 0, 1], [np.sin(a), 0, np.cos(a)])
    for R, axis in ((rot_x(a), (1, 0, 0)), (rot_y(a), (0, 2, 0)), (rot_z(a), (0, 0, 0.5))):
        assert np.allclose(_numeric(rot_axis(axis, a), {}), _numeric(R, {}))
    n = np.array([1.0, -2.0, 0.5])
    Rn = _numeric(rot_axis(tuple(n), a), {})
    assert np.allclose(Rn @ n, n) and np.isclose(np.linalg.det(Rn), 1.0)
    assert vee(skew((1, 2, 3))) == [1, 2, 3]
    base = GROUND.frame(rot_z(a), (0, 0, 2))
    arm = base.frame(rot_y(-a), (1, 0, 0))
    tip = np.array([float(c) for c in arm.point((2, 0, 0))])
    assert np.allclose(tip, [0, 0, 2] + _numeric(rot_z(a), {}) @ ([1, 0, 0] + _numeric(rot_y(-a), {}) @ [2, 0, 0]))
    assert isinstance(arm, Frame) and np.allclose(_numeric(arm.R, {}), _numeric(rot_z(a) * rot_y(-a), {}))


def _spatial(m, name="b", **kw):
    return m.add_body(name, 1.0, (0, 0, m.q[0]), **kw)


@pytest.mark.parametrize("build, message", [
    (lambda m: (_spatial(m), m.add_body("p", 1.0, (m.q[0], 0))),
     r"body 'p' is planar but the model's bodies are spatial: give every body \(x, y, z\)"),
    (lambda m: _spatial(m, rotation=sp.Matrix([[1, 0, 0], [0, 2, 0], [0, 0, 1]])) and m.validate(),
     r"body 'b': rotation is not orthonormal"),
    (lambda m: _spatial(m, rotation=sp.diag(1, 1, -1)) and m.validate(), r"a reflection"),
    (lambda m: _spatial(m, rotation=sp.eye(2)), r"rotation must be a 3x3 matrix"),
    (lambda m: _spatial(m, inertia=sp.Matrix([[1, 0.1, 0], [0, 1, 0], [0, 0, 1]])),
     r"the inertia tensor is not symmetric \(I_xy = 0.1"),
    (lambda m: _spatial(m, inertia=2.0), r"symmetric 3x3 matrix in body axes, 3 principal moments"),
    (lambda m: _spatial(m, angle=m.q[0]), r"a spatial body turns by rotation=R"),
    (lambda m: m.add_body("p", 1.0, (m.coordinates("y")[0], 0), rotation=rot_x(0.1)),
     r"rotation is for spatial bodies"),
    (lambda m: m.add_body("p", 1.0, (m.coordinates("y")[0], 0), inertia=(1, 1, 1)),
     r"a planar body's inertia is one number"),
    (lambda m: m.add_body("p", 1.0, (1, 2, 3, 4)), r"position must be \(y, z\) for a planar or"),
    (lambda m: (_spatial(m), m.add_point_force("f", (0, m.q[0]), (1, 0)), m.validate()),
     r"point force 'f': point and force need 3 components each in a spatial model"),
    (lambda m: (_spatial(m), m.add_torque("tq", "nobody", (0, 0, 1)), m.validate()),
     r"torque 'tq' acts on 'nobody', which is not a body"),
    (lambda m: (_spatial(m), m.add_torque("tq", "b", 1.0), m.validate()),
     r"torque 'tq': 3 component\(s\) in a spatial model, got 1"),
])
def test_bad_spatial_descriptions_are_one_line_model_errors(build, message):
    m = Model("bad")
    m.coordinates("a")
    with pytest.raises(ModelError, match=message) as exc:
        build(m)
    assert "\n" not in str(exc.value)


def test_inertia_forms_and_time_laws_become_laws():
    m = Model("forms")
    a, = m.coordinates("a")
    b = m.add_body("b", Linear(2.0, -0.1), (0, 0, a), inertia=(Linear(1.0, -0.01), 2, 3),
                   rotation=rot_z(a))
    assert [ls.name for ls in m.laws] == ["m_b", "j_b_xx"]
    assert b.inertia == sp.diag(m.laws[1].symbol, 2, 3) and b.spatial and not b.is_particle
    assert m.add_body("p", 1.0, (a, 0, 0)).is_particle
    assert coordinate_units(m) == {"a": "rad"}
    I = sp.Matrix([[1, 0.1, 0], [0.1, 2, 0], [0, 0, 3 + 0.1 * t]])
    assert m.add_body("c", 1.0, (0, a, 0), inertia=I).inertia == I


def _top(flow="paper"):
    m = Model("top", mass_flow=flow)
    psi, th, phi = m.coordinates("psi theta phi")
    mass = m.law("m1", Linear(2.0, -0.1))
    Ixx = m.law("Ixx", Linear(0.3, -0.01))
    R = rot_z(psi) * rot_x(th) * rot_z(phi)
    I = sp.Matrix([[Ixx, 0.01, 0], [0.01, 0.4, 0.02], [0, 0.02, 0.5 + 0.01 * t]])
    m.add_body("top", mass, GROUND.frame(R).point((0.1, 0.2, 0.5)), inertia=I, rotation=R)
    m.add_spring("s", psi, 3.0)
    m.add_torque("drive", "top", (0.1 * sp.sin(t), 0.2, -0.05 * psi))
    return m


def _accelerations(eq, vals):
    M = np.array(eq.M.xreplace(vals).evalf(), float)
    return np.linalg.solve(M, np.array([float(x.xreplace(vals)) for x in eq.r]))


@pytest.mark.parametrize("flow", ["paper", "comoving"])
def test_nielsen_equals_lagrange_on_a_full_time_varying_tensor_and_the_seeded_errors_do_not(flow):
    """Nielsen's body-by-body terms (with the identity d(om_i)/dt - dw/dq_i = om_i x w) against
    Lagrange's form differentiated from T as a whole; the seeded spatial errors differ."""
    m = _top(flow)
    eN, eL = nielsen.derive(m, "nielsen"), nielsen.derive(m, "lagrange")
    S = eN.S
    rng = np.random.default_rng(7)
    for _ in range(3):
        vals = {s: rng.uniform(-1, 1) for s in S.q + S.qd + S.law + S.law_d + S.law_dd + [S.t]}
        aN, aL = _accelerations(eN, vals), _accelerations(eL, vals)
        assert np.linalg.norm(aN - aL) <= 1e-12 * np.linalg.norm(aL)
        qdd = dict(zip(S.qdd, aN))
        zN = float(eN.ZT_rate.xreplace(vals).xreplace(qdd))
        zL = float(eL.ZT_rate.xreplace(vals).xreplace(qdd))
        assert abs(zN - zL) <= 1e-12 * max(1.0, abs(zL))
        for err in nielsen.SPATIAL_ERRORS:
            bad = _accelerations(nielsen.derive(m, spatial_error=err), vals)
            assert np.linalg.norm(bad - aL) > 1e-3 * np.linalg.norm(aL), err


def test_as_spatial_gives_the_planar_equations():
    from cases.pendulum import Pendulum

    planar = Pendulum().build_model(Pendulum().resolve({}))
    eP, eS = nielsen.derive(planar), nielsen.derive(as_spatial(planar))
    vals = {s: 0.37 * (k + 1) for k, s in enumerate(eP.S.q + eP.S.qd + eP.S.laws_all + [t])}
    assert np.allclose(_accelerations(eS, vals), _accelerations(eP, vals), rtol=1e-14, atol=0)


class _Rotor(Case):
    """A free symmetric body in z-x-z Euler angles: singular (gimbal lock) at theta = 0."""

    name = "rotor"
    params = {"theta0": 0.4, "theta_dot0": 0.0}
    t_end, h = 0.5, 0.002

    def build_model(self, p):
        m = Model("rotor", g=0.0)
        psi, th, phi = m.coordinates("psi theta phi")
        R = rot_z(psi) * rot_x(th) * rot_z(phi)
        m.add_body("rotor", 2.0, (0, 0, 0), inertia=(0.05, 0.05, 0.08), rotation=R)
        return m

    def initial_state(self, problem, p):
        return [0.0, p["theta0"], 0.0], [0.5, p["theta_dot0"], 30.0]


def test_gimbal_lock_at_t0_is_refused_naming_the_coordinates_and_writes_nothing(tmp_path):
    with pytest.raises(ModelError, match=r"rotor: the mass matrix is singular at t = 0 s: it does "
                                         r"not determine the coordinates psi, phi \(.*gimbal lock"):
        run(_Rotor(), "rk4", params={"theta0": 0.0})
    assert run(_Rotor(), "rk4").status == "ok"
    f = tmp_path / "rotor.py"
    f.write_text(Path(__file__).read_text())
    p = subprocess.run([sys.executable, "-m", "harness", "run", f"{f}:_Rotor", "--set", "theta0=0",
                        "--out", str(tmp_path / "out")], capture_output=True, text=True,
                       cwd=tmp_path)
    assert p.returncode == 2, p.stderr
    assert p.stderr.count("\n") == 1 and "psi, phi" in p.stderr and "Traceback" not in p.stderr
    assert not (tmp_path / "out").exists()


def test_a_run_that_diverges_near_gimbal_lock_names_the_coordinates():
    r = run(_Rotor(), "rk4", params={"theta0": 1e-3, "theta_dot0": -2.0}, backend="python")
    assert r.status == "diverged"
    assert "nearly singular at t = 0 s: it does not determine the coordinates psi, phi" in r.message
    # a divergence for another reason says nothing about the mass matrix
    from cases.oscillator import Oscillator

    r = run(Oscillator(), "rk4", h=0.5, t_end=400.0, params={"mu": 0.0})
    assert r.status == "diverged" and "mass matrix is" not in r.message


def test_error_estimate_on_a_spatial_body_sees_rk4s_order():
    """``--error-estimate`` on a spatial model: halving h divides RK4's delta_E by about 2^4, and
    the estimate bounds the error against a tight run."""
    from harness.error_estimate import estimate

    est = estimate(_Rotor(), "rk4", h=0.004)
    assert 10.0 < est.delta_E_ratio < 24.0 and est.events_agree
    tight = run(_Rotor(), "DOP853:rtol=1e-12:atol=1e-12", output_dt=0.004)
    err = float(np.max(np.abs(est.run.q - tight.q)))
    assert 0.5 * err <= est.err_est <= 2.0 * err, (err, est.err_est)
