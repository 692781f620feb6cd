"""Writing runs to disk, atomically: every file goes to a temporary name and is renamed at the end,
so an interrupted write leaves the previous files (or none), never half a file."""
from __future__ import annotations

import json
import math
import os
import tempfile
from pathlib import Path

import numpy as np


def _json_default(o):
    if isinstance(o, (np.floating,)):
        return float(o)
    if isinstance(o, (np.integer,)):
        return int(o)
    if isinstance(o, np.ndarray):
        return o.tolist()
    return str(o)


def _clean(o):
    """JSON has no inf/nan: write them as strings."""
    if isinstance(o, float) and not math.isfinite(o):
        return str(o)
    if isinstance(o, dict):
        return {k: _clean(v) for k, v in o.items()}
    if isinstance(o, (list, tuple)):
        return [_clean(v) for v in o]
    return o


def atomic_write_text(path: str | Path, text: str):
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    try:
        with os.fdopen(fd, "w") as fh:
            fh.write(text)
        os.replace(tmp, path)
    except BaseException:
        if os.path.exists(tmp):
            os.unlink(tmp)
        raise


def summary_json(summary: dict) -> str:
    return json.dumps(_clean(summary), indent=2, default=_json_default) + "\n"


def write_files_atomically(out_dir: str | Path, files: dict) -> list:
    """Write ``{name: text}`` into ``out_dir``: every file to a temporary name first, then all renamed,
    so an interrupted write replaces none of the previous files."""
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    tmps = []
    try:
        for name, text in files.items():
            fd, tmp = tempfile.mkstemp(dir=out, prefix=f".{name}.", suffix=".tmp")
            with os.fdopen(fd, "w") as fh:
                fh.write(text)
            tmps.append((tmp, out / name))
        for tmp, dest in tmps:
            os.replace(tmp, dest)
    finally:
        for tmp, _ in tmps:
            if os.path.exists(tmp):
                os.unlink(tmp)
    return [out / name for name in files]


def write_run(run, out_dir: str | Path):
    """``trajectory.csv``, ``summary.json`` and ``events.csv`` of a :class:`harness.simulate.Run`."""
    import pandas as pd

    traj = run.to_dataframe().to_csv(index=False, float_format="%.12g")
    ev = pd.DataFrame(run.events, columns=["t", "contact", "kind", "located"]).to_csv(index=False)
    return write_files_atomically(out_dir, {"trajectory.csv": traj, "events.csv": ev,
                                            "summary.json": summary_json(run.summary())})
