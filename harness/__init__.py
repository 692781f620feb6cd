"""Verification-and-benchmark harness for machines whose mass changes while they move.

Nielsen's equations from energy expressions, interchangeable integrators, and the checking function
``C(t)`` (an energy and power balance that stays constant on a correct solution) with ``delta_E``.
"""
from .version import __version__, versions  # noqa: F401


def run(*args, **kwargs):
    """See :func:`harness.simulate.run`."""
    from .simulate import run as _run

    return _run(*args, **kwargs)


def check(*args, **kwargs):
    """See :func:`harness.trajectory_check.check`."""
    from .trajectory_check import check as _check

    return _check(*args, **kwargs)
