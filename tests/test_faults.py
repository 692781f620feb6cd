"""Faults with real processes, signals and files: kills at named instants, concurrent writers, orphans,
a full disk, foreign folders.  Afterwards the old output set is complete or the new one is, never a
mix and never nothing; no temporary is left after the next run; no child outlives a killed parent.

The narrow windows are hit with the fault hook of :mod:`harness.outputs`: ``HARNESS_FAULT_PAUSE=NAME``
makes the process announce point NAME in ``$HARNESS_FAULT_FILE`` and sleep there.

Nothing here waits a fixed time or assumes how fast the machine is: a test waits for a condition (a
fault point announced in the file, a line read from a named pipe, a pid gone), with a generous
bound that only turns a hang into a failure.  A process held at a fault point stays there until
the test signals it (:data:`HOLD_S` is far beyond any bound; the held processes are killed when the
test ends), or until the test lets it go (:func:`release`, the fault file a named pipe)."""
from __future__ import annotations

import json
import os
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import pandas as pd
import pytest

ROOT = Path(__file__).resolve().parents[1]


#: the sleep at a fault point ($HARNESS_FAULT_SLEEP): "until signalled" (the test ends long before)
HOLD_S = 3600
#: bound on every wait for a condition [s]: a failure, never the mechanism
BOUND_S = 120.0

_started: list[subprocess.Popen] = []


@pytest.fixture(autouse=True)
def _no_process_left():
    """Kill whatever a test started and left running (a failed test, a process held at a point)."""
    yield
    while _started:
        p = _started.pop()
        if p.poll() is None:
            p.kill()
        p.wait(BOUND_S)
        for stream in (p.stdout, p.stderr):
            stream.close()


def _env(**extra):
    env = dict(os.environ)
    env["PYTHONPATH"] = str(ROOT) + os.pathsep + env.get("PYTHONPATH", "")
    env.pop("HARNESS_FAULT_PAUSE", None)
    env["HARNESS_FAULT_SLEEP"] = str(HOLD_S)
    env.update({k: str(v) for k, v in extra.items()})
    return env


def harness(args, cwd, **env):
    return subprocess.run([sys.executable, "-m", "harness", *args], cwd=cwd, env=_env(**env),
                          capture_output=True, text=True, timeout=300)


def _default_sigint():
    # a background job of a non-interactive shell inherits SIGINT ignored (POSIX), and Python then
    # keeps it ignored: the child gets the default so that the test means the same wherever it runs
    signal.signal(signal.SIGINT, signal.SIG_DFL)


#: ``python -c LOCK_SPY ARGS`` is ``python -m harness ARGS`` whose flock on a folder (the output's
#: parent, :class:`harness.outputs._ParentLock`) appends ``lock-busy PID`` to $HARNESS_TEST_LOCK_LOG
#: the first time it finds the lock held and ``lock-taken PID`` when it gets it; the lock is real
LOCK_SPY = """
import fcntl, os, runpy, stat, sys
real, log, told = fcntl.flock, os.environ["HARNESS_TEST_LOCK_LOG"], set()
def note(what, fd):
    fd = fd if isinstance(fd, int) else fd.fileno()
    if what not in told and stat.S_ISDIR(os.fstat(fd).st_mode):
        told.add(what)
        with open(log, "a") as fh:
            fh.write(f"{what} {os.getpid()}\\n")
def flock(fd, op):
    try:
        real(fd, op)
    except BlockingIOError:
        note("lock-busy", fd)
        raise
    if op & fcntl.LOCK_EX:
        note("lock-taken", fd)
fcntl.flock = flock
runpy.run_module("harness", run_name="__main__", alter_sys=True)
"""


def start(args, cwd, point=None, fault_file=None, lock_log=None, **env):
    """Start ``python -m harness ARGS`` that pauses at fault point ``point`` (announced in
    ``fault_file``); with ``lock_log``, its folder locks are reported there (:data:`LOCK_SPY`)."""
    if point is not None:
        env.update(HARNESS_FAULT_PAUSE=point, HARNESS_FAULT_FILE=fault_file)
    if lock_log is not None:
        env.update(HARNESS_TEST_LOCK_LOG=lock_log)
    cmd = ["-c", LOCK_SPY] if lock_log is not None else ["-m", "harness"]
    p = subprocess.Popen([sys.executable, *cmd, *args], cwd=cwd, env=_env(**env),
                         stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                         preexec_fn=_default_sigint)
    _started.append(p)
    return p


def wait_until(condition, what: str, running=(), timeout: float = BOUND_S):
    """Poll ``condition()`` until it is true (returns its value); fails at once when one of the
    processes ``running`` has ended meanwhile, and after ``timeout`` seconds (a hang)."""
    deadline = time.monotonic() + timeout
    while True:
        value = condition()
        if value:
            return value
        for p in running:
            if p.poll() is not None:
                out, err = p.communicate()
                raise AssertionError(f"{what}: pid {p.pid} ended first (exit {p.returncode})\n{err}")
        if time.monotonic() > deadline:
            raise AssertionError(f"{what}: not within {timeout:g} s")
        time.sleep(0.02)


def _lines(path: Path) -> list[list[str]]:
    """The complete lines of a file (a line being appended is left for the next look), split."""
    try:
        text = path.read_text()
    except FileNotFoundError:
        return []
    return [line.split() for line in text.split("\n")[:-1]]


def wait_point(fault_file: Path, point: str, n: int = 1, running=()) -> list[int]:
    """The pids that announced ``point`` (waits until ``n`` have)."""
    def pids():
        found = [int(w[2]) for w in _lines(fault_file) if w[1] == point]
        return found if len(found) >= n else None
    return wait_until(pids, f"fault point {point} x{n}", running)


def release(fifo: Path, running=()) -> list[str]:
    """Let go the process held at a fault point announced on the named pipe ``fifo`` (its
    announcement blocks until the pipe has a reader); returns the announced line, split."""
    fd = os.open(fifo, os.O_RDONLY | os.O_NONBLOCK)
    buf = bytearray()

    def line():
        try:
            buf.extend(os.read(fd, 4096))
        except BlockingIOError:         # the writer is there, its line not yet
            pass
        return buf.endswith(b"\n")
    try:
        wait_until(line, f"a fault point announced on {fifo.name}", running)
    finally:
        os.close(fd)
    return buf.decode().split()


def lock_events(log: Path) -> list[tuple[str, int]]:
    return [(w[0], int(w[1])) for w in _lines(log)]


def alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    # a zombie is dead for our purpose
    try:
        with open(f"/proc/{pid}/stat") as fh:
            return fh.read().split(")")[-1].split()[0] != "Z"
    except OSError:
        return False


def temporaries(folder: Path) -> list[str]:
    return sorted(p.name for p in folder.iterdir() if ".harness-tmp-" in p.name
                  or ".harness-old-" in p.name or p.name.endswith(".tmp"))


def run_set(folder: Path) -> tuple[float, int]:
    """``(h, n_steps)`` of a complete, consistent run set; fails on a partial or mixed one."""
    names = sorted(p.name for p in folder.iterdir())
    assert names == [".harness-output.json", "events.csv", "summary.json", "trajectory.csv"], names
    s = json.loads((folder / "summary.json").read_text())
    traj = pd.read_csv(folder / "trajectory.csv")
    h = s["stats"]["h"] if "stats" in s else s["h"]
    assert len(traj) == s["n_steps"] + 1, "trajectory and summary of different runs"
    assert traj["t"].iloc[1] == pytest.approx(h), "trajectory and summary of different runs"
    return h, s["n_steps"]


RUN = ["run", "oscillator", "--solver", "rk4", "--t-end", "2"]


@pytest.fixture(scope="module")
def old_run_template(tmp_path_factory):
    d = tmp_path_factory.mktemp("template")
    r = harness(RUN + ["--h", "0.01", "--out", "out"], d)
    assert r.returncode == 0, r.stderr
    assert run_set(d / "out") == (0.01, 200)
    return d / "out"


@pytest.fixture
def old_run(tmp_path, old_run_template):
    """A folder holding the complete set of a run with h = 0.01 s in ``out``."""
    shutil.copytree(old_run_template, tmp_path / "out")
    return tmp_path


#: (signal, fault point): SIGKILL at every instant; the handled signals where clean-up matters
KILLS = [(signal.SIGKILL, "before-write"), (signal.SIGKILL, "mid-write"),
         (signal.SIGKILL, "before-swap"), (signal.SIGKILL, "after-swap"),
         (signal.SIGINT, "mid-write"), (signal.SIGTERM, "before-swap"), (signal.SIGTERM, "after-swap")]


@pytest.mark.parametrize("sig, point", KILLS, ids=[f"{s.name}-{p}" for s, p in KILLS])
def test_run_killed_at_any_instant_leaves_old_or_new_set(old_run, sig, point):
    tmp = old_run
    ff = tmp / "faults.txt"
    p = start(RUN + ["--h", "0.005", "--out", "out"], tmp, point, ff)
    wait_point(ff, point, running=[p])          # held there until the signal
    p.send_signal(sig)
    out, err = p.communicate(timeout=BOUND_S)
    expected = {signal.SIGINT: 130, signal.SIGTERM: 143, signal.SIGKILL: -9}[sig]
    assert p.returncode == expected, err
    # the old set or (killed after the swap) the new one, complete and consistent
    h, n = run_set(tmp / "out")
    assert (h, n) == ((0.005, 400) if point == "after-swap" else (0.01, 200))
    if sig != signal.SIGKILL:
        assert "Traceback" not in err and len(err.strip().splitlines()) == 1, err
        assert not temporaries(tmp), "clean-up on a handled signal"
        return
    # the next run removes what the SIGKILL left and writes its own set
    r = harness(RUN + ["--h", "0.004", "--out", "out"], tmp)
    assert r.returncode == 0, r.stderr
    assert run_set(tmp / "out") == (0.004, 500)
    assert not temporaries(tmp)


def test_concurrent_writers_never_mix(old_run):
    """The first writer holds the lock at the swap (its announcement blocks on a named pipe) until
    the second has found the lock held; then the first swaps its set in and the second, after it,
    its own."""
    tmp = old_run
    hold, locks = tmp / "hold.fifo", tmp / "locks.txt"
    os.mkfifo(hold)
    first = start(RUN + ["--h", "0.005", "--out", "out"], tmp, "before-swap", hold, lock_log=locks,
                  HARNESS_FAULT_SLEEP=0)
    wait_until(lambda: ("lock-taken", first.pid) in lock_events(locks), "the first writer's lock",
               [first])
    second = start(RUN + ["--h", "0.004", "--out", "out"], tmp, lock_log=locks,
                   HARNESS_LOCK_WAIT=HOLD_S)
    wait_until(lambda: ("lock-busy", second.pid) in lock_events(locks),
               "the second writer finding the lock held", [first, second])
    assert release(hold, [first]) == ["fault-point", "before-swap", str(first.pid)]
    out, err = first.communicate(timeout=BOUND_S)
    assert first.returncode == 0, err
    out, err = second.communicate(timeout=BOUND_S)
    assert second.returncode == 0, err
    assert lock_events(locks) == [("lock-taken", first.pid), ("lock-busy", second.pid),
                                  ("lock-taken", second.pid)]
    assert run_set(tmp / "out") == (0.004, 500)
    assert not temporaries(tmp)


def test_second_writer_gives_up_naming_the_holder(old_run):
    tmp = old_run
    ff = tmp / "faults.txt"
    first = start(RUN + ["--h", "0.005", "--out", "out"], tmp, "before-swap", ff)
    pid = wait_point(ff, "before-swap", running=[first])[0]      # holds the lock until killed
    r = harness(RUN + ["--h", "0.004", "--out", "out"], tmp, HARNESS_LOCK_WAIT=0.5)
    assert r.returncode == 2, r.stderr
    assert r.stderr.strip() == (f"error: {tmp / 'out'} is being written by another harness "
                                f"process (pid {pid}); waited 0.5 s: try again when it has "
                                f"finished")
    assert first.poll() is None, "the holder left the swap before the second writer gave up"
    first.kill()
    first.wait(BOUND_S)
    assert run_set(tmp / "out") == (0.01, 200)


def _all_gone(pids):
    return lambda: not any(alive(w) for w in pids)


@pytest.mark.parametrize("sig", [signal.SIGKILL, signal.SIGTERM], ids=["SIGKILL", "SIGTERM"])
def test_sweep_workers_die_with_their_parent(tmp_path, sig):
    ff = tmp_path / "faults.txt"
    p = start(["sweep", "oscillator", "--solvers", "rk4", "--h", "0.02,0.01", "--jobs", "2",
               "--no-cache", "--out", "sw"], tmp_path, "worker-start", ff)
    workers = wait_point(ff, "worker-start", n=2, running=[p])
    assert all(alive(w) for w in workers)
    p.send_signal(sig)
    p.wait(BOUND_S)
    wait_until(_all_gone(workers), "orphaned workers: still alive")
    assert not (tmp_path / "sw").exists() and not temporaries(tmp_path)


REPORT = ["report", "--quick", "--cases", "oscillator", "--no-gate", "--jobs", "2"]


def test_report_killed_keeps_the_old_report_and_no_orphans(tmp_path):
    r = harness(REPORT + ["--out", "rep"], tmp_path)
    assert r.returncode == 0, r.stderr
    before = (tmp_path / "rep" / "index.html").read_bytes()
    ff = tmp_path / "faults.txt"
    p = start(REPORT + ["--out", "rep"], tmp_path, "worker-start,before-swap", ff)
    workers = wait_point(ff, "worker-start", n=1, running=[p])
    p.send_signal(signal.SIGKILL)
    p.wait(BOUND_S)
    wait_until(_all_gone(workers), "orphaned workers: still alive")
    assert (tmp_path / "rep" / "index.html").read_bytes() == before
    # killed inside the swap window: the old report is still whole
    ff.unlink()
    p = start(REPORT + ["--out", "rep", "--jobs", "1"], tmp_path, "before-swap", ff)
    wait_point(ff, "before-swap", running=[p])
    p.send_signal(signal.SIGKILL)
    p.wait(BOUND_S)
    assert (tmp_path / "rep" / "index.html").read_bytes() == before
    assert temporaries(tmp_path)  # what SIGKILL left ...
    r = harness(REPORT + ["--out", "rep", "--jobs", "1"], tmp_path)
    assert r.returncode == 0, r.stderr
    assert not temporaries(tmp_path)  # ... the next report removed
    assert (tmp_path / "rep" / "index.html").read_bytes() != before


FOREIGN = {
    "folder": (lambda d: (d / "results").mkdir() or (d / "results" / "notes.txt").write_text("notes"),
               "holds files the harness did not write (notes.txt)"),
    "file": (lambda d: (d / "results").write_text("a file"), "is a file, not a folder"),
}
SWEEP = ["sweep", "oscillator", "--solvers", "rk4", "--h", "0.02,0.01", "--jobs", "1"]


@pytest.mark.parametrize("cmd, target", [(REPORT, "folder"), (RUN, "file"), (SWEEP, "folder")],
                         ids=["report-folder", "run-file", "sweep-folder"])
def test_foreign_targets_are_refused_and_untouched(tmp_path, cmd, target):
    make, expect = FOREIGN[target]
    make(tmp_path)
    before = sorted((p.relative_to(tmp_path), p.read_bytes() if p.is_file() else None)
                    for p in tmp_path.rglob("*"))
    r = harness(cmd + ["--out", "results"], tmp_path)
    assert r.returncode == 2
    assert expect in r.stderr and len(r.stderr.strip().splitlines()) == 1, r.stderr
    after = sorted((p.relative_to(tmp_path), p.read_bytes() if p.is_file() else None)
                   for p in tmp_path.rglob("*"))
    assert after == before


def test_full_disk_one_line_old_set_intact(tmp_path):
    mnt = tmp_path / "small"
    mnt.mkdir()
    if subprocess.run(["mount", "-t", "tmpfs", "-o", "size=400k", "tmpfs", str(mnt)],
                      capture_output=True).returncode != 0:
        pytest.skip("cannot mount a small tmpfs here (needs root)")
    try:
        r = harness(RUN + ["--h", "0.01", "--out", str(mnt / "out")], tmp_path)
        assert r.returncode == 0, r.stderr
        r = harness(RUN + ["--h", "0.0005", "--out", str(mnt / "out")], tmp_path)  # ~1.5 MB: too big
        assert r.returncode == 1
        assert "No space left on device" in r.stderr and "Traceback" not in r.stderr
        assert len(r.stderr.strip().splitlines()) == 1, r.stderr
        assert run_set(mnt / "out") == (0.01, 200)
        assert not temporaries(mnt)
    finally:
        subprocess.run(["umount", str(mnt)], capture_output=True)


def test_twin_a_mixed_set_is_caught(old_run, tmp_path_factory):
    """The consistency check above can fail: the summary of one run beside the trajectory of
    another (what replacing the files one by one left) is rejected."""
    other = tmp_path_factory.mktemp("other")
    r = harness(RUN + ["--h", "0.005", "--out", "out"], other)
    assert r.returncode == 0, r.stderr
    shutil.copy(other / "out" / "summary.json", old_run / "out" / "summary.json")
    with pytest.raises(AssertionError, match="different runs"):
        run_set(old_run / "out")


def test_outputs_are_readable_by_others_as_the_umask_allows(old_run_template):
    """Files 0666 and folders 0777 less the umask (the run used the test process's umask)."""
    umask = os.umask(0o022)
    os.umask(umask)
    folder = old_run_template
    assert (folder.stat().st_mode & 0o777) == 0o777 & ~umask
    for f in folder.iterdir():
        assert (f.stat().st_mode & 0o777) == 0o666 & ~umask, f.name
