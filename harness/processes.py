"""Worker processes that die with their parent, and SIGTERM handled like SIGINT.

Every process pool of the harness (sweeps, the report) comes from :func:`worker_pool`:

* a worker ignores SIGINT (Ctrl-C reaches the whole process group; the parent decides) and, on
  Linux, asks the kernel to kill it when its parent dies (``PR_SET_PDEATHSIG``), whatever signal
  killed the parent, SIGKILL included; elsewhere a watchdog thread checks the parent's pid twice a
  second;
* when the parent leaves the pool by an exception (an error, Ctrl-C, SIGTERM) the workers are
  killed at once instead of finishing their queue.

:func:`handle_termination` makes SIGTERM (what CI time-outs send) raise :class:`Terminated`, a
``KeyboardInterrupt``, so the same clean-up runs and the command exits 143 with one line.
"""
from __future__ import annotations

import contextlib
import ctypes
import os
import signal
import threading
import time

_PR_SET_PDEATHSIG = 1


class Terminated(KeyboardInterrupt):
    """SIGTERM (or SIGHUP) received; ``signum`` says which."""

    def __init__(self, signum: int):
        super().__init__(signal.Signals(signum).name)
        self.signum = signum


def _raise_terminated(signum, frame):
    raise Terminated(signum)


def handle_termination():
    """SIGTERM and SIGHUP raise :class:`Terminated` in the main thread, SIGINT ``KeyboardInterrupt``
    and is remembered (:mod:`harness.interrupts`); call from the main thread."""
    from . import interrupts

    for sig in (signal.SIGTERM, signal.SIGHUP):
        signal.signal(sig, _raise_terminated)
    interrupts.remember_sigint()


def exit_code(exc: KeyboardInterrupt) -> int:
    """128 + the signal number: 130 for SIGINT, 143 for SIGTERM."""
    return 128 + getattr(exc, "signum", signal.SIGINT)


def _watch_parent(ppid: int):
    while True:
        time.sleep(0.5)
        if os.getppid() != ppid:
            os._exit(1)


def _worker_init(ppid: int):
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    for sig in (signal.SIGTERM, signal.SIGHUP):
        signal.signal(sig, signal.SIG_DFL)
    try:
        ctypes.CDLL(None, use_errno=True).prctl(_PR_SET_PDEATHSIG, int(signal.SIGKILL), 0, 0, 0)
    except (OSError, AttributeError):
        pass
    if os.getppid() != ppid:  # the parent died before the request took effect
        os._exit(1)
    threading.Thread(target=_watch_parent, args=(ppid,), daemon=True).start()
    from .outputs import fault_point

    fault_point("worker-start")


def kill_pool(pool):
    """Stop a pool now: cancel its queue and kill its workers."""
    procs = list((getattr(pool, "_processes", None) or {}).values())
    pool.shutdown(wait=False, cancel_futures=True)
    for p in procs:
        with contextlib.suppress(OSError, AttributeError):
            p.kill()
    for p in procs:
        with contextlib.suppress(OSError, AttributeError, ValueError):
            p.join(timeout=5)


def new_pool(jobs: int):
    """A ``ProcessPoolExecutor`` of ``jobs`` workers (forked where the platform allows, so they
    inherit the compiled models) that die with this process."""
    import multiprocessing as mp
    from concurrent.futures import ProcessPoolExecutor

    ctx = mp.get_context("fork") if "fork" in mp.get_all_start_methods() else None
    return ProcessPoolExecutor(max_workers=jobs, mp_context=ctx, initializer=_worker_init,
                               initargs=(os.getpid(),))


@contextlib.contextmanager
def worker_pool(jobs: int):
    """:func:`new_pool` as a context: shut down normally on success, killed on any exception."""
    pool = new_pool(jobs)
    try:
        yield pool
    except BaseException:
        kill_pool(pool)
        raise
    pool.shutdown(wait=True)
