"""What a case is: a named model family with parameters, an initial state and default run settings.

Concrete cases live in the ``cases`` package and register themselves; the harness reaches them only
through :func:`get_case` / :func:`case_names` (arrows point one way).
"""
from __future__ import annotations

import math
import re
from dataclasses import dataclass, field
from pathlib import Path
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

    def build_model(self, p: dict):  # pragma: no cover
        raise NotImplementedError

    def initial_state(self, problem, p: dict):  # pragma: no cover
        raise NotImplementedError

    def default_t_end(self, p: dict) -> float:
        return float(p.get("t_end", self.t_end))

    def exact(self, p: dict) -> Callable | None:
        """An exact solution ``t -> (q, q')`` where one exists, else None."""
        return None

    def setup(self, overrides: dict | None = None, form: str = "nielsen") -> Setup:
        from .problem import compile_model

        p = self.resolve(overrides)
        key = (form, tuple(sorted((k, v) for k, v in p.items() if k not in self.state_params)))
        cache = self.__dict__.setdefault("_cache", {})
        if key not in cache:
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


# --- finding cases ------------------------------------------------------------------------------
#: the cases found so far: key (a name, or the spec a user case was named by) -> instance
_registry: dict[str, Case] = {}
#: where each registered name comes from ("built-in", "plugin DIST (entry point NAME = VALUE)")
_origin: dict[str, str] = {}
_loaded = False

#: entry-point group of plugin packages' cases (``[project.entry-points."harness.cases"]``)
ENTRY_POINT_GROUP = "harness.cases"


def register_case(case_cls):
    """Class decorator: register an instance of a Case subclass under its name (built-in cases and
    scripts; plugin packages use the ``harness.cases`` entry point instead)."""
    _registry[case_cls.name] = case_cls()
    _origin.setdefault(case_cls.name, "built-in" if case_cls.__module__.startswith("cases.")
                       else f"registered by {case_cls.__module__}")
    return case_cls


def _load():
    """Import the built-in cases (every module of the ``cases`` package) and the plugins, once."""
    global _loaded
    if _loaded:
        return
    _loaded = True
    import importlib
    import pkgutil

    import cases

    for m in pkgutil.iter_modules(cases.__path__):
        try:
            importlib.import_module(f"cases.{m.name}")
        except ModuleNotFoundError as exc:  # a module left out of this build
            if exc.name != f"cases.{m.name}":
                raise
    _load_plugins()


def _load_plugins():
    from solvers import plugins

    for name, origin, obj in plugins(ENTRY_POINT_GROUP, {k: _origin.get(k) for k in _registry},
                                     "case", error=InputError):
        case = _instance(obj, origin)
        case.name = name
        _registry[name] = case
        _origin[name] = origin


def _instance(obj, where: str) -> Case:
    """A Case instance from a Case instance or subclass; anything else is bad input."""
    if isinstance(obj, Case):
        return obj
    if isinstance(obj, type) and issubclass(obj, Case):
        try:
            return obj()
        except TypeError as exc:
            raise InputError(f"{where}: {obj.__name__}() cannot be made without arguments "
                             f"({exc})") from None
    what = obj.__name__ if isinstance(obj, type) else type(obj).__name__
    raise InputError(f"{where}: {what} is not a harness.case.Case subclass (a case subclasses "
                     f"harness.case.Case and defines build_model and initial_state)")


def _from_file(path_text: str, cls_name: str, spec: str) -> Case:
    import importlib.util
    import os
    import sys
    import traceback
    from pathlib import Path

    path = Path(path_text).expanduser()
    if not path.is_file():
        raise InputError(f"case {spec!r}: no file {path_text} (relative to {os.getcwd()})")
    mod_name = "harness_user_" + re.sub(r"\W", "_", str(path.resolve()))
    try:
        module = sys.modules.get(mod_name)
        if module is None:
            spec_ = importlib.util.spec_from_file_location(mod_name, path)
            module = importlib.util.module_from_spec(spec_)
            sys.modules[mod_name] = module
            try:
                spec_.loader.exec_module(module)
            except BaseException:
                del sys.modules[mod_name]
                raise
    except SyntaxError as exc:
        raise InputError(f"case {spec!r}: {path}:{exc.lineno}: {exc.msg}") from None
    except SystemExit as exc:
        raise InputError(f"case {spec!r}: importing {path} called {exit_text(exc, exc.__traceback__)}; "
                         f"a model file must not end the process") from None
    except Exception as exc:  # noqa: BLE001  (the user's error, with its line, not our traceback)
        frames = [f for f in traceback.extract_tb(exc.__traceback__)
                  if Path(f.filename).resolve() == path.resolve()]
        where = f"{path}:{frames[-1].lineno}" if frames else str(path)
        raise InputError(f"case {spec!r}: importing {where} failed: {type(exc).__name__}: "
                         f"{exc}") from None
    return _attribute(module, cls_name, spec, str(path))


def _from_module(mod_name: str, cls_name: str, spec: str) -> Case:
    import importlib

    try:
        module = importlib.import_module(mod_name)
    except ModuleNotFoundError as exc:
        if exc.name and mod_name.startswith(exc.name):
            raise InputError(f"case {spec!r}: no module {mod_name!r} (neither a file path.py:Class "
                             f"nor an importable module:Class)") from None
        raise InputError(f"case {spec!r}: importing {mod_name} failed: {exc}") from None
    except SyntaxError as exc:
        raise InputError(f"case {spec!r}: {exc.filename}:{exc.lineno}: {exc.msg}") from None
    except SystemExit as exc:
        raise InputError(f"case {spec!r}: importing {mod_name} called "
                         f"{exit_text(exc, exc.__traceback__)}; a module must not end the process") from None
    except Exception as exc:  # noqa: BLE001
        raise InputError(f"case {spec!r}: importing {mod_name} failed: {type(exc).__name__}: "
                         f"{exc}") from None
    return _attribute(module, cls_name, spec, mod_name)


def _attribute(module, cls_name: str, spec: str, where: str) -> Case:
    obj = getattr(module, cls_name, None)
    if obj is None:
        found = sorted(k for k, v in vars(module).items()
                       if isinstance(v, type) and issubclass(v, Case) and v is not Case)
        raise InputError(f"case {spec!r}: {where} has no {cls_name!r} (Case subclasses there: "
                         f"{', '.join(found) or 'none'})")
    return _instance(obj, f"case {spec!r}")


def case_key(case: "Case") -> str:
    """A string that :func:`get_case` turns back into ``case`` in this process and in processes
    forked from it (the case's name when it is the registered one, else its own key)."""
    if _registry.get(case.name) is case:
        return case.name
    for k, v in _registry.items():
        if v is case:
            return k
    key = f"{case.name}@{id(case):x}"
    _registry[key] = case
    _origin[key] = "Python object"
    return key


def get_case(spec) -> Case:
    """The case named by ``spec``:

    * a registered name (``python -m harness cases``: the built-in cases and plugins);
    * ``path/to/file.py:ClassName``, a file anywhere (relative to the working directory), imported
      by path;
    * ``package.module:ClassName``, an importable module;
    * ``path/to/model.xml`` (or ``.urdf``, ``.mjcf``): a MuJoCo model file (:mod:`harness.engines.mjcf`);
    * a :class:`Case` instance, or a Case subclass (instantiated without arguments).

    The same spec gives the same instance within a process.  Anything else is :class:`InputError`
    with one line (no such file, no such class, not a Case, the user file's own error and line).
    """
    if isinstance(spec, Case):
        return spec
    if isinstance(spec, type):
        return _instance(spec, f"case {spec.__name__}")
    if not isinstance(spec, str):
        raise InputError(f"a case is a name, 'file.py:Class', 'module:Class' or a Case; got "
                         f"{type(spec).__name__}")
    _load()
    if spec in _registry:
        return _registry[spec]
    from .engines.mjcf import is_model_file, model_file_case

    if is_model_file(spec):   # an MJCF / URDF file, compiled by MuJoCo (harness.engines.mjcf)
        key = str(Path(spec).expanduser().resolve())
        if key not in _registry:
            _registry[key] = model_file_case(spec)
            _origin[key] = f"file {spec}"
        return _registry[key]
    if ":" in spec:
        target, _, cls_name = spec.rpartition(":")
        if not cls_name.isidentifier() or not target:
            raise InputError(f"case {spec!r}: give 'path/to/file.py:ClassName' or "
                             f"'package.module:ClassName'")
        is_file = target.endswith(".py") or "/" in target or "\\" in target
        # a file is known by its absolute path: the same relative spec in another folder is
        # another file
        key = f"{Path(target).expanduser().resolve()}:{cls_name}" if is_file else spec
        if key not in _registry:
            _registry[key] = (_from_file(target, cls_name, spec) if is_file
                              else _from_module(target, cls_name, spec))
            _origin[key] = f"file {target}" if is_file else f"module {target}"
        return _registry[key]
    names = [k for k, v in _registry.items() if _registry.get(v.name) is v and k == v.name]
    raise InputError(f"unknown case {spec!r} (valid: {', '.join(sorted(names))}; or a model file "
                     f"'path/to/file.py:ClassName' or 'package.module:ClassName')")


def case_origin(spec) -> str:
    """Where a case comes from: ``built-in``, ``plugin DIST (...)``, ``file PATH``, ``module NAME``."""
    return _origin.get(case_key(get_case(spec)), "")


def case_names() -> list[str]:
    """The registered cases' names (the built-in ones and the plugins', not the user files), in
    their declared ``order``."""
    _load()
    names = [k for k, v in _registry.items() if k == v.name and not _origin.get(k, "").startswith(
        ("file ", "module ", "Python"))]
    return sorted(names, key=lambda k: _registry[k].order)
