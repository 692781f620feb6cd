"""Disk cache of generated code, keyed by a hash of the model and of the generator.

A second process that compiles the same model loads the generated source instead of deriving and
printing it again.  The key text is a canonical description of everything the equations and the
generated law code depend on: the model's expressions (each distinct sub-expression once, atoms
by ``srepr`` with their assumptions: :class:`harness.symdiff.ExpressionText`, so the text grows
with the model's size, not with its expression trees'), its time laws' numbers, the form, the
harness version and a hash of the generator's own source files.  An entry
stores its full key text and is used only if that text equals the current one (a hash collision
or a stale file can never be returned).

Location: ``code/`` below the harness's cache root (:func:`harness.settings.cache_root`:
``$HARNESS_CACHE``, else ``$XDG_CACHE_HOME/harness`` or ``~/.cache/harness``), or
``$HARNESS_CODE_CACHE`` if set (``off`` disables this cache alone).  Entries are written atomically.
"""
from __future__ import annotations

import hashlib
import json
import os
from pathlib import Path

import sympy as sp

from .io import atomic_write_text
from .mass_flow import flow_text
from .settings import CACHE_OFF, cache_root

_GEN_HASH = None


def cache_dir() -> Path | None:
    """The code cache's folder, or None if caching is disabled."""
    env = os.environ.get("HARNESS_CODE_CACHE")
    if env is not None:
        return None if env.strip().lower() in CACHE_OFF else Path(env)
    root = cache_root()
    return None if root is None else root / "code"


#: the modules whose text shapes the generated code (``tests/test_codegen.py`` checks that every
#: harness module they import is listed)
GENERATOR_FILES = ("nielsen.py", "symdiff.py", "cse.py", "codegen.py", "model.py", "laws.py", "problem.py",
                   "protocol.py", "fast/source.py", "mass_flow.py", "spatial.py", "errors.py")


def generator_fingerprint() -> str:
    """Hash of the harness version and of the source files that shape the generated code."""
    global _GEN_HASH
    if _GEN_HASH is None:
        from .version import __version__
        from .fast.source import GENERATOR_VERSION

        here = Path(__file__).parent
        h = hashlib.sha256(f"{__version__}|{GENERATOR_VERSION}|{sp.__version__}".encode())
        for rel in GENERATOR_FILES:
            try:
                h.update((here / rel).read_bytes())
            except OSError:
                h.update(rel.encode())
        _GEN_HASH = h.hexdigest()
    return _GEN_HASH


def _law_text(law) -> str | None:
    form = law.form()
    return None if form is None else form.key_text()


def model_key_text(model, form: str = "nielsen") -> str | None:
    """Canonical text of everything the generated code of ``model`` depends on (None: uncacheable)."""
    from .symdiff import ExpressionText

    S = ExpressionText()  # expressions by reference, each distinct sub-expression defined once
    flows = [flow_text(model.mass_flow, S)] + [flow_text(b.mass_flow, S) for b in model.bodies]
    if None in flows:
        return None  # a mass-flow law without a canonical text
    parts = [f"gen={generator_fingerprint()}", f"form={form}",
             f"g={model.g!r} datum={model.datum!r} flow={flows[0]}",
             "q=" + S(list(model.q)), "qd=" + S(list(model.qd))]
    for ls in model.laws:
        lt = _law_text(ls.law)
        if lt is None:
            return None
        parts.append(f"law {ls.name} {ls.kind} {S(ls.symbol)} {lt}")
    for b in model.bodies:
        if b.spatial:
            parts.append(f"body {b.name} {S(b.mass)} {S(tuple(b.position))} {S(tuple(b.inertia))} "
                         f"{S(tuple(b.rotation))} {flow_text(b.mass_flow, S)}")
        else:
            parts.append(f"body {b.name} {S(b.mass)} {S(tuple(b.position))} {S(b.inertia)} "
                         f"{S(b.angle)} {flow_text(b.mass_flow, S)}")
    for s in model.springs:
        parts.append(f"spring {s.name} {S(s.deformation)} {s.stiffness!r} {s.unilateral} {s.gate}")
    for e in model.force_elements:
        parts.append(f"force {e.name} {S(e.deformation)} {e.stiffness!r} {e.damping!r} {e.gate}")
    for pf in model.point_forces:
        parts.append(f"point {pf.name} {S(tuple(pf.point))} {S(tuple(pf.force))} {pf.gate}")
    for tq in model.torques:
        parts.append(f"torque {tq.name} {tq.body} {S(tuple(tq.torque))} {tq.gate}")
    for gf in model.generalized_forces:
        parts.append("genforce " + S(list(gf)))
    for pot in model.potentials:
        parts.append("potential " + S(pot))
    for st in model.stops:
        parts.append(f"stop {st.name} {S(st.expr)} {st.status}")
    for nm, ex in model.outputs.items():
        parts.append(f"output {nm} {S(ex)}")
    return "\n".join(parts + ["expressions:", S.text()])


#: at most this many entries of each kind are kept (the least recently used are removed)
MAX_ENTRIES = 400


def numba_folders(folder: Path) -> list[Path]:
    """Where numba keeps the cache files of the modules in ``folder``: ``__pycache__`` beside them,
    or, with ``$NUMBA_CACHE_DIR``, the subfolder numba names after ``folder`` there (its name and
    the SHA-1 of its absolute path, as numba's ``_CacheLocator.get_suitable_cache_subpath``), so
    that two code caches sharing one ``$NUMBA_CACHE_DIR`` have a folder each."""
    found = [folder / "__pycache__"]
    root = os.environ.get("NUMBA_CACHE_DIR")
    if root:
        full = os.path.abspath(folder)
        found.append(Path(root) / f"{os.path.basename(full)}_{hashlib.sha1(full.encode()).hexdigest()}")
    return found


#: the files a numba module of the code cache has beside it: its digests of numba's cache files
#: (:mod:`harness.fast.compiled`) and its compile lock
MODULE_SIDECARS = (".nbsum", ".py.jitlock")


def _remove_module(f: Path):
    """A numba module of the code cache, its sidecars and numba's cache files of it."""
    f.unlink()
    for ext in MODULE_SIDECARS:
        f.with_name(f.stem + ext).unlink(missing_ok=True)
    for folder in numba_folders(f.parent):
        for c in folder.glob(f.stem + ".*"):
            c.unlink(missing_ok=True)


def _prune(d: Path, pattern: str, keep: int | None = None):
    """Remove the least recently used files matching ``pattern`` beyond ``keep`` (and, for numba
    modules, their sidecars and compiled files, :func:`_remove_module`)."""
    keep = MAX_ENTRIES if keep is None else keep
    try:
        files = sorted(d.glob(pattern), key=lambda f: f.stat().st_mtime)
    except OSError:
        return
    for f in files[:max(0, len(files) - keep)]:
        try:
            if f.suffix == ".py":
                _remove_module(f)
            else:
                f.unlink()
        except OSError:
            pass


def key_of(text: str) -> str:
    return hashlib.sha256(text.encode()).hexdigest()[:32]


_warned: set = set()


def warn(text: str):
    """One warning line on stderr (each text once per process)."""
    import sys

    if text not in _warned:
        _warned.add(text)
        print(f"warning: {text}", file=sys.stderr)


def payload_digest(payload: dict) -> str:
    """SHA-256 of an entry's payload (canonical JSON): verified on every load."""
    return hashlib.sha256(json.dumps(payload, sort_keys=True).encode()).hexdigest()


def discard(path: Path, why: str):
    """A corrupt cache file: say so in one line and remove it (it is recomputed)."""
    warn(f"cache entry {path} {why}; recomputed")
    try:
        path.unlink()
    except OSError:
        pass


def load(text: str | None, kind: str = "problem") -> dict | None:
    """The stored payload for ``text``, verified, or None (missing, stale or corrupt).

    An entry whose key text differs (a hash collision) is left alone; one that cannot be read, is
    not a JSON object or whose payload does not match its stored digest is removed with one warning
    line and recomputed by the caller.
    """
    d = cache_dir()
    if d is None or text is None:
        return None
    path = d / f"{kind}_{key_of(text)}.json"
    try:
        with open(path, encoding="utf-8") as fh:
            entry = json.load(fh)
    except (FileNotFoundError, NotADirectoryError):
        return None  # no entry (or no cache folder: store() says so)
    except (OSError, ValueError) as exc:
        discard(path, f"unreadable ({type(exc).__name__})")
        return None
    if not isinstance(entry, dict):
        discard(path, "is not a JSON object")
        return None
    if entry.get("key_text") != text:
        return None
    if "sha256" not in entry and "python" in entry:
        return None  # written before entries carried digests: recomputed and rewritten, silently
    payload = {k: v for k, v in entry.items() if k not in ("key_text", "sha256")}
    if entry.get("sha256") != payload_digest(payload):
        discard(path, "does not match its digest (edited or damaged)")
        return None
    try:
        os.utime(path)  # recently used: kept by the pruning
    except OSError:
        pass
    return payload


def store(text: str | None, payload: dict, kind: str = "problem") -> Path | None:
    """Write an entry for ``text`` atomically, with the digest of its payload; returns its path
    (None if caching is off; an unwritable cache gives one warning line and no caching)."""
    d = cache_dir()
    if d is None or text is None:
        return None
    payload = {k: v for k, v in payload.items() if k not in ("key_text", "sha256")}
    path = d / f"{kind}_{key_of(text)}.json"
    try:
        atomic_write_text(path, json.dumps({"key_text": text, "sha256": payload_digest(payload), **payload}))
        _prune(d, f"{kind}_*.json")
        return path
    except OSError as exc:
        warn(f"code cache {d} is not writable ({exc.strerror}); continuing without caching")
        return None


def module_file(text: str, source: str, prefix: str = "nb") -> Path | None:
    """A ``.py`` file holding ``source`` (written once, so that numba's own cache stays valid).

    The file name carries the key of ``text`` and of ``source``; an existing file is reused only if
    its content equals ``source``.
    """
    d = cache_dir()
    if d is None or text is None:
        return None
    name = f"{prefix}_{key_of(text + source)}.py"
    path = d / name
    try:
        if path.exists() and path.read_text(encoding="utf-8") == source:
            return path  # (not touched: numba's cache index checks the file's time stamp)
        atomic_write_text(path, source)
        _prune(d, f"{prefix}_*.py", keep=MAX_ENTRIES // 8)
        return path
    except OSError as exc:
        warn(f"code cache {d} is not writable ({exc.strerror}); continuing without caching")
        return None
