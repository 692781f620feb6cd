"""The examples of the user docs are executed, so that the docs cannot go stale.

A fenced block in ``docs/extending.md``, ``docs/method.md`` or ``docs/engines.md`` is taken when the line before it is a
marker comment:

* ``<!-- file: NAME -->``: the block is written to ``NAME`` in a fresh working directory (a model
  file, a solver module, a gate configuration);
* ``<!-- run -->`` on a ``python`` block: the block is executed there, in one namespace per page, in
  page order (with the working directory on ``sys.path``);
* ``<!-- run -->`` on a ``sh`` block: each ``python -m harness ...`` line is run in-process through
  :func:`harness.cli.main` and must exit 0; the ``# ...`` lines after it are the output it must
  contain, as fragments separated by ``...`` (whitespace runs compared as one space; a fragment's
  numbers ``key=VALUE`` and ``key~VALUE`` are compared as ``tests/shown_numbers.py`` says: one unit
  in the last digit shown, or an upper bound for a value at round-off).

The plugin section's entry points are compared with ``examples/plugin/pyproject.toml``.  Twins show
that a wrong expected number, a failing command and a broken Python block are caught.
"""
from __future__ import annotations

import contextlib
import io
import re
import shlex
import sys
import tomllib
from dataclasses import dataclass
from pathlib import Path

import pytest

import shown_numbers

ROOT = Path(__file__).resolve().parents[1]
PAGES = ("docs/extending.md", "docs/method.md", "docs/engines.md", "docs/recursive.md")
_MARK = re.compile(r"<!--\s*(file:\s*(?P<file>\S+)|(?P<run>run))\s*-->")
_FENCE = re.compile(r"^```(\w*)\s*$")


@dataclass
class Block:
    page: str
    line: int          # 1-based line of the block's first content line
    lang: str
    text: str
    file: str | None   # write to this file
    run: bool          # execute it


def blocks(page: str) -> list[Block]:
    """The fenced blocks of ``page`` (relative to the project root), with their markers."""
    lines = (ROOT / page).read_text().splitlines()
    out, i = [], 0
    while i < len(lines):
        m = _FENCE.match(lines[i])
        if not m:
            i += 1
            continue
        j = i + 1
        while j < len(lines) and not lines[j].startswith("```"):
            j += 1
        prev = next((lines[k] for k in range(i - 1, -1, -1) if lines[k].strip()), "")
        mark = _MARK.fullmatch(prev.strip())
        out.append(Block(page, i + 2, m.group(1), "\n".join(lines[i + 1:j]) + "\n",
                         mark.group("file") if mark else None, bool(mark and mark.group("run"))))
        i = j + 1
    return out


def _squash(text: str) -> str:
    return " ".join(text.split())


def shell_steps(text: str) -> list[tuple[str, list[str]]]:
    """``(command arguments, expected fragments)`` of a ``sh`` block."""
    steps: list[tuple[str, list[str]]] = []
    for raw in text.splitlines():
        line = raw.strip()
        if line.startswith("python -m harness "):
            steps.append((line[len("python -m harness "):], []))
        elif line.startswith("#") and steps:
            steps[-1][1].extend(_squash(f) for f in line[1:].split("...") if f.strip())
        elif line:
            raise AssertionError(f"unexpected line in a runnable sh block: {raw!r}")
    return steps


def run_cli(args: str) -> tuple[int, str]:
    from harness.cli import main

    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        code = main(shlex.split(args))
    return code, out.getvalue() + err.getvalue()


def check_shell(block: Block):
    for args, expected in shell_steps(block.text):
        code, output = run_cli(args)
        where = f"{block.page}:{block.line}: python -m harness {args}"
        assert code == 0, f"{where} exited {code}:\n{output}"
        flat = _squash(output)
        for frag in expected:
            found = (shown_numbers.fragment_in(frag, output) if shown_numbers.has_numbers(frag)
                     else frag in flat)
            assert found, f"{where}: output lacks {frag!r}:\n{output}"


def execute(page: str, workdir: Path, monkeypatch, only=None):
    """Write and run the marked blocks of ``page`` in ``workdir`` (``only``: a block filter)."""
    monkeypatch.chdir(workdir)
    monkeypatch.syspath_prepend(str(workdir))
    ns: dict = {"__name__": "__docs__"}
    taken = [b for b in blocks(page) if b.file or b.run]
    for b in taken:
        if only is not None and not only(b):
            continue
        if b.file:
            (workdir / b.file).write_text(b.text)
        elif b.lang == "python":
            exec(compile(b.text, f"{b.page}:{b.line}", "exec"), ns)
        elif b.lang == "sh":
            check_shell(b)
        else:
            raise AssertionError(f"{b.page}:{b.line}: cannot run a {b.lang!r} block")
    return taken


@pytest.fixture
def fresh_modules():
    """Forget the modules the docs' files define (each test imports its own copies)."""
    yield
    for name in ("cart_bucket", "my_solvers", "my_chain"):
        sys.modules.pop(name, None)


@pytest.mark.parametrize("page", PAGES)
def test_page_examples_run(page, tmp_path, monkeypatch, capsys, fresh_modules):
    taken = execute(page, tmp_path, monkeypatch)
    assert any(b.run for b in taken), f"{page} has no runnable example"


def test_extending_covers_what_it_promises():
    """The page's runnable examples exercise each part of the API it describes."""
    text = "".join(b.text for b in blocks("docs/extending.md") if b.file or b.run)
    for call in ("m.coordinates(", "m.prescribed(", "m.law(", "m.add_body(", "unilateral=True",
                 "gate=", "m.add_damper(", "m.add_point_force(", "m.add_output(", "m.stop_when(",
                 "SweepDefaults(", "report = dict(", "m.add_potential(",
                 "m.add_generalized_force(", "param_info", "state_params", "check_params",
                 "run cart_bucket.py:CartBucket", "cases cart_bucket.py:CartBucket", "sweep ",
                 "gate --config", "--set", "ev.F(", "ev.mass_matrix_and_rhs(", "ev.rates(",
                 "Param(", "assert_delta_E("):
        assert call in text, call


def test_plugin_entry_points_match_the_example():
    """The entry points shown in docs/extending.md are those of examples/plugin/pyproject.toml."""
    shown = [b for b in blocks("docs/extending.md") if b.lang == "toml" and "entry-points" in b.text]
    assert len(shown) == 1
    doc = tomllib.loads(shown[0].text)["project"]["entry-points"]
    real = tomllib.loads((ROOT / "examples/plugin/pyproject.toml").read_text())["project"]["entry-points"]
    assert doc == real


# -- twins: the checks above can fail ---------------------------------------------------------------
def test_twin_wrong_expected_number_is_caught(tmp_path, monkeypatch, fresh_modules):
    (tmp_path / "page").mkdir()
    execute("docs/extending.md", tmp_path, monkeypatch, only=lambda b: b.file == "cart_bucket.py")
    good = Block("twin", 1, "sh", "python -m harness run cart_bucket.py:CartBucket --out r\n"
                 "# cart-bucket rk4: status=ok t=4s delta_E=4.818e-06 ...\n", None, True)
    check_shell(good)
    bad = Block("twin", 1, "sh", good.text.replace("4.818e-06", "4.820e-06").replace("--out r",
                                                                                     "--out r2"),
                None, True)
    with pytest.raises(AssertionError, match="output lacks"):
        check_shell(bad)
    out = "cart-bucket DOP853: status=ok t=4s delta_E=1.837e-14 delta_K=6.8e-13 events=2"
    assert shown_numbers.fragment_in("status=ok t=4s delta_E~2e-14", out)
    assert not shown_numbers.fragment_in("status=ok t=4s delta_E~1e-15", out)   # above the bound
    assert not shown_numbers.fragment_in("t=4s status=ok", out)                   # another order


def test_twin_failing_command_and_broken_block_are_caught(tmp_path, monkeypatch, fresh_modules):
    monkeypatch.chdir(tmp_path)
    with pytest.raises(AssertionError, match="exited 2"):
        check_shell(Block("twin", 1, "sh", "python -m harness run no_such_file.py:Case\n", None, True))
    with pytest.raises(AssertionError, match="unexpected line"):
        shell_steps("pip install something\n")
    page = tmp_path / "docs" / "x.md"
    page.parent.mkdir()
    page.write_text("<!-- run -->\n```python\nassert 1 == 2, 'stale'\n```\n")
    monkeypatch.setattr(sys.modules[__name__], "ROOT", tmp_path)
    with pytest.raises(AssertionError, match="stale"):
        execute("docs/x.md", tmp_path, monkeypatch)


@pytest.mark.slow
def test_report_plan_of_the_docs_model(tmp_path, monkeypatch, fresh_modules):
    """The report plan declared on the page's model gives a report section (points, chains)."""
    execute("docs/extending.md", tmp_path, monkeypatch, only=lambda b: b.file == "cart_bucket.py")
    code, output = run_cli("report --quick --cases cart_bucket.py:CartBucket --no-gate --jobs 1 "
                           "--out rep")
    assert code == 0, output
    html = (tmp_path / "rep" / "index.html").read_text()
    for part in ("Cart with a draining bucket", "Schematic at t = 0", "Checking function",
                 "Convergence table", "Work-precision"):
        assert part in html, part
