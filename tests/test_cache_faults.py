"""Every cache heals itself: a truncated, empty, wrongly shaped or tampered entry of the code cache,
the reference cache and numba's cache is detected, reported in one warning line, recomputed, and the
run gives the same numbers as with a clean cache.  Real files in real subprocesses."""
from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

ROOT = Path(__file__).resolve().parents[1]


def harness(args, tmp: Path, **env):
    e = dict(os.environ, PYTHONPATH=str(ROOT), XDG_CACHE_HOME=str(tmp / "xdg"))
    e.pop("HARNESS_CACHE", None)    # the root from XDG_CACHE_HOME: code/ and references/ below it
    e.pop("HARNESS_CODE_CACHE", None)
    e.pop("NUMBA_CACHE_DIR", None)  # numba writes its files beside the module, where the test looks
    e.update(env)
    return subprocess.run([sys.executable, "-m", "harness", *args], cwd=tmp, env=e,
                          capture_output=True, text=True, timeout=300)


def summary(tmp: Path, out: str) -> dict:
    return json.loads((tmp / out / "summary.json").read_text())


def warnings(stderr: str) -> list[str]:
    return [line for line in stderr.splitlines() if line.startswith("warning:")]


def truncate(f: Path):
    data = f.read_bytes()
    f.write_bytes(data[:len(data) // 3])


def empty(f: Path):
    f.write_bytes(b"")


CODE_CORRUPTIONS = {
    "truncated": truncate,
    "empty": empty,
    "list": lambda f: f.write_text("[1, 2, 3]"),
    "missing-key": lambda f: f.write_text(json.dumps(
        {k: v for k, v in json.loads(f.read_text()).items() if k != "python"})),
    # the generated source edited (a mass-law rate): the key still matches, the payload does not
    "tampered": lambda f: f.write_text(f.read_text().replace("-0.05", "-0.09")),
}

RUN = ["run", "oscillator", "--solver", "rk4", "--h", "0.01"]


@pytest.fixture(scope="module")
def clean_oscillator(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("clean")
    r = harness(RUN + ["--backend", "python", "--out", "o"], tmp)  # bit-identical to numba's
    assert r.returncode == 0 and not warnings(r.stderr), r.stderr
    return tmp, summary(tmp, "o")


def _tamper(f: Path):
    entry = json.loads(f.read_text())
    assert "-0.05" in entry["python"]
    entry["python"] = entry["python"].replace("-0.05", "-0.09")
    f.write_text(json.dumps(entry))


CODE_CORRUPTIONS["tampered"] = _tamper


@pytest.mark.parametrize("kind", list(CODE_CORRUPTIONS))
def test_code_cache_entry_corrupt(tmp_path, monkeypatch, capsys, kind):
    from harness.case import get_case
    from harness.problem import compile_model
    from harness.simulate import run

    monkeypatch.setenv("HARNESS_CODE_CACHE", str(tmp_path))
    case = get_case("oscillator")
    p = case.resolve({})

    def delta_E():
        problem = compile_model(case.build_model(p))
        setup = case.setup()
        setup.problem = problem
        return problem, run(case, "rk4", h=0.01, setup=setup, backend="python").delta_E

    first, clean = delta_E()
    hit, again = delta_E()
    assert hit.cache_hit and again == clean
    entry, = tmp_path.glob("problem_*.json")
    CODE_CORRUPTIONS[kind](entry)
    capsys.readouterr()
    healed, value = delta_E()
    err = capsys.readouterr().err
    assert not healed.cache_hit, "a corrupt entry was trusted"
    w = warnings(err)
    assert len(w) == 1 and str(entry) in w[0] and "recomputed" in w[0], err
    assert value == clean  # 4.069e-05, not the tampered entry's 7e-4
    later, _ = delta_E()
    assert later.cache_hit and not warnings(capsys.readouterr().err)  # rewritten, healed


def _flip_a_byte(f: Path):
    """An edit that keeps the file readable: one byte of the pickled machine code changed."""
    data = bytearray(f.read_bytes())
    data[len(data) // 2] ^= 0x5A
    f.write_bytes(bytes(data))


NUMBA_CORRUPTIONS = {"truncated": truncate, "empty": empty, "tampered": _flip_a_byte}


@pytest.mark.parametrize("kind", ["truncated", pytest.param("empty", marks=pytest.mark.slow),
                                  "tampered"])
def test_numba_cache_corrupt(tmp_path, clean_oscillator, kind):
    _, ref = clean_oscillator
    r = harness(RUN + ["--backend", "numba", "--out", "o"], tmp_path)
    assert r.returncode == 0
    files = sorted((tmp_path / "xdg" / "harness" / "code" / "__pycache__").glob("*.nbc"))
    assert files
    for f in files:
        NUMBA_CORRUPTIONS[kind](f)
    r = harness(RUN + ["--backend", "auto", "--out", "o"], tmp_path)
    assert r.returncode == 0, r.stderr
    w = warnings(r.stderr)
    assert len(w) == 1 and "(numba)" in w[0] and "recomputed" in w[0], r.stderr
    if kind == "tampered":  # readable, so only the recorded digest can tell
        assert "does not match its digest" in w[0], r.stderr
    s = summary(tmp_path, "o")
    assert s["delta_E"] == ref["delta_E"] and s["backend"] == "numba"


# -- the reference cache, in process (its loader is a function of a path) --------------------------
def _npz_rewrite(f: Path, **changes):
    with np.load(f) as z:
        d = {k: z[k] for k in z.files}
    d.update(changes)
    np.savez(f.with_suffix(""), **d)  # np.savez appends .npz


REF_CORRUPTIONS = {
    "truncated": truncate,
    "empty": empty,
    "wrong-shape": lambda f: _npz_rewrite(f, q=np.zeros(7)),
    "tampered": lambda f: _npz_rewrite(f, q=np.load(f)["q"] * (1 + 1e-6)),
    "no-digest": lambda f: _npz_rewrite(f, sha256=np.array("0" * 64)),
}


@pytest.mark.parametrize("kind", list(REF_CORRUPTIONS))
def test_reference_cache_entry_corrupt(tmp_path, capsys, kind):
    from harness.case import get_case
    from harness.sweep import prepare_reference

    case = get_case("pendulum")
    params = {"t_end": 1.0}

    def reference():
        prep = prepare_reference(case, params, 1.0, 0.01, cache=tmp_path, check=False)
        if prep.ready is not None:
            return prep, prep.ready
        from harness.sweep.reference import tight_run

        runs = {w: tight_run(case, spec, prep.params, prep.t_end, prep.dt) for w, spec in prep.needed}
        return prep, prep.finish(runs)

    _, clean = reference()
    prep, hit = reference()
    assert prep.ready is not None  # a cache hit
    entry, = tmp_path.glob("ref-*.npz")
    REF_CORRUPTIONS[kind](entry)
    capsys.readouterr()
    prep, again = reference()
    err = capsys.readouterr().err
    assert prep.ready is None, "a corrupt entry was trusted"
    w = warnings(err)
    assert len(w) == 1 and str(entry) in w[0] and "recomputed" in w[0], err
    assert np.array_equal(again.q, clean.q) and np.array_equal(again.t, clean.t)
    prep, _ = reference()
    assert prep.ready is not None and not warnings(capsys.readouterr().err)  # rewritten, healed


def test_unwritable_caches_degrade_to_no_caching(tmp_path, clean_oscillator):
    _, ref = clean_oscillator
    blocker = tmp_path / "blocker"
    blocker.write_text("a file where the cache folder should be")
    r = harness(RUN + ["--out", "o"], tmp_path, XDG_CACHE_HOME=str(blocker))
    assert r.returncode == 0, r.stderr
    w = warnings(r.stderr)
    assert len(w) == 1 and "not writable" in w[0] and "without caching" in w[0], r.stderr
    assert summary(tmp_path, "o")["delta_E"] == ref["delta_E"]


_TWO_LOOPS = """
import json, sys
import numpy as np
from harness.simulate import run
out = {}
for case in sys.argv[1:]:
    a = run(case, "rk4", h=0.01, t_end=1.0, backend="numba")
    b = run(case, "rk4", h=0.01, t_end=1.0, backend="python")
    out[case] = [a.stats["backend"], a.status, bool(np.array_equal(a.step_y, b.step_y))]
print(json.dumps(out))
"""


def test_two_models_loops_from_numbas_cache_in_one_process(tmp_path):
    """The compiled RK4 loops of two models, each compiled and cached by its own process, then both
    loaded from numba's cache in a third: each equals its interpreted run bit for bit.  (Numba named
    the skeleton jitted for a model after its module and a per-process counter, so both models had
    one symbol and the second model's cached loop ran the first one's skeleton.)"""
    pytest.importorskip("numba")
    env = dict(os.environ, PYTHONPATH=str(ROOT), HARNESS_CODE_CACHE=str(tmp_path / "code"))
    env.pop("NUMBA_CACHE_DIR", None)

    def proc(*cases):
        r = subprocess.run([sys.executable, "-c", _TWO_LOOPS, *cases], env=env, cwd=tmp_path,
                           capture_output=True, text=True, timeout=600)
        assert r.returncode == 0, r.stderr
        return json.loads(r.stdout.splitlines()[-1])

    assert proc("pendulum") == {"pendulum": ["numba", "ok", True]}
    assert proc("oscillator") == {"oscillator": ["numba", "ok", True]}
    both = proc("pendulum", "oscillator")
    assert both == {"pendulum": ["numba", "ok", True], "oscillator": ["numba", "ok", True]}, both


def test_one_cache_root_holds_both_caches_and_off_writes_none(tmp_path):
    """``$HARNESS_CACHE`` is the one root: the generated code under ``code/``, a sweep's reference
    under ``references/``, nothing in the working directory; ``off`` writes no cache at all."""
    sweep = ["sweep", "pendulum", "--solvers", "rk4", "--h", "0.02,0.01", "--set", "t_end=1",
             "--jobs", "1", "--no-check", "--quiet", "--out", "sw"]
    root = tmp_path / "root"
    work = tmp_path / "work"
    work.mkdir()
    xdg = tmp_path / "xdg"          # matplotlib keeps its font cache there: only ours is looked for
    r = harness(sweep, work, HARNESS_CACHE=str(root), XDG_CACHE_HOME=str(xdg))
    assert r.returncode == 0, r.stderr
    assert list((root / "code").glob("*.json")) and list((root / "references").glob("ref-pendulum-*.npz"))
    assert sorted(p.name for p in work.iterdir()) == ["sw"] and not (xdg / "harness").exists()
    off = tmp_path / "off"
    off.mkdir()
    r = harness(sweep, off, HARNESS_CACHE="off", XDG_CACHE_HOME=str(xdg))
    assert r.returncode == 0, r.stderr
    assert sorted(p.name for p in off.iterdir()) == ["sw"] and not (xdg / "harness").exists()
