"""The product's modules import one another without a cycle, and the arrows point one way: from the
commands (CLI, report, gate, pytest helpers) down to the model and the errors, never back.

The graph is read from the source (``tests/import_graph.py``), function-local imports included, so
that no cycle hides behind an import moved into a function.  Twins: a cycle and an upward import
seeded into a throw-away package are found.
"""
from __future__ import annotations

import import_graph as ig

#: the command layer: nothing below it imports it
COMMANDS = ("harness.cli", "harness.__main__", "harness.report", "harness.gate", "harness.gate_cli",
            "harness.gate_output", "harness.pytest_plugin", "harness.testing", "harness.sweep.cli")
#: the bottom: these import nothing of the product but the modules named
BOTTOM = {"harness.errors": {"solvers.errors"}, "harness.version": set(), "harness.settings": set(),
          "harness.protocol": set(), "solvers.errors": set()}


def _is_command(mod: str) -> bool:
    return any(mod == c or mod.startswith(c + ".") for c in COMMANDS)


def upward_imports(g) -> list[str]:
    """``a -> b`` where ``b`` is a command module and ``a`` is not (cases may use the report's kit
    for their own sections: they are at the top, beside the commands)."""
    return [f"{a} -> {b} (line {line})" for a, targets in sorted(g.items()) for b, line in targets.items()
            if _is_command(b) and not _is_command(a) and not a.startswith("cases")]


def test_no_import_cycle():
    g = ig.graph()
    found = ig.cycles(g)
    assert not found, "\n".join(f"{len(c)} modules: {' '.join(c)}\n{ig.describe(g, c)}" for c in found)


def test_arrows_point_down_from_the_commands():
    g = ig.graph()
    assert not upward_imports(g)
    for mod, allowed in BOTTOM.items():
        assert set(g[mod]) <= allowed, (mod, g[mod])


def test_the_walk_sees_the_product():
    """The walk finds the modules and the edges it must (a walk that saw nothing would pass)."""
    g = ig.graph()
    assert len(g) > 60 and "harness.simulate" in g["harness.cli"]
    assert "harness.errors" in g["harness.case"] and "solvers.catalogue" in g["solvers"]


def test_twin_a_seeded_cycle_and_an_upward_import_are_found(tmp_path):
    pkg = tmp_path / "harness"
    pkg.mkdir()
    (pkg / "__init__.py").write_text("")
    (pkg / "a.py").write_text("from .b import x\n")
    (pkg / "b.py").write_text("def f():\n    from . import a  # a function-local import\n")
    (pkg / "model.py").write_text("def g():\n    from harness.cli import main\n")
    (pkg / "cli.py").write_text("from . import a\n")
    g = ig.graph(tmp_path, ("harness",))
    assert ig.cycles(g) == [["harness.a", "harness.b"]]
    assert upward_imports(g) == ["harness.model -> harness.cli (line 2)"]
