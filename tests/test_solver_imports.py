"""The solver contract's import rule (solvers/base.py, rule 6): ``solvers`` imports nothing from
``harness`` (so there is no import cycle between the two packages)."""
from __future__ import annotations

import ast
import os
import subprocess
import sys

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))


def harness_imports(source: str) -> list[str]:
    """The ``harness`` modules a Python source imports (anywhere in it, also inside functions)."""
    found = []
    for node in ast.walk(ast.parse(source)):
        if isinstance(node, ast.Import):
            found += [a.name for a in node.names if a.name.split(".")[0] == "harness"]
        elif isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
            if node.module.split(".")[0] == "harness":
                found.append(node.module)
    return found


def test_no_solver_module_imports_harness():
    folder = os.path.join(ROOT, "solvers")
    bad = {}
    for name in sorted(os.listdir(folder)):
        if name.endswith(".py"):
            with open(os.path.join(folder, name), encoding="utf-8") as fh:
                found = harness_imports(fh.read())
            if found:
                bad[name] = found
    assert not bad, bad


def test_loading_every_solver_loads_no_harness_module():
    code = ("import sys, solvers; solvers.load_all(); "
            "print(sorted(m for m in sys.modules if m == 'harness' or m.startswith('harness.')))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, cwd=ROOT,
                         env={**os.environ, "PYTHONPATH": ROOT}, check=True).stdout
    assert out.strip() == "[]", out


def test_the_import_check_sees_a_harness_import():
    """Seeded failure: an import inside a function, and a plain one, are found."""
    src = "import numpy\ndef f():\n    from harness.problem import SingularMassMatrix\nimport harness.checking\n"
    assert sorted(harness_imports(src)) == ["harness.checking", "harness.problem"]
    assert harness_imports("from .base import Solver\nimport numpy as np\n") == []
