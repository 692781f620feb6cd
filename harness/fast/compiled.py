"""Loading the generated numba module of a problem (compiled on first use, cached on disk).

The module source (:func:`harness.fast.source.numba_module`) is written once to the code cache
(:func:`harness.cache.module_file`) and imported from there, so that numba's ``cache=True`` keeps the
machine code beside it: a second process loads it instead of compiling.  With the cache disabled the
file goes to a temporary folder (compiled in every process).
"""
from __future__ import annotations

import importlib.util
import os
import sys
import tempfile
import time
from pathlib import Path

_loaded: dict = {}
_TMP = None


def numba_available() -> bool:
    """True if numba can be imported (checked without importing it)."""
    return importlib.util.find_spec("numba") is not None


def _module_path(problem) -> Path:
    from .. import cache

    text = problem._cache_text or problem.model.name
    path = cache.module_file(text, problem._numba_src) if problem._cache_text else None
    if path is None:
        global _TMP
        if _TMP is None:
            _TMP = Path(tempfile.mkdtemp(prefix="harness-nb-"))
        path = _TMP / f"nb_{cache.key_of(text + problem._numba_src)}.py"
        if not path.exists():
            path.write_text(problem._numba_src, encoding="utf-8")
    return path


def is_compiled(problem) -> bool:
    """True if numba's on-disk cache already holds the loop of this problem's module."""
    if problem._numba_src is None:
        return False
    from .. import cache

    if cache.cache_dir() is None or problem._cache_text is None:
        return False
    path = cache.cache_dir() / f"nb_{cache.key_of(problem._cache_text + problem._numba_src)}.py"
    pyc = path.parent / "__pycache__"
    return path.exists() and pyc.is_dir() and any(pyc.glob(f"{path.stem}.rk4_loop-*.nbi"))


def load(problem):
    """The problem's compiled module (imported once per process).  ``module.load_s`` is the import
    time, ``module.jit_s`` the time of the first (compiling or cache-loading) call of its loop."""
    if problem._numba_src is None:
        raise RuntimeError("this problem has no generated numba module")
    path = _module_path(problem)
    key = str(path)
    if key in _loaded:
        return _loaded[key]
    t0 = time.perf_counter()
    name = "harness_nb_" + path.stem
    spec = importlib.util.spec_from_file_location(name, path)
    mod = importlib.util.module_from_spec(spec)
    sys.modules[name] = mod
    spec.loader.exec_module(mod)
    mod.load_s = time.perf_counter() - t0
    mod.jit_s = None
    _loaded[key] = mod
    return mod


def warm(mod, problem):
    """Compile (or load from numba's cache) the module's RK4 loop and post-processing; returns s."""
    import numpy as np

    if mod.jit_s is not None:
        return 0.0
    t0 = time.perf_counter()
    n = problem.n
    y0 = np.zeros(2 * n + 2)
    nc = len(problem.contact_names)
    mod.rk4_loop(y0, 1.0, 0, np.empty(0), False, np.empty(1), np.empty((1, 2 * n + 2)),
                 np.empty((1, nc)), np.zeros(7))
    mod.post_all(np.empty(0), np.empty((0, 2 * n + 2)),
                 np.empty((0, 5 + len(problem.output_names) + len(problem.stop_names))))
    mod.jit_s = time.perf_counter() - t0
    return mod.jit_s
