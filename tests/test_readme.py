"""The README's worked example runs as written."""
import math
import os
import re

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
    """``(argv, shown)`` for each README line ``python -m harness run ...`` followed by ``# ...``."""
    lines = [ln.strip() for ln in text.splitlines()]
    out = []
    for a, b in zip(lines, lines[1:]):
        if a.startswith("python -m harness run ") and b.startswith("#"):
            argv = a.split("#")[0].split()[3:]
            out.append((argv, b.lstrip("# ")))
    return out


def _close(shown: str, actual: str) -> bool:
    """A shown number is the printed one rounded to the digits shown."""
    try:
        v, w = float(shown.rstrip("Js")), float(actual.rstrip("Js"))
    except ValueError:
        return shown == actual
    mant = shown.rstrip("Js").lower().split("e")[0]
    digits = len(mant.replace("-", "").replace(".", "").lstrip("0")) or 1
    return math.isclose(float(f"{w:.{digits - 1}e}"), v, rel_tol=1e-12)


def assert_shown_output(argv, shown, capsys, page="README", exits=(0,)) -> str:
    """Run ``python -m harness`` with ``argv`` in-process; every ``key=value`` of ``shown`` is in
    its first printed line (rounded as shown).  Returns that line."""
    from harness.cli import main

    assert main(argv) in exits
    printed = capsys.readouterr().out.splitlines()[0]
    got = dict(kv.split("=", 1) for kv in printed.split() if "=" in kv)
    for kv in shown.split():
        if "=" in kv:
            key, val = kv.split("=", 1)
            assert key in got and _close(val, got[key]), f"{page} shows {kv}, the command prints {printed}"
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
    assert _close("4.069e-05", "4.069e-05") and _close("1.4e-09", "1.425e-09")
    assert not _close("2.050e-05", "4.107e-05") and not _close("1.4e-09", "1.46e-09")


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
