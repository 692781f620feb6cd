"""The unrolled SPD solve of harness/codegen.py against numpy.linalg.solve, dense and sparse."""
import math

import numpy as np
import pytest

from harness.codegen import elimination_order, emit_spd_solve


def tree_matrix(parents, rng):
    """An SPD matrix with the sparsity of a body tree (``M_ij != 0`` iff one of ``i, j`` is an
    ancestor of the other), built as ``J^T J`` from each body's ancestor chain."""
    n = len(parents)
    chain = []
    for k in range(n):
        anc, p = {k}, parents[k]
        while p >= 0:
            anc.add(p)
            p = parents[p]
        chain.append(anc)
    J = np.zeros((3 * n, n))
    for k in range(n):
        for i in chain[k]:
            J[3 * k:3 * k + 3, i] = rng.uniform(-1, 1, 3)
    return J.T @ J + 0.1 * np.eye(n)


def solve_with(lines, M, r, n):
    ns = {"math": math}
    for i in range(n):
        ns[f"r{i}"] = r[i]
        for j in range(n):
            ns[f"m{i}_{j}"] = M[i, j]
    exec("\n".join(lines), ns)
    return np.array([ns[f"a_{i}"] for i in range(n)])


def names(n):
    return [f"m{i}_{j}" for i in range(n) for j in range(n)], [f"r{i}" for i in range(n)]


@pytest.mark.parametrize("seed", range(6))
def test_sparse_solve_matches_numpy_in_any_listing(seed):
    rng = np.random.default_rng(seed)
    n = int(rng.integers(3, 15))
    parents = [-1] + [int(rng.integers(-1, k)) for k in range(1, n)]
    perm = rng.permutation(n)  # the coordinates listed in another order
    M = tree_matrix(parents, rng)[np.ix_(perm, perm)]
    r = rng.uniform(-1, 1, n)
    zero = [M[i, j] == 0 for i in range(n) for j in range(n)]
    mn, rn = names(n)
    sparse = emit_spd_solve(n, mn, rn, zero=zero)
    x = solve_with(sparse, M, r, n)
    assert np.allclose(x, np.linalg.solve(M, r), rtol=1e-12, atol=1e-12)
    # a tree pattern has no fill-in in minimum-degree order: every L entry is an M entry
    n_L = sum(ln.startswith("L_") and "math.sqrt" not in ln for ln in sparse)
    assert n_L == (sum(not z for z in zero) - n) // 2
    assert len("\n".join(sparse)) <= len("\n".join(emit_spd_solve(n, mn, rn)))


def test_twin_sparse_solve_with_a_wrong_pattern_is_wrong():
    """Marking a non-zero entry as structurally zero changes the solution: the check above sees it."""
    rng = np.random.default_rng(0)
    n = 6
    M = tree_matrix([-1, 0, 1, 2, 3, 4], rng)   # a chain: dense
    r = rng.uniform(-1, 1, n)
    zero = [False] * (n * n)
    zero[2 * n + 0] = zero[0 * n + 2] = True
    mn, rn = names(n)
    x = solve_with(emit_spd_solve(n, mn, rn, zero=zero), M, r, n)
    assert not np.allclose(x, np.linalg.solve(M, r), rtol=1e-6)


def test_dense_matrix_keeps_the_identity_order():
    n = 5
    assert elimination_order(n, [False] * n * n) == list(range(n)) == elimination_order(n, None)
    mn, rn = names(n)
    assert emit_spd_solve(n, mn, rn, zero=[False] * n * n) == emit_spd_solve(n, mn, rn)


def test_the_code_cache_key_covers_every_module_that_shapes_the_code():
    """Editing any harness module the generator imports changes the disk cache's key (a stale entry
    written by the old text would otherwise be served).  ``fast/linalg.py`` (the interpreted solve,
    called at run time), ``errors.py`` (exception classes) and ``cache.py`` itself do not shape the
    generated text."""
    import ast
    from pathlib import Path

    from harness.cache import GENERATOR_FILES

    root = Path(__file__).resolve().parent.parent / "harness"
    runtime_only = {"fast/linalg.py", "cache.py", "__init__.py", "errors.py"}
    listed = set(GENERATOR_FILES)
    for rel in GENERATOR_FILES:
        pkg = Path(rel).parent
        for node in ast.walk(ast.parse((root / rel).read_text())):
            if not isinstance(node, ast.ImportFrom) or not node.level:
                continue
            base = pkg
            for _ in range(node.level - 1):
                base = base.parent
            targets = [node.module] if node.module else [a.name for a in node.names]
            for mod in targets:
                dep = (base / mod.replace(".", "/")).with_suffix(".py").as_posix().lstrip("./")
                if (root / dep).is_file():
                    assert dep in listed | runtime_only, f"{rel} imports {dep}, which the cache key does not hash"


def test_cached_function_is_generated_once_and_equals_lambdify(tmp_path, monkeypatch, capsys):
    """``cached_function``: the first call builds the expressions and stores lambdify's source; a
    later one (another problem of the same model: a new process) takes it from the code cache
    without building, and evaluates to the same bits as ``sympy.lambdify``; another tag builds
    anew; a damaged entry is recomputed with one warning line."""
    import json

    import sympy as sp

    from harness.derived import cached_function
    from harness.model import Model
    from harness.problem import compile_model

    monkeypatch.setenv("HARNESS_CODE_CACHE", str(tmp_path))

    def problem():
        m = Model("cached")
        x, z = m.coordinates("x z")
        m.add_body("b", 2.0, (x, z), inertia=0)
        return compile_model(m)

    built = []
    x, z = sp.symbols("x z", real=True)

    def build():
        built.append(1)
        e = sp.sin(x) * sp.exp(z) / 3 + x**2
        return [[e.diff(x), e.diff(z)], [[e.diff(x, 2)]]]

    f = cached_function(problem(), "grad", ([x, z],), build)
    g = cached_function(problem(), "grad", ([x, z],), build)
    assert len(built) == 1
    ref = sp.lambdify(([x, z],), build(), "math")
    for q in ([0.3, -0.2], [1.7, 0.4]):
        assert f(q) == g(q) == ref(q)
    cached_function(problem(), "other tag", ([x, z],), build)
    assert len(built) == 3                     # the reference above, and the other tag
    entry = next(f for f in tmp_path.glob("derived_*.json") if "derived: grad" in f.read_text())
    data = json.loads(entry.read_text())
    data["python"] = data["python"].replace("return", "return -1.0 *")
    entry.write_text(json.dumps(data))
    h = cached_function(problem(), "grad", ([x, z],), build)
    assert h([0.3, -0.2]) == ref([0.3, -0.2]) and len(built) == 4
    assert "does not match its digest" in capsys.readouterr().err
