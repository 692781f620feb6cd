"""Loading the generated numba module of a problem (compiled on first use, cached on disk).

The module source (:func:`harness.fast.source.numba_module`, the model's kernels) is written once
to the code cache (:func:`harness.cache.module_file`) and imported from there, so that numba's
``cache=True`` keeps the machine code beside it: a second process loads it instead of compiling.
With the cache disabled the file goes to a temporary folder (compiled in every process).

A fixed-step method's loop is the skeleton of :mod:`harness.fast.skeleton` with the method's step
kernel (:class:`solvers.base.StepKernel`), both plain Python: :func:`bind` jits them (the kernel's
functions inlined into the skeleton, the model's ``rhs`` inlined into the kernel's step) behind an
entry point ``loop_<kernel>`` that is appended to the module's text, so that its machine code is
cached beside the model's kernels.  The text carries a
fingerprint of the kernel's and the skeleton's source (numba's cache would not see an edit there).
"""
from __future__ import annotations

import functools
import hashlib
import importlib.util
import inspect
import json
import os
import sys
import tempfile
import time
import types
from pathlib import Path
from types import SimpleNamespace

_loaded: dict = {}
_TMP = None

#: the entry point of a method's loop in the model's module (its body is the bound skeleton)
_ENTRY = '''

# step kernel {name}: source {fingerprint}
@njit(cache=True, error_model='numpy')
def loop_{name}(y0, h, N, bps, split, par, stats, ts, ys, G, EV, info):
    _loop_{name}(y0, h, N, bps, split, par, stats, ts, ys, G, EV, info)
'''


def numba_available() -> bool:
    """True if numba can be imported (checked without importing it)."""
    return importlib.util.find_spec("numba") is not None


@functools.lru_cache(maxsize=None)
def _fingerprint(kernel) -> str:
    """A digest of the source of the kernel's module, the skeleton and this module (read once a
    process): the whole module of ``kernel.make``, so that a helper it calls at module level
    invalidates numba's cache of the loop too."""
    from . import linalg, skeleton

    h = hashlib.sha256()
    for obj in (inspect.getmodule(kernel.make) or kernel.make, skeleton, linalg, sys.modules[__name__]):
        try:
            h.update(inspect.getsource(obj).encode())
        except (OSError, TypeError):
            h.update(repr(obj).encode())
    h.update(repr((kernel.name, kernel.stats, kernel.uses_jacobian)).encode())
    return h.hexdigest()[:16]


def module_source(problem, kernel=None) -> str:
    """The numba module text: the model's kernels; with a step ``kernel`` also its loop's entry
    point and, if the kernel uses it, the Jacobian kernel (generated on first use, kept in the code
    cache)."""
    if kernel is None:
        return problem.numba_source
    src = problem.numba_source
    if kernel.uses_jacobian:
        from .. import cache
        from .source import jacobian_kernel

        entry = cache.load(problem.cache_key_text) if problem.cache_key_text else None
        jac = (entry or {}).get("numba_jac") or problem.memo.get("numba_jac")
        if jac is None:
            jac = jacobian_kernel(problem.eq, problem.model)
            problem.memo["numba_jac"] = jac
            if entry is not None:
                cache.store(problem.cache_key_text, {**{k: v for k, v in entry.items() if k != "key_text"},
                                                  "numba_jac": jac})
        src += "\n\n" + jac
    return src + _ENTRY.format(name=kernel.name, fingerprint=_fingerprint(kernel))


def _module_path(problem, src) -> Path:
    from .. import cache

    text = problem.cache_key_text or problem.model.name
    path = cache.module_file(text, src) if problem.cache_key_text else None
    if path is None:
        path = _temporary_folder() / f"nb_{cache.key_of(text + src)}.py"
        if not path.exists():
            path.write_text(src, encoding="utf-8")
    return path


def _temporary_folder() -> Path:
    """The folder of this process's numba modules when the code cache is off or not writable
    (``harness-nb-*`` in the temporary directory): made on first use and removed when the process
    exits, with the cache files numba wrote for its modules (:func:`_remove_temporary`)."""
    global _TMP
    if _TMP is None:
        from multiprocessing import util

        _TMP = Path(tempfile.mkdtemp(prefix="harness-nb-"))
        # a multiprocessing finalizer, not atexit: it also runs when a pool's worker ends (which
        # leaves by os._exit); a forked child does not inherit it
        util.Finalize(None, _remove_temporary, args=(_TMP, os.getpid()), exitpriority=0)
    return _TMP


def _remove_temporary(folder: Path, owner: int):
    """Remove ``folder`` (:func:`_temporary_folder`) and numba's cache folders of its modules (under
    ``$NUMBA_CACHE_DIR`` they lie elsewhere, in a subfolder named after ``folder``); only in the
    process that made it."""
    import shutil

    if os.getpid() != owner:
        return
    numba = {_numba_folder(m) for m in _loaded.values()
             if Path(getattr(m, "__file__", "") or "").parent == folder}
    for d in numba - {None, folder / "__pycache__"}:
        if d.name.startswith(folder.name + "_"):   # numba's subfolder of this folder alone
            shutil.rmtree(d, ignore_errors=True)
    shutil.rmtree(folder, ignore_errors=True)


def is_compiled(problem, kernel=None, function: str = "rhs_nb") -> bool:
    """True if numba's on-disk cache already holds the loop of ``kernel`` for this problem (None:
    the model's own kernel ``function`` of its plain module, e.g. ``rhs_nb``, which the adaptive
    solvers call, or ``post_all``)."""
    if problem.numba_source is None:
        return False
    from .. import cache

    if cache.cache_dir() is None or problem.cache_key_text is None:
        return False
    if kernel is not None and kernel.uses_jacobian and not has_jacobian_kernel(problem):
        return False
    src = module_source(problem, kernel)
    path = cache.cache_dir() / f"nb_{cache.key_of(problem.cache_key_text + src)}.py"
    # the folder numba uses: $NUMBA_CACHE_DIR's subfolder where that is set, else __pycache__
    folder = cache.numba_folders(path.parent)[-1]
    func = function if kernel is None else f"loop_{kernel.name}"
    return path.exists() and folder.is_dir() and any(folder.glob(f"{path.stem}.{func}-*.nbi"))


def has_jacobian_kernel(problem) -> bool:
    """True if the model's generated Jacobian kernel (``jac_nb``) is at hand: in this process or in
    the code cache."""
    from .. import cache

    if problem.memo.get("numba_jac") is not None:
        return True
    if cache.cache_dir() is None or problem.cache_key_text is None:
        return False
    return bool((cache.load(problem.cache_key_text) or {}).get("numba_jac"))


def load(problem, kernel=None):
    """The problem's compiled module (imported once per process), with the loop of ``kernel``
    bound if given.  ``module.load_s`` is the import time."""
    if problem.numba_source is None:
        raise RuntimeError("this problem has no generated numba module")
    # the module of a (problem, kernel) is found once: assembling its text, hashing it and (for a
    # kernel with a Jacobian) reading the code cache took a tenth of a short compiled run
    mine = problem.memo.setdefault("compiled_modules", {})
    if kernel in mine:
        return mine[kernel]
    path = _module_path(problem, module_source(problem, kernel))
    key = str(path)
    if key in _loaded:
        mine[kernel] = _loaded[key]
        return _loaded[key]
    t0 = time.perf_counter()
    name = "harness_nb_" + path.stem
    spec = importlib.util.spec_from_file_location(name, path)
    mod = importlib.util.module_from_spec(spec)
    sys.modules[name] = mod
    spec.loader.exec_module(mod)
    if kernel is not None:
        bind(mod, kernel)
    mod.load_s = time.perf_counter() - t0
    mod.jit_s = None
    _loaded[key] = mine[kernel] = mod
    return mod


def model_functions(mod, jit, inline):
    """The model's functions in kernel form from its compiled module: ``rhs`` inlined (one call
    site a stage, so the straight-line code is compiled once, inside the loop), the others called."""
    from .linalg import make_solve_compiled

    import numpy as np

    def zeros(n):
        return np.zeros(n)

    def zeros2(r, c):
        return np.zeros((r, c))

    def copy(a):
        return a.copy()

    return SimpleNamespace(rhs=inline(mod.rhs_nb.py_func), eom=mod.eom_nb,
                           jac=getattr(mod, "jac_nb", None), gaps=mod.gaps_nb, stops=mod.stops_nb,
                           solve=make_solve_compiled(jit), n=mod.N_Q, m=2 * mod.N_Q + 2, nc=mod.N_C,
                           ns=mod.N_S, zeros=inline(zeros), zeros2=inline(zeros2), copy=inline(copy))


def bind(mod, kernel):
    """Bind ``kernel``'s loop in ``mod``: the skeleton jitted with the kernel's functions inlined,
    called by the entry point ``loop_<name>``; returns the entry point."""
    from numba import njit

    from .skeleton import make_loop

    def jit(fn):
        # a copy of fn owned by this module: numba names a compiled function's symbol after its
        # module, qualified name and a per-process counter, so the skeleton (and the helpers it
        # calls) jitted for two models in two processes had one symbol name, and the second
        # model's loop, loaded from numba's cache, linked to the first one's skeleton
        own = types.FunctionType(fn.__code__, fn.__globals__, fn.__name__, fn.__defaults__, fn.__closure__)
        own.__kwdefaults__, own.__qualname__, own.__module__ = fn.__kwdefaults__, fn.__qualname__, mod.__name__
        return njit(error_model="numpy")(own)

    def inline(fn):
        return njit(inline="always", error_model="numpy")(fn)

    fns = model_functions(mod, jit, inline)
    kfns = tuple(inline(f) for f in kernel.make(fns, jit))
    # called, not inlined, by the entry point: it runs once a run, and a third level of inlining
    # (right-hand side into step into skeleton into entry) costs more than a second of JIT
    setattr(mod, f"_loop_{kernel.name}", jit(make_loop(kfns, fns, jit)))
    return getattr(mod, f"loop_{kernel.name}")


def warm(mod, problem, kernel=None, par=None):
    """Compile (or load from numba's cache) the module's loop of ``kernel`` and post-processing
    (None: only the kernels an adaptive run calls, ``rhs_nb``, ``gaps_nb``, ``stops_nb``; the others
    are compiled on first use); returns s."""
    if mod.jit_s is not None:
        return 0.0
    t0 = time.perf_counter()
    with _jit_lock(mod):
        _verify_numba_cache(mod)
        _guard_saves(mod)
        try:
            _warm_calls(mod, problem, kernel, par)
        except Exception as exc:  # noqa: BLE001  (numba raises pickle/EOF errors on damaged files)
            if not _numba_cache_files(mod):
                raise
            _discard_numba_cache(mod, f"unreadable ({type(exc).__name__})")
            _warm_calls(mod, problem, kernel, par)  # an empty index: numba compiles anew
        _record_numba_cache(mod)
    mod.jit_s = time.perf_counter() - t0
    return mod.jit_s


def _guard_saves(mod):
    """numba writes a function's cache files right after compiling it, and an OSError there (a full
    or read-only folder) went up through the call, where it looked like a damaged file: the
    module's files were removed and every later run compiled again.  Each cached function's save
    is wrapped here: a failed write is one warning line with the errno's text, the function just
    compiled is used, and the files on disk (those that load) are kept."""
    from .. import cache

    for obj in list(vars(mod).values()):
        store = getattr(obj, "_cache", None)
        save = getattr(store, "save_overload", None)
        if getattr(store, "cache_path", None) is None or getattr(save, "guarded", False):
            continue

        def guarded(sig, data, save=save, folder=store.cache_path):
            try:
                save(sig, data)
            except OSError as exc:
                cache.warn(f"numba cache {folder} is not writable ({exc.strerror or exc}); "
                           f"continuing without caching the compiled code")

        guarded.guarded = True
        store.save_overload = guarded


def _sums_path(mod) -> Path:
    return Path(mod.__file__).with_suffix(".nbsum")


def _digests(files) -> dict:
    """``{file name: SHA-256}``; a file that cannot be read is left out (numba cannot load it either,
    and :func:`warm` removes it as unreadable)."""
    out = {}
    for f in files:
        try:
            out[f.name] = hashlib.sha256(f.read_bytes()).hexdigest()
        except OSError:
            pass
    return out


def _records(mod) -> dict | None:
    """The digest records of ``mod``: ``{numba folder: {file name: SHA-256}}``, one per folder
    numba kept the module's files in (``__pycache__``, one ``$NUMBA_CACHE_DIR`` or another), so
    that a run with another ``$NUMBA_CACHE_DIR`` does not judge these files by those ones; ``{}``
    without a record (or with an earlier version's, one flat mapping), None if it is damaged."""
    try:
        recorded = json.loads(_sums_path(mod).read_text())
    except FileNotFoundError:
        return {}
    except (OSError, ValueError):
        return None
    if not isinstance(recorded, dict):
        return None
    folders = recorded.get("numba_folders", {})
    return folders if isinstance(folders, dict) else None


def _recorded_digests(mod) -> dict | None:
    """The recorded digests of the files in the folder numba uses now (None: no record)."""
    recorded = (_records(mod) or {}).get(str(_cache_folder(mod)))
    return recorded if isinstance(recorded, dict) else None


def _record_numba_cache(mod):
    """The SHA-256 of numba's cache files of ``mod``, as they are after a good load or compile
    (``<module>.nbsum`` beside the module, keyed by numba's folder, :func:`_records`; rewritten
    only when they changed), so that an edited file is never loaded."""
    from ..io import atomic_write_text

    files = _numba_cache_files(mod)
    if not files:
        return
    current = _digests(files)
    if _recorded_digests(mod) == current:
        return
    records = {**(_records(mod) or {}), str(_cache_folder(mod)): current}
    try:
        atomic_write_text(_sums_path(mod), json.dumps({"numba_folders": records}, sort_keys=True))
    except OSError:
        pass  # no record: the files are still checked by numba's own index


def _verify_numba_cache(mod):
    """Before numba loads its cache files of ``mod``: a file whose digest differs from the one
    recorded (:func:`_record_numba_cache`) was edited or damaged; all of the module's files are
    removed with one warning line and numba compiles anew.  (Files numba added since, for other
    signatures, are not judged here.)"""
    if not getattr(mod, "__file__", None) or not _sums_path(mod).exists():
        return
    records = _records(mod)
    recorded = None if records is None else records.get(str(_cache_folder(mod)))
    if records is not None and not isinstance(recorded, dict):
        return  # no record for the folder numba uses in this run: judged by numba, then recorded
    current = _digests(_numba_cache_files(mod))
    if recorded is None or any(n in recorded and recorded[n] != d for n, d in current.items()):
        _discard_numba_cache(mod, "does not match its digest (edited or damaged)")


def _discard_numba_cache(mod, why: str):
    """Remove numba's cache files of ``mod`` (in the folder numba uses now) and their digests, with
    one warning line."""
    from .. import cache

    cache.warn(f"cache entry {_sums_path(mod).with_suffix('')}.* (numba) {why}; recomputed")
    for f in _numba_cache_files(mod):
        f.unlink(missing_ok=True)
    _sums_path(mod).unlink(missing_ok=True)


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


def _numba_folder(mod) -> Path | None:
    """The folder numba keeps the cache files of ``mod`` in, as numba's locator chose it when the
    module's functions were decorated (``__pycache__`` beside it, the subfolder of
    ``$NUMBA_CACHE_DIR`` named after the module's folder, or numba's user-wide folder); None when
    no function of the module is cached."""
    for obj in vars(mod).values():
        path = getattr(getattr(obj, "_cache", None), "cache_path", None)
        if isinstance(path, str) and path:
            return Path(path)
    return None


def _numba_cache_files(mod) -> list:
    """numba's index and data files of module ``mod``, in the one folder numba uses for it
    (:func:`_numba_folder`): never the files of a module of the same name in another code cache
    that shares ``$NUMBA_CACHE_DIR``."""
    path = Path(getattr(mod, "__file__", "") or "")
    if not path.name:
        return []
    return sorted(f for f in _cache_folder(mod).glob(f"{path.stem}.*") if f.suffix in (".nbi", ".nbc"))


def _cache_folder(mod) -> Path:
    """:func:`_numba_folder`, else ``__pycache__`` beside the module."""
    return _numba_folder(mod) or Path(mod.__file__).parent / "__pycache__"


def _warm_calls(mod, problem, kernel, par):
    import numpy as np

    from .skeleton import buffers

    n = problem.n
    y0 = np.zeros(2 * n + 2)
    y0[:n] = 1.0  # any state: the loop runs no step (N = 0)
    if kernel is None:
        J = np.zeros(max(len(problem.contact_names), 1))
        mod.rhs_nb(0.0, y0, 0.0, J, True, np.empty_like(y0))
        mod.gaps_nb(0.0, y0, 0.0, np.empty(max(len(problem.contact_names), 1)))
        mod.stops_nb(0.0, y0, 0.0, np.empty(max(len(problem.stop_names), 1)))
        return
    _, bps, ts, ys, G, EV, info = buffers(problem, 1.0, 0.0, False, False)
    getattr(mod, f"loop_{kernel.name}")(y0, 1.0, 0, bps, False, par,
                                        np.zeros(len(kernel.stats)), ts, ys, G, EV, info)
    mod.post_all(np.empty(0), np.empty((0, 2 * n + 2)),
                 np.empty((0, 5 + len(problem.output_names) + len(problem.stop_names))))
