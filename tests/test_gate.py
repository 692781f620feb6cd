"""The CI gate: exit 0 when the thresholds hold, 1 with a readable table when one fails, 2 on a bad
configuration (one line naming the key)."""
from __future__ import annotations

import math
import textwrap

import pytest

from harness import gate
from harness.cli import main as cli_main
from harness.simulate import run
from testmodels import GATE_CHECK

CHECK = GATE_CHECK


def _write(tmp_path, text, name="gate.toml"):
    f = tmp_path / name
    f.write_text(textwrap.dedent(text))
    return str(f)


@pytest.fixture(scope="module")
def measured():
    """delta_E of the configured run, measured independently of the gate."""
    return run("oscillator", "rk4", h=0.05, t_end=1.0).delta_E


def test_default_config_parses():
    checks = gate.load_config()
    assert checks and all(c.bounds or c.status for c in checks)


def test_holding_threshold_exits_0(tmp_path, measured, capsys):
    cfg = _write(tmp_path, CHECK.format(bound=2 * measured))
    assert cli_main(["gate", "--config", cfg]) == 0
    out = capsys.readouterr().out
    assert "gate passed" in out and f"{measured:.3e}" in out


def test_broken_threshold_exits_1_with_table(tmp_path, measured, capsys):
    bound = measured / 10
    cfg = _write(tmp_path, CHECK.format(bound=bound))
    assert cli_main(["gate", "--config", cfg]) == 1
    out = capsys.readouterr().out
    failed = out.split("gate FAILED")[1]
    assert "measured" in failed and "bound" in failed and "by" in failed
    assert "the failed thresholds:" in failed                # the repeat has its heading
    row = [ln for ln in failed.splitlines() if "delta_E" in ln][0]
    assert f"{measured:.3e}" in row and f"{bound:.3e}" in row
    assert "x10 of bound" in row                      # by how much: measured / bound


def test_results_match_an_independent_run(tmp_path, measured):
    cfg = _write(tmp_path, CHECK.format(bound=1.0))
    (res,) = gate.evaluate(gate.load_config(cfg))
    assert res.passed and math.isclose(res.measured, measured, rel_tol=1e-12)


def test_pyproject_style_and_plain_files(tmp_path):
    plain = _write(tmp_path, CHECK.format(bound=1.0).replace("tool.harness.gate.", ""))
    assert gate.load_config(plain)[0].case == "oscillator"


@pytest.mark.parametrize("text, key", [
    (CHECK.format(bound=1.0).replace('"oscillator"', '"oscilator"'), "check[0].case"),
    (CHECK.format(bound=1.0).replace('"rk4"', '"rk5"'), "check[0].solver"),
    (CHECK.format(bound='"small"'), "check[0].delta_E_max"),
    (CHECK.format(bound=1.0).replace("delta_E_max", "delta_e_max"), "check[0].delta_e_max"),
    (CHECK.format(bound=1.0) + 'params = {m_0 = 2.0}\n', "check[0].params"),
    (CHECK.format(bound=-1.0), "check[0].delta_E_max"),
    (CHECK.format(bound=1.0).replace("h = 0.05", "h = 0"), "check[0].h"),
    (CHECK.format(bound=1.0) + "order_min = 3.5\n", "check[0].order_min"),
    ("[tool.harness.gate]\n", "tool.harness.gate.check"),
    ("[[tool.harness.gate.check]\n", "not valid TOML"),
])
def test_bad_config_exits_2_with_one_line(tmp_path, capsys, text, key):
    cfg = _write(tmp_path, text)
    assert cli_main(["gate", "--config", cfg]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and key in err, err


def test_missing_file_exits_2(tmp_path, capsys):
    assert cli_main(["gate", "--config", str(tmp_path / "nope.toml")]) == 2
    assert "no such file" in capsys.readouterr().err


def test_order_and_err_ref_from_the_sweep(tmp_path, capsys):
    """Observed order of RK4 on the exact oscillator (theory: 4); a bound above it fails."""
    base = """
[[tool.harness.gate.check]]
case = "oscillator"
solver = "rk4"
h = [0.04, 0.02]
t_end = 2.0
err_ref_max = 1e-3
order_min = {order}
"""
    res = gate.evaluate(gate.load_config(_write(tmp_path, base.format(order=3.5))))
    orders = [r for r in res if r.quantity == "order"]
    assert len(orders) == 1 and 3.5 < orders[0].measured < 4.5 and all(r.passed for r in res)
    assert cli_main(["gate", "--config", _write(tmp_path, base.format(order=4.8), "g2.toml")]) == 1
    assert "order" in capsys.readouterr().out.split("gate FAILED")[1]


def test_a_case_file_is_found_beside_the_configuration_not_in_the_working_directory(
        tmp_path, monkeypatch, capsys):
    """Issue 32 item 6: ``case = "model.py:Class"`` in ``conf/gate.toml`` is ``conf/model.py``,
    whatever the working directory; a missing file names where it was looked for."""
    from pathlib import Path

    conf = tmp_path / "conf"
    conf.mkdir()
    (conf / "swing.py").write_text((Path(__file__).parent / "user_models" / "swing.py").read_text())
    (conf / "gate.toml").write_text('[[check]]\ncase = "swing.py:Swing"\nsolver = "rk4"\n'
                                    'h = 0.01\ndelta_E_max = 1.0\n')
    elsewhere = tmp_path / "elsewhere"
    elsewhere.mkdir()
    monkeypatch.chdir(elsewhere)
    assert cli_main(["gate", "--config", str(conf / "gate.toml")]) == 0
    assert "swing.py:Swing" in capsys.readouterr().out
    (conf / "gate.toml").write_text('[[check]]\ncase = "nofile.py:Swing"\nsolver = "rk4"\n'
                                    'h = 0.01\ndelta_E_max = 1.0\n')
    assert cli_main(["gate", "--config", str(conf / "gate.toml")]) == 2
    assert str(conf / "nofile.py") in capsys.readouterr().err


def test_the_order_of_a_contact_model_can_be_gated_with_landed_steps(tmp_path, capsys):
    """Issue 32 item 2: ``land_on_events`` with ``order_min`` gates the order that landing restores
    (RK4 on the bouncing ball: about 5 landed, 2.1 and 1.2 plain), and the plain twin fails."""
    from pathlib import Path

    models = Path(__file__).parent / "testmodels.py"
    check = (f'[[check]]\ncase = "{models}:BouncingBall"\nsolver = "rk4"\n'
             f'h = [0.004, 0.002, 0.001]\norder_min = 3.5\n')
    (tmp_path / "land.toml").write_text(check + "land_on_events = true\n")
    (tmp_path / "plain.toml").write_text(check)
    assert cli_main(["gate", "--config", str(tmp_path / "land.toml")]) == 0
    assert cli_main(["gate", "--config", str(tmp_path / "plain.toml")]) == 1
    out = capsys.readouterr().out
    assert "rk4 land" in out and "gate FAILED" in out


def test_without_a_configuration_the_gate_says_where_it_looked(tmp_path, monkeypatch, capsys):
    """Issue 32 item 11, as installed from a wheel (no pyproject beside the package): the gate looks
    from the working directory upwards, says where, shows the minimal table, exit 2; the report
    leaves the gate out with one line."""
    from harness.report import NO_GATE_CONFIG, _gate_checks

    monkeypatch.setattr(gate, "__file__", str(tmp_path / "site-packages" / "harness" / "gate.py"))
    work = tmp_path / "work"
    work.mkdir()
    monkeypatch.chdir(work)
    assert cli_main(["gate"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and f"no pyproject.toml in {work} or its parents" in err
    assert "[[tool.harness.gate.check]]" in err and "--config FILE" in err
    (work / "pyproject.toml").write_text('[project]\nname = "mine"\n')
    assert cli_main(["gate"]) == 2
    assert f"{work / 'pyproject.toml'} has no [tool.harness.gate] table" in capsys.readouterr().err
    assert _gate_checks(None) is NO_GATE_CONFIG
    assert "the report leaves the gate out" in capsys.readouterr().err
    (work / "pyproject.toml").write_text('[project]\nname = "mine"\n' + GATE_CHECK.format(bound=1.0))
    sub = work / "sub"
    sub.mkdir()
    monkeypatch.chdir(sub)
    assert len(gate.load_config(None)) >= 1   # found in a parent folder
