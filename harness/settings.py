"""The harness's own settings, in one place: the tight solvers its comparisons are made against, its
tolerance of "the same time", and where its caches live.  Each value says why it is what it is; the modules that use them
import them from here (nothing else of ours is imported: this module is at the bottom).

The tight solvers differ on purpose, by what each comparison needs:

* :data:`REFERENCE_SOLVER` and :data:`CHECK_SOLVER`: a sweep's reference trajectory and its
  independent check, from two method families (DOP853 a one-step explicit Runge-Kutta method,
  LSODA a variable-order multistep method switching to BDF when stiff).  The check was Radau at
  rtol 1e-10 until issue 9: 5x slower on the excavator's pad contacts, with the same agreement
  (crane 2e-11 Radau, 1e-11 LSODA; excavator 3e-14, 1e-12 [m, rad]).
* :data:`REPORT_REFERENCE`: the report's response figures and mass-contrast runs (many per page:
  looser, still far below the plotted differences).
* :data:`SWITCH_TIMING_REFERENCE`: the switch-timing blind spot (docs/limits.md, section 1): the
  errors of RK4 runs down to 1e-7 are measured against it, so it is tighter than those.
* :data:`MUTATION_SOLVER`: the detection runs of the mutation matrix; a clean tree's delta_E at it
  is ~1e-10, ten orders below what a seeded error gives.
"""
from __future__ import annotations

import os
from pathlib import Path

REFERENCE_SOLVER = "DOP853:rtol=1e-12:atol=1e-13"
CHECK_SOLVER = "LSODA:rtol=1e-12:atol=1e-14"
REPORT_REFERENCE = "DOP853:rtol=1e-10:atol=1e-12"
SWITCH_TIMING_REFERENCE = "DOP853:rtol=1e-12:atol=1e-14"
MUTATION_SOLVER = "DOP853:rtol=1e-10:atol=1e-10"

#: two times are "the same" (a grid point and ``k h``, two runs' grids, ``t_stop`` and a
#: breakpoint) within this, relative to ``max(1, |t|)``: far above the round-off of ``k * h``
#: (1e-16 relative) and far below any step (``h`` is at least 1e-6 s relative to the interval)
SAME_TIME = 1e-9

#: two contact switches located within this of each other (relative to ``max(1, |t|)``) are one
#: event, both contacts flipped together: zeros that coincide in exact arithmetic (a symmetric pair
#: of pads) are located up to ``round-off / |u'|`` apart (seen: 7e-13 s on crane3d), and two real
#: switches this close are not resolved by any tolerance the solvers take (a tight run's rtol 1e-12
#: of a step of 1e-2 s is 1e-14 s of timing, but its contact forces are integrated to 1e-12 only)
SIMULTANEOUS_SWITCH = 1e-10

#: values of ``$HARNESS_CACHE`` / ``$HARNESS_CODE_CACHE`` that switch caching off
CACHE_OFF = ("", "0", "off", "none", "false")


def cache_root() -> Path | None:
    """The one root of the harness's disk caches, or None when caching is off.

    ``$HARNESS_CACHE`` if set (``off`` switches every cache off), else ``$XDG_CACHE_HOME/harness``
    or ``~/.cache/harness``.  Below it: ``code/`` (generated code and the compiled loops,
    :mod:`harness.cache`; ``$HARNESS_CODE_CACHE`` still names another folder for it, or ``off``
    for it alone) and ``references/`` (the sweeps' reference trajectories,
    :mod:`harness.sweep.reference`; ``sweep --cache DIR`` names another).  Nothing is written into
    the working directory."""
    env = os.environ.get("HARNESS_CACHE")
    if env is not None:
        return None if env.strip().lower() in CACHE_OFF else Path(env)
    base = os.environ.get("XDG_CACHE_HOME") or os.path.join(os.path.expanduser("~"), ".cache")
    return Path(base) / "harness"
