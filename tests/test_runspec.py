"""RunSpec: one description of a run, equal for equal runs, reproducible from its command line."""
import pytest

from harness.cli import main
from harness.runspec import RunSpec
from harness.simulate import run


def test_equal_runs_have_equal_hashable_specs():
    a = RunSpec.of("oscillator", "rk4", {"mu": 0.02, "k": 50.0}, h=0.01)
    b = RunSpec.of("oscillator", "rk4", {"k": 50.0, "mu": 0.02}, h=0.01)
    assert a == b and hash(a) == hash(b) and len({a, b}) == 1
    assert a != RunSpec.of("oscillator", "rk4", {"mu": 0.02, "k": 50.0}, h=0.005)  # twin


def test_run_and_command_reproduce_the_same_run(tmp_path, monkeypatch, capsys):
    spec = RunSpec.of("oscillator", "rk4", {"mu": 0.02}, h=0.02, t_end=4.0)
    direct = run("oscillator", "rk4", h=0.02, t_end=4.0, params={"mu": 0.02})
    assert spec.run().delta_E == direct.delta_E
    assert spec.command() == ("python -m harness run oscillator --solver rk4 --h 0.02 --set mu=0.02 "
                              "--t-end 4")
    monkeypatch.chdir(tmp_path)
    assert main(spec.command().split()[3:] + ["--out", "o"]) == 0
    assert f"delta_E={direct.delta_E:.3e}" in capsys.readouterr().out


def test_unknown_option_is_refused():
    with pytest.raises(TypeError, match="no option 'hh'"):
        RunSpec.of("oscillator", "rk4", hh=0.01)
