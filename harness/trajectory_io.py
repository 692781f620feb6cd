"""Reading a trajectory computed by any simulator, and checking it against a model's column contract.

The contract (docs/check.md): a table with a header,

* ``t`` [s], strictly increasing, finite;
* one column per generalized coordinate, named as the model names it (``python -m harness cases NAME``
  shows the case; the harness's own ``trajectory.csv`` uses the same names) [m or rad];
* ``<name>_dot`` per coordinate [m/s or rad/s] (may be left out with ``differentiate``);
* optionally ``<name>_ddot`` per coordinate [m/s^2 or rad/s^2] (all of them or none).

Other columns are ignored.  Sources: a ``.csv`` file, a ``.npz`` archive (one array per name), a
``.parquet`` file (needs pyarrow), a pandas DataFrame, a mapping of names to arrays, or an object with
``to_dataframe()`` (a :class:`harness.simulate.Run`).  Every violation is an
:class:`harness.case.InputError` with one line saying what is wrong and what the contract expects.
"""
from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from .errors import InputError

#: file suffixes :func:`read_table` understands
SUFFIXES = (".csv", ".npz", ".parquet")


@dataclass(frozen=True)
class Samples:
    """A validated trajectory: ``t`` (N,) [s], ``q``, ``qd`` and (if given) ``qdd`` (N, n) in SI units,
    columns in the model's coordinate order; ``qd`` is None when the table had no velocities."""

    t: np.ndarray
    q: np.ndarray
    qd: np.ndarray | None
    qdd: np.ndarray | None
    source: str


def read_table(source) -> tuple[dict, str]:
    """``({column: 1-d float array}, description)`` of any supported source (module docstring)."""
    if hasattr(source, "to_dataframe"):
        source = source.to_dataframe()
    if hasattr(source, "columns") and hasattr(source, "to_numpy"):
        return {str(c): source[c].to_numpy() for c in source.columns}, "DataFrame"
    if isinstance(source, dict):
        return {str(k): np.asarray(v) for k, v in source.items()}, "mapping"
    path = Path(source)
    if path.suffix.lower() not in SUFFIXES:
        raise InputError(f"trajectory {str(path)!r}: unknown file type {path.suffix or '(none)'!r} "
                         f"(valid: {', '.join(SUFFIXES)})")
    if not path.is_file():
        raise InputError(f"trajectory {str(path)!r} does not exist or is not a file")
    suffix = path.suffix.lower()
    try:
        if suffix == ".npz":
            with np.load(path, allow_pickle=False) as z:
                return {k: np.asarray(z[k]) for k in z.files}, str(path)
        import pandas as pd

        if suffix == ".parquet":
            try:
                import pyarrow  # noqa: F401
            except ImportError:
                raise InputError(f"trajectory {str(path)!r}: reading .parquet needs pyarrow "
                                 f"(pip install pyarrow), or export .csv/.npz") from None
            df = pd.read_parquet(path)
        else:
            df = pd.read_csv(path)
    except InputError:
        raise
    except Exception as exc:  # a file that is not what its suffix says
        raise InputError(f"trajectory {str(path)!r} cannot be read as {suffix}: "
                         f"{str(exc).splitlines()[0] if str(exc) else type(exc).__name__}") from None
    return {str(c).strip(): df[c].to_numpy() for c in df.columns}, str(path)


def state_columns(t, names, q, qd) -> dict:
    """``{t, <name>, <name>_dot}`` of a trajectory given as arrays ``q``, ``qd`` of shape
    ``(len(t), len(names))``: the columns ``check`` reads (what an exporter writes)."""
    q, qd = np.asarray(q, float), np.asarray(qd, float)
    out = {"t": np.asarray(t, float)}
    out.update({nm: q[:, i] for i, nm in enumerate(names)})
    out.update({nm + "_dot": qd[:, i] for i, nm in enumerate(names)})
    return out


def expected_columns(names, velocities=True) -> str:
    """The contract's column list for coordinates ``names`` (for messages)."""
    cols = ["t", *names] + ([f"{n}_dot" for n in names] if velocities else [])
    return ", ".join(cols) + ", optional " + ", ".join(f"{n}_ddot" for n in names)


#: numpy's kinds of data that are not real numbers, and what a column of each holds
_NOT_REAL = {"c": "complex numbers", "b": "booleans", "M": "dates/times (datetime64)",
             "m": "time spans (timedelta64)", "U": "text", "S": "bytes", "V": "records"}


def _not_real(a: np.ndarray) -> str:
    """What a column holds instead of real numbers ("" if it holds them): numpy would take a complex
    column's real part (with a mere warning), booleans as 0/1 and dates as nanoseconds since 1970."""
    kind = _NOT_REAL.get(a.dtype.kind, "")
    if kind or a.dtype.kind != "O":
        return kind
    for v in a.ravel():         # an object column (pandas' for mixed cells): the first odd cell
        if isinstance(v, (bool, np.bool_)):
            return "booleans"
        if isinstance(v, (complex, np.complexfloating)):
            return "complex numbers"
        if isinstance(v, (np.datetime64, np.timedelta64)) or hasattr(v, "isoformat"):
            return "dates/times"
    return ""


def _as_float(cols, name, what):
    raw = np.asarray(cols[name])
    held = _not_real(raw)
    if held:
        fix = "t in seconds from the start, as floats" if name == "t" else "real numbers (floats)"
        raise InputError(f"{what}: column {name!r} holds {held}, not real numbers; give {fix}")
    try:
        a = np.asarray(raw, dtype=float)
    except (TypeError, ValueError):
        raise InputError(f"{what}: column {name!r} is not numeric") from None
    if a.ndim != 1:
        raise InputError(f"{what}: column {name!r} must be one-dimensional, has shape {a.shape}")
    return a


def samples_for(source, names, require_velocities=True, min_samples=2) -> Samples:
    """Read ``source`` and validate it against coordinates ``names`` (module docstring).

    ``require_velocities=False`` accepts a table without ``_dot`` columns (``qd`` is then None).
    """
    cols, what = read_table(source)
    names = list(names)
    dots = [f"{n}_dot" for n in names]
    ddots = [f"{n}_ddot" for n in names]
    found = ", ".join(cols) or "none"
    need = ["t", *names]
    missing = [c for c in need if c not in cols]
    has_dots = [c for c in dots if c in cols]
    if require_velocities or has_dots:
        missing += [c for c in dots if c not in cols]
    if missing:
        hint = "" if require_velocities or not has_dots else " (or none of the _dot columns)"
        if require_velocities and all(c in cols for c in need):
            hint = "; for positions only, pass --differentiate (differentiate=True)"
        raise InputError(f"{what}: missing column(s) {', '.join(missing)}{hint} "
                         f"(expected: {expected_columns(names)}; found: {found})")
    given = [c for c in ddots if c in cols]
    if given and len(given) != len(ddots):
        raise InputError(f"{what}: give all of {', '.join(ddots)} or none "
                         f"(missing {', '.join(c for c in ddots if c not in cols)})")
    arrays = {c: _as_float(cols, c, what) for c in need + (dots if has_dots else []) + given}
    lengths = {len(a) for a in arrays.values()}
    if len(lengths) != 1:
        raise InputError(f"{what}: columns have different lengths {sorted(lengths)}")
    for c, a in arrays.items():
        bad = np.flatnonzero(~np.isfinite(a))
        if bad.size:
            k = int(bad[0])
            at = f" (t = {arrays['t'][k]:.9g} s)" if c != "t" and np.isfinite(arrays["t"][k]) else ""
            raise InputError(f"{what}: column {c!r} has a NaN or inf at data row {k + 1}{at}; "
                             f"every value must be finite")
    t = arrays["t"]
    if len(t) < min_samples:
        raise InputError(f"{what}: {len(t)} samples, the quadrature needs at least {min_samples}")
    dt = np.diff(t)
    bad = np.flatnonzero(dt <= 0)
    if bad.size:
        k = int(bad[0])
        kind = "repeated" if dt[k] == 0 else "decreasing"
        raise InputError(f"{what}: t is {kind} at data rows {k + 1}-{k + 2} "
                         f"(t = {t[k]:.9g} then {t[k + 1]:.9g} s); t must be strictly increasing "
                         f"(sort the rows, drop repeated times)")

    def stack(cs):
        return np.column_stack([arrays[c] for c in cs]) if cs else np.empty((len(t), 0))

    return Samples(t=t, q=stack(names), qd=stack(dots) if has_dots else None,
                   qdd=stack(ddots) if given else None, source=what)
