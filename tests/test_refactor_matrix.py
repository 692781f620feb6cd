"""The run matrix of ``tests/refactor_matrix.py`` against its recorded fingerprints
(``tests/data/refactor_matrix.json``): every run bit-identical (``t, q, qd, C`` and the solver's own
steps by the hash of their bytes; status, message, counts, events).

The record guards refactors of the time-stepping code: a change that is meant to keep every result
re-records nothing.  It was last recorded (``python tests/refactor_matrix.py record FILE``) when the
generator's common sub-expressions changed from sympy's ``cse`` to :mod:`harness.cse` (issue 18),
which evaluates the same expressions in another order: the runs moved at round-off (final states
within 7e-13 relative of the previous record), except the two runs that diverge on purpose
(oscillator, h = 0.5 s), which now overflow at another step.  Every compiled run equals its
interpreted twin bit for bit in the record.

The interpreted runs are in the default suite; the compiled ones (``backend="numba"``) are slow (their
modules take minutes to compile cold).  On another platform (numpy, numba, machine) the hashes are not
comparable: the status, counts and values are compared to 1e-9 instead.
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
EXACT = DATA["environment"] == rm.environment()


def _params():
    out = []
    for k, e in enumerate(rm.runs()):
        marks = [pytest.mark.slow] if e["backend"] == "numba" else []
        out.append(pytest.param(e, id=f"{k}-{e['case']}-{e['solver']}-{e['backend']}", marks=marks))
    return out


@pytest.mark.parametrize("entry", _params())
def test_run_is_bit_identical_to_the_recorded_one(entry):
    if entry["backend"] == "numba":
        pytest.importorskip("numba")
    got = rm.fingerprint(rm.execute(entry))
    bad = rm.differences(DATA["runs"][entry["id"]], got, EXACT)
    assert not bad, "\n".join(bad)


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


def test_fingerprints_see_a_one_ulp_change_and_another_run():
    """Seeded failures: the same run with one coordinate moved by one ulp at its last step, and the
    plain-summation RK4 run judged against the compensated one's fingerprint."""
    e = next(x for x in rm.runs() if x["case"] == "pendulum" and x["solver"] == "rk4"
             and x["backend"] == "python")
    r = rm.execute(e)
    expected = DATA["runs"][e["id"]]
    assert not rm.differences(expected, rm.fingerprint(r), EXACT)
    r.step_y[-1, 0] = np.nextafter(r.step_y[-1, 0], np.inf)
    assert rm.differences(expected, rm.fingerprint(r), exact=True)
    plain = dict(e, solver="rk4:summation=plain")
    assert rm.differences(expected, rm.fingerprint(rm.execute(plain)), exact=True)
