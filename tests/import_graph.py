"""The import graph of the product's modules (``harness``, ``solvers``, ``cases``), read from the
source: every ``import`` statement, at module level or inside a function (a function-local import
that closes a cycle is still a cycle, only a later one).

``from P import a`` is an edge to ``P.a`` when that is a module, else to ``P``; the import of a
module's parent package that Python does on the way (``from harness.case import X`` runs
``harness/__init__.py`` first) is not an edge: a package's ``__init__`` that imports nothing at its
top level adds no dependency.
"""
from __future__ import annotations

import ast
from collections import defaultdict
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
PACKAGES = ("harness", "solvers", "cases")


def modules(root: Path = ROOT, packages=PACKAGES) -> dict[str, Path]:
    """``{dotted name: file}`` of every product module (a package by its ``__init__.py``)."""
    out = {}
    for pkg in packages:
        for f in sorted((root / pkg).rglob("*.py")):
            parts = list(f.relative_to(root).with_suffix("").parts)
            if parts[-1] == "__init__":
                parts = parts[:-1]
            out[".".join(parts)] = f
    return out


def _targets(mod: str, is_pkg: bool, node, known) -> list[tuple[str, int]]:
    if isinstance(node, ast.Import):
        return [(a.name, node.lineno) for a in node.names if a.name in known]
    base = node.module or ""
    if node.level:
        parts = mod.split(".") if is_pkg else mod.split(".")[:-1]
        parts = parts[:len(parts) - (node.level - 1)]
        base = ".".join(parts + ([base] if base else []))
    out = []
    for a in node.names:
        sub = f"{base}.{a.name}"
        if sub in known:
            out.append((sub, node.lineno))
        elif base in known:
            out.append((base, node.lineno))
    return out


def graph(root: Path = ROOT, packages=PACKAGES) -> dict[str, dict[str, int]]:
    """``{module: {imported module: line of the first such import}}`` among product modules."""
    mods = modules(root, packages)
    g: dict[str, dict[str, int]] = defaultdict(dict)
    for mod, path in mods.items():
        tree = ast.parse(path.read_text(encoding="utf-8"), str(path))
        for node in ast.walk(tree):
            if isinstance(node, (ast.Import, ast.ImportFrom)):
                for target, line in _targets(mod, path.name == "__init__.py", node, mods):
                    if target != mod:
                        g[mod].setdefault(target, line)
        g.setdefault(mod, {})
    return dict(g)


def cycles(g: dict[str, dict[str, int]]) -> list[list[str]]:
    """The strongly connected components of more than one module (Tarjan), each sorted."""
    index, low, stack, on, out = {}, {}, [], set(), []
    counter = [0]

    def visit(v):
        index[v] = low[v] = counter[0]
        counter[0] += 1
        stack.append(v)
        on.add(v)
        for w in g.get(v, {}):
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in on:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            comp = []
            while True:
                w = stack.pop()
                on.discard(w)
                comp.append(w)
                if w == v:
                    break
            if len(comp) > 1:
                out.append(sorted(comp))

    for v in sorted(g):
        if v not in index:
            visit(v)
    return out


def describe(g, comp: list[str], root: Path = ROOT, packages=PACKAGES) -> str:
    """The edges inside one component, ``a -> b (file:line)``."""
    mods = modules(root, packages)
    lines = []
    for a in comp:
        for b, line in sorted(g[a].items()):
            if b in comp:
                lines.append(f"  {a} -> {b} ({mods[a].relative_to(root)}:{line})")
    return "\n".join(lines)


if __name__ == "__main__":
    gr = graph()
    for c in cycles(gr):
        print(len(c), "modules:", " ".join(c))
        print(describe(gr, c))
