"""CI gate: thresholds on ``delta_E`` (and ``delta_K``, ``err_ref``, observed order) per run.

``python -m harness gate [--config FILE]`` exits 0 when every threshold holds, 1 with a table of the
failures (measured, bound, by how much), 2 for a bad configuration (one line naming the key).

Configuration (TOML, parsed with :mod:`tomllib`): by default the ``[tool.harness.gate]`` table of the
project's ``pyproject.toml`` (found from the current directory upwards), like coverage's
``fail_under``; ``--config FILE`` reads another file, either a ``pyproject.toml``-like file with that
table or a plain file whose top level is the table.  Each check is one ``[[...check]]`` entry::

    [[tool.harness.gate.check]]
    case = "oscillator"          # python -m harness cases
    solver = "rk4"               # NAME[:KEY=VALUE]... (python -m harness solvers)
    h = 0.01                     # step size [s], or a list [0.02, 0.01] (fixed-step solvers only)
    params = {mu = 0.05}         # case parameters (optional)
    t_end = 10.0                 # [s] (optional; default the case's)
    breakpoint_aware = false     # fixed-step options of harness.simulate.run (optional)
    land_on_events = false
    status = "ok"                # expected run status (optional)
    generator = "recursive"      # nielsen | recursive | auto (optional; default --generator's)
    delta_E_max = 1e-4           # bounds: measured <= bound (dimensionless) ...
    delta_K_max = 1e-4
    err_ref_max = 1e-6           # ... max error against the sweep's reference [m, rad]
    err_est_max = 1e-6           # ... reference-free estimate, run at h/2 (harness.error_estimate)
    order_min = 3.8              # ... observed order >= bound (needs an h list)
    name = "free text"           # label in the tables (optional)

``delta_E``/``delta_K`` bounds apply to every ``h`` of a check; they come from
:func:`harness.simulate.run`.  ``err_ref_max`` and ``order_min`` are measured by
:func:`harness.sweep.sweep` (the one place where reference solutions and orders are computed).
"""
from __future__ import annotations

import math
import os
from dataclasses import dataclass, field, fields
from pathlib import Path

import tomllib

from . import generators
from .case import get_case
from .errors import InputError
from .runspec import RunSpec

#: bound keys -> (quantity measured, kind): "max" means measured <= bound, "min" measured >= bound
BOUNDS = {"delta_E_max": ("delta_E", "max"), "delta_K_max": ("delta_K", "max"),
          "err_ref_max": ("err_ref", "max"), "order_min": ("order", "min"),
          "err_est_max": ("err_est", "max")}
#: keys of a check: the fields of its runs (:class:`harness.runspec.RunSpec`; the gate judges the
#: solver's own steps, so no output grid), the expected status and a label
OPTION_KEYS = {f.name for f in fields(RunSpec)} - {"output_dt"} | {"status", "name", "generator"}


@dataclass
class Check:
    """One configured check: a run setting and its bounds (``quantity -> (kind, bound)``)."""

    key: str
    case: str
    solver: str
    hs: list
    params: dict = field(default_factory=dict)
    t_end: float | None = None
    breakpoint_aware: bool = False
    land_on_events: bool = False
    status: str | None = None
    name: str = ""
    bounds: dict = field(default_factory=dict)
    #: the case as the configuration wrote it (``case`` is resolved: a relative file path is
    #: relative to the configuration file's folder)
    case_text: str = ""
    #: the equations' generator of this check (None: the process's, ``--generator``)
    generator: str | None = None

    @property
    def label(self) -> str:
        if self.name:
            return self.name
        ps = " ".join(f"{k}={v}" for k, v in self.params.items())
        opts = " aware" if self.breakpoint_aware else ""
        opts += " land" if self.land_on_events else ""
        opts += f" {self.generator}" if self.generator else ""
        return f"{self.case_text or self.case} {ps} {self.solver}{opts}".replace("  ", " ").strip()

    def run_spec(self, h) -> RunSpec:
        """The run of this check at step ``h`` (None: an adaptive solver)."""
        return RunSpec.of(self.case, self.solver, self.params, h=h, t_end=self.t_end,
                          breakpoint_aware=self.breakpoint_aware, land_on_events=self.land_on_events)

    @property
    def needs_sweep(self) -> bool:
        return "err_ref" in self.bounds or "order" in self.bounds


@dataclass
class Result:
    """One bound checked on one run (``h`` None for adaptive solvers and for the order)."""

    check: str
    case: str
    solver: str
    setting: str
    quantity: str
    kind: str
    bound: float
    measured: float
    passed: bool
    status: str = ""
    note: str = ""

    @property
    def by(self) -> str:
        """How far the measured value is on the wrong (or right) side of the bound."""
        m, b = self.measured, self.bound
        if not math.isfinite(m):
            return "not finite"
        if self.kind == "max":
            return f"x{m / b:.3g} of bound" if b > 0 else f"{m - b:+.3g}"
        return f"{m - b:+.3g}"


# ---------------------------------------------------------------------------------------------
def find_pyproject(start: str | Path | None = None) -> Path | None:
    """The nearest ``pyproject.toml`` from ``start`` (default: the current directory) upwards."""
    p = Path(start or os.getcwd()).resolve()
    for d in (p, *p.parents):
        f = d / "pyproject.toml"
        if f.is_file():
            return f
    return None


def _read_toml(path: Path) -> dict:
    """The TOML document at ``path``; anything unreadable or malformed is bad input (one line)."""
    try:
        return tomllib.loads(path.read_text(encoding="utf-8"))
    except FileNotFoundError:
        raise InputError(f"--config {path}: no such file") from None
    except IsADirectoryError:
        raise InputError(f"--config {path}: is a folder; name a TOML file") from None
    except UnicodeDecodeError:
        raise InputError(f"{path}: not a text file (not UTF-8); name a TOML file") from None
    except OSError as exc:
        raise InputError(f"{path}: cannot be read ({exc.strerror})") from None
    except tomllib.TOMLDecodeError as exc:
        raise InputError(f"{path}: not valid TOML ({exc})") from None


class NoConfig(InputError):
    """No gate configuration where one is looked for (the report then leaves the gate out)."""


#: the smallest configuration, shown when none is found
MINIMAL_TABLE = ('[[tool.harness.gate.check]] with case = "...", solver = "..." and a bound such as '
                 'delta_E_max = 1e-8')


def _default_config_path() -> Path:
    """The nearest ``pyproject.toml`` with a ``[tool.harness.gate]`` table, from the working
    directory upwards (as pytest finds its rootdir); else the project's own (a source checkout,
    the harness's pyproject beside the package).  :class:`NoConfig` when there is none."""
    f = find_pyproject()
    if f is not None and "gate" in _read_toml(f).get("tool", {}).get("harness", {}):
        return f
    own = Path(__file__).resolve().parent.parent / "pyproject.toml"
    if own.is_file() and "gate" in _read_toml(own).get("tool", {}).get("harness", {}):
        return own
    where = (f"{f} has no [tool.harness.gate] table" if f is not None
             else f"no pyproject.toml in {Path.cwd()} or its parents")
    raise NoConfig(f"no gate configuration: {where}; write {MINIMAL_TABLE} (docs/usage.md), or "
                   f"give --config FILE")


def _is_number(v) -> bool:
    return isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v)


def load_config(path: str | Path | None = None) -> list[Check]:
    """Parse and validate a gate configuration; bad input raises :class:`InputError` naming the key."""
    path = Path(path) if path else _default_config_path()
    data = _read_toml(path)
    prefix = "tool.harness.gate"
    table = data.get("tool", {}).get("harness", {}).get("gate")
    if table is None:
        if "tool" in data:
            raise InputError(f"{path}: no [tool.harness.gate] table")
        table, prefix = data, ""
    if not isinstance(table, dict):
        raise InputError(f"{path}: {prefix or 'gate'} must be a table")
    extra = set(table) - {"check"}
    if extra:
        k = sorted(extra)[0]
        raise InputError(f"{path}: {_key(prefix, k)}: unknown key (valid: check)")
    entries = table.get("check")
    if not isinstance(entries, list) or not entries:
        raise InputError(f"{path}: need at least one [[{_key(prefix, 'check')}]] table")
    return [_parse_check(f"{path}: {_key(prefix, f'check[{i}]')}", e, path.parent)
            for i, e in enumerate(entries)]


def config_relative_case(spec: str, base: Path) -> str:
    """``spec`` with a relative ``FILE.py:Class`` path or a relative MJCF/URDF file made relative to
    ``base`` (the folder of the configuration file that names it); names and ``module:Class``
    specs unchanged."""
    from .engines.mjcf import is_model_file

    if is_model_file(spec) and not Path(spec).expanduser().is_absolute():
        return str((base / spec).resolve())
    target, sep, cls = spec.rpartition(":")
    if sep and target.endswith(".py") and not Path(target).expanduser().is_absolute():
        return f"{(base / target).resolve()}:{cls}"
    return spec


def _key(prefix, k):
    return f"{prefix}.{k}" if prefix else k


def _parse_check(key: str, e, base: Path) -> Check:
    from solvers import make_solver
    from solvers.base import SettingsError

    if not isinstance(e, dict):
        raise InputError(f"{key}: must be a table")
    unknown = set(e) - OPTION_KEYS - set(BOUNDS)
    if unknown:
        raise InputError(f"{key}.{sorted(unknown)[0]}: unknown key "
                         f"(valid: {', '.join(sorted(OPTION_KEYS | set(BOUNDS)))})")
    for req in ("case", "solver"):
        if not isinstance(e.get(req), str):
            raise InputError(f"{key}.{req}: required, a string")
    case_text = e["case"]
    spec = config_relative_case(case_text, base)
    try:
        case = get_case(spec)
    except InputError as exc:
        raise InputError(f"{key}.case: {exc}") from None
    try:
        slv = make_solver(e["solver"])
    except SettingsError as exc:
        raise InputError(f"{key}.solver: {exc}") from None
    params = e.get("params", {})
    if not isinstance(params, dict):
        raise InputError(f"{key}.params: must be a table of case parameters")
    try:
        case.resolve(params)
    except InputError as exc:
        raise InputError(f"{key}.params: {exc}") from None
    hs = e.get("h")
    if hs is None:
        hs = [None] if slv.adaptive else [case.h]
    else:
        if slv.adaptive:
            raise InputError(f"{key}.h: solver {slv.name!r} is adaptive; set its tolerances in the "
                             f"solver string (e.g. 'DOP853:rtol=1e-10'), not h")
        hs = hs if isinstance(hs, list) else [hs]
        for v in hs:
            if not _is_number(v) or v <= 0:
                raise InputError(f"{key}.h: {v!r} is not a step size > 0 [s]")
    for opt in ("breakpoint_aware", "land_on_events"):
        if not isinstance(e.get(opt, False), bool):
            raise InputError(f"{key}.{opt}: must be true or false")
    gen = e.get("generator")
    if gen is not None:
        if gen not in generators.GENERATORS:
            raise InputError(f"{key}.generator: {gen!r} is not one of {', '.join(generators.GENERATORS)}")
        try:
            generators.resolve(case, case.resolve(params), gen, "nielsen")
        except InputError as exc:
            raise InputError(f"{key}.generator: {exc}") from None
    t_end = e.get("t_end")
    if t_end is not None and (not _is_number(t_end) or t_end <= 0):
        raise InputError(f"{key}.t_end: {t_end!r} is not a time > 0 [s]")
    status = e.get("status")
    if status is not None:
        valid = run_statuses(case, params)
        if status not in valid:
            raise InputError(f"{key}.status: {status!r} is not a status of case {case.name!r} "
                             f"(valid: {', '.join(valid)})")
    bounds = {}
    for bk, (qty, kind) in BOUNDS.items():
        if bk in e:
            v = e[bk]
            if not _is_number(v):
                raise InputError(f"{key}.{bk}: {v!r} is not a finite number")
            if kind == "max" and v <= 0:
                raise InputError(f"{key}.{bk}: {v!r} must be > 0")
            bounds[qty] = (kind, float(v))
    if not bounds and status is None:
        raise InputError(f"{key}: no bound (give one of {', '.join(BOUNDS)})")
    if "order" in bounds and len(hs) < 2:
        raise InputError(f"{key}.order_min: an observed order needs a list of at least two h")
    chk = Check(key=key, case=spec, solver=e["solver"], hs=hs, params=dict(params),
                t_end=t_end, breakpoint_aware=e.get("breakpoint_aware", False),
                land_on_events=e.get("land_on_events", False), status=status,
                name=str(e.get("name", "")), bounds=bounds, case_text=case_text, generator=gen)
    if chk.needs_sweep:
        if _sweep_module() is None:
            raise InputError(f"{key}: err_ref_max/order_min need harness.sweep, which is not in this build")
        if t_end is not None and "t_end" not in case.params:
            raise InputError(f"{key}.t_end: case {case.name!r} has no t_end parameter for the sweep")
        if "err_est" in bounds:
            raise InputError(f"{key}.err_est_max: give it in a check of its own, not with "
                             f"err_ref_max/order_min (sweep)")
    return chk


def run_statuses(case, params=None) -> list[str]:
    """The statuses a run of ``case`` can end with: ``ok``, ``diverged``, ``failed`` and those of
    the model's stop conditions."""
    stops = [st.status for st in case.setup(params or None).problem.model.stops]
    return list(dict.fromkeys(["ok", "diverged", "failed", *stops]))


def _sweep_module():
    try:
        from . import sweep
    except ModuleNotFoundError as exc:
        if exc.name != "harness.sweep":
            raise
        return None
    return sweep


# ---------------------------------------------------------------------------------------------
def setting_label(h):
    return "adaptive" if h is None else f"h={h:g}"


def evaluate(checks: list[Check], progress=None, on_run=None) -> list[Result]:
    """Run every check; one :class:`Result` per (check, h, bound).

    ``progress(text)`` (optional) is called before each check; ``on_run(check, h, run)``
    (optional) with each :class:`harness.simulate.Run` of a check without a sweep (the failure
    texts of :mod:`harness.gate_output` say where ``|C|`` peaked).
    """
    out: list[Result] = []
    for i, c in enumerate(checks):
        if progress:
            progress(f"gate {i + 1}/{len(checks)}: {c.label}")
        with generators.using(c.generator):
            out += _evaluate_check(c, on_run)
    return out


def _evaluate_check(c: Check, on_run=None) -> list[Result]:
    """The results of one check (:func:`evaluate`)."""
    out: list[Result] = []
    rows = []          # (h, status, {quantity: value})
    if c.needs_sweep:
        params = dict(c.params)
        if c.t_end is not None:
            params["t_end"] = c.t_end
        sw = _sweep_module().sweep(c.case, [c.solver], [h for h in c.hs if h is not None] or None,
                                   params=params or None, jobs=1, progress=False,
                                   breakpoint_aware=c.breakpoint_aware,
                                   land_on_events=c.land_on_events)
        for _, r in sw.table.iterrows():
            rows.append((float(r["h"]) if r["h"] == r["h"] else None, str(r["status"]),
                         {q: float(r[q]) for q in ("delta_E", "delta_K", "err_ref", "order")
                          if q in r}))
    else:
        for h in c.hs:
            spec = c.run_spec(h)
            r = spec.run()
            if on_run:
                on_run(c, h, r)
            vals = {"delta_E": r.delta_E, "delta_K": r.delta_K}
            if "err_est" in c.bounds:
                from .error_estimate import estimate

                vals["err_est"] = estimate(spec.case, spec.solver, params=spec.param_dict or None,
                                           **spec.options, coarse=r).err_est
            rows.append((h, r.status, vals))
    # a run without an expected status must end as the case intends (ok, or a declared stop)
    finished = get_case(c.case).setup(c.params or None).problem.finished_statuses
    for h, status, vals in rows:
        base = dict(check=c.label, case=c.case, solver=c.solver, setting=setting_label(h), status=status)
        if c.status is not None:
            ok = status == c.status
            out.append(Result(**base, quantity="status", kind="eq", bound=math.nan,
                              measured=math.nan, passed=ok,
                              note="" if ok else f"status {status!r}, expected {c.status!r}"))
        elif status not in finished:
            out.append(Result(**base, quantity="status", kind="eq", bound=math.nan,
                              measured=math.nan, passed=False, note=f"run {status}"))
        for qty, (kind, bound) in c.bounds.items():
            v = vals.get(qty, math.nan)
            if qty == "order" and not math.isfinite(v):
                continue                      # the coarsest h has no order
            ok = math.isfinite(v) and (v <= bound if kind == "max" else v >= bound)
            out.append(Result(**base, quantity=qty, kind=kind, bound=bound, measured=v,
                              passed=bool(ok)))
    return out


def results_frame(results: list[Result]):
    """The results as a pandas DataFrame (one row per bound checked)."""
    import pandas as pd

    return pd.DataFrame([dict(check=r.check, case=r.case, solver=r.solver, setting=r.setting,
                              quantity=r.quantity, bound=r.bound, measured=r.measured,
                              by=r.by if r.quantity != "status" else r.note, passed=r.passed,
                              status=r.status) for r in results])


def table_cells(r: Result) -> tuple:
    """The cells of one row of the gate's tables (text, Markdown): check, setting, quantity,
    measured, bound, by."""
    if r.quantity == "status":
        return (r.check, r.setting, "status", r.status, "", r.note)
    rel = "<=" if r.kind == "max" else ">="
    return (r.check, r.setting, r.quantity, f"{r.measured:.3e}", f"{rel} {r.bound:.3e}", r.by)


def format_table(results: list[Result]) -> str:
    """A fixed-width text table of ``results`` (measured, bound, by how much)."""
    head = ("check", "setting", "quantity", "measured", "bound", "by")
    rows = [table_cells(r) for r in results]
    w = [max(len(str(x)) for x in col) for col in zip(head, *rows)]
    line = lambda xs: "  ".join(str(x).ljust(n) for x, n in zip(xs, w)).rstrip()  # noqa: E731
    return "\n".join([line(head), line(["-" * n for n in w]), *map(line, rows)])
