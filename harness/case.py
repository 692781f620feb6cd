"""What a case is: a named model family with parameters, an initial state and default run settings.

Concrete cases live in the ``cases`` package and register themselves; the harness reaches them only
through :func:`get_case` / :func:`case_names` (arrows point one way).
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any, Callable

import numpy as np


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
    :meth:`build_model` and :meth:`initial_state`."""

    name: str = ""
    description: str = ""
    params: dict = {}
    choices: dict = {}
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
                    val = float(val)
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
