"""MJCF files as cases and MuJoCo runs judged by the oracle (``harness.engines``).

The independent reference is MuJoCo itself: its compiler reads the file, its own RK4 integrates
it.  ``examples/chain.xml``: a spatial hinge/slide/hinge chain with oblique axes, offset mass
centres, full inertia tensors, damping, stiffness with a spring reference, armature, a keyframe.
"""
from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from harness.engines.mujoco_run import mujoco_trajectory, write_csv
from harness.simulate import run

CHAIN = str(Path(__file__).resolve().parent.parent / "examples" / "chain.xml")


def _harness(path=CHAIN, **kw):
    return run(path, "DOP853:rtol=1e-13:atol=1e-13", output_dt=0.01, **kw)


def _max_dq(r, mj, h):
    idx = np.round(r.t / h).astype(int)
    return max(np.max(np.abs(mj[n][idx] - r.q[:, i])) for i, n in enumerate(r.names))


def test_harness_run_equals_mujoco_rk4():
    """``harness run chain.xml`` (DOP853, rtol 1e-13) against MuJoCo's own RK4: q to 1e-7 at
    h = 1e-4 (measured 2.1e-13; 1.2e-11 at h = 1e-3, RK4's h^4)."""
    r = _harness()
    assert r.names == ["swing", "slide", "tilt"] and r.status == "ok"
    assert _max_dq(r, mujoco_trajectory(CHAIN, "RK4", 1e-4, 2.0), 1e-4) < 1e-7


def _heavier(tmp_path, factor=1.05):
    text = Path(CHAIN).read_text().replace('mass="2.0"', f'mass="{2.0 * factor:g}"')
    p = tmp_path / "chain_heavier.xml"
    p.write_text(text)
    return str(p)


def test_twin_a_heavier_link_moves_otherwise(tmp_path):
    """Seeded: the file with link1 5 % heavier, run by the harness, is 1e-3 away from MuJoCo's
    run of the original (the comparison above can fail)."""
    r = _harness(_heavier(tmp_path))
    assert _max_dq(r, mujoco_trajectory(CHAIN, "RK4", 1e-4, 2.0), 1e-4) > 1e-3


def _check(csv, case, tmp_path, *extra):
    return subprocess.run([sys.executable, "-m", "harness", "check", str(csv), "--case", case,
                           "--out", str(tmp_path / "checks"), *extra], capture_output=True,
                          text=True, cwd=tmp_path)


def _delta_E(out: str) -> float:
    return float(out.split("delta_E=")[1].split()[0])


def test_check_of_mujoco_rk4_falls_at_order_4(tmp_path):
    """``harness check`` of MuJoCo's RK4 exports at h = 4, 2, 1 ms: delta_E falls at order 4
    (measured 1.97e-10, 1.27e-11, 8.0e-13: 3.96, 3.98); against the file with link1 5 % heavier
    the finest export exits 1 at --max-delta-E 1e-8 (and 0 against the right file)."""
    dE = []
    for h in (4e-3, 2e-3, 1e-3):
        csv = tmp_path / f"mj_{h:g}.csv"
        write_csv(mujoco_trajectory(CHAIN, "RK4", h, 2.0), str(csv))
        res = _check(csv, CHAIN, tmp_path, "--max-delta-E", "1e-8")
        assert res.returncode == 0, res.stdout + res.stderr
        dE.append(_delta_E(res.stdout))
    orders = np.log2(np.array(dE[:-1]) / np.array(dE[1:]))
    assert np.all(np.abs(orders - 4) < 0.3), (dE, orders)
    bad = _check(csv, _heavier(tmp_path), tmp_path, "--max-delta-E", "1e-8")
    assert bad.returncode == 1, bad.stdout + bad.stderr
    assert _delta_E(bad.stdout) > 1e-4


@pytest.mark.parametrize("text,says", [
    ("<mujoco><worldbody><body><joint type='hinge'/><geom size='.1'/></body></worldbod></mujoco>",
     "MuJoCo cannot compile it"),
    ("<mujoco><worldbody><body name='b'><joint name='j' type='hinge'/><geom size='.1' "
     "contype='0' conaffinity='0'/></body></worldbody><actuator><motor joint='j'/></actuator>"
     "</mujoco>", "1 actuators"),
    ("<mujoco><worldbody><geom type='plane' size='1 1 .1'/><body name='b' pos='0 0 1'>"
     "<joint name='h' type='hinge'/><geom size='.1'/></body></worldbody></mujoco>",
     "enabled contacts"),
    ("<mujoco><worldbody><body name='b'><joint name='j' type='hinge' range='-1 1' limited='true'/>"
     "<geom size='.1'/></body></worldbody></mujoco>", "joint limits (j)"),
])
def test_bad_files_exit_2_with_one_line(tmp_path, text, says):
    """A malformed file, an actuator, enabled contacts, a joint limit: exit 2, one line naming it,
    nothing written."""
    f = tmp_path / "bad.xml"
    f.write_text(text)
    res = subprocess.run([sys.executable, "-m", "harness", "run", str(f), "--out",
                          str(tmp_path / "out")], capture_output=True, text=True, cwd=tmp_path)
    assert res.returncode == 2
    lines = res.stderr.strip().splitlines()
    assert len(lines) == 1 and says in lines[0], res.stderr
    assert not (tmp_path / "out").exists()


def test_set_overrides_a_joint_and_the_keyframe_is_the_start():
    """The first keyframe is the initial state; ``--set tilt=0.2`` overrides one joint's value."""
    r = run(CHAIN, "rk4", h=1e-3, t_end=0.01)
    np.testing.assert_allclose(r.q[0], [0.4, 0.1, -0.6])
    np.testing.assert_allclose(r.qd[0], [0.5, -0.2, 1.0])
    r2 = run(CHAIN, "rk4", h=1e-3, t_end=0.01, params={"tilt": 0.2})
    assert r2.q[0, 2] == 0.2


def test_mujoco_mass_rewrite_solves_the_comoving_law():
    """MuJoCo's workaround for variable mass (``body_mass``/``body_inertia`` rewritten before each
    step, examples/mujoco_variable_mass.py) judged under both laws: it solves ``comoving``, first
    order in h with the mass of the step's start (delta_E 1.20e-5, 6.0e-6, 3.0e-6 at 4, 2, 1 ms)
    and second order with the midpoint's (4.9e-8, 1.2e-8, 3.0e-9); under ``paper`` delta_E stays at
    7.1e-3 whatever the step (the oracle says which equations the engine solves)."""
    from harness.trajectory_check import check

    sys.path.insert(0, str(Path(__file__).parent.parent / "examples"))
    import mujoco_variable_mass as vm

    case = vm.DrainingChain()
    for where, order in (("start", 1), ("mid", 2)):
        dE = {law: [] for law in ("comoving", "paper")}
        for h in (4e-3, 2e-3, 1e-3):
            cols = vm.run_mujoco(h, where)
            for law in dE:
                dE[law].append(check(cols, case, params={"mass_flow": law}).delta_E)
        orders = np.log2(np.array(dE["comoving"][:-1]) / np.array(dE["comoving"][1:]))
        assert np.all(np.abs(orders - order) < 0.15), (where, dE)
        assert min(dE["paper"]) > 1e-3 and min(dE["paper"]) > 100 * max(dE["comoving"])


TUMBLER = str(Path(__file__).resolve().parent.parent / "examples" / "tumbler.xml")


def test_ball_and_free_joints_equal_mujoco_rk4():
    """examples/tumbler.xml: a ball-joint pendulum with a hinged flap and a free tumbling body (full
    tensors, offset centres), each ball/free rotation as three angles: the harness's run against
    MuJoCo's RK4 at h = 1e-4 to 1e-7 (measured 1.6e-12)."""
    r = run(TUMBLER, "DOP853:rtol=1e-13:atol=1e-13", output_dt=0.01)
    assert r.names[:4] == ["pivot_rz", "pivot_ry", "pivot_rx", "hinge"] and r.status == "ok"
    assert _max_dq(r, mujoco_trajectory(TUMBLER, "RK4", 1e-4, 2.0), 1e-4) < 1e-7


def test_check_of_ball_joint_exports_and_a_wrong_rate_conversion(tmp_path, monkeypatch):
    """``check`` of MuJoCo's RK4 exports of the tumbler: delta_E falls at order 4 (measured 3.9-4.0);
    seeded: an export that takes a ball's angular velocity (body axes) for the angles' rates is
    flagged (delta_E > 1e-3)."""
    from harness.engines import mjcf
    from harness.trajectory_check import check

    dE = [check(mujoco_trajectory(TUMBLER, "RK4", h, 1.0), TUMBLER).delta_E
          for h in (4e-3, 2e-3, 1e-3)]
    orders = np.log2(np.array(dE[:-1]) / np.array(dE[1:]))
    assert np.all(np.abs(orders - 4) < 0.3), dE
    monkeypatch.setattr(mjcf, "zyx_rates", lambda angles, w: tuple(float(x) for x in w))
    assert check(mujoco_trajectory(TUMBLER, "RK4", 1e-3, 1.0), TUMBLER).delta_E > 1e-3


def test_ball_joint_near_its_singularity_is_refused(tmp_path):
    """A keyframe with the ball turned 89 deg about y: exit 2, one line naming the joint."""
    text = ("<mujoco><option><flag contact='disable'/></option><worldbody><body name='b'>"
            "<joint name='pivot' type='ball'/><inertial pos='0 0 -1' mass='1' diaginertia='.1 .1 .1'/>"
            "</body></worldbody><keyframe><key qpos='0.7133 0 0.7009 0'/></keyframe></mujoco>")
    f = tmp_path / "singular.xml"
    f.write_text(text)
    res = subprocess.run([sys.executable, "-m", "harness", "run", str(f)], capture_output=True,
                         text=True, cwd=tmp_path)
    assert res.returncode == 2
    assert len(res.stderr.strip().splitlines()) == 1 and "pivot" in res.stderr, res.stderr


def test_a_urdf_file_equals_mujoco_rk4():
    """examples/two_link.urdf (MuJoCo reads URDF too): the harness's run against MuJoCo's RK4 at
    h = 1e-4 to 1e-7 (offset, rotated inertial frames, a skew joint axis; measured 4.2e-13)."""
    urdf = str(Path(CHAIN).parent / "two_link.urdf")
    r = run(urdf, "DOP853:rtol=1e-13:atol=1e-13", output_dt=0.01, params={"shoulder": 0.5})
    assert r.names == ["shoulder", "elbow"]
    mj = mujoco_trajectory(urdf, "RK4", 1e-4, 2.0, qpos=[0.5, 0.0])
    assert _max_dq(r, mj, 1e-4) < 1e-7


def test_gate_takes_a_model_file_relative_to_its_config(tmp_path):
    """A gate config naming ``case = "chain.xml"`` beside it, run from another folder: the file
    is found beside the config and the threshold is judged (measured delta_E 4.5e-13 at 1 ms)."""
    sub = tmp_path / "ci"
    sub.mkdir()
    (sub / "chain.xml").write_text(Path(CHAIN).read_text())
    (sub / "gate.toml").write_text('[[tool.harness.gate.check]]\ncase = "chain.xml"\n'
                                   'solver = "rk4"\nh = 0.001\ndelta_E_max = 2e-12\n')
    res = subprocess.run([sys.executable, "-m", "harness", "gate", "--config", "ci/gate.toml"],
                         capture_output=True, text=True, cwd=tmp_path)
    assert res.returncode == 0 and "gate passed: 1 thresholds" in res.stdout, res.stdout + res.stderr


def test_ignore_leaves_a_part_out_and_the_summary_says_so(tmp_path):
    """A file with an actuator: refused (exit 2) unless ``--set ignore=actuators``, which runs it
    with the actuator left out and a warning in the summary; a part that cannot be left out is
    refused by name."""
    f = tmp_path / "act.xml"
    f.write_text("<mujoco><worldbody><body name='b'><joint name='j' type='hinge' axis='1 0 0'/>"
                 "<geom size='.1' pos='0 0 -1' contype='0' conaffinity='0'/></body></worldbody>"
                 "<actuator><motor joint='j'/></actuator></mujoco>")
    r = run(str(f), "rk4", h=1e-3, t_end=0.1, params={"ignore": "actuators", "j": 0.3})
    assert any("left out of the equations (ignore=actuators): 1 actuators" in w for w in r.warnings)
    res = subprocess.run([sys.executable, "-m", "harness", "run", str(f), "--set", "ignore=plugins"],
                         capture_output=True, text=True, cwd=tmp_path)
    assert res.returncode == 2 and "the parts that can be left out are" in res.stderr
