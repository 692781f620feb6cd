"""A Ctrl-C remembered, so that one swallowed on its way still stops the command.

Raised inside a ctypes callback (llvmlite's, while numba compiles) a ``KeyboardInterrupt`` is
printed and dropped by ctypes.  :func:`remember_sigint` installs a SIGINT handler that raises as
usual and also records the signal; :func:`raise_if_interrupted`, called before an output set is
written and when a command ends, raises it again.  This module imports nothing of the harness (the
output and process modules both use it).
"""
from __future__ import annotations

import signal

#: the signal number of a Ctrl-C received since :func:`remember_sigint` (0: none)
_interrupted = 0


def _raise_interrupt(signum, frame):
    global _interrupted
    _interrupted = signum
    raise KeyboardInterrupt("SIGINT")


def remember_sigint():
    """Forget earlier Ctrl-Cs and install the remembering handler (where SIGINT has Python's
    default handler; call from the main thread)."""
    global _interrupted
    _interrupted = 0
    if signal.getsignal(signal.SIGINT) in (signal.default_int_handler, _raise_interrupt):
        signal.signal(signal.SIGINT, _raise_interrupt)


def raise_if_interrupted():
    """Raise ``KeyboardInterrupt`` if a Ctrl-C arrived and was swallowed on its way."""
    if _interrupted:
        raise KeyboardInterrupt("SIGINT")
