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


def module_source(problem, kind: str = "rk4") -> str:
    """The numba module text: the kernels and the RK4 loop; for ``kind='ga'`` also the Jacobian
    kernel and the generalized-alpha loop (generated on first use, kept in the code cache)."""
    if kind == "rk4":
        return problem._numba_src
    from .. import cache
    from .loops import GA_LOOP
    from .source import jacobian_kernel

    entry = cache.load(problem._cache_text) if problem._cache_text else None
    jac = (entry or {}).get("numba_jac") or getattr(problem, "_numba_jac", None)
    if jac is None:
        jac = jacobian_kernel(problem.eq, problem.model)
        problem._numba_jac = jac
        if entry is not None:
            cache.store(problem._cache_text, {**{k: v for k, v in entry.items() if k != "key_text"},
                                              "numba_jac": jac})
    return problem._numba_src + "\n\n" + jac + "\n\n" + GA_LOOP


def _module_path(problem, src) -> Path:
    from .. import cache

    text = problem._cache_text or problem.model.name
    path = cache.module_file(text, src) if problem._cache_text else None
    if path is None:
        global _TMP
        if _TMP is None:
            _TMP = Path(tempfile.mkdtemp(prefix="harness-nb-"))
        path = _TMP / f"nb_{cache.key_of(text + src)}.py"
        if not path.exists():
            path.write_text(src, encoding="utf-8")
    return path


def is_compiled(problem, kind: str = "rk4") -> bool:
    """True if numba's on-disk cache already holds the loop of this problem's module."""
    if problem._numba_src is None:
        return False
    from .. import cache

    if cache.cache_dir() is None or problem._cache_text is None:
        return False
    if kind == "rk4":
        src = problem._numba_src
    else:
        entry = cache.load(problem._cache_text)
        if not entry or not entry.get("numba_jac"):
            return False
        src = module_source(problem, kind)
    path = cache.cache_dir() / f"nb_{cache.key_of(problem._cache_text + src)}.py"
    pyc = path.parent / "__pycache__"
    return path.exists() and pyc.is_dir() and any(pyc.glob(f"{path.stem}.{kind}_loop-*.nbi"))


def load(problem, kind: str = "rk4"):
    """The problem's compiled module (imported once per process).  ``module.load_s`` is the import
    time, ``module.jit_s`` the time of the first (compiling or cache-loading) call of its loop."""
    if problem._numba_src is None:
        raise RuntimeError("this problem has no generated numba module")
    path = _module_path(problem, module_source(problem, kind))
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
    mod.jit_rk4 = mod.jit_ga = None
    _loaded[key] = mod
    return mod


def warm(mod, problem, kind: str = "rk4"):
    """Compile (or load from numba's cache) the module's loop and post-processing; returns s."""
    if getattr(mod, "jit_" + kind, None) is not None:
        return 0.0
    t0 = time.perf_counter()
    with _jit_lock(mod):
        try:
            _warm_calls(mod, problem, kind)
        except Exception as exc:  # noqa: BLE001  (numba raises pickle/EOF errors on damaged files)
            damaged = _numba_cache_files(mod)
            if not damaged:
                raise
            from .. import cache

            cache.warn(f"cache entry {damaged[0].parent / Path(mod.__file__).stem}.* (numba) "
                       f"unreadable ({type(exc).__name__}); recomputed")
            for f in damaged:
                f.unlink(missing_ok=True)
            _warm_calls(mod, problem, kind)  # an empty index: numba compiles and caches anew
    setattr(mod, "jit_" + kind, time.perf_counter() - t0)
    return getattr(mod, "jit_" + kind)


class _jit_lock:
    """An exclusive file lock beside the module while its loops are compiled: a second process
    (e.g. another worker of a pool) waits, then loads the first one's result from numba's disk
    cache instead of compiling the same module at the same time."""

    def __init__(self, mod):
        self.path = str(getattr(mod, "__file__", "") or "") + ".jitlock"
        self.fh = None

    def __enter__(self):
        try:
            import fcntl

            self.fh = open(self.path, "a")
            fcntl.flock(self.fh, fcntl.LOCK_EX)
        except (ImportError, OSError):
            self.fh = None
        return self

    def __exit__(self, *exc):
        if self.fh is not None:
            import fcntl

            fcntl.flock(self.fh, fcntl.LOCK_UN)
            self.fh.close()
        return False


def _numba_cache_files(mod) -> list:
    """numba's index and data files of module ``mod``: in ``__pycache__`` beside it, or under
    ``$NUMBA_CACHE_DIR`` where that is set."""
    path = Path(getattr(mod, "__file__", "") or "")
    if not path.name:
        return []
    found = list((path.parent / "__pycache__").glob(f"{path.stem}.*"))
    if os.environ.get("NUMBA_CACHE_DIR"):
        found += Path(os.environ["NUMBA_CACHE_DIR"]).rglob(f"{path.stem}.*")
    return sorted(f for f in found if f.suffix in (".nbi", ".nbc"))


def _warm_calls(mod, problem, kind):
    import numpy as np

    n = problem.n
    y0 = np.zeros(2 * n + 2)
    y0[:n] = 1.0  # any state: the loop runs no step (N = 0)
    nc = len(problem.contact_names)
    if kind == "rk4":
        mod.rk4_loop(y0, 1.0, 0, np.empty(0), False, True, np.empty(1), np.empty((1, 2 * n + 2)),
                     np.empty((1, nc)), np.zeros(7))
    else:
        mod.ga_loop(y0, 1.0, 0, np.empty(0), False, 0.0, 0.0, 0.25, 0.5, 1e-10, 20, np.empty(1),
                    np.empty((1, 2 * n + 2)), np.empty((1, nc)), np.zeros(11))
    mod.post_all(np.empty(0), np.empty((0, 2 * n + 2)),
                 np.empty((0, 5 + len(problem.output_names) + len(problem.stop_names))))
