"""Progress on stderr, drawn by tqdm: one bar for counted work (a sweep's runs, the gate's checks,
random trees), for a run's simulated time, or for the stage a long build is in (the report).

When is it shown (:func:`shown`, the same rule for every command and API function):

- ``None`` (the default): only when the stream is a terminal, so logs, pipes, CI jobs and
  captured test output stay clean;
- ``True`` ("asked", ``--progress``): also when it is not a terminal; then in a Jupyter kernel it
  is tqdm's notebook widget and elsewhere one plain line per update (no carriage returns in a log);
- ``False`` (``--quiet``): never.

tqdm's own environment overrides apply too (``TQDM_DISABLE=1``, ``TQDM_NCOLS=...``).
"""
from __future__ import annotations

import importlib.util
import os
import sys
import time

__all__ = ["Bar", "add_arguments", "shown", "wanted"]

#: plain-line mode: at most one line per this many seconds from :meth:`Bar.to` (a run's clock)
LINE_INTERVAL_S = 1.0


def _is_tty(stream) -> bool:
    try:
        return bool(stream.isatty())
    except (AttributeError, ValueError):      # no isatty, or a closed stream
        return False


def _columns(stream) -> int:
    try:
        return os.get_terminal_size(stream.fileno()).columns
    except (AttributeError, ValueError, OSError):
        return 0


def _in_notebook() -> bool:
    """True inside a Jupyter kernel (IPython already imported by the kernel, never by us)."""
    ipy = sys.modules.get("IPython")
    ip = getattr(ipy, "get_ipython", lambda: None)() if ipy else None
    return ip is not None and "IPKernelApp" in getattr(ip, "config", {})


def shown(requested: bool | None = None, stream=None) -> bool:
    """Whether progress is shown on ``stream`` (default stderr) for ``requested`` (see the module)."""
    if requested is None:
        return _is_tty(stream if stream is not None else sys.stderr)
    return bool(requested)


def add_arguments(parser, quiet_help: str = "no progress on stderr"):
    """``--quiet`` and ``--progress`` (mutually exclusive) on a subcommand's parser."""
    g = parser.add_mutually_exclusive_group()
    g.add_argument("--quiet", action="store_true", help=quiet_help)
    g.add_argument("--progress", action="store_true",
                   help="show progress on stderr even when it is not a terminal (default: only on a "
                        "terminal; one line per update in a log)")


def wanted(args) -> bool | None:
    """The request for :func:`shown` from the parsed ``--quiet`` / ``--progress`` (None: decide by
    the terminal)."""
    if getattr(args, "quiet", False):
        return False
    return True if getattr(args, "progress", False) else None


class Bar:
    """A progress bar on stderr; every method is a no-op when progress is not shown.

    Parameters
    ----------
    total : number of items (runs, checks, trees), or the end time [s] for :meth:`to`; None for a
        stage display without a count (:meth:`update` with the stage's text).
    desc : what is in progress, shown first ("sweep crane", "gate", "report").
    enabled : None (terminal only), True, False (see the module docstring).
    unit : the item's name ("run", "check", "tree", "s").
    stream : default ``sys.stderr`` (looked up when the bar is made, so pytest's capture works).

    The bar is drawn from its first update (lines logged before go out as plain lines) and closes
    itself when the count reaches ``total``.
    """

    def __init__(self, total=None, desc: str = "", enabled: bool | None = None, unit: str = "run",
                 stream=None):
        self.stream = stream if stream is not None else sys.stderr
        self.enabled = shown(enabled, self.stream)
        self.desc, self.unit = desc, unit
        self._total = total
        self.n = 0
        self.t0 = time.perf_counter()
        self._last_line = -float("inf")
        self._tqdm = None
        self._closed = False
        if not self.enabled:
            self.mode = "off"
        elif _is_tty(self.stream):
            self.mode = "tty"
        elif _in_notebook():
            self.mode = "notebook"
        else:
            self.mode = "lines"

    # -- the count ------------------------------------------------------------------------------
    @property
    def total(self):
        return self._total

    @total.setter
    def total(self, value):
        self._total = value
        if self._tqdm is not None:
            self._tqdm.total = value
            self._tqdm.refresh()

    def _format(self):
        """tqdm's ``bar_format``: its default for counted items; the time for a run's clock; the
        whole text for a stage (:meth:`_stage`)."""
        if self._total is None:
            return "{desc}"
        if self.unit == "s":
            return "{desc}: {percentage:3.0f}%|{bar}| t = {n:.4g}/{total:.4g} s [{elapsed}<{remaining}]"
        return None

    def _stage(self, what: str) -> str:
        return f"[{self.desc} {time.perf_counter() - self.t0:6.1f} s] {what}"

    def _bar(self):
        if self._tqdm is None:
            from tqdm import tqdm

            kw = dict(total=self._total, desc=self.desc, unit=self.unit, leave=True,
                      bar_format=self._format(), mininterval=0.1)
            if self.mode == "notebook":
                if importlib.util.find_spec("ipywidgets") is not None:
                    from tqdm.notebook import tqdm as tqdm_notebook

                    self._tqdm = tqdm_notebook(**kw)
                    return self._tqdm
                self.mode = "tty"         # no ipywidgets: the text bar (a notebook shows it too)
            sized = _columns(self.stream) > 0   # a pty of size 0x0 (some containers) draws nothing
            self._tqdm = tqdm(**kw, file=self.stream, dynamic_ncols=sized,
                              ncols=None if sized else 100, nrows=None if sized else 20)
        return self._tqdm

    def _line(self, what: str):
        from tqdm import tqdm

        if self._total is None:
            text = self._stage(what)
        else:
            text = tqdm.format_meter(self.n, self._total, time.perf_counter() - self.t0,
                                     prefix=self.desc, unit=self.unit, postfix=what or None,
                                     bar_format=self._format())
        print(text, file=self.stream, flush=True)

    def update(self, what: str = "", n: int = 1):
        """``n`` more items done (``what``: the item just finished, or the stage now entered)."""
        self.n += n
        if self.mode == "off" or self._closed:
            return
        if self.mode == "lines":
            self._line(what)
        elif self._total is None:
            bar = self._bar()
            bar.set_description_str(self._stage(what), refresh=False)
            bar.update(n)
            bar.refresh()          # a stage is shown at once, whatever tqdm's mininterval
        else:
            bar = self._bar()
            bar.set_postfix_str(what[:80], refresh=False)
            bar.update(n)
        if self._total is not None and self._total > 0 and self.n >= self._total:
            self.close()

    def to(self, value: float, total: float | None = None):
        """Set the position (a run's time ``t`` of ``t_end`` [s]); the call form of
        :func:`harness.simulate.run`'s ``progress(t, t_end)``."""
        if total is not None and total != self._total:
            self.total = total
        if self.mode == "off" or self._closed:
            self.n = value
            return
        if self.mode == "lines":
            self.n = value
            now = time.perf_counter()
            if now - self._last_line >= LINE_INTERVAL_S:
                self._last_line = now
                self._line("")
            return
        bar = self._bar()
        bar.update(value - bar.n)
        self.n = value

    __call__ = to

    def log(self, text: str):
        """A line of text (above the bar on a terminal)."""
        if self.mode == "off":
            return
        if self._tqdm is not None and not self._closed:
            self._tqdm.write(text, file=self.stream)
        else:
            print(text, file=self.stream, flush=True)

    def close(self):
        if self._closed:
            return
        self._closed = True
        if self._tqdm is not None:
            self._tqdm.close()

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()
        return False
