"""Issue 32, a user fault pass: impossible adaptive step bounds, gate outputs in places that cannot
be written, caches sharing one ``$NUMBA_CACHE_DIR``, a full numba cache, leaked temporary module
folders, non-real trajectory columns, a mount point as ``--out``, a deleted working directory and a
stdout that cannot be written.  Real files, real subprocesses, real mounts and signals.

A test that needs root's powers (mounting a small tmpfs) skips without them; one that needs a
process *without* them (a folder whose parent it may not write) runs as is for an ordinary user and,
for root, in a user namespace where it holds no capabilities (:func:`unprivileged`).  Nothing waits
a fixed time: a bound on a subprocess only turns a hang (what the faults did) into a failure."""
from __future__ import annotations

import contextlib
import json
import os
import re
import resource
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

ROOT = Path(__file__).resolve().parents[1]
#: bound on every subprocess and wait [s]: a failure, never the mechanism
BOUND_S = 300.0
RUN = ["run", "oscillator", "--solver", "rk4", "--t-end", "1"]


def _env(tmp: Path | None = None, **extra) -> dict:
    env = dict(os.environ)
    # no empty entry: Python cannot start with one (the working directory) when that is deleted
    env["PYTHONPATH"] = os.pathsep.join([str(ROOT)] + [p for p in env.get("PYTHONPATH", "")
                                                       .split(os.pathsep) if p])
    for k in ("HARNESS_FAULT_PAUSE", "HARNESS_CACHE", "HARNESS_CODE_CACHE", "NUMBA_CACHE_DIR"):
        env.pop(k, None)
    if tmp is not None:                     # the caches below the test's folder
        env["XDG_CACHE_HOME"] = str(tmp / "xdg")
    env.update({k: str(v) for k, v in extra.items()})
    return env


def harness(args, cwd, tmp=None, prefix=(), stdout=subprocess.PIPE, preexec_fn=None, **env):
    return subprocess.run([*prefix, sys.executable, "-m", "harness", *args], cwd=cwd,
                          env=_env(tmp, **env), stdout=stdout, stderr=subprocess.PIPE, text=True,
                          timeout=BOUND_S, preexec_fn=preexec_fn)


def one_line(r) -> str:
    """The single line of stderr (fails on a traceback or more lines)."""
    err = r.stderr.strip()
    assert "Traceback" not in err and len(err.splitlines()) == 1, err
    return err


def warnings(stderr: str) -> list[str]:
    return [line for line in stderr.splitlines() if line.startswith("warning:")]


def run_set(folder: Path) -> int:
    """``n_steps`` of the complete, consistent run set in ``folder``."""
    names = sorted(p.name for p in folder.iterdir())
    assert names == [".harness-output.json", "events.csv", "summary.json", "trajectory.csv"], names
    s = json.loads((folder / "summary.json").read_text())
    assert len(pd.read_csv(folder / "trajectory.csv")) == s["n_steps"] + 1, "a mixed set"
    return s["n_steps"]


@contextlib.contextmanager
def tmpfs(path: Path, size: str):
    """A small tmpfs mounted at ``path`` (root only: skips elsewhere), unmounted afterwards."""
    path.mkdir()
    if subprocess.run(["mount", "-t", "tmpfs", "-o", f"size={size}", "tmpfs", str(path)],
                      capture_output=True).returncode != 0:
        pytest.skip("cannot mount a small tmpfs here (needs root)")
    try:
        yield path
    finally:
        subprocess.run(["umount", "-l", str(path)], capture_output=True)


def fill(folder: Path, leave: int = 0):
    """Fill the file system of ``folder`` (a file ``filler``) until a write fails, but for ``leave``
    bytes (a file that size written first and removed at the end)."""
    spare = folder / "spare"
    if leave:
        spare.write_bytes(b"\0" * leave)
    with open(folder / "filler", "wb", buffering=0) as fh:
        with contextlib.suppress(OSError):
            while True:
                fh.write(b"\0" * 4096)
    spare.unlink(missing_ok=True)


def unprivileged() -> list[str]:
    """A command prefix under which a process has no power over file permissions: nothing for an
    ordinary user; for root a user namespace in which it is uid 1000 without capabilities (its
    files still belong to root outside, and the permission bits of root's files apply to it)."""
    if os.geteuid() != 0:
        return []
    prefix = ["unshare", "--user", "--map-user=1000", "--map-group=1000"]
    try:
        ok = subprocess.run(prefix + ["true"], capture_output=True).returncode == 0
    except OSError:
        ok = False
    if not ok:
        pytest.skip("running as root, and no user namespace to drop root's rights")
    return prefix


@contextlib.contextmanager
def read_only(folder: Path):
    """``folder`` made read-only (mode 0555) for an unprivileged process; restored afterwards."""
    mode = folder.stat().st_mode & 0o7777
    folder.chmod(0o555)
    try:
        yield folder
    finally:
        folder.chmod(mode)


# --- 18: adaptive runs that cannot end are refused up front ------------------------------------------
IMPOSSIBLE = ["DOP853:max_step=1e-300", "DOP853:max_step=1e-9", "Radau:max_step=1e-12",
              "rk4-energy:eps=1e-300:h_min=1e-300"]


@pytest.mark.parametrize("spec", IMPOSSIBLE)
def test_adaptive_step_bounds_that_cannot_end_are_refused(tmp_path, spec):
    """They ran until killed, memory growing; now one line naming the setting and a bound that is
    accepted, before any work (nothing written)."""
    r = harness(["run", "oscillator", "--solver", spec, "--out", "o"], tmp_path)
    assert r.returncode == 2
    err = one_line(r)
    key = "h_min" if "h_min" in spec else "max_step"
    assert err.startswith("error: ") and f"{key}=" in err and f"choose {key} >= " in err, err
    assert not (tmp_path / "o").exists()


def test_a_sweep_refuses_an_impossible_max_step(tmp_path):
    r = harness(["sweep", "oscillator", "--solvers", "DOP853:max_step=1e-9", "--jobs", "1",
                 "--no-cache", "--out", "sw"], tmp_path)
    assert r.returncode == 2 and "max_step=1e-09" in one_line(r)
    assert not (tmp_path / "sw").exists()


def test_the_suggested_bound_is_accepted_and_tight(monkeypatch):
    """The value the line suggests passes the same check, nine tenths of it does not; the default
    rk4-energy (h_min = 1e-10 s, a ceiling of 1e11 steps it never nears) is not refused."""
    from harness import budget
    from harness.case import get_case
    from harness.errors import InputError
    from solvers import make_solver

    monkeypatch.setattr(budget, "available_memory", lambda: 8 << 30)
    problem = get_case("oscillator").setup().problem
    for key, spec in (("max_step", "DOP853:max_step=1e-9"), ("h_min", "rk4-energy:h_min=1e-300")):
        with pytest.raises(InputError) as exc:
            budget.check_adaptive(make_solver(spec), 10.0, problem)
        ok = float(re.search(rf"choose {key} >= (\S+) s", str(exc.value)).group(1))
        budget.check_adaptive(make_solver(f"{spec.split(':')[0]}:{key}={ok!r}"), 10.0, problem)
        with pytest.raises(InputError):
            budget.check_adaptive(make_solver(f"{spec.split(':')[0]}:{key}={0.9 * ok!r}"), 10.0,
                                  problem)
    budget.check_adaptive(make_solver("rk4-energy"), 10.0, problem)
    budget.check_adaptive(make_solver("DOP853"), 10.0, problem)


# --- 20: the gate's outputs in places that cannot be written ------------------------------------
GATE_OK = '[[check]]\ncase = "oscillator"\nsolver = "rk4"\nh = 0.01\ndelta_E_max = 1e-4\n'
#: six thresholds: a JUnit XML of ~5 KB, more than one 4 KiB page
GATE_SIX = ('[[check]]\ncase = "oscillator"\nsolver = "rk4"\nh = [0.02, 0.01, 0.005]\n'
            'delta_E_max = 1.0\ndelta_K_max = 1.0\n')


@pytest.mark.parametrize("opt, rel", [("--junit-xml", "ro/gate.xml"), ("--json", "ro/gate.json"),
                                      ("--summary-md", "ro/missing/deeper/gate.md")])
def test_gate_output_in_a_read_only_folder_refused_before_any_check(tmp_path, opt, rel):
    """Before: every check ran, then an OSError traceback and exit 1 though the gate passed."""
    prefix = unprivileged()
    (tmp_path / "c.toml").write_text(GATE_OK)
    (tmp_path / "ro").mkdir()
    with read_only(tmp_path / "ro"):
        r = harness(["gate", "--config", "c.toml", opt, rel], tmp_path, prefix=prefix)
    assert r.returncode == 2
    err = one_line(r)
    assert err.startswith(f"error: {opt} {rel}: cannot write in ") and "Permission denied" in err, err
    assert r.stdout == "", "a check ran"
    assert list((tmp_path / "ro").iterdir()) == []


def test_gate_output_on_a_full_file_system_refused_before_any_check(tmp_path):
    (tmp_path / "c.toml").write_text(GATE_OK)
    with tmpfs(tmp_path / "full", "64k") as full:
        fill(full)
        r = harness(["gate", "--config", "c.toml", "--json", str(full / "gate.json")], tmp_path)
        assert r.returncode == 2
        assert "No space left on device" in one_line(r) and r.stdout == ""
        assert sorted(p.name for p in full.iterdir()) == ["filler"]


def test_gate_output_that_does_not_fit_one_line_after_the_checks(tmp_path):
    """Room for the up-front probe but not for the file: the table and the verdict are printed,
    the other outputs written, then one line naming the path and the errno's text, exit 1; no
    temporary is left."""
    (tmp_path / "c.toml").write_text(GATE_SIX)
    with tmpfs(tmp_path / "small", "8k") as small:
        fill(small, leave=4096)
        r = harness(["gate", "--config", "c.toml", "--junit-xml", str(small / "gate.xml"),
                     "--json", "gate.json"], tmp_path)
        assert r.returncode == 1
        err = one_line(r)
        assert err == (f"error: writing {small / 'gate.xml'}: No space left on device (the gate "
                       f"itself passed, 6 thresholds)"), err
        assert "gate passed: 6 thresholds" in r.stdout
        assert json.loads((tmp_path / "gate.json").read_text())["n_thresholds"] == 6
        assert sorted(p.name for p in small.iterdir()) == ["filler"]


# --- 21: two code caches sharing one NUMBA_CACHE_DIR ------------------------------------------------
NUMBA_RUN = RUN + ["--h", "0.01", "--backend", "numba", "--out", "o"]


def _numba_files(folder: Path) -> dict:
    """``{relative path: (inode, mtime_ns, bytes)}`` of numba's cache files below ``folder``: a file
    deleted, recompiled or rewritten changes."""
    return {str(f.relative_to(folder)): (f.stat().st_ino, f.stat().st_mtime_ns, f.read_bytes())
            for f in sorted(folder.rglob("*")) if f.suffix in (".nbi", ".nbc")}


def test_code_caches_sharing_a_numba_folder_do_not_clash(tmp_path):
    """Used in turn (two HARNESS_CODE_CACHE folders, and the cache off), each keeps its files and
    loads them; before, every other run warned ``does not match its digest``, deleted the other's
    files and compiled again."""
    pytest.importorskip("numba")
    nb = tmp_path / "nb"

    def run(code, numba=nb):
        r = harness(NUMBA_RUN, tmp_path, tmp_path, NUMBA_CACHE_DIR=numba, HARNESS_CODE_CACHE=code,
                    TMPDIR=tmp_path)
        assert r.returncode == 0, r.stderr
        assert json.loads((tmp_path / "o" / "summary.json").read_text())["backend"] == "numba"
        return warnings(r.stderr)

    assert run(tmp_path / "A") == [] and run(tmp_path / "B") == []
    compiled = _numba_files(nb)
    assert len({Path(k).parts[0] for k in compiled}) == 2        # a numba folder per code cache
    for code in ("A", "off", "B"):
        assert run(tmp_path / code if code != "off" else "off") == [], code
    assert _numba_files(nb) == compiled, "files deleted or compiled again"
    # the same code cache with numba's files beside it, then in the shared folder again: the
    # digests are recorded per numba folder, so neither judges the other's files
    assert run(tmp_path / "A", numba="") == []
    assert run(tmp_path / "A") == []
    assert _numba_files(nb) == compiled


# --- 22: a full numba cache is "not writable", and what loads is kept ------------------------------
def _no_bigger_files():
    """preexec: files may grow to 20 KB (numba's data files are 30-80 KB); SIGXFSZ ignored, so that
    a longer write fails with EFBIG instead of killing the process."""
    signal.signal(signal.SIGXFSZ, signal.SIG_IGN)
    resource.setrlimit(resource.RLIMIT_FSIZE, (20_000, 20_000))


@pytest.mark.parametrize("limit", ["full-tmpfs", "file-size-limit"])
def test_numba_cache_that_cannot_be_written_keeps_what_loads(tmp_path, limit):
    """The module's loop is cached; its post-processing's data file is missing (as a save that
    failed on a full disk leaves it: numba writes the index first).  With the folder full (a real
    tmpfs; or, without root, a real file-size limit: EFBIG) the run compiles the post-processing,
    cannot save it, says so in one warning with the errno's text, and keeps the loop's files; it
    said ``unreadable (OSError)`` and deleted them, and later runs compiled everything again."""
    pytest.importorskip("numba")
    stack = contextlib.ExitStack()
    with stack:
        nb = (stack.enter_context(tmpfs(tmp_path / "nb", "1m")) if limit == "full-tmpfs"
              else tmp_path / "nb")

        def run(constrained):
            pre = _no_bigger_files if constrained and limit == "file-size-limit" else None
            r = harness(NUMBA_RUN, tmp_path, tmp_path, NUMBA_CACHE_DIR=nb, preexec_fn=pre)
            assert r.returncode == 0, r.stderr
            return r, json.loads((tmp_path / "o" / "summary.json").read_text())

        _, clean = run(False)
        post, = [f for f in nb.rglob("*.nbc") if ".post_all-" in f.name]
        post.unlink()
        if limit == "full-tmpfs":
            fill(nb)
        loop = {k: v for k, v in _numba_files(nb).items() if ".loop_rk4-" in k}
        assert len(loop) == 2                                  # its index and its data file
        why = "No space left on device" if limit == "full-tmpfs" else "File too large"
        for _ in range(2):
            r, s = run(True)
            w = warnings(r.stderr)
            assert len(w) == 1 and f"is not writable ({why})" in w[0], r.stderr
            assert str(nb) in w[0] and "unreadable" not in r.stderr
            assert s["delta_E"] == clean["delta_E"] and s["backend"] == "numba"
            now = _numba_files(nb)
            assert {k: now.get(k) for k in loop} == loop, "the loop's cache files were touched"
        if limit == "full-tmpfs":
            (nb / "filler").unlink()
        r, _ = run(False)                                      # room again: saved, then loaded
        assert warnings(r.stderr) == [] and any(".post_all-" in k for k in _numba_files(nb))


# --- 23: no harness-nb-* folder is left in the temporary directory ---------------------------------
@pytest.mark.parametrize("cache", ["off", "unwritable"])
def test_uncached_numba_modules_leave_no_temporary_folder(tmp_path, cache):
    pytest.importorskip("numba")
    tmp, nb = tmp_path / "tmp", tmp_path / "nb"
    tmp.mkdir()
    blocker = tmp_path / "blocker"
    blocker.write_text("a file where the code cache folder should be")
    code = "off" if cache == "off" else blocker
    # numba's files elsewhere (below $NUMBA_CACHE_DIR) and beside the module
    for env in ({"NUMBA_CACHE_DIR": nb}, {}) if cache == "off" else ({"NUMBA_CACHE_DIR": nb},):
        r = harness(NUMBA_RUN, tmp_path, tmp_path, HARNESS_CODE_CACHE=code, TMPDIR=tmp, **env)
        assert r.returncode == 0, r.stderr
        assert json.loads((tmp_path / "o" / "summary.json").read_text())["backend"] == "numba"
        assert list(tmp.iterdir()) == [], "a temporary module folder left"
        assert not nb.exists() or list(nb.iterdir()) == [], "numba's files of it left"


def test_uncached_numba_modules_removed_after_sigterm(tmp_path):
    """Held after the run, before its output is written (the module loaded and used), SIGTERM: exit
    143, and the temporary folder is gone too."""
    pytest.importorskip("numba")
    tmp, ff = tmp_path / "tmp", tmp_path / "faults.txt"
    tmp.mkdir()
    p = subprocess.Popen([sys.executable, "-m", "harness", *NUMBA_RUN], cwd=tmp_path,
                         env=_env(tmp_path, HARNESS_CODE_CACHE="off", TMPDIR=tmp,
                                  HARNESS_FAULT_PAUSE="before-write", HARNESS_FAULT_FILE=ff,
                                  HARNESS_FAULT_SLEEP=3600),
                         stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        deadline = time.monotonic() + BOUND_S
        while not (ff.exists() and "before-write" in ff.read_text()):
            assert p.poll() is None, p.communicate()[1]
            assert time.monotonic() < deadline, "the run never reached its write"
            time.sleep(0.02)
        assert [d.name for d in tmp.iterdir() if d.name.startswith("harness-nb-")]
        p.send_signal(signal.SIGTERM)
        out, err = p.communicate(timeout=BOUND_S)
    finally:
        if p.poll() is None:
            p.kill()
            p.communicate()
    assert p.returncode == 143, err
    assert list(tmp.iterdir()) == []


# --- 25: columns that are not real numbers -----------------------------------------------------------
@pytest.fixture(scope="module")
def oscillator_export(tmp_path_factory) -> pd.DataFrame:
    d = tmp_path_factory.mktemp("export")
    r = harness(RUN + ["--h", "0.01", "--out", "o"], d)
    assert r.returncode == 0, r.stderr
    return pd.read_csv(d / "o" / "trajectory.csv")[["t", "x", "x_dot"]]


def _complex_npz(df, path):
    np.savez(path, t=df.t.to_numpy(), x=df.x.to_numpy() + 1e-3j, x_dot=df.x_dot.to_numpy())


def _bool_parquet(df, path):
    df.assign(x=df.x > 0).to_parquet(path)


def _datetime_t(df, path):
    df.assign(t=pd.to_datetime(df.t, unit="s")).to_parquet(path)


#: the file, the column and what the line says it holds
NOT_REAL = {"complex.npz": (_complex_npz, "x", "complex numbers"),
            "bool.parquet": (_bool_parquet, "x", "booleans"),
            "datetime.parquet": (_datetime_t, "t", "dates/times")}


@pytest.mark.parametrize("name", list(NOT_REAL))
def test_check_refuses_columns_that_are_not_real_numbers(tmp_path, oscillator_export, name):
    """Before: a complex column's imaginary part was dropped (a numpy warning), booleans taken as
    0/1, and a datetime t refused because "a mass law reaches zero in [0, 1e10] s"."""
    make, column, held = NOT_REAL[name]
    if name.endswith(".parquet"):
        pytest.importorskip("pyarrow")
    make(oscillator_export, tmp_path / name)
    r = harness(["check", name, "--case", "oscillator", "--out", "ck"], tmp_path)
    assert r.returncode == 2
    err = one_line(r)
    assert err.startswith(f"error: {name}: column {column!r} holds {held}"), err
    assert ("give t in seconds" if column == "t" else "give real numbers") in err
    assert not (tmp_path / "ck").exists()


# --- 26: an output folder that cannot be replaced is written into ------------------------------------
def test_an_empty_mount_point_as_out_is_written_into(tmp_path):
    """A mount point cannot be renamed (EBUSY): the set is written into it, again on the next run;
    one holding a file the harness did not write is refused and left as it is."""
    with tmpfs(tmp_path / "vol", "4m") as vol:
        r = harness(RUN + ["--h", "0.01", "--out", "vol"], tmp_path)
        assert r.returncode == 0, r.stderr
        assert run_set(vol) == 100
        r = harness(RUN + ["--h", "0.005", "--out", "vol"], tmp_path)
        assert r.returncode == 0, r.stderr
        assert run_set(vol) == 200
    with tmpfs(tmp_path / "foreign", "1m") as foreign:
        (foreign / "notes.txt").write_text("mine")
        r = harness(RUN + ["--h", "0.01", "--out", "foreign"], tmp_path)
        assert r.returncode == 2 and "holds files the harness did not write (notes.txt)" in one_line(r)
        assert [(p.name, p.read_text()) for p in foreign.iterdir()] == [("notes.txt", "mine")]


def test_a_folder_in_a_parent_we_may_not_write_is_written_into(tmp_path):
    """Renaming it fails (EACCES), its own permissions allow writing into it: an empty one and then
    our own set are written into; a folder with another's file, and a folder still to be made, are
    refused before any work, untouched."""
    prefix = unprivileged()
    parent = tmp_path / "p"
    for d in ("out", "foreign"):
        (parent / d).mkdir(parents=True)
    (parent / "foreign" / "notes.txt").write_text("mine")
    with read_only(parent):
        for h, n in (("0.01", 100), ("0.005", 200)):
            r = harness(RUN + ["--h", h, "--out", "p/out"], tmp_path, prefix=prefix, HARNESS_CACHE="off")
            assert r.returncode == 0, r.stderr
            assert run_set(parent / "out") == n
        r = harness(RUN + ["--h", "0.01", "--out", "p/foreign"], tmp_path, prefix=prefix,
                    HARNESS_CACHE="off")
        assert r.returncode == 2 and "did not write (notes.txt)" in one_line(r)
        r = harness(RUN + ["--h", "0.01", "--out", "p/new"], tmp_path, prefix=prefix,
                    HARNESS_CACHE="off")
        assert r.returncode == 2 and one_line(r) == f"error: --out p/new: {parent} is not writable"
    assert sorted(p.name for p in parent.iterdir()) == ["foreign", "out"]
    assert [(p.name, p.read_text()) for p in (parent / "foreign").iterdir()] == [("notes.txt", "mine")]


def test_a_kill_while_writing_into_a_fixed_folder_leaves_the_old_set(tmp_path):
    """SIGKILL with the new set complete in its temporary folder inside: the old set is whole; the
    next run removes the temporary and writes its own set."""
    with tmpfs(tmp_path / "vol", "4m") as vol:
        assert harness(RUN + ["--h", "0.01", "--out", "vol"], tmp_path).returncode == 0
        ff = tmp_path / "faults.txt"
        p = subprocess.Popen([sys.executable, "-m", "harness", *RUN, "--h", "0.005", "--out", "vol"],
                             cwd=tmp_path, env=_env(None, HARNESS_FAULT_PAUSE="before-swap",
                                                    HARNESS_FAULT_FILE=ff, HARNESS_FAULT_SLEEP=3600),
                             stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
        try:
            deadline = time.monotonic() + BOUND_S
            while not (ff.exists() and "before-swap" in ff.read_text()):
                assert p.poll() is None and time.monotonic() < deadline, "never reached the swap"
                time.sleep(0.02)
        finally:
            p.kill()
            p.wait(BOUND_S)
        hidden = [e for e in vol.iterdir() if e.name.startswith(".harness-tmp-")]
        assert hidden and all(e.name.endswith(".tmp") for e in hidden)
        assert sorted(p.name for p in vol.iterdir() if p not in hidden) == [
            ".harness-output.json", "events.csv", "summary.json", "trajectory.csv"]
        r = harness(RUN + ["--h", "0.004", "--out", "vol"], tmp_path)
        assert r.returncode == 0, r.stderr
        assert run_set(vol) == 250


# --- 27: a deleted working directory; a stdout that cannot be written ----------------------------
@pytest.mark.parametrize("args", [RUN + ["--h", "0.01"], ["gate"]], ids=["run", "gate"])
def test_a_deleted_working_directory_is_one_line(tmp_path, args):
    gone = tmp_path / "gone"
    gone.mkdir()
    r = subprocess.run(["sh", "-c", 'rmdir "$PWD" && exec "$0" -m harness "$@"', sys.executable,
                        *args], cwd=gone, env=_env(tmp_path, PWD=gone), capture_output=True, text=True,
                       timeout=BOUND_S)
    assert r.returncode == 2
    assert one_line(r) == (f"error: the working directory {gone} no longer exists; cd to an "
                           f"existing folder (or give absolute paths)")


@pytest.mark.parametrize("args", [["cases"], RUN + ["--h", "0.01", "--out", "o"]], ids=["cases", "run"])
def test_stdout_to_dev_full_is_one_line(tmp_path, args):
    """The output set is written (it was before too); then one line, exit 1, not a traceback."""
    with open("/dev/full", "w") as full:
        r = harness(args, tmp_path, stdout=full)
    assert r.returncode == 1
    assert one_line(r) == ("error: cannot write to standard output (No space left on device); what "
                           "the command printed there is lost")
    if args[0] == "run":
        assert run_set(tmp_path / "o") == 100


@pytest.mark.parametrize("args", [["cases"], RUN + ["--h", "0.01", "--out", "o"]], ids=["cases", "run"])
def test_a_closed_stdout_is_refused_up_front(tmp_path, args):
    r = subprocess.run(["sh", "-c", 'exec "$0" -m harness "$@" >&-', sys.executable, *args],
                       cwd=tmp_path, env=_env(tmp_path), capture_output=True, text=True,
                       timeout=BOUND_S)
    assert r.returncode == 2
    assert one_line(r) == ("error: standard output is closed; give it a file or /dev/null "
                           "(> /dev/null), not >&-")
    assert not (tmp_path / "o").exists()


# -- 19: a Ctrl-C that a ctypes callback swallows --------------------------------------------------
def test_a_ctrl_c_swallowed_in_a_ctypes_callback_still_stops_the_command(tmp_path):
    """A real SIGINT delivered while C code calls back into Python (llvmlite does so while numba
    compiles; here libc's qsort during build_model, tests/user_models/swallowed_interrupt.py):
    ctypes prints the KeyboardInterrupt and drops it.  The command still stops, before writing
    anything: exit 130, the one line ``interrupted (SIGINT); ...`` (the reason was empty), no
    output folder.  Without the mend the run completed and exited 0."""
    model = ROOT / "tests" / "user_models" / "swallowed_interrupt.py"
    # a background job of a non-interactive shell inherits SIGINT ignored (POSIX), and Python then
    # keeps it ignored: the child gets the default, as in a terminal, wherever the suite runs
    r = harness(["run", f"{model}:Swallow", "--out", "out"], tmp_path, tmp_path,
                preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL))
    assert r.returncode == 130, r.stderr
    assert r.stderr.strip().splitlines()[-1] == "interrupted (SIGINT); no partial output left"
    assert not (tmp_path / "out").exists()
