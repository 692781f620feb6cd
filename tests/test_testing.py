"""The pytest helper ``assert_delta_E``: passes below the bound, fails with a message that gives the
measured delta_E, the bound and where |C| peaked."""
from __future__ import annotations

import numpy as np
import pytest

from harness.simulate import run
from harness.testing import assert_delta_E, delta_E_message, harness_run  # noqa: F401 (fixture)
from closed_forms import Oscillator, oracle, rk4_replay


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
    # the peak instant, from the hand-written oracle on the run's steps (after the kink at 3 s;
    # the largest |C| leads the next one by 3 %, far above the replay's round-off)
    t_peak = kinked.step_t[np.argmax(np.abs(hand_written_oracle(kinked)["C"]))]
    assert t_peak > 3.0 and f"t = {t_peak:.6g} s" in msg
    assert "oscillator" in msg and "rk4" in msg


def hand_written_oracle(r):
    """``C`` and its measures of the kinked oscillator recomputed without the harness: its
    equation, energy and ``Z_T' = m' x'^2 / 2`` written by hand (tests/closed_forms.py), a textbook
    RK4 on the run's step times, each stage taking the law piece at its own time (the plain
    convention: the last stage of the step ending at 3 s takes the new rate)."""
    osc = Oscillator(kinked=True, t_kink=3.0, mu2=0.2)
    return oracle(osc, r.step_t, rk4_replay(osc.F, r.step_t, [0.1, 0.0, 0.0, 0.0]))


def test_message_uses_oracle_delta_E(kinked):
    """The delta_E and max|C| of the message are the oracle's, checked against the hand-written
    oscillator replayed on the run's steps.  The two RK4s agree to round-off (measured 1e-13
    relative in max|C|); 1e-6 relative allows any CPU and still sees a wrong oracle (seeded: C
    without Z_T) or a wrong plain convention at the kink (the stage on the breakpoint taking the
    old rate: 0.45 % in max|C|)."""
    ref = hand_written_oracle(kinked)
    msg = delta_E_message(kinked, 1.0)
    assert f"{kinked.delta_E:.3e}" in msg and f"max|C| = {kinked.max_abs_C:.3e} J" in msg
    assert kinked.delta_E == pytest.approx(ref["delta_E"], rel=1e-6)
    assert kinked.max_abs_C == pytest.approx(ref["max_abs_C"], rel=1e-6)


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
