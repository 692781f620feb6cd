"""Which solvers there are: the built-in families and the plugins' solvers, found by name.

:func:`make_solver` makes a solver from a spec string ``NAME[:KEY=VALUE]...``; :func:`load_all`
imports every family (each registers its classes with :func:`solvers.base.register`) and the
solvers of installed plugin packages.
"""
from __future__ import annotations

from .base import Solver, SettingsError, parse_value, registry

_FAMILIES = ("rk4", "scipy_ivp", "newmark", "energy_adaptive", "sundials")


#: where each registered solver comes from: "built-in" or "plugin DIST (entry point NAME = VALUE)"
origin: dict = {}
#: entry-point group of plugin packages' solvers (``[project.entry-points."harness.solvers"]``)
ENTRY_POINT_GROUP = "harness.solvers"
_plugins_loaded = False


def load_all():
    """Import every solver family so that it registers itself, then the plugins' solvers."""
    import importlib

    for fam in _FAMILIES:
        try:
            importlib.import_module(f"{__package__}.{fam}")
        except ModuleNotFoundError as exc:
            if exc.name != f"{__package__}.{fam}":
                raise
    for name in registry:
        origin.setdefault(name, "built-in")
    _load_plugins()


def plugins(group: str, taken: dict, kind: str, error=SettingsError):
    """``(name, origin, object)`` of every entry point of ``group`` (plugin packages' cases or
    solvers), loaded.  ``taken`` maps the names registered so far to their origin: a plugin that
    reuses one is an ``error`` naming both, and so is one that fails to load (its message)."""
    from importlib.metadata import entry_points

    for ep in entry_points(group=group):
        dist = getattr(getattr(ep, "dist", None), "name", None) or "?"
        where = f"plugin {dist} (entry point {ep.name} = {ep.value})"
        if ep.name in taken:
            raise error(f"{kind} name clash: {where} and {taken[ep.name] or 'built-in'} both define "
                        f"{ep.name!r}; rename one of them")
        try:
            obj = ep.load()
        except Exception as exc:  # noqa: BLE001  (the plugin's own error, in one line)
            raise error(f"{where}: cannot be loaded ({type(exc).__name__}: {exc})") from None
        yield ep.name, where, obj


def _load_plugins():
    """Solver classes of installed plugin packages, written against :mod:`solvers.base`."""
    global _plugins_loaded
    if _plugins_loaded:
        return
    _plugins_loaded = True
    for name, where, cls in plugins(ENTRY_POINT_GROUP, {k: origin.get(k) for k in registry}, "solver"):
        if not (isinstance(cls, type) and issubclass(cls, Solver)):
            raise SettingsError(f"{where}: {cls!r} is not a solvers.base.Solver subclass")
        cls.name = name
        registry[name] = cls
        origin[name] = where


def unavailable(spec) -> str | None:
    """Why the solver named in ``spec`` cannot run in this installation (an optional package is
    missing: the message gives the install command), or None."""
    load_all()
    cls = registry.get(str(spec).split(":")[0].strip())
    return getattr(cls, "missing", None)


def make_solver(spec: str | Solver, **overrides) -> Solver:
    """A solver from a spec string ``NAME[:KEY=VALUE]...`` (or pass a solver through)."""
    if isinstance(spec, Solver):
        return spec
    load_all()
    parts = [p for p in str(spec).split(":")]
    name = parts[0].strip()
    if name not in registry:
        raise SettingsError(f"unknown solver {name!r} (valid: {', '.join(sorted(registry))})")
    settings = {}
    for p in parts[1:]:
        if "=" not in p:
            raise SettingsError(f"solver setting {p!r} in {spec!r} is not KEY=VALUE")
        k, v = p.split("=", 1)
        if k.strip() in settings:
            raise SettingsError(f"solver setting {k.strip()!r} appears twice in {spec!r}; give it once")
        settings[k.strip()] = parse_value(v.strip())
    settings.update(overrides)
    return registry[name](**settings)
