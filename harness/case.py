"""What a case is: a named model family with parameters, an initial state and default run settings.

Concrete cases live in the ``cases`` package and register themselves; the harness reaches them only
through :func:`get_case` / :func:`case_names` (arrows point one way).
"""
from __future__ import annotations

import math
import re
from dataclasses import dataclass, field
from typing import Any, Callable

import numpy as np
from solvers.base import parse_number


class InputError(ValueError):
    """Bad input from a user (CLI or API): the message is one line, what is wrong and what is right."""


@dataclass
class Setup:
    """A built case: the compiled problem, the initial state and the interval."""

    problem: Any
    q0: np.ndarray
    qd0: np.ndarray
    t_end: float
    params: dict
    info: dict = field(default_factory=dict)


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

    def build_model(self, p: dict):  # pragma: no cover
        raise NotImplementedError

    def initial_state(self, problem, p: dict):  # pragma: no cover
        raise NotImplementedError

    def default_t_end(self, p: dict) -> float:
        return float(p.get("t_end", self.t_end))

    def exact(self, p: dict) -> Callable | None:
        """An exact solution ``t -> (q, q')`` where one exists, else None."""
        return None

    def setup(self, overrides: dict | None = None, form: str = "nielsen", mutate=None) -> Setup:
        from .problem import compile_model

        p = self.resolve(overrides)
        key = (form, repr(mutate), tuple(sorted((k, v) for k, v in p.items()
                                                 if k not in self.state_params)))
        cache = self.__dict__.setdefault("_cache", {})
        if key not in cache:
            cache[key] = compile_model(self.build_model(p), form=form, mutate=mutate)
        problem = cache[key]
        q0, qd0 = self.initial_state(problem, p)
        return Setup(problem, np.asarray(q0, float), np.asarray(qd0, float),
                     self.default_t_end(p), p)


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


_registry: dict[str, Case] = {}


def register_case(case_cls):
    """Class decorator: register an instance of a Case subclass under its name."""
    _registry[case_cls.name] = case_cls()
    return case_cls


def _load():
    import cases  # noqa: F401  (registers the built-in cases)


def get_case(name: str) -> Case:
    _load()
    if name not in _registry:
        raise InputError(f"unknown case {name!r} (valid: {', '.join(sorted(_registry))})")
    return _registry[name]


def case_names() -> list[str]:
    _load()
    return list(_registry)
