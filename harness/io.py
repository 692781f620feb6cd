"""Writing runs to disk: a run's files as one output set (:mod:`harness.outputs`: replaced as a whole,
never over a folder the harness did not write), single files atomically (a temporary sibling renamed
at the end), so an interrupted write leaves the previous files, never half a file or a mixed set."""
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


def clean_for_json(o):
    """JSON has no inf/nan: write them as strings."""
    if isinstance(o, float) and not math.isfinite(o):
        return str(o)
    if isinstance(o, dict):
        return {k: clean_for_json(v) for k, v in o.items()}
    if isinstance(o, (list, tuple)):
        return [clean_for_json(v) for v in o]
    return o


def atomic_write_text(path: str | Path, text: str):
    """Write one file atomically (a temporary sibling renamed over it), mode 0666 less the umask."""
    from .outputs import file_mode

    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    try:
        os.chmod(tmp, file_mode())
        with os.fdopen(fd, "w") as fh:
            fh.write(text)
        os.replace(tmp, path)
    except BaseException:
        if os.path.exists(tmp):
            os.unlink(tmp)
        raise


def summary_json(summary: dict) -> str:
    return json.dumps(clean_for_json(summary), indent=2, default=_json_default) + "\n"


#: the files of a run's output set (``python -m harness run --out DIR``)
RUN_FILES = ("trajectory.csv", "events.csv", "summary.json")


def write_files_atomically(out_dir: str | Path, files: dict, kind: str) -> list:
    """Write ``{name: text}`` as the output set ``out_dir`` of command ``kind``, replaced as a whole
    (:func:`harness.outputs.write_set`): an interrupted write leaves the previous set."""
    from .outputs import write_set, write_text_files

    out = write_set(out_dir, kind, lambda d: write_text_files(d, files), files=files)
    return [out / name for name in files]


def check_run_out(out_dir) -> Path:
    """``run --out`` checked before the work (:func:`harness.outputs.check_target`)."""
    from .outputs import check_target

    return check_target(out_dir, files=RUN_FILES, kind="run")


def write_run(run, out_dir: str | Path):
    """``trajectory.csv``, ``summary.json`` and ``events.csv`` of a :class:`harness.simulate.Run`."""
    import pandas as pd

    traj = run.to_dataframe().to_csv(index=False, float_format="%.12g")
    ev = pd.DataFrame(run.events, columns=["t", "contact", "kind", "located"]).to_csv(index=False)
    texts = dict(zip(RUN_FILES, (traj, ev, summary_json(run.summary()))))
    return write_files_atomically(out_dir, texts, "run")
