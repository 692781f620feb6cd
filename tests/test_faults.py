"""Faults with real processes, signals and files: kills at named instants, concurrent writers, orphans,
a full disk, foreign folders.  Afterwards the old output set is complete or the new one is, never a
mix and never nothing; no temporary is left after the next run; no child outlives a killed parent.

The narrow windows are hit with the fault hook of :mod:`harness.outputs`: ``HARNESS_FAULT_PAUSE=NAME``
makes the process announce point NAME in ``$HARNESS_FAULT_FILE`` and sleep there."""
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


def _env(**extra):
    env = dict(os.environ)
    env["PYTHONPATH"] = str(ROOT) + os.pathsep + env.get("PYTHONPATH", "")
    env.pop("HARNESS_FAULT_PAUSE", None)
    env.update({k: str(v) for k, v in extra.items()})
    return env


def harness(args, cwd, **env):
    return subprocess.run([sys.executable, "-m", "harness", *args], cwd=cwd, env=_env(**env),
                          capture_output=True, text=True, timeout=300)


def _default_sigint():
    # a background job of a non-interactive shell inherits SIGINT ignored (POSIX), and Python then
    # keeps it ignored: the child gets the default so that the test means the same wherever it runs
    signal.signal(signal.SIGINT, signal.SIG_DFL)


def start(args, cwd, point, fault_file, **env):
    """Start ``python -m harness ARGS`` that pauses at fault point ``point``."""
    return subprocess.Popen([sys.executable, "-m", "harness", *args], cwd=cwd,
                            env=_env(HARNESS_FAULT_PAUSE=point, HARNESS_FAULT_FILE=fault_file, **env),
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            preexec_fn=_default_sigint)


def wait_point(fault_file: Path, point: str, n: int = 1, timeout: float = 120.0) -> list[int]:
    """The pids that announced ``point`` (waits until ``n`` have)."""
    t0 = time.monotonic()
    while time.monotonic() - t0 < timeout:
        if fault_file.exists():
            pids = [int(line.split()[2]) for line in fault_file.read_text().splitlines()
                    if line.split()[1] == point]
            if len(pids) >= n:
                return pids
        time.sleep(0.05)
    raise AssertionError(f"fault point {point} not reached in {timeout} s")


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
    wait_point(ff, point)
    p.send_signal(sig)
    out, err = p.communicate(timeout=60)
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
    tmp = old_run
    ff = tmp / "faults.txt"
    # the first writer holds the lock for 3 s at the swap; the second waits for it, then writes
    first = start(RUN + ["--h", "0.005", "--out", "out"], tmp, "before-swap", ff,
                  HARNESS_FAULT_SLEEP=3)
    wait_point(ff, "before-swap")
    second = subprocess.Popen([sys.executable, "-m", "harness", *RUN, "--h", "0.004", "--out", "out"],
                              cwd=tmp, env=_env(), stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                              text=True)
    assert first.wait(60) == 0 and second.wait(60) == 0, second.stderr.read()
    assert run_set(tmp / "out") == (0.004, 500)
    assert not temporaries(tmp)


def test_second_writer_gives_up_naming_the_holder(old_run):
    tmp = old_run
    ff = tmp / "faults.txt"
    first = start(RUN + ["--h", "0.005", "--out", "out"], tmp, "before-swap", ff, HARNESS_FAULT_SLEEP=20)
    try:
        pid = wait_point(ff, "before-swap")[0]
        r = harness(RUN + ["--h", "0.004", "--out", "out"], tmp, HARNESS_LOCK_WAIT=0.5)
        assert r.returncode == 2
        assert r.stderr.strip() == (f"error: {tmp / 'out'} is being written by another harness "
                                    f"process (pid {pid}); waited 0.5 s: try again when it has "
                                    f"finished")
    finally:
        first.kill()
        first.wait()
    assert run_set(tmp / "out") == (0.01, 200)


@pytest.mark.parametrize("sig", [signal.SIGKILL, signal.SIGTERM])
def test_sweep_workers_die_with_their_parent(tmp_path, sig):
    ff = tmp_path / "faults.txt"
    p = start(["sweep", "oscillator", "--solvers", "rk4", "--h", "0.02,0.01", "--jobs", "2",
               "--no-cache", "--out", "sw"], tmp_path, "worker-start", ff)
    workers = wait_point(ff, "worker-start", n=2)
    assert all(alive(w) for w in workers)
    p.send_signal(sig)
    p.wait(60)
    t0 = time.monotonic()
    while any(alive(w) for w in workers) and time.monotonic() - t0 < 10:
        time.sleep(0.1)
    assert not any(alive(w) for w in workers), "orphaned workers"
    assert not (tmp_path / "sw").exists() and not temporaries(tmp_path)


REPORT = ["report", "--quick", "--cases", "oscillator", "--no-gate", "--jobs", "2"]


def test_report_killed_keeps_the_old_report_and_no_orphans(tmp_path):
    r = harness(REPORT + ["--out", "rep"], tmp_path)
    assert r.returncode == 0, r.stderr
    before = (tmp_path / "rep" / "index.html").read_bytes()
    ff = tmp_path / "faults.txt"
    p = start(REPORT + ["--out", "rep"], tmp_path, "worker-start,before-swap", ff)
    workers = wait_point(ff, "worker-start", n=1)
    p.send_signal(signal.SIGKILL)
    p.wait(60)
    t0 = time.monotonic()
    while any(alive(w) for w in workers) and time.monotonic() - t0 < 10:
        time.sleep(0.1)
    assert not any(alive(w) for w in workers)
    assert (tmp_path / "rep" / "index.html").read_bytes() == before
    # killed inside the swap window: the old report is still whole
    ff.unlink()
    p = start(REPORT + ["--out", "rep", "--jobs", "1"], tmp_path, "before-swap", ff)
    wait_point(ff, "before-swap")
    p.send_signal(signal.SIGKILL)
    p.wait(60)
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
