"""The run matrix of ``tests/refactor_matrix.py`` against its recorded fingerprints
(``tests/data/refactor_matrix.json``), each run at the tolerances of its conditioning
(:class:`refactor_matrix.Tolerance`: the status, the message, counts and switches to their margins,
the final state, ``delta_E`` and the switch times to stated tolerances).

The record was made on one machine; numbers at round-off differ between CPUs (OpenBLAS picks its
kernel per CPU), so it is never compared bit for bit here.  Bit identity is checked where it is a
property of our code: each compiled run against its interpreted twin, both run in this process
(slow: the compiled modules take minutes to compile cold), and a refactor's before and after on one
machine (``python tests/refactor_matrix.py record`` before the change, ``compare --exact`` after).
The record was last re-recorded when the generator's common sub-expressions changed to
:mod:`harness.cse` (issue 18); its switch lists were added in issue 25 from runs that reproduced it
bit for bit (with ``OPENBLAS_CORETYPE=Haswell``, the kernel it was recorded with).
"""
from __future__ import annotations

import json
import os

import numpy as np
import pytest

import refactor_matrix as rm

FIXTURE = os.path.join(os.path.dirname(__file__), "data", "refactor_matrix.json")

with open(FIXTURE, encoding="utf-8") as _fh:
    DATA = json.load(_fh)


def _params():
    out = []
    for k, e in enumerate(rm.runs()):
        marks = [pytest.mark.slow] if e["backend"] == "numba" else []
        out.append(pytest.param(e, id=f"{k}-{e['case']}-{e['solver']}-{e['backend']}", marks=marks))
    return out


@pytest.mark.parametrize("entry", _params())
def test_run_matches_the_record_at_its_tolerance(entry):
    if entry["backend"] == "numba":
        pytest.importorskip("numba")
    got = rm.fingerprint(rm.execute(entry))
    bad = rm.differences(DATA["runs"][entry["id"]], got, exact=False, tol=rm.tolerance(entry))
    assert not bad, "\n".join(bad)
    if entry["backend"] == "numba":
        # the in-process twin: the interpreted driver, same machine, same process: bit for bit
        twin = rm.fingerprint(rm.execute(dict(entry, backend="python")))
        bad = rm.differences({**twin, "backend": "numba"}, got, exact=True)
        assert not bad, "compiled != interpreted in one process:\n" + "\n".join(bad)


def test_every_run_has_a_fingerprint():
    assert sorted(DATA["runs"]) == sorted(e["id"] for e in rm.runs())


def test_compiled_runs_are_their_interpreted_twins_in_the_record():
    """The record itself: each compiled run has the fingerprint of the interpreted one."""
    runs = DATA["runs"]
    pairs = [(k, k[:-len("python")] + "numba") for k in runs if k.endswith("|python")]
    pairs = [(a, b) for a, b in pairs if b in runs]
    assert pairs
    for a, b in pairs:
        assert {**runs[a], "backend": "numba"} == runs[b], a


def test_exact_comparison_sees_a_one_ulp_change_and_another_summation():
    """Seeded failures of the bit-for-bit comparison (a refactor on one machine): one coordinate
    moved by one ulp at its last step, and the plain-summation RK4 run against the compensated one."""
    e = next(x for x in rm.runs() if x["case"] == "pendulum" and x["solver"] == "rk4"
             and x["backend"] == "python")
    r = rm.execute(e)
    same = rm.fingerprint(r)
    assert not rm.differences(same, rm.fingerprint(rm.execute(e)), exact=True)
    r.step_y[-1, 0] = np.nextafter(r.step_y[-1, 0], np.inf)
    assert rm.differences(same, rm.fingerprint(r), exact=True)
    plain = dict(e, solver="rk4:summation=plain")
    assert rm.differences(same, rm.fingerprint(rm.execute(plain)), exact=True)
    # ... and the tolerance takes what is round-off: the ulp, the other summation
    assert not rm.differences(same, rm.fingerprint(r), exact=False, tol=rm.tolerance(e))
    assert not rm.differences(same, rm.fingerprint(rm.execute(plain)), exact=False,
                              tol=rm.tolerance(e))


def test_tolerances_see_what_is_not_round_off():
    """Seeded failures of the tolerance comparison: another step size (h 0.01 -> 0.0099: q moves by
    the truncation error), a seeded coding error in the equations (Nielsen's factor 1 instead of 2),
    one step more, a switch moved by 1e-8 s, a lost switch, another status."""
    from harness.mutation import seeded_setup

    e = next(x for x in rm.runs() if x["case"] == "pendulum" and x["solver"] == "rk4"
             and x["backend"] == "python")
    tol = rm.tolerance(e)
    rec = DATA["runs"][e["id"]]
    assert tol is rm.FIXED_STEP and not rm.differences(rec, rm.fingerprint(rm.execute(e)), False, tol)
    other_h = rm.fingerprint(rm.execute(dict(e, kw=dict(e["kw"], h=0.0099, t_end=1.98))))
    assert any(b.startswith("q_end") for b in rm.differences(rec, other_h, False, tol))
    from harness.simulate import run

    wrong = rm.fingerprint(run("pendulum", "rk4", backend="python",
                               setup=seeded_setup("pendulum", "nielsen_factor_1"), **e["kw"]))
    assert any(b.startswith("q_end") for b in rm.differences(rec, wrong, False, tol))
    assert rm.differences(rec, dict(rec, counts=dict(rec["counts"], n_steps=201)), False, tol)

    ball = next(x for x in rm.runs() if x["case"] == "ball" and x["solver"].startswith("DOP853"))
    tb, rb = rm.tolerance(ball), DATA["runs"][ball["id"]]
    assert tb is rm.ADAPTIVE and rb["event_list"] and rb["event_list"][0][3]
    moved = [list(x) for x in rb["event_list"]]
    moved[0][0] += 1e-8
    assert any("switch time" in b for b in rm.differences(rb, dict(rb, event_list=moved), False, tb))
    lost = dict(rb, event_list=rb["event_list"][1:], n_events=rb["n_events"] - 1)
    assert any(b.startswith("events") for b in rm.differences(rb, lost, False, tb))
    assert rm.differences(rb, dict(rb, status="stopped"), False, tb)
    assert rm.differences(rb, dict(rb, delta_E=rb["delta_E"] * 1.001), False, tb)
