"""Bad input, refused before the work: exit 2, one line on stderr, no traceback, nothing written.

One row per kind of input found by the fault-injection pass (issue: reliability under faults)."""
from __future__ import annotations

import pytest

from harness.cli import main

BINARY = bytes(range(256)) * 4


def _setup_foreign(d):
    (d / "results").mkdir()
    (d / "results" / "notes.txt").write_text("notes")


def _setup_file(d):
    (d / "afile").write_text("not a folder")


def _setup_run_set(d):
    assert main(["run", "oscillator", "--t-end", "1", "--out", "runs/osc"]) == 0


def _setup_bad_toml(d):
    (d / "pyproject.toml").write_text("x = [\n")


def _setup_configs(d):
    (d / "bin.toml").write_bytes(BINARY)
    (d / "cfgdir").mkdir()
    (d / "bogus.toml").write_text('[[check]]\ncase = "oscillator"\nsolver = "rk4"\nstatus = "bogus"\n')


def _setup_empty_gate(d):
    (d / "pyproject.toml").write_text("[tool.harness.gate]\n")


REPORT = ["report", "--quick", "--cases", "oscillator", "--no-gate"]
#: (id, argv, set-up of the working directory, words the one line must contain)
ROWS = [
    ("report-foreign-folder", REPORT + ["--out", "results"], _setup_foreign, "did not write (notes.txt)"),
    ("report-dot", REPORT + ["--out", "."], None, "working directory"),
    ("report-onto-a-run", REPORT + ["--out", "runs/osc"], _setup_run_set, "holds files the harness did "
     "not write (the output of `run`)"),
    ("report-empty-name", REPORT + ["--out", ""], None, "is empty"),
    ("report-a-file", REPORT + ["--out", "afile"], _setup_file, "is a file"),
    ("run-a-file", ["run", "oscillator", "--out", "afile"], _setup_file, "is a file"),
    ("run-under-a-file", ["run", "oscillator", "--out", "afile/sub"], _setup_file, "is a file"),
    ("run-name-too-long", ["run", "oscillator", "--out", "x" * 300], None, "bytes long"),
    ("sweep-foreign-folder", ["sweep", "oscillator", "--solvers", "rk4", "--h", "0.02,0.01",
                              "--out", "results"], _setup_foreign, "did not write"),
    ("h-underflow", ["run", "oscillator", "--h", "1e-320"], None, "more than can be counted"),
    ("output-dt-overflow", ["run", "oscillator", "--output-dt", "1e308"], None, "longer than the interval"),
    ("output-dt-adaptive", ["run", "oscillator", "--solver", "DOP853", "--output-dt", "1e308"], None,
     "longer than the interval"),
    ("steps-exabytes", ["run", "oscillator", "--t-end", "1e9", "--h", "1e-9"], None, "EiB of trajectory"),
    ("sweep-terabytes", ["sweep", "pendulum", "--set", "t_end=1e9", "--solvers", "rk4"], None,
     "TiB of trajectory"),
    ("sweep-mass-zero", ["sweep", "oscillator", "--set", "t_end=30", "--solvers", "rk4"], None,
     "reaches zero"),
    ("gate-bad-pyproject", ["gate"], _setup_bad_toml, "not valid TOML"),
    ("report-bad-pyproject", REPORT[:-1] + ["--out", "rep"], _setup_bad_toml, "--no-gate"),
    ("gate-binary-config", ["gate", "--config", "bin.toml"], _setup_configs, "not a text file"),
    ("gate-folder-config", ["gate", "--config", "cfgdir"], _setup_configs, "is a folder"),
    ("gate-bogus-status", ["gate", "--config", "bogus.toml"], _setup_configs, "'bogus' is not a status"),
    ("integer-setting", ["run", "oscillator", "--solver", "newmark:max_iter=2.5"], None,
     "must be an integer"),
    ("repeated-setting", ["run", "oscillator", "--solver", "hht:alpha=-0.1:alpha=-0.2"], None,
     "appears twice"),
    ("full-width-digits", ["run", "oscillator", "--set", "k=１００"], None, "is not a number"),
    ("underscore-digits", ["run", "oscillator", "--set", "k=1_000"], None, "is not a number"),
    ("full-width-h", ["run", "oscillator", "--h", "０.01"], None, "is not a number"),
    ("rtol-twice", ["run", "oscillator", "--solver", "DOP853:rtol=1e-12", "--rtol", "1e-10"], None,
     "rtol given twice"),
    ("eps-twice", ["run", "oscillator", "--solver", "rk4-energy:eps=1e-6", "--rtol", "1e-7"], None,
     "eps given twice"),
    ("gate-empty-table", ["gate"], _setup_empty_gate, "need at least one [[tool.harness.gate.check]] table"),
]


@pytest.mark.parametrize("value", ["30s", "abc", "", "nan", "-1", "inf"])
def test_bad_lock_wait_is_one_line_before_any_work(tmp_path, monkeypatch, capsys, value):
    """``$HARNESS_LOCK_WAIT`` is checked when the command starts, not after the computation."""
    import harness.simulate

    monkeypatch.chdir(tmp_path)
    monkeypatch.setenv("HARNESS_LOCK_WAIT", value)
    real_run = harness.simulate.run

    def no_work(*a, **k):
        raise AssertionError("the run started before HARNESS_LOCK_WAIT was checked")

    monkeypatch.setattr(harness.simulate, "run", no_work)
    assert main(["run", "oscillator", "--out", "o"]) == 2
    monkeypatch.setattr(harness.simulate, "run", real_run)
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "HARNESS_LOCK_WAIT" in err[0] and not (tmp_path / "o").exists()
    monkeypatch.setenv("HARNESS_LOCK_WAIT", "0.5")                # twin: a good value runs
    assert main(["run", "oscillator", "--t-end", "1", "--out", "o"]) == 0


def _tree(d):
    return sorted((str(p.relative_to(d)), p.read_bytes() if p.is_file() else None) for p in d.rglob("*"))


@pytest.mark.parametrize("argv, setup, words", [r[1:] for r in ROWS], ids=[r[0] for r in ROWS])
def test_bad_input_one_line_exit_2_nothing_written(tmp_path, monkeypatch, capsys, argv, setup, words):
    monkeypatch.chdir(tmp_path)
    if setup:
        setup(tmp_path)
    before = _tree(tmp_path)
    capsys.readouterr()
    code = main(argv)
    err = capsys.readouterr().err
    lines = [line for line in err.splitlines() if not line.startswith("[")]  # progress lines
    assert code == 2, err
    assert len(lines) == 1 and lines[0].startswith("error: ") and "Traceback" not in err, err
    assert words in lines[0], lines[0]
    assert _tree(tmp_path) == before, "something was written"


SYSTEM_EXIT_MODELS = {
    "in-build-model": ("import sympy as sp\nfrom harness.case import Case\n"
                       "class Bad(Case):\n    name = 'bad'\n    params = {}\n    t_end, h = 1.0, 0.01\n"
                       "    def build_model(self, p):\n        raise SystemExit(0)\n", "bad.py:8"),
    "at-import": ("import sys\nsys.exit(0)\n", "bad.py:2"),
}


@pytest.mark.parametrize("where", sorted(SYSTEM_EXIT_MODELS))
def test_a_model_that_calls_sys_exit_is_a_model_error(tmp_path, monkeypatch, capsys, where):
    """``sys.exit(0)`` in a model file ended every command silently with exit 0 (a gate whose check
    must fail reported success): it is one line naming the file and line, exit 2, nothing written,
    for run and for the gate."""
    text, line = SYSTEM_EXIT_MODELS[where]
    monkeypatch.chdir(tmp_path)
    (tmp_path / "bad.py").write_text(text)
    (tmp_path / "g.toml").write_text('[[check]]\ncase = "bad.py:Bad"\nsolver = "rk4"\ndelta_E_max = 1e-3\n')
    before = _tree(tmp_path)
    for argv in (["run", "bad.py:Bad", "--out", "o"], ["gate", "--config", "g.toml"]):
        capsys.readouterr()
        assert main(argv) == 2, argv
        err = capsys.readouterr().err.strip().splitlines()
        assert len(err) == 1 and "sys.exit(0)" in err[0] and line in err[0], err
    assert _tree(tmp_path) == before
