"""Progress on stderr (harness/progress.py, tqdm) and its call sites: shown on a terminal or when
asked, never in a log or a captured stream by default, never with --quiet."""
from __future__ import annotations

import io
import re
import time

import pytest

from harness import progress as P
from harness.cli import main


class TTY(io.StringIO):
    """A stream that says it is a terminal."""

    def isatty(self):
        return True


def test_shown_rule():
    assert P.shown(None, TTY()) and not P.shown(None, io.StringIO())
    assert P.shown(True, io.StringIO()) and not P.shown(False, TTY())


def test_not_a_terminal_is_quiet_unless_asked():
    s = io.StringIO()
    with P.Bar(3, "sweep x", stream=s) as b:
        for k in range(3):
            b.update(f"run {k}")
    assert s.getvalue() == ""
    with P.Bar(3, "sweep x", enabled=True, stream=s) as b:     # asked: one plain line per update
        for k in range(3):
            b.update(f"run {k}")
    lines = s.getvalue().splitlines()
    assert "\r" not in s.getvalue() and len(lines) == 3
    assert [re.search(r"(\d)/3", ln).group(1) for ln in lines] == ["1", "2", "3"]
    assert lines[-1].startswith("sweep x: 100%") and "run 2" in lines[-1]


def test_terminal_draws_a_tqdm_bar():
    s = TTY()
    b = P.Bar(4, "gate", stream=s, unit="check")
    assert b.mode == "tty"
    for k in range(4):
        b.update(f"check {k}")
    out = s.getvalue()
    assert "\r" in out and "gate: 100%" in out and "4/4" in out and "check/s" in out
    assert b._closed                       # closes itself at the total


def test_quiet_on_a_terminal():
    s = TTY()
    b = P.Bar(2, "gate", enabled=False, stream=s)
    b.update("a")
    b.log("text")
    b.to(1.0, 2.0)
    assert s.getvalue() == ""


class FakeTime:
    """``harness.progress.time`` with a clock that only the test moves: ``perf_counter()`` reads
    ``now``; anything else is the real module."""

    def __init__(self, now: float):
        self.now = now

    def perf_counter(self) -> float:
        return self.now

    def __getattr__(self, name):
        return getattr(time, name)


def test_stage_line_and_clock(monkeypatch):
    fake = FakeTime(100.0)
    monkeypatch.setattr(P, "time", fake)     # the Bar's clock: no wall time in what is asserted
    s = io.StringIO()
    stage = P.Bar(None, "report", enabled=True, stream=s)
    fake.now = 102.5
    stage.update("crane sweep")
    assert s.getvalue() == "[report    2.5 s] crane sweep\n"
    # a run's clock in a log: a line at the first call, then one when LINE_INTERVAL_S = 1 s has
    # passed since the last line (not since the last call), however many calls come between
    assert P.LINE_INTERVAL_S == 1.0
    s = io.StringIO()
    fake.now = 200.0
    clock = P.Bar(desc="run crane", unit="s", enabled=True, stream=s)
    calls = [(200.0, 0), (200.0, 1), (200.5, 2), (200.999, 3),     # (wall clock [s], t [s])
             (201.0, 4), (201.5, 5), (201.999, 6),
             (202.0, 7), (205.0, 8), (205.75, 9), (205.999, 10)]
    printed = []
    for now, t in calls:
        fake.now = now
        before = len(s.getvalue().splitlines())
        clock(float(t), 10.0)
        printed += [t] * (len(s.getvalue().splitlines()) - before)
    assert printed == [0, 4, 7, 8]
    lines = s.getvalue().splitlines()
    assert lines[0].startswith("run crane:   0%") and "t = 0/10 s [00:00<" in lines[0]
    assert "t = 4/10 s [00:01<" in lines[1] and "t = 8/10 s [00:05<" in lines[3]
    # eleven calls at one instant: one line
    s = io.StringIO()
    clock = P.Bar(desc="run crane", unit="s", enabled=True, stream=s)
    for t in range(11):
        clock(float(t), 10.0)
    assert s.getvalue().splitlines() == [lines[0]]
    # ... and every call without the throttle
    monkeypatch.setattr(P, "LINE_INTERVAL_S", 0.0)
    s = io.StringIO()
    clock = P.Bar(desc="run crane", unit="s", enabled=True, stream=s)
    for t in range(11):
        clock(float(t), 10.0)
    lines = s.getvalue().splitlines()
    assert len(lines) == 11 and lines[-1].startswith("run crane: 100%") and "t = 10/10 s" in lines[-1]


def test_log_lines_above_the_bar():
    s = TTY()
    b = P.Bar(2, "sweep x", stream=s)
    b.log("reference: DOP853")                 # before the bar: a plain line
    b.update("a")
    b.log("reference check: LSODA")            # under tqdm: written above the bar
    b.update("b")
    out = s.getvalue()
    assert out.startswith("reference: DOP853\n") and "reference check: LSODA\n" in out and "2/2" in out


def test_notebook_without_ipywidgets_falls_back_to_text(monkeypatch):
    import importlib.util

    monkeypatch.setattr(P, "_in_notebook", lambda: True)
    real = importlib.util.find_spec
    monkeypatch.setattr(importlib.util, "find_spec",
                        lambda name, *a: None if name == "ipywidgets" else real(name, *a))
    s = io.StringIO()
    b = P.Bar(2, "x", enabled=True, stream=s)
    assert b.mode == "notebook"
    b.update("a")
    b.update("b")
    assert "2/2" in s.getvalue()


# ---------------------------------------------------------------------------------------------
def test_sweep_progress(capsys):
    from harness.sweep import sweep

    sweep("oscillator", ["rk4"], [0.02, 0.01], jobs=1, cache=False, check=False)
    assert capsys.readouterr().err == ""                     # captured: not a terminal
    sweep("oscillator", ["rk4"], [0.02, 0.01], jobs=1, cache=False, check=False, progress=True)
    err = capsys.readouterr().err
    assert "sweep oscillator: 100%" in err and "2/2" in err, err


def test_run_progress_and_quiet(tmp_path, capsys):
    args = ["run", "oscillator", "--solver", "DOP853:rtol=1e-6", "--out", str(tmp_path)]
    assert main(args) == 0
    assert capsys.readouterr().err == ""
    assert main(args + ["--progress"]) == 0
    assert "run oscillator: 100%" in capsys.readouterr().err
    assert main(args + ["--progress", "--quiet"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "not allowed with argument" in err


def test_gate_progress(tmp_path, capsys):
    cfg = tmp_path / "c.toml"
    cfg.write_text('[[check]]\ncase = "oscillator"\nsolver = "rk4"\nh = 0.01\ndelta_E_max = 1e-4\n')
    assert main(["gate", "--config", str(cfg)]) == 0
    assert capsys.readouterr().err == ""
    assert main(["gate", "--config", str(cfg), "--progress"]) == 0
    assert "gate: 100%" in capsys.readouterr().err
    assert main(["gate", "--config", str(cfg), "--quiet"]) == 0
    out = capsys.readouterr()
    assert out.err == "" and out.out.startswith("gate passed: 1 thresholds")


def test_report_context_progress(capsys):
    from harness.report.blocks import Context

    Context().progress("crane sweep")                       # the API's default: asked
    assert "] crane sweep" in capsys.readouterr().err
    Context(progress=None).progress("crane sweep")
    assert capsys.readouterr().err == ""


def test_mutation_trials_progress(monkeypatch, capsys):
    from harness import mutation

    monkeypatch.setattr(mutation, "tree_trial", lambda seed, mutations=None: [{"seed": seed}])
    mutation.trials(2, seed=5, progress=True)
    err = capsys.readouterr().err
    assert "mutation matrix: 100%" in err and "tree 6" in err
    mutation.trials(2, seed=5)
    assert capsys.readouterr().err == ""
    seen = []
    mutation.trials(2, seed=5, progress=lambda k, n: seen.append((k, n)))
    assert seen == [(1, 2), (2, 2)]


@pytest.mark.parametrize("sub", ["run", "sweep", "report", "gate"])
def test_every_progress_subcommand_has_quiet_and_progress(sub):
    from harness.cli import build_parser

    sp = build_parser()._subparsers._group_actions[0].choices[sub]
    opts = {o for a in sp._actions for o in a.option_strings}
    assert {"--quiet", "--progress"} <= opts
