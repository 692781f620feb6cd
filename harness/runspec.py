"""One description of a run, shared by the command line, the gate, the sweep and the report.

A :class:`RunSpec` is frozen and hashable: the report caches runs by it, the sweep's tasks carry it,
the gate makes one per step size of a check, and :meth:`RunSpec.command` writes the
``python -m harness run`` line that reproduces it.  :meth:`RunSpec.run` is
:func:`harness.simulate.run` with exactly these arguments.
"""
from __future__ import annotations

from dataclasses import dataclass, fields


@dataclass(frozen=True)
class RunSpec:
    """What a run is: the case (a name or spec :func:`harness.case.get_case` accepts), its
    parameters (sorted ``(key, value)`` pairs), the solver spec ``NAME[:KEY=VALUE]...``, the step
    ``h`` [s] (fixed-step solvers), the interval end ``t_end`` [s] (None: the case's), the output
    grid spacing ``output_dt`` [s] (None: the solver's steps) and the fixed-step options."""

    case: str
    solver: str = "rk4"
    h: float | None = None
    params: tuple = ()
    t_end: float | None = None
    output_dt: float | None = None
    breakpoint_aware: bool = False
    land_on_events: bool = False

    @classmethod
    def of(cls, case, solver: str = "rk4", params: dict | None = None, **options) -> "RunSpec":
        """A spec from the arguments of :func:`harness.simulate.run`.  The case is named by its
        :func:`harness.case.case_key` (a built-in's name, a model file's absolute path), so equal
        runs get equal specs and a spec stays a string that forked workers resolve."""
        from .case import case_key, get_case

        key = case_key(get_case(case))
        unknown = set(options) - OPTIONS
        if unknown:
            raise TypeError(f"RunSpec has no option {sorted(unknown)[0]!r} (valid: {sorted(OPTIONS)})")
        return cls(key, str(solver), params=tuple(sorted((params or {}).items())), **options)

    @property
    def param_dict(self) -> dict:
        return dict(self.params)

    @property
    def options(self) -> dict:
        """The keyword options of :func:`harness.simulate.run` beyond case, solver, params."""
        return {f.name: getattr(self, f.name) for f in fields(self) if f.name in OPTIONS}

    def run(self, **extra):
        """:func:`harness.simulate.run` of this spec (``extra``: backend, progress, setup ...)."""
        from .simulate import run

        return run(self.case, self.solver, params=self.param_dict or None, **self.options, **extra)

    def command(self) -> str:
        """The ``python -m harness run`` line that reproduces this run."""
        parts = ["python -m harness run", self.case, f"--solver {self.solver}"]
        if self.h is not None:
            parts.append(f"--h {self.h:g}")
        parts += [f"--set {k}={v}" for k, v in self.params]
        for name in ("t_end", "output_dt"):
            if getattr(self, name) is not None:
                parts.append(f"--{name.replace('_', '-')} {getattr(self, name):g}")
        parts += [f"--{name.replace('_', '-')}" for name in ("breakpoint_aware", "land_on_events")
                  if getattr(self, name)]
        return " ".join(parts)


#: the keyword options of a run besides case, solver and params
OPTIONS = frozenset(f.name for f in fields(RunSpec)) - {"case", "solver", "params"}
