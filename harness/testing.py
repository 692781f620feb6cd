"""Pytest helpers for users' own models: assert that a run's checking function stays small.

Example::

    from harness.simulate import run
    from harness.testing import assert_delta_E

    def test_my_crane():
        r = run(my_case, "rk4", h=0.005)
        assert_delta_E(r, below=1e-6)

On failure the message gives the measured ``delta_E``, the bound, where in time ``|C|`` peaked
(``run.t_peak_C``), ``max|C|`` and the energy scale, the run's status and its setting, so a failing
test says at once whether the step is too large everywhere or something happens at one instant
(a contact switch, a jump of ``m'`` or ``p''``).

The fixture ``harness_run`` returns :func:`harness.simulate.run`; it comes with the harness's
pytest plugin (:mod:`harness.pytest_plugin`, loaded wherever the harness is installed), and is
re-exported here so that ``pytest -p harness.testing`` keeps working.
"""
from __future__ import annotations

import math

from .verdict import delta_E_message

__all__ = ["assert_delta_E", "delta_E_message", "harness_run"]


def assert_delta_E(run, below: float):
    """Assert ``run.delta_E < below``; raise :class:`AssertionError` with a readable message.

    Parameters
    ----------
    run : :class:`harness.simulate.Run`
    below : the bound on ``delta_E = sup|C| / sup max(|E|, |Z_T|, |Z|)`` (dimensionless, > 0).

    A non-finite ``delta_E`` (a diverged run) fails.
    """
    if not (isinstance(below, (int, float)) and math.isfinite(below) and below > 0):
        raise ValueError(f"below must be a finite number > 0, got {below!r}")
    d = run.delta_E
    if not (math.isfinite(d) and d < below):
        __tracebackhide__ = True  # noqa: F841  (pytest: show the assertion, not this frame)
        raise AssertionError(delta_E_message(run, below))


try:  # the fixture exists only where pytest is installed
    from .pytest_plugin import harness_run  # noqa: F401
except ImportError:  # pragma: no cover
    pass
