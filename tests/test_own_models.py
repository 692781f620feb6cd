"""Users' own models everywhere: every way of naming a case (file path, module path, entry point,
instance, class) through ``run``, ``sweep``, ``cases NAME``, ``report`` and ``gate``, with the same
numbers as the Python API; a custom stop status; generic defaults; the one-line errors."""
from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
import sympy as sp

from harness.case import Case, InputError, get_case
from harness.cli import main
from harness.model import Model, ModelError
from harness.simulate import run
from harness.sweep import sweep

ROOT = Path(__file__).resolve().parents[1]
MODELS = Path(__file__).resolve().parent / "user_models"
FILE = f"{MODELS / 'swing.py'}"
PLUGIN = ROOT / "examples" / "plugin"


@pytest.fixture
def work(tmp_path, monkeypatch):
    """A working directory holding a copy of the user's model file as ``my_models/swing.py``."""
    (tmp_path / "my_models").mkdir()
    shutil.copy(MODELS / "swing.py", tmp_path / "my_models" / "swing.py")
    monkeypatch.chdir(tmp_path)
    return tmp_path


def cli(argv, capsys):
    code = main(argv)
    out = capsys.readouterr()
    return code, out.out, out.err


def summary(folder) -> dict:
    return json.loads((Path(folder) / "summary.json").read_text())


# -- naming forms -------------------------------------------------------------------------------------
def test_file_path_module_path_instance_and_class_give_the_same_run(work, capsys, monkeypatch):
    from swing import Swing

    api = run(Swing(), "rk4", h=0.01, params={"l": 1.5})
    code, out, err = cli(["run", "my_models/swing.py:Swing", "--h", "0.01", "--set", "l=1.5",
                          "--out", "a"], capsys)
    assert code == 0, err
    assert f"delta_E={api.delta_E:.3e}" in out
    assert summary("a")["delta_E"] == api.delta_E
    code, out, err = cli(["run", "swing:Swing", "--h", "0.01", "--set", "l=1.5",
                          "--out", "b"], capsys)
    assert code == 0, err
    assert summary("b")["delta_E"] == api.delta_E
    from_class = run(Swing, "rk4", h=0.01, params={"l": 1.5})
    assert np.array_equal(from_class.q, api.q) and from_class.delta_E == api.delta_E
    assert get_case("my_models/swing.py:Swing") is get_case("my_models/swing.py:Swing")


@pytest.fixture(autouse=True)
def _module_form(monkeypatch):
    """``swing`` importable as a module (a user's package on sys.path): ``swing:Swing``."""
    monkeypatch.syspath_prepend(str(MODELS))


def test_cases_name_on_a_file(work, capsys):
    code, out, err = cli(["cases", "my_models/swing.py:Swing"], capsys)
    assert code == 0, err
    assert out.splitlines()[0].startswith("swing: a bob of decreasing mass")
    assert "rod length" in out and " m " in out


@pytest.mark.parametrize("jobs", [1, 2])
def test_sweep_of_a_file_case_matches_the_python_api(work, capsys, jobs):
    from swing import Swing

    args = dict(solvers="rk4,DOP853", hs=[0.02, 0.01], tols=[1e-6, 1e-8], cache=False, check=False,
                progress=False)
    api = sweep(Swing(), jobs=1, **args)
    assert (api.table["status"] == "ok").all(), api.table[["solver", "status", "message"]]
    code, out, err = cli(["sweep", "my_models/swing.py:Swing", "--solvers", "rk4,DOP853", "--h",
                          "0.02,0.01", "--tols", "1e-6,1e-8", "--no-cache", "--no-check",
                          "--jobs", str(jobs), "--quiet", "--out", "sw"], capsys)
    assert code == 0, err
    csv = pd.read_csv(work / "sw" / "convergence.csv")
    assert list(csv["status"]) == ["ok"] * 4
    for col in ("delta_E", "err_ref"):  # the CSV holds 12 significant digits
        assert list(csv[col]) == [float(f"{v:.12g}") for v in api.table[col]], col
    # and the Python API with an unregistered instance on a pool
    pooled = sweep(Swing(), jobs=2, **args)
    np.testing.assert_array_equal(pooled.table["delta_E"].values, api.table["delta_E"].values)


def test_report_and_gate_on_a_file_case(work, capsys):
    code, out, err = cli(["report", "--quick", "--cases", "my_models/swing.py:NoPlan", "--no-gate",
                          "--jobs", "1", "--out", "rep"], capsys)
    assert code == 0, err
    text = (work / "rep" / "index.html").read_text()
    for part in ("NoPlan", "Parameters", "Checking function", "Convergence table", "Work-precision"):
        assert part in text, part
    (work / "gate.toml").write_text(
        '[[check]]\ncase = "my_models/swing.py:Swing"\nsolver = "rk4"\nh = 0.01\n'
        'delta_E_max = 1e-6\n\n'
        '[[check]]\ncase = "my_models/swing.py:Capsizing"\nsolver = "rk4"\nh = 0.01\n'
        'delta_E_max = 1e-6\n')
    code, out, err = cli(["gate", "--config", "gate.toml"], capsys)
    assert code == 0, out + err


def test_entry_point_plugin_cases_solvers_run_gate(tmp_path):
    """The example plugin package made discoverable by a ``*.dist-info`` on the path (what
    ``pip install`` writes): ``cases``, ``solvers``, ``run`` and ``gate`` find its case and solver."""
    site = tmp_path / "site"
    shutil.copytree(PLUGIN / "harness_example_plugin", site / "harness_example_plugin")
    info = site / "harness_example_plugin-0.1.0.dist-info"
    info.mkdir()
    (info / "METADATA").write_text("Metadata-Version: 2.1\nName: harness-example-plugin\n"
                                   "Version: 0.1.0\n")
    (info / "entry_points.txt").write_text(
        "[harness.cases]\ntrolley = harness_example_plugin.models:Trolley\n\n"
        "[harness.solvers]\nmidpoint = harness_example_plugin.midpoint:ExplicitMidpoint\n")
    (tmp_path / "gate.toml").write_text('[[check]]\ncase = "trolley"\nsolver = "midpoint"\n'
                                        'h = 0.005\ndelta_E_max = 2e-5\n')
    env = dict(os.environ, PYTHONPATH=f"{site}{os.pathsep}{ROOT}")

    def harness(*args):
        return subprocess.run([sys.executable, "-m", "harness", *args], cwd=tmp_path, env=env,
                              capture_output=True, text=True, timeout=300)

    r = harness("cases")
    assert "trolley" in r.stdout and "[plugin harness-example-plugin" in r.stdout, r.stderr
    r = harness("solvers")
    assert "midpoint" in r.stdout and "order 2" in r.stdout, r.stderr
    r = harness("run", "trolley", "--solver", "midpoint", "--h", "0.005", "--out", "t")
    assert r.returncode == 0, r.stderr
    s = summary(tmp_path / "t")
    assert s["case"] == "trolley" and s["solver"] == "midpoint" and 1e-8 < s["delta_E"] < 2e-5
    r = harness("gate", "--config", "gate.toml")
    assert r.returncode == 0, r.stdout + r.stderr
    # twin: a plugin that takes a built-in's name is refused, naming both
    (info / "entry_points.txt").write_text(
        "[harness.cases]\ncrane = harness_example_plugin.models:Trolley\n")
    r = harness("run", "crane", "--out", "c")
    assert r.returncode == 2 and not (tmp_path / "c").exists()
    assert r.stderr.strip().splitlines() == [
        "error: case name clash: plugin harness-example-plugin (entry point crane = "
        "harness_example_plugin.models:Trolley) and built-in both define 'crane'; rename one of them"]


# -- a stop status of the user's own -------------------------------------------------------------------
def test_custom_stop_status_counts_as_finished(work, capsys):
    code, out, err = cli(["run", "my_models/swing.py:Capsizing", "--out", "c"], capsys)
    assert code == 0, err
    s = summary("c")
    assert s["status"] == "capsized" and s["finished"] is True and 0 < s["t_stop"] < 5
    from swing import Capsizing

    sw = sweep(Capsizing(), solvers="rk4", hs=[0.02, 0.01], jobs=1, cache=False, check=False,
               progress=False)
    assert list(sw.table["status"]) == ["capsized", "capsized"]
    assert np.isfinite(sw.table["err_ref"]).all() and (sw.table["err_ref"] < 1e-3).all()
    # twin: the same stop declared a failure makes the run fail
    class Failing(Capsizing):
        def add_stop(self, m, th):
            m.stop_when("over", th - np.pi / 2, status="capsized", finished=False)

    r = run(Failing(), "rk4")
    assert r.status == "capsized" and not r.finished


def test_generic_defaults_for_a_case_that_declares_nothing():
    from swing import NoPlan

    c = NoPlan()
    assert c.name == "NoPlan"
    d = c.sweep_defaults()
    assert d.solvers == ("rk4", "DOP853") and d.hs == (0.04, 0.02, 0.01, 0.005)
    plan = c.report_plan()
    assert plan["h_good"] == 0.01 and plan["h_bad"] == pytest.approx(0.06)
    assert run(NoPlan, "rk4").summary_line().startswith("NoPlan rk4: status=ok")


# -- one-line errors ------------------------------------------------------------------------------------
@pytest.mark.parametrize("spec, words", [
    ("my_models/broken.py:Swing", "my_models/broken.py:3: invalid syntax"),
    ("my_models/raises.py:Swing", "importing my_models/raises.py:2 failed: ZeroDivisionError"),
    ("my_models/swing.py:NotACase", "NotACase is not a harness.case.Case subclass"),
    ("my_models/swing.py:Nothing", "has no 'Nothing' (Case subclasses there: Capsizing, NoPlan, Swing)"),
    ("my_models/none.py:Swing", "no file my_models/none.py"),
    ("no_such_module:Swing", "no module 'no_such_module'"),
    ("nosuch", "unknown case 'nosuch'"),
])
@pytest.mark.parametrize("command", ["run", "sweep", "cases"])
def test_bad_case_names_one_line_exit_2(work, capsys, spec, words, command):
    (work / "my_models" / "broken.py").write_text("from harness.case import Case\n\nclass Swing(Case:\n")
    (work / "my_models" / "raises.py").write_text("import math\nx = 1 / 0\n")
    before = sorted(p.name for p in work.rglob("*"))
    code, out, err = cli([command, spec] + (["--out", "o"] if command != "cases" else []), capsys)
    assert code == 2
    lines = err.strip().splitlines()
    assert len(lines) == 1 and words in lines[0] and "Traceback" not in err, err
    assert sorted(p.name for p in work.rglob("*")) == before


# -- friction a new user met --------------------------------------------------------------------------
class _Base(Case):
    params = {}
    t_end, h = 1.0, 0.01

    def initial_state(self, problem, p):
        return [0.2], [0.0]


def test_sympy_time_symbol_and_recreated_coordinates_are_the_models():
    from sympy.physics.vector import dynamicsymbols

    class Driven(_Base):
        def build_model(self, p):
            m = Model("driven")
            m.coordinates("th")
            th = sp.Symbol("th")  # re-created without real=True
            tt = dynamicsymbols._t
            m.add_body("bob", 1.0, (sp.sin(th) + 0.01 * sp.sin(3 * tt), -sp.cos(th)))
            return m

    r = run(Driven(), "rk4")
    assert r.status == "ok" and r.delta_E < 1e-8


def test_undefined_function_mass_is_refused_with_the_fix():
    from harness.model import t

    m = Model("x")
    th, = m.coordinates("th")
    with pytest.raises(ModelError, match=r"m2\(t\) is an undefined function of time.*harness.laws"):
        m.add_body("bob", sp.Function("m2")(t), (th, 0))


def test_initial_state_of_the_wrong_shape_names_the_coordinates():
    class Two(_Base):
        def build_model(self, p):
            m = Model("two")
            a, b = m.coordinates("a b")
            m.add_body("p", 1.0, (a, b))
            return m

    with pytest.raises(InputError, match=r"q0 has shape \(1,\); expected \(2,\), one value per "
                                         r"coordinate \(a, b\)"):
        run(Two(), "rk4")


@pytest.mark.parametrize("backend", ["auto", "python", "numba"])
def test_singular_mass_matrix_at_t0_is_refused_on_every_backend(backend):
    class Singular(_Base):
        def build_model(self, p):
            m = Model("singular")
            x, y = m.coordinates("x y")
            m.add_body("b", 1.0, (x, 0))
            return m

        def initial_state(self, problem, p):
            return [0.0, 0.0], [0.0, 0.0]

    with pytest.raises(ModelError, match="does not determine the coordinate y "):
        run(Singular(), "rk4", backend=backend)


def test_the_same_relative_spec_in_two_folders_is_two_files(tmp_path, monkeypatch):
    for folder, l in (("a", 1.0), ("b", 3.0)):
        (tmp_path / folder).mkdir()
        (tmp_path / folder / "m.py").write_text(
            (MODELS / "swing.py").read_text().replace('"l": 2.0', f'"l": {l}'))
    monkeypatch.chdir(tmp_path / "a")
    first = get_case("m.py:Swing")
    monkeypatch.chdir(tmp_path / "b")
    second = get_case("m.py:Swing")
    assert first is not second and (first.params["l"], second.params["l"]) == (1.0, 3.0)
