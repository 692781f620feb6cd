"""The pytest plugin (harness/pytest_plugin.py) and the installed entry points.

pytest runs in a subprocess on a temporary project with its own pyproject.toml; the plugin is
named with ``-p harness.pytest_plugin`` (a no-op where the ``pytest11`` entry point already loaded
it).  The tests of the installed entry point and console script run where the project is
installed (``pip install -e .``) and are skipped elsewhere.
"""
from __future__ import annotations

import importlib.metadata
import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest
from junitparser import JUnitXml

ROOT = Path(__file__).resolve().parent.parent

#: rk4 runs: oscillator delta_E 1.2e-3 at h = 0.02 (above 1e-4: the broken threshold), 4.1e-5 at
#: 0.01; pendulum at h = 0.01: delta_E 4.8e-10, delta_K 4.5e-9
GATE = """
[[tool.harness.gate.check]]
name = "osc"
case = "oscillator"
solver = "rk4"
h = [0.02, 0.01]
delta_E_max = {osc_bound}

[[tool.harness.gate.check]]
case = "pendulum"
solver = "rk4"
h = 0.01
delta_E_max = 1e-9
delta_K_max = 1e-8
"""
ITEMS = ["harness-gate::osc::delta_E_max h=0.02", "harness-gate::osc::delta_E_max h=0.01",
         "harness-gate::pendulum rk4::delta_E_max h=0.01", "harness-gate::pendulum rk4::delta_K_max h=0.01"]
FIXTURE_TEST = """
def test_fixture(harness_run):
    from harness.simulate import run
    assert harness_run is run
"""


def _entry_point_installed() -> bool:
    return any(e.name == "harness.pytest_plugin" for e in importlib.metadata.entry_points(group="pytest11"))


def _pytest(project: Path, *args, plugin=True):
    env = dict(os.environ, PYTHONPATH=os.pathsep.join([str(ROOT), os.environ.get("PYTHONPATH", "")]))
    cmd = [sys.executable, "-m", "pytest", "-p", "no:cacheprovider",
           *(["-p", "harness.pytest_plugin"] if plugin else []), *args]
    return subprocess.run(cmd, cwd=project, env=env, capture_output=True, text=True, timeout=300)


def _project(tmp_path, osc_bound=1e-4, ini="", tests=True) -> Path:
    (tmp_path / "pyproject.toml").write_text(f"[tool.pytest.ini_options]\n{ini}\n"
                                             + GATE.format(osc_bound=osc_bound))
    if tests:
        (tmp_path / "test_fix.py").write_text(FIXTURE_TEST)
    return tmp_path


def _collected(p) -> list[str]:
    return [ln for ln in p.stdout.splitlines() if ln.startswith("harness-gate::")]


def _outcomes(xml: Path) -> dict:
    """nodeid-like ``classname::name`` -> "passed" | "failed" | ... from pytest's own JUnit XML."""
    out = {}
    for suite in JUnitXml.fromfile(str(xml)):
        for c in suite:
            kind = "passed" if c.is_passed else type(c.result[0]).__name__.lower()
            out[f"{c.classname}::{c.name}"] = kind
    return out


# ---------------------------------------------------------------------------------------------
def test_one_item_per_threshold_and_exactly_the_broken_one_fails(tmp_path):
    """Every threshold is an item (pytest's own JUnit XML lists them); only the one whose bound is
    below the measured value fails (the others, on the same runs, are the passing twins), with
    assert_delta_E's message."""
    from harness.simulate import run
    from harness.testing import delta_E_message

    proj = _project(tmp_path)
    p = _pytest(proj, "--harness-gate", "--junitxml", "report.xml", "-q")
    assert p.returncode == 1, p.stdout + p.stderr
    got = _outcomes(proj / "report.xml")
    assert got == {"harness-gate.osc::delta_E_max h=0.02": "failure",
                   "harness-gate.osc::delta_E_max h=0.01": "passed",
                   "harness-gate.pendulum rk4::delta_E_max h=0.01": "passed",
                   "harness-gate.pendulum rk4::delta_K_max h=0.01": "passed",
                   "test_fix::test_fixture": "passed"}, got
    assert [f"{n.split('.', 1)[0]}::{n.split('.', 1)[1]}" for n in got if n.startswith("harness-gate")] \
        == ITEMS                                                  # nodeids, in the config's order
    # the message is assert_delta_E's on the same run, made here independently
    r = run("oscillator", "rk4", h=0.02)
    assert r.delta_E > 1e-4
    assert delta_E_message(r, 1e-4) in p.stdout, p.stdout
    assert "1 failed, 4 passed" in p.stdout


def test_ini_option_config_file_and_a_users_model_file(tmp_path):
    """``harness_gate = true`` turns the gate on; ``harness_gate_config`` (relative to the ini file)
    names a plain TOML file whose top level is the gate table; a case named by its model file
    (``path.py:Class``) works as in the gate; an observed order has no item at the coarsest h."""
    (tmp_path / "my_models").mkdir()
    shutil.copy(ROOT / "tests" / "user_models" / "swing.py", tmp_path / "my_models" / "swing.py")
    (tmp_path / "gate.toml").write_text('[[check]]\nname = "other"\ncase = "oscillator"\n'
                                        'solver = "rk4"\nh = [0.02, 0.01]\norder_min = 3.5\n'
                                        '[[check]]\ncase = "my_models/swing.py:Swing"\n'
                                        'solver = "rk4"\nh = 0.01\ndelta_E_max = 1e-6\n')
    proj = _project(tmp_path, ini='harness_gate = true\nharness_gate_config = "gate.toml"', tests=False)
    p = _pytest(proj, "-q", "--junitxml", "report.xml")
    assert p.returncode == 0, p.stdout + p.stderr
    got = _outcomes(proj / "report.xml")
    assert got == {"harness-gate.other::order_min h=0.01": "passed",
                   "harness-gate.my_models/swing.py:Swing rk4::delta_E_max h=0.01": "passed"}, got


def test_gate_read_only_when_asked_and_bad_config_is_one_usage_error(tmp_path):
    """A broken gate file named by --harness-gate-config: unread without --harness-gate (the
    project's tests run as usual), one usage-error line with it."""
    (tmp_path / "bad.toml").write_text('[[check]]\ncase = "oscillator"\nsolver = "rk4"\nh_max = 1\n')
    proj = _project(tmp_path)
    p = _pytest(proj, "-q", "--harness-gate-config", "bad.toml")
    assert p.returncode == 0 and "1 passed" in p.stdout and "harness-gate" not in p.stdout, p.stdout
    p = _pytest(proj, "--harness-gate", "--harness-gate-config", "bad.toml")
    assert p.returncode == 4, p.stdout + p.stderr
    assert "Traceback" not in p.stderr and "check[0].h_max: unknown key" in p.stderr, p.stderr


# ---------------------------------------------------------------------------------------------
@pytest.mark.skipif(not _entry_point_installed(), reason="harness not installed (pip install -e .)")
def test_entry_point_loads_the_plugin_without_p(tmp_path):
    """No ``-p``: the fixture and the gate items come from the entry point (and the old
    ``-p harness.testing`` beside it changes nothing)."""
    p = _pytest(_project(tmp_path, osc_bound=1.0), "--harness-gate", "-q", "-p", "harness.testing",
                plugin=False)
    assert p.returncode == 0 and "5 passed" in p.stdout, p.stdout + p.stderr


def _script():
    return shutil.which("harness", path=os.path.dirname(sys.executable))


def _env():
    return dict(os.environ, PYTHONPATH=os.pathsep.join([str(ROOT), os.environ.get("PYTHONPATH", "")]))


@pytest.mark.skipif(_script() is None, reason="console script not installed (pip install -e .)")
def test_console_script_runs_like_python_m_harness(tmp_path):
    """``harness run`` prints what ``python -m harness run`` prints; bad input names the script."""
    args = ["run", "oscillator", "--solver", "rk4", "--h", "0.01", "--out"]
    a = subprocess.run([_script(), *args, str(tmp_path / "a")], capture_output=True, text=True,
                       env=_env(), cwd=tmp_path, timeout=300)
    b = subprocess.run([sys.executable, "-m", "harness", *args, str(tmp_path / "b")],
                       capture_output=True, text=True, env=_env(), cwd=tmp_path, timeout=300)
    assert a.returncode == b.returncode == 0, a.stderr + b.stderr
    assert a.stdout.split(" wall=")[0] == b.stdout.split(" wall=")[0]
    assert (tmp_path / "a/trajectory.csv").read_text() == (tmp_path / "b/trajectory.csv").read_text()
    c = subprocess.run([_script(), "run"], capture_output=True, text=True, env=_env(), timeout=60)
    assert c.returncode == 2 and c.stderr.startswith("error: harness run:"), c.stderr


@pytest.mark.slow
@pytest.mark.skipif(_script() is None, reason="console script not installed (pip install -e .)")
def test_console_script_report_quick_is_python_m_harness(tmp_path):
    """``harness report --quick`` writes what ``python -m harness report --quick`` writes."""
    env = _env()
    args = ["report", "--quick", "--cases", "oscillator", "--no-gate", "--jobs", "1", "--out"]
    a = subprocess.run([_script(), *args, str(tmp_path / "a")], capture_output=True, text=True,
                       env=env, cwd=tmp_path, timeout=300)
    b = subprocess.run([sys.executable, "-m", "harness", *args, str(tmp_path / "b")],
                       capture_output=True, text=True, env=env, cwd=tmp_path, timeout=300)
    assert a.returncode == b.returncode == 0, a.stderr + b.stderr
    files = [sorted(p.relative_to(tmp_path / d) for p in (tmp_path / d).rglob("*")) for d in "ab"]
    assert files[0] == files[1] and Path("index.html") in files[0]
    assert a.stdout.replace("/a/", "/b/").split("(")[0] == b.stdout.split("(")[0]
    # the data behind the page is the same, apart from wall times
    for f in files[0]:
        if f.suffix == ".csv" and "wall" not in (tmp_path / "a" / f).read_text().splitlines()[0]:
            assert (tmp_path / "a" / f).read_text() == (tmp_path / "b" / f).read_text(), f
