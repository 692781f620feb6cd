"""The text that says why a run failed a bound on ``delta_E``: the measured value against the bound,
where ``|C|`` peaked, ``max|C|`` against the energy scale, the run's setting and status (for
:func:`harness.testing.assert_delta_E`, the gate's JUnit failures and its pytest items)."""
from __future__ import annotations

import math


def delta_E_message(run, below: float) -> str:
    """The failure text of :func:`assert_delta_E` for ``run`` and the bound ``below``."""
    h = run.stats.get("h")
    setting = f"h={h:g} s" if isinstance(h, (int, float)) and h else "adaptive"
    lines = [
        f"delta_E = {run.delta_E:.3e} is not below {below:.3e} "
        f"({run.delta_E / below:.3g} x the bound)" if math.isfinite(run.delta_E) and below > 0 else
        f"delta_E = {run.delta_E!r} is not below {below:.3e}",
        f"  |C| peaked at t = {run.t_peak_C:.6g} s: max|C| = {run.max_abs_C:.3e} J "
        f"on an energy scale sup max(|E|,|Z_T|,|Z|) = {run.max_scale:.3e} J (datum z = {run.datum:g} m)",
        f"  run: {run.case} with {run.solver} ({setting}), status {run.status}, "
        f"t = [0, {run.t_stop:.6g}] s, {run.stats.get('n_steps', '?')} steps, {len(run.events)} events",
    ]
    if run.status != "ok" and run.message:
        lines.append(f"  message: {run.message}")
    return "\n".join(lines)
