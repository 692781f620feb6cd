"""The :class:`Case` base class: a named model family with parameters, an initial state and
default run settings, and what a case's setup is (:class:`Setup`, :class:`SweepDefaults`).

The registry of cases and :func:`harness.case.get_case` are in :mod:`harness.case`, which re-exports
these names (``from harness.case import Case`` is how users name them); modules that build cases
from other sources (``harness.engines.mjcf``) import this module, so that ``get_case`` can import
them without a cycle.
"""
from __future__ import annotations

import math
import re
from dataclasses import dataclass, field
from typing import Any, Callable

import numpy as np
from solvers.base import parse_number

from .errors import InputError  # noqa: F401 (harness.case.InputError: the name users know)


def exit_text(exc: SystemExit, tb) -> str:
    """``sys.exit(CODE) at FILE:LINE`` of a ``SystemExit`` raised by a user's model code."""
    import traceback

    frames = traceback.extract_tb(tb)
    where = f" at {frames[-1].filename}:{frames[-1].lineno}" if frames else ""
    return f"sys.exit({exc.code!r}){where}"


class _no_exit:
    """A model's ``SystemExit`` (``sys.exit`` in ``build_model`` or ``initial_state``) is a model
    error: one line naming the method, the file and the line, not a silent end of the command."""

    def __init__(self, case, method: str):
        self.case, self.method = case, method

    def __enter__(self):
        return self

    def __exit__(self, kind, exc, tb):
        if kind is not None and issubclass(kind, SystemExit):
            raise InputError(f"{self.case.name}.{self.method} called {exit_text(exc, tb)}; a model "
                             f"must not end the process (raise an exception or return)") from None
        return False


@dataclass
class Setup:
    """A built case: the compiled problem, the initial state and the interval."""

    problem: Any
    q0: np.ndarray
    qd0: np.ndarray
    t_end: float
    params: dict
    info: dict = field(default_factory=dict)


@dataclass(frozen=True)
class SweepDefaults:
    """The default sweep of a case (:attr:`Case.sweep`): solvers, step sizes [s], tolerances, the
    damping measurement.

    ``damping``: a :class:`harness.damping.DampingSpec` or a function of the resolved parameters
    returning one (None: no damping columns); ``linear_omega``: function of the parameters
    returning the natural circular frequency ``w`` [rad/s] where the case is the linear
    constant-coefficient oscillator (theory columns), else None; ``atol_ratio``: ``atol =
    atol_ratio * tol`` for the adaptive solvers; ``params``: case parameters of the default sweep
    (under the user's ``--set``).
    """

    solvers: tuple
    hs: tuple
    tols: tuple = (1e-4, 1e-5, 1e-6, 1e-7, 1e-8)
    damping: Any = None
    linear_omega: Callable | None = None
    atol_ratio: float = 1e-3
    params: dict = field(default_factory=dict)

    def damping_for(self, p: dict):
        return self.damping(p) if callable(self.damping) else self.damping


class Case:
    """Base class of a case.  Subclasses set ``name``, ``description``, ``params`` (name -> default;
    numbers or strings, ``choices`` for the strings), ``t_end``, ``h`` (default step) and implement
    :meth:`build_model` and :meth:`initial_state`.

    ``param_info`` declares what each parameter is: name -> ``(unit, meaning)``.  The unit is plain
    text in the unit the code assumes (``kg``, ``kg m^2``, ``kg/s``, ``N/m``, ``N s/m``, ``m``,
    ``m/s``, ``s``, ``deg``, ``rad``, ``rad/s``, ``1/s``; ``""`` for dimensionless numbers, choices
    and seeds); the meaning is one short phrase, and for a parameter with ``choices`` it starts with
    the choices, e.g. ``"load": ("", "variable | constant: the load's mass law")``.  It is shown by
    ``python -m harness cases [NAME]`` and in the report's parameter table.  Optional: a case
    without it (or without an entry) shows the unit and meaning blank; :func:`param_info_problems`
    lists what is missing or stale.
    """

    name: str = ""
    description: str = ""
    params: dict = {}
    choices: dict = {}
    #: parameter name -> (unit, meaning); see the class docstring
    param_info: dict = {}
    t_end: float = 10.0
    h: float = 0.01
    #: parameters that change only the initial state or the interval, not the equations
    state_params: tuple = ()
    #: position in listings and in the report (smaller first; user cases after the built-in ones)
    order: float = 100.0
    #: the default sweep (``python -m harness sweep CASE``, the report); None: :meth:`sweep_defaults`
    sweep: SweepDefaults | None = None
    #: the report plan (docs/extending.md lists its keys); None: :meth:`report_plan`'s generic one
    report: dict | None = None
    #: False: the report leaves the case out (a generator of models rather than one machine)
    in_report: bool = True

    def __init_subclass__(cls, **kw):
        super().__init_subclass__(**kw)
        if not cls.__dict__.get("name"):
            cls.name = cls.__name__  # a user case that declares no name is named by its class

    def sweep_defaults(self) -> SweepDefaults:
        """The declared :attr:`sweep`, else RK4 and DOP853 over ``4h, 2h, h, h/2``."""
        if self.sweep is not None:
            return self.sweep
        h = float(self.h)
        return SweepDefaults(solvers=("rk4", "DOP853"), hs=(4 * h, 2 * h, h, h / 2))

    def report_plan(self) -> dict:
        """The declared :attr:`report` over the generic plan: the model tables and schematic, C(t)
        at a good and a too-large step (``h`` and ``6 h``), the runs, the default sweep's
        convergence table and work-precision figure."""
        plan = dict(title=self.description or self.name, params={}, h_good=float(self.h),
                    h_bad=6 * float(self.h), units={}, points=(), pads=())
        plan.update(self.report or {})
        return plan

    def resolve(self, overrides: dict | None) -> dict:
        """Defaults updated with ``overrides`` (strings from ``--set`` converted), validated."""
        p = dict(self.params)
        for key, val in (overrides or {}).items():
            if key not in self.params:
                raise InputError(f"case {self.name!r} has no parameter {key!r} "
                                 f"(valid: {', '.join(sorted(self.params))})")
            default = self.params[key]
            if isinstance(default, str):
                val = str(val)
                allowed = self.choices.get(key)
                if allowed and val not in allowed:
                    raise InputError(f"{self.name}: {key}={val!r} is not one of {', '.join(allowed)}")
            else:
                try:
                    val = parse_number(val) if isinstance(val, str) else float(val)
                except (TypeError, ValueError):
                    raise InputError(f"{self.name}: {key}={val!r} is not a number") from None
                if not math.isfinite(val):
                    raise InputError(f"{self.name}: {key}={val!r} must be a finite number")
                if isinstance(default, int) and not isinstance(default, bool):
                    if val != int(val):
                        raise InputError(f"{self.name}: {key}={val!r} must be an integer")
                    val = int(val)
            p[key] = val
        self.check_params(p)
        return p

    def param_unit(self, key: str) -> str:
        """The declared unit of parameter ``key`` (``""`` when undeclared)."""
        return str((self.param_info.get(key) or ("", ""))[0])

    def param_meaning(self, key: str) -> str:
        """The declared meaning of parameter ``key`` (``""`` when undeclared)."""
        return str((self.param_info.get(key) or ("", ""))[1])

    def check_params(self, p: dict):
        """Physical range checks of a subclass (raise InputError)."""

    def build_model(self, p: dict):
        """The :class:`harness.model.Model` at parameters ``p``; a tree case's default expands
        :meth:`build_tree` (:meth:`harness.tree.Tree.to_model`, planar if ``planar_tree``)."""
        tree = self.tree(p)
        if tree is None:  # pragma: no cover
            raise NotImplementedError(f"{type(self).__name__} defines neither build_model nor build_tree")
        return tree.to_model(planar=self.planar_tree)

    #: a tree case (:meth:`build_tree`) expanded as a planar model for Nielsen's generator
    planar_tree: bool = False

    def tree(self, p: dict):
        """The case's :class:`harness.tree.Tree` at ``p`` (:meth:`build_tree`), None if it has none."""
        if type(self).build_tree is Case.build_tree:
            return None
        with _no_exit(self, "build_tree"):
            return self.build_tree(p)

    def build_tree(self, p: dict):
        """A joint tree (:class:`harness.tree.Tree`) at ``p``: define it to make the case run on
        either generator (``--generator``, :mod:`harness.generators`)."""
        return None

    def initial_state(self, problem, p: dict):  # pragma: no cover
        raise NotImplementedError

    def default_t_end(self, p: dict) -> float:
        return float(p.get("t_end", self.t_end))

    def exact(self, p: dict) -> Callable | None:
        """An exact solution ``t -> (q, q')`` where one exists, else None."""
        return None

    def setup(self, overrides: dict | None = None, form: str = "nielsen",
              generator: str | None = None) -> Setup:
        """The case built at ``overrides``: its problem from the ``generator`` (``nielsen``,
        ``recursive``, ``auto``; None: the process's, :mod:`harness.generators`), the initial
        state and the interval."""
        from . import generators
        from .problem import compile_model

        p = self.resolve(overrides)
        gen = generator if generator is not None else generators.current()
        key = (form, gen, tuple(sorted((k, v) for k, v in p.items() if k not in self.state_params)))
        cache = self.__dict__.setdefault("_cache", {})
        if key not in cache:
            gen, tree = generators.resolve(self, p, gen, form)
            if gen == "recursive":
                from .recursive import RecursiveProblem

                cache[key] = RecursiveProblem(tree)
            else:
                with _no_exit(self, "build_model"):
                    model = self.build_model(p)
                cache[key] = compile_model(model, form=form)
        problem = cache[key]
        with _no_exit(self, "initial_state"):
            state = self.initial_state(problem, p)
        names = ", ".join(problem.names)
        try:
            q0, qd0 = (np.asarray(x, float) for x in state)
        except (TypeError, ValueError):
            raise InputError(f"{self.name}.initial_state must return (q0, qd0): two sequences of "
                             f"{problem.n} numbers ({names}); got {type(state).__name__}") from None
        for what, x in (("q0", q0), ("qd0", qd0)):
            if x.shape != (problem.n,):
                raise InputError(f"{self.name}.initial_state: {what} has shape {x.shape}; expected "
                                 f"({problem.n},), one value per coordinate ({names})")
            if not np.all(np.isfinite(x)):
                raise InputError(f"{self.name}.initial_state: {what} = {x.tolist()} is not finite")
        return Setup(problem, q0, qd0, self.default_t_end(p), p)


def param_info_problems(case, units=None) -> list[str]:
    """What is wrong with ``case.param_info`` (empty list: nothing).

    A parameter without an entry, an entry for a parameter that does not exist (stale), an entry
    that is not ``(unit, meaning)`` strings, an empty meaning, a unit outside ``units`` (when
    given), a choice of ``case.choices`` that the meaning does not name.
    """
    info = getattr(case, "param_info", None) or {}
    out = [f"{case.name}: parameter {k!r} has no param_info entry" for k in case.params if k not in info]
    out += [f"{case.name}: param_info names {k!r}, which is not a parameter" for k in info
            if k not in case.params]
    for k, entry in info.items():
        if k not in case.params:
            continue
        if not (isinstance(entry, tuple) and len(entry) == 2 and all(isinstance(x, str) for x in entry)):
            out.append(f"{case.name}: param_info[{k!r}] = {entry!r} is not (unit, meaning) strings")
            continue
        unit, meaning = entry
        if not meaning.strip():
            out.append(f"{case.name}: param_info[{k!r}] has an empty meaning")
        if units is not None and unit not in units:
            out.append(f"{case.name}: param_info[{k!r}] unit {unit!r} is not one of {sorted(units)}")
        for c in case.choices.get(k, ()):
            if not re.search(rf"(?<![\w.]){re.escape(c)}(?![\w.])", meaning):
                out.append(f"{case.name}: param_info[{k!r}] meaning does not name the choice {c!r}")
    return out
