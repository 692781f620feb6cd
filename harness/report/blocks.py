"""The pieces of a report page: figures, tables, notes and sections, plus the build context.

Every figure and table carries the data behind it (a DataFrame written as CSV beside the page), a
caption that says what to see, and the commands that regenerate it.
"""
from __future__ import annotations

import re
import sys
import time
from dataclasses import dataclass, field

import pandas as pd


def slug(text: str) -> str:
    return re.sub(r"[^A-Za-z0-9]+", "-", text).strip("-").lower()


@dataclass
class Figure:
    """A PNG figure (base64), its caption, the CSV data behind it and the regenerating commands."""

    key: str
    title: str
    png_b64: str
    caption: str
    data: pd.DataFrame | None = None
    commands: list = field(default_factory=list)
    width_px: int = 0


@dataclass
class Table:
    """A table shown in the page (``shown``: formatted strings) and written as CSV (``data``)."""

    key: str
    title: str
    data: pd.DataFrame
    caption: str = ""
    commands: list = field(default_factory=list)
    shown: pd.DataFrame | None = None
    #: optional CSS class per cell (same shape as ``shown``), e.g. "pass"/"fail"
    classes: pd.DataFrame | None = None


@dataclass
class Note:
    """A paragraph; ``kind`` is "info" or "missing" (a source module not in this build)."""

    text: str
    kind: str = "info"


@dataclass
class Section:
    title: str
    blocks: list = field(default_factory=list)
    intro: str = ""
    subsections: list = field(default_factory=list)

    @property
    def anchor(self) -> str:
        return slug(self.title)


class Context:
    """State of one report build: options, progress on stderr, a cache of runs."""

    def __init__(self, quick: bool = False, jobs: int | None = None, progress: bool = True,
                 cases_cmd: str = ""):
        self.quick = quick
        self.jobs = jobs
        self.show_progress = progress
        self.t0 = time.perf_counter()
        self.runs: dict = {}
        self.cases_cmd = cases_cmd
        self.timings: dict = {}

    def progress(self, text: str):
        if self.show_progress:
            print(f"[report {time.perf_counter() - self.t0:6.1f} s] {text}", file=sys.stderr,
                  flush=True)

    def run(self, case: str, solver: str = "rk4", h=None, params=None, **kw):
        """:func:`harness.simulate.run`, cached by its arguments (one run feeds several figures)."""
        from ..simulate import run

        key = (case, solver, h, tuple(sorted((params or {}).items())), tuple(sorted(kw.items())))
        if key not in self.runs:
            hs = "" if h is None else f" h={h:g}"
            ps = " ".join(f"{k}={v}" for k, v in (params or {}).items())
            self.progress(f"{case} {ps} run {solver}{hs}")
            self.runs[key] = run(case, solver, h=h, params=params or None, **kw)
        return self.runs[key]


def run_command(case: str, solver: str = "rk4", h=None, params=None, **kw) -> str:
    """The ``python -m harness run`` command line that reproduces a run's data."""
    parts = ["python -m harness run", case, f"--solver {solver}"]
    if h is not None:
        parts.append(f"--h {h:g}")
    for k, v in (params or {}).items():
        parts.append(f"--set {k}={v}")
    for k, v in kw.items():
        if v is True:
            parts.append("--" + k.replace("_", "-"))
        elif v not in (None, False):
            parts.append(f"--{k.replace('_', '-')} {v:g}")
    return " ".join(parts)
