"""The pytest helper ``assert_delta_E``: passes below the bound, fails with a message that gives the
measured delta_E, the bound and where |C| peaked."""
from __future__ import annotations

import numpy as np
import pytest

from harness import checking
from harness.simulate import run
from harness.testing import assert_delta_E, delta_E_message, harness_run  # noqa: F401 (fixture)


@pytest.fixture(scope="module")
def kinked():
    """Plain RK4 across a jump of m' at t = 3 s: |C| takes a step there and peaks after it."""
    return run("oscillator", "rk4", h=0.05, t_end=4.0,
               params={"law": "kinked", "t_kink": 3.0, "mu2": 0.2})


def test_passes_below_bound(kinked):
    assert_delta_E(kinked, below=2 * kinked.delta_E)


def test_fails_above_bound_with_readable_message(kinked):
    bound = kinked.delta_E / 3
    with pytest.raises(AssertionError) as exc:
        assert_delta_E(kinked, below=bound)
    msg = str(exc.value)
    assert f"{kinked.delta_E:.3e}" in msg and f"{bound:.3e}" in msg
    # the peak instant, found independently from the solver's own steps
    t_peak = kinked.step_t[np.argmax(np.abs(kinked.step_C))]
    assert f"t = {t_peak:.6g} s" in msg
    assert "oscillator" in msg and "rk4" in msg


def test_message_uses_oracle_delta_E(kinked):
    """The delta_E in the message is the oracle's (checking.delta_E on the step data)."""
    assert f"{kinked.delta_E:.3e}" in delta_E_message(kinked, 1.0)
    assert kinked.max_abs_C == pytest.approx(np.max(np.abs(kinked.step_C)))


def test_non_finite_fails_and_bad_bound_refused(kinked):
    import copy
    r = copy.copy(kinked)
    r.delta_E = float("nan")
    with pytest.raises(AssertionError, match="nan"):
        assert_delta_E(r, below=1.0)
    with pytest.raises(ValueError, match="below"):
        assert_delta_E(kinked, below=0)


def test_fixture(harness_run):
    assert harness_run is run
