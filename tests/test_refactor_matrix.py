"""The run matrix of ``tests/refactor_matrix.py`` against the fingerprints recorded before the
refactor of issue 15 (``tests/data/refactor_matrix.json``): every run bit-identical (``t, q, qd, C``
and the solver's own steps by the hash of their bytes; status, message, counts, events).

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

_CRANE_HHT = 'crane|hht:alpha=-0.1|{"h": 0.005, "t_end": 1.0}|'
_SINGULAR_NM = "singular|newmark-avg|{}|"
#: the changes the refactor made on purpose: run id -> (why, the fields that differ from the record)
INTENDED = {
    # the compiled Newton matrix used M from the Jacobian kernel, the interpreted one the residual's
    # own M (their cse differ in the last bit on the crane); both use the residual's now, and the
    # compiled run equals the interpreted one bit for bit (it was 1.7e-21 apart)
    _CRANE_HHT + "numba": ("Newton matrix from the residual's M",
                           {k: v for k, v in DATA["runs"][_CRANE_HHT + "python"].items() if k != "backend"}),
    # a failed start is worded once for both backends (the interpreted wording)
    _SINGULAR_NM + "numba": ("one message for a failed start",
                             {"message": DATA["runs"][_SINGULAR_NM + "python"]["message"]}),
}


def expected(run_id: str) -> dict:
    """The recorded fingerprint with the intended changes applied."""
    return {**DATA["runs"][run_id], **INTENDED.get(run_id, ("", {}))[1]}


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
    bad = rm.differences(expected(entry["id"]), got, EXACT)
    assert not bad, "\n".join(bad)


def test_every_run_has_a_fingerprint():
    assert sorted(DATA["runs"]) == sorted(e["id"] for e in rm.runs())
    assert set(INTENDED) <= set(DATA["runs"])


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
