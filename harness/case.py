"""What a case is: a named model family with parameters, an initial state and default run settings.

Concrete cases live in the ``cases`` package and register themselves; the harness reaches them only
through :func:`get_case` / :func:`case_names` (arrows point one way).  The base class and the setup
types are in :mod:`harness.case_base` and re-exported here.
"""
from __future__ import annotations

import re
from pathlib import Path

from .case_base import (Case, Setup, SweepDefaults, _no_exit, exit_text,  # noqa: F401 (re-exported)
                        param_info_problems)
from .errors import InputError  # noqa: F401 (harness.case.InputError: the name users know)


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
