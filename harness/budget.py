"""Work that cannot be done, refused before it starts: step and sample counts, the memory they imply,
intervals a case's mass laws do not allow.

The checks are shared by ``run``, ``sweep`` and ``report`` so that each refuses the same input with the
same line (:class:`harness.case.InputError`) before allocating anything.
"""
from __future__ import annotations

import math
import os

from .errors import InputError

#: fraction of the available memory a run may plan to use
MEMORY_FRACTION = 0.5
#: bytes stored per recorded state value: the state, its post-processed columns, the CSV text
_BYTES_PER_VALUE = 8 * 3


def available_memory() -> int:
    """Bytes of memory available to a new allocation (``MemAvailable``; the physical size where
    that is unknown)."""
    try:
        with open("/proc/meminfo") as fh:
            for line in fh:
                if line.startswith("MemAvailable:"):
                    return int(line.split()[1]) * 1024
    except (OSError, ValueError, IndexError):
        pass
    try:
        return os.sysconf("SC_PHYS_PAGES") * os.sysconf("SC_PAGE_SIZE")
    except (ValueError, OSError, AttributeError):
        return 1 << 34


def _bytes(n: float) -> str:
    for unit in ("B", "KiB", "MiB", "GiB", "TiB", "PiB", "EiB"):
        if n < 1024 or unit == "EiB":
            return f"{n:.3g} {unit}"
        n /= 1024
    return f"{n:.3g} EiB"  # pragma: no cover


def check_samples(count: float, n_values: int, what: str, fix: str, unit: str = "samples"):
    """Refuse ``count`` samples of ``n_values`` numbers each when they cannot be counted exactly
    (2^53) or do not fit in memory (:data:`MEMORY_FRACTION` of what is available)."""
    if not math.isfinite(count):
        raise InputError(f"{what} is {count:.3g} {unit}, more than can be counted; {fix}")
    need = (count + 1) * n_values * _BYTES_PER_VALUE
    have = available_memory()
    if count >= 2 ** 53 or need > have * MEMORY_FRACTION:
        raise InputError(f"{what} is {count:.3g} {unit}, ~{_bytes(need)} of trajectory (this "
                         f"machine has {_bytes(have)} available); {fix}")


def n_values(problem) -> int:
    """Numbers recorded per sample: the state [q, q', Z_T, Z] and the post-processed columns."""
    return 2 * problem.n + 2 + 9 + len(problem.output_names) + len(problem.stop_names)


def check_fixed_step(h: float, t_end: float, problem):
    """A fixed-step run of ``t_end / h`` steps must fit in memory."""
    steps = t_end / h
    check_samples(steps, n_values(problem), f"h = {h:g} s over t_end = {t_end:g} s",
                  "choose a larger h or a shorter t_end", unit="steps")


def _round_up(x: float) -> float:
    """``x > 0`` rounded up to two significant digits (a suggested bound is accepted as printed)."""
    unit = 10.0 ** (math.floor(math.log10(x)) - 1)
    return math.ceil(x / unit * (1 + 1e-9)) * unit


def smallest_step(t_end: float, n_values: int) -> float:
    """The smallest step [s] whose ``t_end / step`` steps of ``n_values`` numbers each
    :func:`check_samples` accepts (two significant digits, rounded up)."""
    most = min(2.0 ** 53 - 1, available_memory() * MEMORY_FRACTION / (n_values * _BYTES_PER_VALUE) - 1)
    return _round_up(t_end / max(most, 1.0))


def check_adaptive(solver, t_end: float, problem):
    """An adaptive solver's step bounds must allow a run that can end.

    ``max_step`` [s] (scipy's family, SUNDIALS) forces at least ``t_end / max_step`` steps: refused as
    :func:`check_fixed_step` refuses ``h``.  ``h_min`` [s] (``rk4-energy``) lets the step shrink to it,
    up to ``t_end / h_min`` steps: refused when that count cannot be counted (2^53; an ``h_min``
    below ~1e-16 ``t_end`` takes steps that no longer advance ``t``, and the run never ends).  Its
    memory is not checked: the count is a ceiling the controller seldom nears (the default
    ``h_min = 1e-10`` s allows 1e11 steps over 10 s), where ``max_step``'s is a floor.
    """
    settings = getattr(solver, "settings", {})
    nv = n_values(problem)
    max_step = settings.get("max_step")
    if isinstance(max_step, float) and math.isfinite(max_step):
        check_samples(t_end / max_step, nv, f"{solver.name}:max_step={max_step:g} s over t_end = "
                      f"{t_end:g} s", f"choose max_step >= {smallest_step(t_end, nv):.2g} s or a "
                      f"shorter t_end", unit="steps")
    h_min = settings.get("h_min")
    if isinstance(h_min, float) and not t_end / h_min < 2 ** 53:
        raise InputError(f"{solver.name}:h_min={h_min:g} s over t_end = {t_end:g} s allows "
                         f"{t_end / h_min:.3g} steps, more than can be counted (steps that no longer "
                         f"advance t); choose h_min >= {_round_up(t_end / 2.0 ** 53):.2g} s")


def check_output_grid(output_dt: float, t_end: float, problem):
    """The output grid ``t = k output_dt`` must lie inside ``[0, t_end]`` and fit in memory."""
    if output_dt > t_end:
        raise InputError(f"--output-dt {output_dt:g} s is longer than the interval [0, {t_end:g}] s; "
                         f"choose output_dt <= t_end")
    check_samples(t_end / output_dt, n_values(problem), f"--output-dt {output_dt:g} s over "
                  f"t_end = {t_end:g} s", "choose a larger output_dt or a shorter t_end")


def check_masses(case_name: str, problem, t_end: float):
    """No mass or inertia law may reach zero inside ``[0, t_end]``."""
    bad = problem.first_nonpositive_mass(0.0, t_end)
    if bad is not None:
        what, when = bad
        raise InputError(f"{case_name}: the {what} reaches zero at t = {when:.6g} s, inside "
                         f"[0, {t_end:g}] s; choose t_end < {when:.6g} s or a law that stays positive")
