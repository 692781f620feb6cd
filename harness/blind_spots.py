"""What ``C`` cannot see in a run, said by the run itself: warnings for fixed steps taken across
contact switches and law breakpoints (``docs/limits.md``; the measurement behind them is
:mod:`harness.switch_timing`).  Pure: it reads a finished run's records and imports nothing of ours.

A bilinear contact force is continuous at ``u = 0``, so a switch taken at the wrong instant costs
almost no energy: ``C`` is insensitive to switch timing to first order, and a plain fixed-step run
that mistimes (or miscounts) its switches can still show a small ``delta_E``.  At a law breakpoint
(a jump of ``m'`` or ``p''``) a plain fixed step evaluates a stage with the wrong law piece and loses
its order.  Both are known from what the run records: its events (``located`` False for a switch
found between step points) and the breakpoints against its stepping mode.
"""
from __future__ import annotations

from typing import Callable

from .settings import SAME_TIME


#: where the blind spots are measured and their remedies explained
DOC = "docs/limits.md"


def stepping_warnings(events, stats: dict, t_stop: float,
                      breakpoints: Callable[[float, float], list]) -> list[str]:
    """Warnings for a finished run (its ``events``, ``stats`` and end time ``t_stop`` [s], as in
    :class:`harness.simulate.Run`) whose fixed steps crossed contact switches or law breakpoints
    without landing on them.

    ``breakpoints(t0, t1)``: the model's law breakpoints strictly inside ``(t0, t1)`` [s].
    A switch counts when the run recorded it between step points (``located`` False: a plain
    fixed-step run); a breakpoint in ``(0, t_stop]`` counts for a fixed-step run that neither split
    its steps there (``breakpoint_aware``) nor landed (``land_on_events``): a stage on or across
    the breakpoint takes the other law piece.  Adaptive runs locate both and get no warning.
    """
    out = []
    n_sw = sum(1 for e in events if not e.get("located", True))
    if n_sw:
        out.append(f"{n_sw} contact switch(es) fall inside fixed steps, not located: C cannot see a "
                   f"mistimed switch at a continuous-force contact ({DOC}); use --land-on-events or "
                   f"an adaptive solver (--error-estimate measures the error)")
    fixed = stats.get("h") is not None
    split = stats.get("breakpoint_aware") or stats.get("land_on_events")
    if fixed and not split:
        t1 = t_stop + SAME_TIME * max(1.0, abs(t_stop))
        bps = breakpoints(0.0, t1)
        h = stats["h"]
        on_grid = [b for b in bps if abs(b / h - round(b / h)) <= SAME_TIME * max(1.0, b / h)]
        n_bp = len(bps) - len(on_grid)
        remedy = "use --breakpoint-aware, --land-on-events or an adaptive solver"
        if n_bp:
            out.append(f"{n_bp} law breakpoint(s) (jumps of m', p'') stepped across without splitting "
                       f"the step: the method loses its order there ({DOC}); {remedy}")
        if on_grid:
            at = ", ".join(f"{b:g}" for b in on_grid[:3]) + (", ..." if len(on_grid) > 3 else "")
            out.append(f"{len(on_grid)} law breakpoint(s) on the step grid (t = {at} s): the step "
                       f"that ends there takes its last stage from the law's next piece (jumps of "
                       f"m', p''), an O(h) error in that step ({DOC}); {remedy}")
    return out
