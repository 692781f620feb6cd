"""Reference solutions of a sweep: the exact solution or a tight run checked by a second method,
cached on disk (keyed by the case, its parameters, the grid, the solvers and every source file that
can change a number; payload verified by its digest)."""
from __future__ import annotations

import functools
import hashlib
import inspect
import json
import math
import os
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Callable

import numpy as np

#: the tight reference and its independent check (:mod:`harness.settings` says why these)
from ..settings import CHECK_SOLVER, REFERENCE_SOLVER, SAME_TIME, cache_root  # noqa: F401


def _code_files() -> list[Path]:
    """Every source file that can change a reference's numbers: the harness (but its report) and
    the solvers, sorted."""
    root = Path(__file__).resolve().parents[2]
    files = [f for f in (root / "harness").rglob("*.py") if "report" not in f.relative_to(root).parts]
    return sorted(files + list((root / "solvers").glob("*.py")))


def _digest_files(files, hsh):
    for f in files:
        try:
            hsh.update(f.read_bytes())
        except OSError:
            hsh.update(str(f).encode())
    return hsh


@functools.lru_cache(maxsize=1)
def _sources_digest() -> str:
    """sha256 of :func:`_code_files` (read once per process: the sources do not change under it)."""
    return _digest_files(_code_files(), hashlib.sha256()).hexdigest()


def _code_hash(case) -> str:
    """sha256 over the case module's source and every source file a reference depends on."""
    hsh = _digest_files([Path(inspect.getfile(type(case)))], hashlib.sha256())
    hsh.update(_sources_digest().encode())
    return hsh.hexdigest()[:16]


def default_cache_dir() -> Path | None:
    """``references/`` below the harness's cache root (:func:`harness.settings.cache_root`), or
    None when caching is off."""
    root = cache_root()
    return None if root is None else root / "references"


def reference_key(case, p: dict, t_end: float, dt: float, check: bool) -> dict:
    """The cache key of a reference: everything its numbers depend on."""
    from ..version import __version__

    return {"case": case.name, "params": {k: p[k] for k in sorted(p)}, "t_end": repr(float(t_end)),
            "dt": repr(float(dt)), "solver": REFERENCE_SOLVER, "check": CHECK_SOLVER if check else None,
            "harness": __version__, "code": _code_hash(case)}


@dataclass
class Reference:
    """The reference solution of one sweep on one grid ``t_k = k dt``.

    ``kind`` is ``"exact"`` (``case.exact(p)``) or ``"solver"`` (a tight run); ``q`` (m, rad) on ``t``;
    ``t_stop`` [s] is where it ends (a tip-over stops the reference too); ``info`` says how it was
    made and checked.
    """

    kind: str
    dt: float
    t: np.ndarray
    q: np.ndarray
    t_stop: float
    status: str
    info: dict = field(default_factory=dict)
    exact: Callable | None = None

    def at(self, t) -> np.ndarray:
        """The reference coordinates at times ``t`` (on its grid, or anywhere for an exact one)."""
        t = np.asarray(t, float)
        if self.exact is not None:
            return _exact_q(self.exact, t, self.q.shape[1])
        k = np.round(t / self.dt).astype(int)
        if np.any(np.abs(k * self.dt - t) > SAME_TIME * max(1.0, float(np.max(np.abs(t), initial=0)))) \
                or np.any(k >= len(self.t)):
            raise ValueError("time not on the reference grid")
        return self.q[k]


def _exact_q(fn, t, n):
    q = np.asarray(fn(t)[0], float)
    if q.ndim == 1:
        q = q[:, None]
    elif q.shape[0] == n and q.shape[1] == len(t) and n != len(t):
        q = q.T
    return q


def tight_run(case, spec, params, t_end, dt):
    from ..simulate import run

    return run(case, spec, params=params, t_end=t_end, output_dt=dt)


def _run_info(r) -> dict:
    return {"solver": r.solver, "status": r.status, "message": r.message, "t_stop": r.t_stop,
            "delta_E": r.delta_E, "delta_K": r.delta_K, "max_abs_C": r.max_abs_C,
            "n_steps": r.stats["n_steps"], "n_rhs": r.stats["n_rhs"], "n_events": len(r.events),
            "wall_s": r.stats["wall_s"]}


def _agreement(ta, qa, tb, qb):
    n = min(len(ta), len(tb))
    if n == 0:
        return math.nan
    return float(np.max(np.abs(qa[:n] - qb[:n])))


def get_reference(case, params: dict, t_end: float, dt: float, cache=True, check: bool = True,
                  log=None) -> Reference:
    """The reference of ``case`` on the grid ``t_k = k dt``, ``0 <= t_k <= t_end`` (see module doc).

    ``cache``: True (:func:`default_cache_dir`), False, or a folder.  ``check``: also run
    :data:`CHECK_SOLVER` and report its agreement (for an exact reference: the tight solver's
    agreement with the exact solution).
    """
    prep = prepare_reference(case, params, t_end, dt, cache=cache, check=check)
    if prep.ready is not None:
        return prep.ready
    runs = {}
    for which, spec in prep.needed:
        if log:
            log(f"reference: {spec} on {case.name} (t_end = {t_end:g} s, grid {dt:g} s)"
                if which == "reference" else f"reference check: {spec}")
        runs[which] = tight_run(case, spec, params, t_end, dt)
    return prep.finish(runs)


@dataclass
class PreparedReference:
    """A reference before its tight runs: ``ready`` (exact without check, or a cache hit) or the
    runs it still ``needed`` (``(which, spec)``, which = "reference" | "check"); :meth:`finish`
    builds it from those runs (wherever they were computed: the numbers do not depend on it)."""

    case: Any
    params: dict
    t_end: float
    dt: float
    key: dict
    path: Path | None
    check: bool
    ready: Reference | None = None
    needed: list = field(default_factory=list)
    exact: Callable | None = None
    q_exact: np.ndarray | None = None
    info: dict = field(default_factory=dict)

    def finish(self, runs: dict) -> Reference:
        if self.ready is not None:
            return self.ready
        dt, t_end, key, path = self.dt, self.t_end, self.key, self.path
        if self.exact is not None:
            info = dict(self.info)
            tgrid = np.arange(int(round(t_end / dt)) + 1) * dt
            r = runs["check"]
            info["check"] = _run_info(r)
            info["check"]["agreement"] = _agreement(tgrid, self.q_exact, r.t, r.q)
            info["agreement"] = info["check"]["agreement"]
            return Reference("exact", dt, tgrid, self.q_exact, float(tgrid[-1]), "ok", info,
                             self.exact)
        r = runs["reference"]
        info = {"kind": "solver", **_run_info(r), "grid_dt": dt, "t_end": t_end,
                "events_located": True, "restarted_at_breakpoints": True}
        if self.check:
            rc = runs["check"]
            info["check"] = _run_info(rc)
            info["check"]["agreement"] = _agreement(r.t, r.q, rc.t, rc.q)
            info["agreement"] = info["check"]["agreement"]
        ref = Reference("solver", dt, np.asarray(r.t, float), np.asarray(r.q, float),
                        float(r.t_stop), r.status, info)
        if path is not None and r.finished:
            _store_reference(path, ref, key, info)
        info["cache"] = {"path": str(path) if path else None, "hit": False, "key": key}
        return ref


def prepare_reference(case, params: dict, t_end: float, dt: float, cache=True,
                      check: bool = True) -> PreparedReference:
    """The first half of :func:`get_reference`: the exact solution or the cache, else the tight
    runs still needed (which the caller may run anywhere, e.g. in a process pool)."""
    p = case.resolve(params)
    ex = case.exact(p)
    n_grid = int(round(t_end / dt))
    tgrid = np.arange(n_grid + 1) * dt
    key = reference_key(case, p, t_end, dt, check)
    prep = PreparedReference(case, params, t_end, dt, key, None, check)
    if ex is not None:
        info = {"kind": "exact", "source": f"{type(case).__name__}.exact(p), the case's closed-form "
                                          f"solution", "grid_dt": dt, "t_end": t_end}
        n = len(case.setup(params).q0)
        q = _exact_q(ex, tgrid, n)
        if not check:
            prep.ready = Reference("exact", dt, tgrid, q, float(tgrid[-1]), "ok", info, ex)
        else:
            prep.exact, prep.q_exact, prep.info = ex, q, info
            prep.needed = [("check", REFERENCE_SOLVER)]
        return prep

    folder = None if cache is False else default_cache_dir() if cache is True else Path(cache)
    if folder is not None:
        digest = hashlib.sha256(json.dumps(key, sort_keys=True).encode()).hexdigest()[:20]
        path = folder / f"ref-{case.name}-{digest}.npz"
        prep.path = path
        hit = _load_reference(path, key)
        if hit is not None:
            t, q, info = hit
            info["cache"] = {"path": str(path), "hit": True, "key": key}
            prep.ready = Reference("solver", dt, t, q, float(info["t_stop"]), info["status"], info)
            return prep
    prep.needed = [("reference", REFERENCE_SOLVER)] + ([("check", CHECK_SOLVER)] if check else [])
    return prep


def _reference_digest(t, q, key_text: str, info_text: str) -> str:
    h = hashlib.sha256()
    for a in (t, q):
        h.update(str((a.dtype.str, a.shape)).encode())
        h.update(np.ascontiguousarray(a).tobytes())
    h.update(key_text.encode())
    h.update(info_text.encode())
    return h.hexdigest()


def _store_reference(path: Path, ref, key: dict, info: dict):
    """Write a reference to the cache atomically, with the digest of its arrays and texts; an
    unwritable cache gives one warning line and no caching."""
    from ..cache import warn
    from ..io import clean_for_json

    key_text, info_text = json.dumps(key, sort_keys=True), json.dumps(clean_for_json(info))
    tmp = path.with_name(path.name + f".{os.getpid()}.tmp.npz")
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        np.savez(tmp, t=ref.t, q=ref.q, key=key_text, info=info_text,
                 sha256=_reference_digest(ref.t, ref.q, key_text, info_text))
        os.replace(tmp, path)
    except OSError as exc:
        tmp.unlink(missing_ok=True)
        warn(f"reference cache {path.parent} is not writable ({exc.strerror}); continuing without "
             f"caching")


def _load_reference(path: Path, key: dict):
    """``(t, q, info)`` of a cached reference, verified against its digest; None when missing or
    stale (another key).  A corrupt entry (truncated, empty, wrong shape, tampered) is removed with
    one warning line and recomputed."""
    from ..cache import discard

    if not path.exists():
        return None
    try:
        with np.load(path, allow_pickle=False) as z:
            key_text, info_text = str(z["key"]), str(z["info"])
            if json.loads(key_text) != key:
                return None
            t, q = np.array(z["t"]), np.array(z["q"])
            ok = (str(z["sha256"]) == _reference_digest(t, q, key_text, info_text)
                  and t.ndim == 1 and q.ndim == 2 and len(t) == len(q))
            info = json.loads(info_text)
    except Exception as exc:  # noqa: BLE001  (zipfile, EOF, pickle, JSON, key errors: all corrupt)
        discard(path, f"unreadable ({type(exc).__name__})")
        return None
    if not ok:
        discard(path, "does not match its digest (edited or damaged)")
        return None
    return t, q, info



