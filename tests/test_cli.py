"""The command line: outputs of `run`, and bad input as one line, exit 2, nothing written."""
import json
import os
import subprocess
import sys

import pandas as pd
import pytest

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))


def cli(*args, cwd=None):
    return subprocess.run([sys.executable, "-m", "harness", *args], capture_output=True, text=True,
                          cwd=cwd or ROOT, timeout=120)


def test_run_writes_trajectory_summary_and_events(tmp_path):
    out = tmp_path / "o"
    p = cli("run", "pendulum", "--solver", "rk4", "--h", "0.01", "--output-dt", "0.1", "--out", str(out))
    assert p.returncode == 0, p.stderr
    assert "delta_E=" in p.stdout
    traj = pd.read_csv(out / "trajectory.csv")
    for col in ("t", "theta", "theta_dot", "T", "V", "E", "Z_T", "Z", "C"):
        assert col in traj.columns
    assert traj["t"].iloc[1] == pytest.approx(0.1)
    s = json.loads((out / "summary.json").read_text())
    for key in ("case", "solver", "settings", "t_end", "status", "message", "delta_E", "max_abs_C",
                "max_scale", "n_steps", "n_rejected", "n_rhs", "n_jac", "n_events", "wall_s", "versions"):
        assert key in s
    assert s["status"] == "ok" and s["n_steps"] == 1000 and s["n_rhs"] == 4000
    assert (out / "events.csv").exists()


def test_cases_and_solvers_listing():
    assert "oscillator" in cli("cases").stdout
    out = cli("solvers").stdout
    for name in ("rk4", "DOP853", "Radau", "BDF", "LSODA", "RK45", "RK23"):
        assert name in out


def test_solvers_listing_says_what_each_setting_means():
    """Every setting of every solver has its line: ``key=default``, its meaning (``Param.doc``, none
    empty) and, for a tolerance, the flag that sets it."""
    from solvers import load_all, registry

    load_all()
    lines = cli("solvers").stdout.splitlines()
    for cls in registry.values():
        for key, par in cls.params.items():
            assert par.doc, (cls.name, key)
            assert any(ln.split()[:1] == [f"{key}={par.default}"] and par.doc in ln for ln in lines), \
                (cls.name, key)
    assert any(ln.split()[:1] == ["eps=0.001"] and "--rtol" in ln for ln in lines)


@pytest.mark.parametrize("args,needle", [
    (["run", "nope"], "valid: "),
    (["run", "oscillator", "--solver", "foo"], "valid: "),
    (["run", "oscillator", "--h", "0"], "--h"),
    (["run", "oscillator", "--h", "-0.01"], "--h"),
    (["run", "oscillator", "--t-end", "0"], "--t-end"),
    (["run", "oscillator", "--set", "k=nan"], "finite"),
    (["run", "oscillator", "--set", "k=inf"], "finite"),
    (["run", "oscillator", "--set", "mu=0.2", "--t-end", "10"], "t = 5 s"),
    (["run", "oscillator", "--set", "nope=1"], "valid: "),
    (["run", "oscillator", "--solver", "DOP853:rtol=-1"], "rtol"),
    (["run", "oscillator", "--h", "0.001", "--output-dt", "0.0015"], "multiple"),
])
def test_bad_input_is_one_line_exit_2_nothing_written(tmp_path, capsys, args, needle):
    from harness.cli import main

    out = tmp_path / "never"
    assert main([*args, "--out", str(out)]) == 2
    err = capsys.readouterr().err
    lines = [ln for ln in err.splitlines() if ln.strip()]
    assert len(lines) == 1 and "Traceback" not in err, err
    assert needle in lines[0]
    assert not out.exists()


def test_bad_input_in_a_subprocess():
    p = cli("run", "oscillator", "--set", "mu=0.2", "--t-end", "10")
    assert p.returncode == 2 and p.stderr.count("\n") == 1 and "reaches zero at t = 5 s" in p.stderr


def test_blow_up_is_a_status_not_a_traceback(tmp_path):
    # RK4 is unstable for w h > 2.83: w = 10 rad/s, h = 0.5 s grows x by ~21 per step until overflow
    p = cli("run", "oscillator", "--set", "mu=0", "--h", "0.5", "--t-end", "400", "--out", str(tmp_path / "d"))
    assert p.returncode == 1
    assert "status=diverged" in p.stdout and "t = " in p.stdout
    s = json.loads((tmp_path / "d" / "summary.json").read_text())
    assert s["status"] == "diverged"


def test_singular_mass_matrix_at_t0_is_refused_for_every_solver_kind():
    """A coordinate that moves no mass (M singular at t = 0): a model error naming it, for every
    solver kind, never an exception from inside the run."""
    from harness.errors import ModelError
    from harness.simulate import run
    from testmodels import SingularMass as Singular

    for solver in ("rk4", "DOP853", "Radau", "newmark-avg"):
        with pytest.raises(ModelError, match=r"singular at t = 0 s: it does not determine the "
                                             r"coordinate y \("):
            run(Singular(), solver, backend="python") if solver in ("rk4", "newmark-avg") else run(Singular(), solver)


def test_version_and_help_say_what_they_should(capsys):
    """``--version``; the top help's description is a whole sentence without reST markup; run's
    help names its defaults and every option has a help text."""
    from harness.cli import build_parser, main
    from harness.version import __version__

    with pytest.raises(SystemExit) as exc:
        main(["--version"])
    assert exc.value.code == 0 and capsys.readouterr().out.strip() == f"harness {__version__}"
    p = build_parser()
    assert p.description.endswith(".") and "``" not in p.description
    run = p._subparsers._group_actions[0].choices["run"]
    assert all(a.help for a in run._actions)
    text = " ".join(run.format_help().split())
    assert "default rk4" in text and "default: the case's" in text
    sweep = p._subparsers._group_actions[0].choices["sweep"]
    assert all(a.help for a in sweep._actions)
    text = " ".join(sweep.format_help().split())
    assert text.count("default: the case's") >= 3 and "the default) or dask" in text


def test_cases_name_lists_the_coordinates_with_units_laws_and_contacts(capsys):
    """Issue 32 item 4: ``cases NAME`` names what a trajectory for ``check`` must contain."""
    from harness.cli import main

    assert main(["cases", "crane"]) == 0
    out = capsys.readouterr().out
    assert "coordinates: y [m], z [m], phi [rad], gamma [rad] (velocities <name>_dot)" in out
    assert "laws: beta (prescribed)" in out and "m_load (parameter)" in out
    assert "contacts: L, R" in out and "(planar," in out
    assert main(["cases", "rocket"]) == 0
    out = capsys.readouterr().out
    assert "mass flow: ejection at (0, -800) m/s" in out and "contacts" not in out
