"""The README's worked example runs as written."""
import os
import re

import shown_numbers

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))


def test_readme_python_example_runs():
    text = open(os.path.join(ROOT, "README.md")).read()
    code = re.search(r"```python\n(.*?)```", text, re.S).group(1)
    exec(compile(code, "README.md", "exec"), {})


def test_readme_names_the_two_setup_commands():
    text = open(os.path.join(ROOT, "README.md")).read()
    assert "pip install -e .[test] && python -m harness report" in text
    assert "pip install -e .[test] && python -m pytest -q" in text
    ci = open(os.path.join(ROOT, ".ci", "run")).read()
    assert "python -m pytest -q" in ci and "pip install" in ci


def _shown_runs(text):
    """``(argv, shown)`` for each README line ``python -m harness run ...`` (or ``check ...``)
    followed by ``# ...``."""
    lines = [ln.strip() for ln in text.splitlines()]
    out = []
    for a, b in zip(lines, lines[1:]):
        if a.startswith(("python -m harness run ", "python -m harness check ")) and b.startswith("#"):
            argv = a.split("#")[0].split()[3:]
            out.append((argv, b.lstrip("# ")))
    return out


def _close(shown: str, actual: str) -> bool:
    """A shown number against a printed one (``tests/shown_numbers.py``: one unit in the last
    digit shown)."""
    return shown_numbers.value_matches(shown, actual)


def assert_shown_output(argv, shown, capsys, page="README", exits=(0,)) -> str:
    """Run ``python -m harness`` with ``argv`` in-process; every ``key=value`` (or ``key~value``,
    about a value at round-off) of ``shown`` matches its first printed line as
    ``tests/shown_numbers.py`` says.  Returns that line."""
    from harness.cli import main

    assert main(argv) in exits
    printed = capsys.readouterr().out.splitlines()[0]
    bad = shown_numbers.mismatches(shown, printed)
    assert not bad, f"{page} shows {' '.join(bad)}, the command prints {printed}"
    return printed


def test_readme_shown_outputs_are_what_the_commands_print(tmp_path, monkeypatch, capsys):
    import shutil

    shutil.copytree(os.path.join(ROOT, "examples"), tmp_path / "examples")  # model files named by path
    monkeypatch.chdir(tmp_path)
    runs = _shown_runs(open(os.path.join(ROOT, "README.md")).read())
    assert len(runs) >= 4
    for argv, shown in runs:
        assert_shown_output(argv, shown, capsys)


def test_twin_a_stale_shown_value_is_caught():
    """One unit in the last shown digit is allowed (the printed rounding and a flip by round-off
    drift), two are not; an "about" value is an upper bound at ten times the shown one."""
    assert _close("4.069e-05", "4.069e-05") and _close("1.4e-09", "1.425e-09")
    assert _close("4.060e-11", "4.059e-11") and _close("4.060e-11", "4.061e-11")
    assert not _close("4.060e-11", "4.058e-11") and not _close("4.060e-11", "4.062e-11")
    assert not _close("2.050e-05", "4.107e-05") and not _close("1.4e-09", "1.52e-09")
    assert _close("5.05s", "5.05s") and not _close("5.05s", "5.07s") and _close("29", "30")
    assert not shown_numbers.mismatches("delta_E~2e-14 status=ok", "x: status=ok delta_E=1.837e-14")
    assert not shown_numbers.mismatches("delta_E~2e-14", "delta_E=1.9e-13")
    assert shown_numbers.mismatches("delta_E~2e-14", "delta_E=2.1e-13")          # above the bound
    assert shown_numbers.mismatches("delta_E~2e-14", "delta_E=nan")
    assert shown_numbers.mismatches("status=ok", "status=diverged delta_E=1e-14")
    assert shown_numbers.mismatches("events=2", "delta_E=1e-14")                 # key not printed


def test_closed_stdout_is_not_a_traceback():
    """``python -m harness cases | head -1``: the reader goes away; no traceback, exit 141."""
    import subprocess
    import sys

    p = subprocess.Popen([sys.executable, "-m", "harness", "cases"], cwd=ROOT,
                         stdout=subprocess.PIPE, stderr=subprocess.PIPE)
    p.stdout.close()
    err = p.stderr.read().decode()
    p.wait()
    assert "Traceback" not in err and p.returncode == 141, err


def _ci_run(tmp_path, failing: str) -> tuple[int, list[str]]:
    """``.ci/run`` in a copy, with ``python`` a stand-in that logs its arguments and fails on
    ``failing`` (``gate``, ``pytest`` or ``none``)."""
    import shutil
    import stat
    import subprocess

    (tmp_path / ".ci").mkdir(parents=True)
    shutil.copy(os.path.join(ROOT, ".ci", "run"), tmp_path / ".ci" / "run")
    bin_ = tmp_path / "bin"
    bin_.mkdir()
    log = tmp_path / "log"
    for name, body in (("python", f'echo "$*" >> {log}\ncase "$*" in *{failing}*) exit 3;; esac\n'),
                       ("chromium", "exit 0\n")):
        f = bin_ / name
        f.write_text("#!/bin/sh\n" + body)
        f.chmod(f.stat().st_mode | stat.S_IEXEC)
    env = dict(os.environ, PATH=f"{bin_}{os.pathsep}{os.environ['PATH']}")
    p = subprocess.run(["bash", str(tmp_path / ".ci" / "run")], env=env, capture_output=True, text=True)
    return p.returncode, log.read_text().splitlines()


def test_ci_runs_the_tests_when_the_gate_fails(tmp_path):
    """A gate failure does not hide the test results: both run, and CI fails if either failed."""
    code, calls = _ci_run(tmp_path / "a", "gate")
    assert code == 1 and any("harness gate" in c for c in calls) and "-m pytest -q" in calls[-1]
    code, calls = _ci_run(tmp_path / "b", "pytest")
    assert code == 1 and any("harness gate" in c for c in calls)
    code, calls = _ci_run(tmp_path / "c", "none")
    assert code == 0 and "-m pytest -q" in calls[-1]
