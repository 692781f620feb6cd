"""The sections of the report, one per case, built from whatever modules exist in this build.

Every number comes from the harness's own APIs (:func:`harness.simulate.run`, ``harness.sweep``,
``harness.mutation``); nothing is recomputed here but the plotting.  A section whose source module
is missing says so.
"""
from __future__ import annotations

import importlib
import inspect
import math

import numpy as np
import pandas as pd
import sympy as sp

from ..case import get_case
from ..errors import InputError
from ..mass_flow import as_mass_flow
from ..model import coordinate_units
from ..runspec import RunSpec
from . import figures as F
from .blocks import Note, Section, Table, run_command
from .kit import figure, fmt, params_text, run_frame, shown_frame, table  # noqa: F401 (fmt: the report's)
from .limits import switch_timing_blocks
from .plans import MUTATION_SEED, MUTATION_TREES, QUICK_HS, REFERENCE



def optional_module(name: str):
    """The module ``name`` or None when it is not in this build."""
    try:
        return importlib.import_module(name)
    except ModuleNotFoundError as exc:
        if exc.name != name:
            raise
        return None


def missing(module: str, what: str) -> Note:
    return Note(f"Source module <code>{module}</code> is not in this build: {what} is missing "
                f"from this page.", kind="missing")




def body_coordinates(model, body) -> frozenset:
    """The generalized and prescribed coordinates (symbols) that ``body``'s position, angle and
    rotation depend on: the joints between it and the ground."""
    motion = set(model.q) | {ls.symbol for ls in model.laws if ls.kind == "prescribed"}
    exprs = list(body.position) + [body.angle]
    if body.rotation is not None:
        exprs += list(sp.Matrix(body.rotation))
    return frozenset(s for e in exprs for s in sp.sympify(e).free_symbols if s in motion)


def body_parents(model) -> dict:
    """``{body name: parent name or None}``: the model's tree read off its expressions.

    A body hangs on the body whose coordinates (:func:`body_coordinates`) are the largest proper
    subset of its own: its position is that body's plus the joints it adds.  A body with the same
    coordinates declared before it (the same rigid link) counts as such a body too; among equals the
    one declared last before it is taken (the link's bodies then hang on one another in declaration
    order).  None: a root, hung on the ground as far as the expressions tell.
    """
    names = [b.name for b in model.bodies]
    coords = [body_coordinates(model, b) for b in model.bodies]
    out = {}
    for i, name in enumerate(names):
        cands = [j for j in range(len(names))
                 if coords[j] < coords[i] or (coords[j] == coords[i] and j < i)]
        # the largest coordinate set; then a body declared before it, the latest such
        best = max(cands, key=lambda j: (len(coords[j]), j < i, j if j < i else -j), default=None)
        out[name] = None if best is None else names[best]
    return out


def tree_chains(parents: dict) -> list:
    """The paths from each root to each leaf of the tree ``{child: parent or None}``, the longest
    first (a branched tree: one path per branch, sharing the trunk)."""
    children = {}
    for child, parent in parents.items():
        children.setdefault(parent, []).append(child)
    paths = []

    def walk(path):
        kids = children.get(path[-1], [])
        if not kids:
            paths.append(path)
        for k in kids:
            walk(path + [k])

    for root in children.get(None, []):
        walk([root])
    return sorted(paths, key=len, reverse=True)


def chains_text(plan) -> str:
    """How the schematic joins the bodies: the plan's ``chains``, else :func:`body_parents`."""
    if plan.get("chains"):
        return "in the kinematic chains of the case's report plan"
    return ("parent to child, as the positions say (a body hangs on the body whose coordinates its "
            "own position uses, plus joints of its own)")


# ---------------------------------------------------------------------------------------------
class CaseContext:
    """A case being reported: the plan, the case object, the report context."""

    def __init__(self, ctx, name):
        self.ctx = ctx
        self.case = name
        self.obj = get_case(name)
        self.plan = self.obj.report_plan()

    def run(self, solver="rk4", h=None, params=None, **kw):
        return self.ctx.run(self.case, solver, h=h, params=params, **kw)

    def cmd(self, solver="rk4", h=None, params=None, **kw):
        return run_command(self.case, solver, h=h, params=params, **kw)


def model_blocks(cc: CaseContext) -> list:
    """Parameters, laws (``describe()``), bodies and a schematic at ``t = 0``."""
    case, p = cc.obj, cc.plan["params"]
    setup = case.setup(p)
    model = setup.problem.model
    blocks = []
    keys = list(setup.params)
    par = pd.DataFrame({"parameter": keys, "value": list(setup.params.values()),
                        "unit": [case.param_unit(k) for k in keys],
                        "meaning": [case.param_meaning(k) for k in keys]})
    # values as a user types them with --set (12 digits: no rounding of an input, no 1e+04 for 10000)
    shown = pd.DataFrame({"parameter": keys, "value": [f"{v:.12g}" if isinstance(v, float) else str(v)
                                                       for v in setup.params.values()],
                          "unit": par["unit"], "meaning": par["meaning"]})
    blocks.append(table(cc, "params", "Parameters", par.astype({"value": str}),
                         caption=f"{case.description}. Defaults, units and meanings of "
                                 f"<code>python -m harness cases {cc.case}</code>; this section uses "
                                 f"{params_text(p) or 'the defaults'}.",
                         shown=shown))
    t_end = setup.t_end
    laws = pd.DataFrame([{"law": ls.name, "kind": ls.kind, "describe()": ls.law.describe(),
                          "value at t=0": ls.law.value(0.0),
                          "breakpoints in (0, t_end) [s]": ", ".join(f"{b:g}" for b in
                                                                     ls.law.breakpoints(0.0, t_end))}
                         for ls in model.laws])
    blocks.append(table(cc, "laws", "Mass and excitation laws", laws,
                         caption="Each time law as it describes itself; at a breakpoint the new piece "
                                 "applies (m' or p'' jumps there: a discontinuity instant of C).",
                         shown=shown_frame(laws) if len(laws) else None))
    subs = {ls.symbol: ls.law.value(0.0) for ls in model.laws}
    subs.update(dict(zip(model.q, setup.q0)))
    subs[sp.Symbol("t", real=True)] = 0.0

    def num(e):
        return float(sp.sympify(e).subs(subs))

    if hasattr(setup.problem, "body_view"):   # the recursive generator: the tree's own numbers
        from types import SimpleNamespace

        view, parents = setup.problem.body_view(0.0, setup.q0)
        numeric = SimpleNamespace(bodies=view, mass_flow=model.mass_flow, outputs={}, datum=model.datum)
        return blocks + spatial_model_blocks(cc, numeric, num, parents)
    if model.dimension == 3:
        return blocks + spatial_model_blocks(cc, model, num)
    bodies = [(b.name, num(b.position[0]), num(b.position[1]), num(b.mass), num(b.inertia),
               b.mass_flow or model.mass_flow) for b in model.bodies]
    btab = pd.DataFrame(bodies, columns=["body", "y(0) [m]", "z(0) [m]", "m(0) [kg]",
                                         "j(0) [kg m^2]", "mass flow"])
    blocks.append(table(cc, "bodies", "Bodies at t = 0", btab,
                         caption="Mass centres evaluated from the model's expressions at the initial "
                                 "state q(0) (static equilibrium where the case defines one).",
                         shown=shown_frame(btab)))
    points = {}
    for base in cc.plan.get("points", ()):
        points[base] = (num(model.outputs[base + "_y"]), num(model.outputs[base + "_z"]))
    chains = cc.plan.get("chains") or tree_chains(body_parents(model))
    fig = F.schematic([b[:4] for b in bodies], points, chains,
                      title=f"{cc.case} at t = 0 ({params_text(p) or 'defaults'})")
    data = pd.DataFrame([{"name": k, "kind": "body", "y": v[0], "z": v[1]}
                         for k, v in ((b[0], b[1:3]) for b in bodies)]
                        + [{"name": k, "kind": "point", "y": v[0], "z": v[1]} for k, v in points.items()])
    pads = list(cc.plan.get("pads", ()))
    blocks.append(figure(cc, "schematic", "Schematic at t = 0", fig,
                       "Filled dots: body mass centres (size ~ mass), joined "
                       + chains_text(cc.plan)
                       + "; hollow dots: the points the case's report plan names"
                       + (f"; triangles: pads {', '.join(pads)}" if pads else
                          " (the case exposes no pad points)")
                       + "; black line: the ground z = 0, also the potential-energy datum "
                         f"(datum z = {model.datum:g} m). Lengths in m, aspect 1:1.", data))
    return blocks


def spatial_model_blocks(cc: CaseContext, model, num, parents: dict | None = None) -> list:
    """The bodies table and the schematic of a spatial model (``num``: an expression's value at
    ``t = 0`` and the initial state): mass centres ``x, y, z``, masses, the principal moments of the
    inertia tensors, and three orthogonal views (:func:`harness.report.figures.schematic_spatial`).
    A point of the plan needs the outputs ``NAME_x``, ``NAME_y``, ``NAME_z``; ``parents``: the
    tree's ``{body: parent}`` where the model knows it (else read off its expressions)."""
    p = cc.plan["params"]
    rows, bodies = [], []
    for b in model.bodies:
        x, y, z = (num(c) for c in b.position)
        mass = num(b.mass)
        tensor = np.array([[num(b.inertia[i, j]) for j in range(3)] for i in range(3)])
        moments = np.linalg.eigvalsh(0.5 * (tensor + tensor.T))      # ascending
        bodies.append((b.name, x, y, z, mass))
        rows.append({"body": b.name, "x(0) [m]": x, "y(0) [m]": y, "z(0) [m]": z, "m(0) [kg]": mass,
                     "I_1(0) [kg m^2]": moments[0], "I_2(0) [kg m^2]": moments[1],
                     "I_3(0) [kg m^2]": moments[2],
                     "diagonal in body axes": bool(np.all(tensor == np.diag(np.diag(tensor)))),
                     "mass flow": str(as_mass_flow(b.mass_flow if b.mass_flow is not None
                                                   else model.mass_flow))})
    btab = pd.DataFrame(rows)
    blocks = [table(cc, "bodies", "Bodies at t = 0", btab,
                    caption="Mass centres in ground axes (x, y horizontal, z up) evaluated from the "
                            "model's expressions at the initial state q(0); I_1 <= I_2 <= I_3 are "
                            "the principal moments of each inertia tensor about its mass centre "
                            "(the eigenvalues of the body-axes tensor; 0 for a particle), and the "
                            "next column says whether that tensor is diagonal in the body's own "
                            "axes.", shown=shown_frame(btab))]
    points = {}
    for base in cc.plan.get("points", ()):
        names = [f"{base}_{a}" for a in "xyz"]
        absent = [n for n in names if n not in model.outputs]
        if absent:
            raise InputError(f"{cc.case}: report plan point {base!r} of a spatial model needs the "
                             f"outputs {', '.join(names)} (missing: {', '.join(absent)})")
        points[base] = tuple(num(model.outputs[n]) for n in names)
    chains = cc.plan.get("chains") or tree_chains(parents if parents is not None else body_parents(model))
    pads = list(cc.plan.get("pads", ()))
    fig = F.schematic_spatial(bodies, points, chains, pads,
                              title=f"{cc.case} at t = 0 ({params_text(p) or 'defaults'})")
    data = pd.DataFrame([{"name": b[0], "kind": "body", "x": b[1], "y": b[2], "z": b[3]}
                         for b in bodies]
                        + [{"name": k, "kind": "point", "x": v[0], "y": v[1], "z": v[2]}
                           for k, v in points.items()])
    views = "; ".join(v[0] for v in F.SPATIAL_VIEWS)
    blocks.append(figure(cc, "schematic", "Schematic at t = 0 (three views)", fig,
                         f"The spatial model in three orthogonal views at one scale ({views}; each "
                         "view right-handed, its third axis towards the reader). Filled dots: body "
                         "mass centres (size ~ mass), joined " + chains_text(cc.plan)
                         + " (the first bold); hollow dots: the points the case's report plan names"
                         + (f"; triangles: pads {', '.join(pads)}" if pads else "")
                         + "; black line in the elevations: the ground z = 0 (the potential-energy "
                           f"datum is z = {model.datum:g} m). Lengths in m, aspect 1:1.", data))
    return blocks


def checking_blocks(cc: CaseContext) -> list:
    """The paper's Fig. 3 (C, E, Z_T, Z for a correct and a too-large step) and Fig. 4 (responses)."""
    pl, p = cc.plan, cc.plan["params"]
    good, bad = cc.run("rk4", pl["h_good"], p), cc.run("rk4", pl["h_bad"], p)
    runs = [(f"RK4 h = {pl['h_good']:g} s", good), (f"RK4 h = {pl['h_bad']:g} s", bad)]
    parts = []
    for label, r in runs:
        d = run_frame(r, ["E", "Z_T", "Z", "C"])
        d.insert(0, "run", label)
        parts.append(d)
    fig = F.checking_panels(runs)
    blocks = [figure(cc, "checking", "Checking function (paper Fig. 3)", fig,
                   f"Energy E = T + V, the kinetic-energy term Z_T and the work term Z [J] (top) and "
                   f"the checking function C = E - E(0) + Z_T + Z [J] (bottom), on RK4's steps. "
                   f"What to see: with h = {pl['h_good']:g} s C stays small against the energy scale "
                   f"(delta_E = {good.delta_E:.2e}); with h = {pl['h_bad']:g} s it grows "
                   f"(delta_E = {bad.delta_E:.2e}, {bad.delta_E / max(good.delta_E, 1e-300):.3g}x). "
                   f"Datum z = {good.datum:g} m.",
                   pd.concat(parts, ignore_index=True),
                   [cc.cmd("rk4", pl["h_good"], p), cc.cmd("rk4", pl["h_bad"], p)])]
    # responses: reference (exact or tight) against both steps
    names = list(good.names)
    # the plan's units, else the model's (harness.model.coordinate_units: an angle is a coordinate
    # that turns a body or enters a trigonometric function of a position)
    from_model = coordinate_units(cc.obj.setup(p).problem.model)
    units = [pl.get("units", {}).get(n, from_model[n]) for n in names]
    curves, data = [], []
    if pl.get("exact"):
        sol = cc.obj.exact(cc.obj.resolve(p))
        tt = np.linspace(0, good.t[-1], 2001)
        qx, _ = sol(tt)
        qx = np.asarray(qx, float)
        Q = qx[:, None] if qx.ndim == 1 else qx      # Case.exact: (len(t),) or (len(t), n)
        curves.append(("exact", tt, Q, dict(color=F.COLORS["ref"], lw=2.2, alpha=0.5)))
        ref_label = "the exact solution"
        data.append(pd.DataFrame({"run": "exact", "t": tt, **{nm: Q[:, i] for i, nm in enumerate(names)}}))
    else:
        ref = cc.run(REFERENCE, None, p, output_dt=pl["h_good"])
        curves.append((f"tight ({REFERENCE.split(':')[0]})", ref.t, ref.q,
                       dict(color=F.COLORS["ref"], lw=2.2, alpha=0.5)))
        ref_label = f"the tight reference ({REFERENCE})"
        d = run_frame(ref, names)
        d.insert(0, "run", "reference")
        data.append(d)
    for (label, r), col in zip(runs, ("good", "bad")):
        curves.append((label, r.t, r.q, dict(color=F.COLORS[col], lw=0.9)))
        d = run_frame(r, names)
        d.insert(0, "run", label)
        data.append(d)
    fig = F.response(names, units, curves)
    blocks.append(figure(cc, "response", "Response: correct against damped run (paper Fig. 4)", fig,
                       f"Generalized coordinates over time: {ref_label} (grey, wide), RK4 with the "
                       f"correct step (blue) and the too-large step (red). What to see: the blue "
                       f"curve lies on the reference; the red one loses amplitude or phase "
                       f"(algorithmic damping and period error of the large step), which C above "
                       f"flagged.", pd.concat(data, ignore_index=True),
                       [cc.cmd(REFERENCE, None, p, output_dt=pl["h_good"]) if not pl.get("exact")
                        else "exact: case.exact(params)"]))
    win = pl.get("response_window")
    if win:
        a, b = win
        zc = []
        for label, t, Q, style in curves:
            sel = (t >= a) & (t <= b)
            zc.append((label, t[sel], Q[sel], style))
        fig = F.response(names, units, zc)
        d = pd.concat(data, ignore_index=True)
        blocks.append(figure(cc, "response-zoom", f"Response in {a:g} <= t <= {b:g} s", fig,
                           f"The curves above in the window {a:g}-{b:g} s: "
                           f"{pl.get('response_what', 'the fast base vibration')}. What to see: the "
                           f"correct step (blue) lies on the reference; the large step (red) "
                           f"loses amplitude (algorithmic damping) or phase (period error) of the "
                           f"fast vibration.",
                           d[(d["t"] >= a) & (d["t"] <= b)],
                           [cc.cmd("rk4", pl["h_bad"], p)]))
    return blocks


def zoom_blocks(cc: CaseContext) -> list:
    """The paper's Fig. 5b: the zoom of C with the discontinuity instants marked."""
    z = cc.plan.get("zoom")
    if not z:
        return []
    p, h = z["params"], z["h"]
    plain = cc.run("rk4", h, p)
    runs = [(f"RK4 h = {h:g} s, plain", plain, F.COLORS["bad"])]
    cmds = [cc.cmd("rk4", h, p)]
    if z.get("aware"):
        aw = cc.run("rk4", h, p, breakpoint_aware=True)
        runs.append((f"RK4 h = {h:g} s, breakpoint-aware", aw, F.COLORS["aware"]))
        cmds.append(cc.cmd("rk4", h, p, breakpoint_aware=True))
    setup = cc.obj.setup(p)
    bps = setup.problem.breakpoints(0.0, plain.t_end)
    marks, label = bps, "law breakpoints (jumps of m', p'')"
    if z.get("events"):
        marks = [e["t"] for e in plain.events]
        label = "contact switches (RK4, between step points)"
    t0, t1 = z["window"]
    marks_in = [m for m in marks if t0 <= m <= t1]
    fig = F.zoom_C(runs, z["window"], marks_in, label)
    data = []
    for lab, r, _ in runs:
        sel = (r.step_t >= t0) & (r.step_t <= t1)
        data.append(pd.DataFrame({"run": lab, "t": r.step_t[sel], "C": r.step_C[sel]}))
    data.append(pd.DataFrame({"run": "marks", "t": marks_in, "C": np.nan}))
    if z.get("aware"):
        what = (f"plain RK4 (red) takes a step in C at each breakpoint (order 1 in h: they set "
                f"delta_E = {plain.delta_E:.2e}); splitting the steps there (green) removes them "
                f"(delta_E = {runs[1][1].delta_E:.2e}).")
    elif marks_in:
        what = (f"C changes its slope or takes a small step at the marked instants "
                f"(delta_E = {plain.delta_E:.2e}).")
    else:
        what = (f"no discontinuity instant in the window: C varies smoothly from step to step "
                f"(delta_E = {plain.delta_E:.2e}).")
    return [figure(cc, "zoom", "Zoom of C at the discontinuity instants (paper Fig. 5b)", fig,
                 f"C [J] on RK4's steps for {t0:g} <= t <= {t1:g} s ({params_text(p) or 'defaults'}), "
                 f"dashed: {z['what']}. What to see: {what}",
                 pd.concat(data, ignore_index=True), cmds)]


def planned_runs(case: str) -> list:
    """The runs ``(solver, h, params, kw)`` the section of ``case`` will ask ``ctx.run`` for (read
    off the same plan as the section builders), so that the report can start them early in its
    pool.  A run left out here is computed when the section asks for it: only slower."""
    pl = get_case(case).report_plan()
    p = pl["params"]
    out = [("rk4", pl["h_good"], p, {}), ("rk4", pl["h_bad"], p, {})]
    if not pl.get("exact"):
        out.append((REFERENCE, None, p, {"output_dt": pl["h_good"]}))
    z = pl.get("zoom")
    if z:
        out.append(("rk4", z["h"], z["params"], {}))
        if z.get("aware"):
            out.append(("rk4", z["h"], z["params"], {"breakpoint_aware": True}))
    # the variants a case's own sections compare (tight runs on the section's grid)
    out += [(REFERENCE, None, vp, {"output_dt": pl["h_good"]}) for _, vp, _ in pl.get("variants", ())]
    return out


def section_builder(spec):
    """A case's own section builder: a callable ``builder(cc) -> blocks``, or ``"module:function"``
    (imported when the section is built, so that loading the case does not load the report)."""
    if callable(spec):
        return spec
    mod, _, fn = str(spec).partition(":")
    try:
        return getattr(importlib.import_module(mod), fn)
    except (ImportError, AttributeError) as exc:
        raise InputError(f"report plan: section builder {spec!r} cannot be loaded ({exc})") from None


def runs_table(cc: CaseContext, keys_before: set) -> list:
    """The runs made for this section (their summaries)."""
    rows = []
    own = RunSpec.of(cc.case).case
    for key, r in cc.ctx.runs.items():
        if key in keys_before or key.case != own:
            continue
        h = r.stats.get("h")
        opts = " ".join(k.replace("_", "-") for k in ("breakpoint_aware", "land_on_events")
                        if getattr(key, k))
        rows.append({"params": params_text(key.param_dict), "solver": r.solver + (f" ({opts})" if opts else ""),
                     "h [s]": h if isinstance(h, float) else math.nan, "status": r.status,
                     "delta_E": r.delta_E, "delta_K": r.delta_K, "max|C| [J]": r.max_abs_C,
                     "t_peak_C [s]": r.t_peak_C, "n_rhs": r.stats["n_rhs"], "events": len(r.events),
                     "wall [s]": r.stats["wall_s"]})
    if not rows:
        return []
    df = pd.DataFrame(rows)
    return [table(cc, "runs", "Runs behind the figures", df,
                   caption="Every run of this section, from <code>harness.simulate.run</code>; delta_E "
                           "and delta_K are measured on the solver's own steps (ground datum).",
                   shown=shown_frame(df))]


# ---------------------------------------------------------------------------------------------
CONV_COLS = ["solver", "h", "tol", "status", "delta_E", "delta_K", "err_ref", "order", "amp_ratio",
             "period_err", "n_rhs", "wall_s"]
DAMP_COLS = ["solver", "h", "Omega", "rho", "xi_bar", "amp_ratio", "amp_ratio_theory", "period_err",
             "period_err_theory"]


def _thin(xs, n):
    """``n`` values of ``xs`` spread over its range (the quick report's fewer step sizes)."""
    xs = sorted(xs)
    if len(xs) <= n:
        return xs
    idx = np.unique(np.round(np.linspace(0, len(xs) - 1, n)).astype(int))
    return [xs[i] for i in idx]


def sweep_blocks(cc: CaseContext) -> list:
    """Convergence table, damping table beside theory, work-precision plot (harness.sweep).

    The sweeps are the plan's ``sweeps`` (parameter sets; default: the section's parameters), each
    with the sweep module's default solvers, step sizes and tolerances for the case.
    """
    mod = optional_module("harness.sweep")
    if mod is None:
        return [missing("harness.sweep", "the convergence table, the algorithmic-damping table and "
                                         "the work-precision plot")]
    blocks = []
    for k, sp_ in enumerate(cc.plan.get("sweeps") or [dict(params=cc.plan["params"])]):
        blocks += _one_sweep(cc, mod, sp_, f"-{k}" if k else "")
    return blocks


def sweep_inputs(ctx, case: str, plan: dict) -> dict:
    """The arguments of ``harness.sweep.sweep`` for one of a case's planned sweeps (the module's
    defaults for the case; the quick report: fewer step sizes, no cross-check), plus ``absent``:
    default solvers not in this build."""
    from solvers import load_all, registry, unavailable

    mod = optional_module("harness.sweep")
    load_all()
    dflt = mod.defaults_for(get_case(case))
    params = plan.get("params") or {}
    # a plan may name its own solvers, steps and tolerances (a short look beside the full sweep)
    solvers, hs, tols = (list(plan.get(k) or getattr(dflt, k)) for k in ("solvers", "hs", "tols"))
    absent = [sv for sv in solvers if sv.split(":")[0] not in registry or unavailable(sv)]
    solvers = [sv for sv in solvers if sv not in absent]
    if ctx.quick:
        # fewer step sizes, and not the finest (the costliest): a fast look at the same table
        hs = _thin(sorted(hs)[1:] if len(hs) > QUICK_HS else hs, QUICK_HS)
        tols = _thin(tols, 2)
    hs, tols = sorted(hs, reverse=True), sorted(tols, reverse=True)
    kw = {}
    if (ctx.quick or plan.get("check") is False) and "check" in inspect.signature(mod.sweep).parameters:
        kw["check"] = False            # quick: the reference is not cross-checked by a 2nd solver
    for opt in ("breakpoint_aware", "land_on_events"):   # a plan's landed / split sweep
        if plan.get(opt):
            kw[opt] = True
    return dict(case=case, solvers=solvers, hs=hs, params=params or None, tols=tols,
                jobs=ctx.jobs, kw=kw, absent=absent)


def _stepping_notes(tab) -> list:
    """Each distinct stepping warning of a sweep's runs with the runs (solver h) it concerns."""
    from .html import esc

    if "warnings" not in tab.columns:
        return []
    where = {}
    for _, r in tab.iterrows():
        for w in filter(None, str(r.get("warnings", "") or "").split(" | ")):
            where.setdefault(w, []).append(f"{r['solver']} h={r['h']:g}")
    return [f"{esc(w)} ({', '.join(runs)})" for w, runs in where.items()]


def planned_sweeps(ctx, case: str) -> list:
    """The sweep plans (``plan["sweeps"]``) of a case section, in page order."""
    pl = get_case(case).report_plan()
    return list(pl.get("sweeps") or [dict(params=pl.get("params", {}))])


def _one_sweep(cc, mod, plan, suffix):
    a = sweep_inputs(cc.ctx, cc.case, plan)
    params, solvers, hs, tols, absent = a["params"] or {}, a["solvers"], a["hs"], a["tols"], a["absent"]
    notes = [missing("solvers.newmark" if any(x.startswith(("newmark", "hht", "genalpha"))
                                              for x in absent) else "solvers",
                     f"the solvers {', '.join(absent)} of the default sweep")] if absent else []
    cc.ctx.progress(f"{cc.case} {params_text(params)} sweep: {len(solvers)} solvers, {len(hs)} h, "
                    f"{len(tols)} tol")
    sw = cc.ctx.sweep(mod, a)
    tab = sw.table
    solvers = ",".join(solvers)
    hstr = ",".join(f"{h:g}" for h in sorted(set(tab["h"].dropna())))
    cmd = (f"python -m harness sweep {cc.case} --solvers {solvers}" + (f" --h {hstr}" if hstr else "")
           + (f" --tols {','.join(f'{t:g}' for t in tols)}" if tols else "")
           + "".join(f" --set {k}={v}" for k, v in params.items())
           + "".join(f" --{opt.replace('_', '-')}" for opt in ("breakpoint_aware", "land_on_events")
                     if plan.get(opt))
           + (" --no-check" if plan.get("check") is False else ""))
    show = plan.get("show", ("convergence", "damping", "work-precision"))
    tag = f" ({params_text(params)})" if params else ""
    quick = (" Quick report: fewer step sizes and tolerances, the reference not cross-checked by "
             "the sweep's second tight solver." if cc.ctx.quick else
             " The reference is not cross-checked by the sweep's second tight solver (the plan's "
             "check=False)." if plan.get("check") is False else "")
    blocks = list(notes)
    if "convergence" in show:
        conv = tab[[c for c in CONV_COLS if c in tab.columns]].reset_index(drop=True)
        classes = pd.DataFrame("", index=conv.index, columns=conv.columns)
        if "status" in conv:
            classes.loc[~conv["status"].isin(sw.finished), "status"] = "fail"
        blocks.append(table(
            cc, "convergence" + suffix, "Convergence table" + tag, tab,
            caption="From <code>harness.sweep.sweep</code> (the case's default solvers and step "
                    "sizes): delta_E, delta_K on the solver's own steps; err_ref = max error of q "
                    f"against the sweep's reference (exact solution, or a tight {mod.REFERENCE_SOLVER} "
                    f"run checked by a second method, {mod.CHECK_SOLVER}) [m, rad]; "
                    "order = observed order of err_ref between neighbouring h; amp_ratio, "
                    "period_err = algorithmic damping and period error measured on the response; "
                    "n_rhs = right-hand-side evaluations; wall_s [s]. The CSV has every column."
                    + quick, commands=[cmd], shown=shown_frame(conv), classes=classes))
        warned = _stepping_notes(tab)
        if warned:
            blocks.append(Note("Runs of this sweep stepped across what a fixed step must land on, so "
                               "their observed orders are not the methods' (the fitted orders say "
                               "so in their note): " + "; ".join(warned) + ". A landed sweep: "
                               "<code>--land-on-events</code> / <code>--breakpoint-aware</code> (plan "
                               "keys <code>land_on_events</code>, <code>breakpoint_aware</code>).",
                               kind="warning"))
        orders = getattr(sw, "orders", None)
        if orders is not None and len(orders):
            blocks.append(table(cc, "orders" + suffix, "Fitted orders" + tag, orders,
                                 caption="Least-squares slope of log(err_ref) and log(delta_E) on "
                                         "log(h) over the asymptotic range, per solver (adaptive "
                                         "solvers: against the tolerance).", commands=[cmd],
                                 shown=shown_frame(orders)))
    if "damping" in show and "amp_ratio_theory" in tab.columns and tab["amp_ratio_theory"].notna().any():
        d = tab[[c for c in DAMP_COLS if c in tab.columns]]
        d = d[d["amp_ratio_theory"].notna()].reset_index(drop=True)
        blocks.append(table(
            cc, "damping" + suffix, "Algorithmic damping beside theory" + tag, d,
            caption="Amplitude ratio per period and relative period error measured on the response, "
                    "next to the linear theory of each scheme's amplification matrix (Omega = omega "
                    "h, rho its spectral radius, xi_bar the algorithmic damping ratio). What to see: "
                    "the measured columns follow the theory columns; RK4 and the average-"
                    "acceleration Newmark hardly damp, HHT and generalized-alpha damp by design."
                    + quick, commands=[cmd], shown=shown_frame(d)))
    if "work-precision" in show and "n_rhs" in tab.columns:
        yk = "err_ref" if "err_ref" in tab.columns and tab["err_ref"].notna().any() else "delta_E"
        fig = F.work_precision(tab, "n_rhs", yk)
        blocks.append(figure(
            cc, "work-precision" + suffix, "Work-precision" + tag, fig,
            "Left: max error of q against the reference [m, rad]; right: delta_E [-]; both against "
            "the work (right-hand-side evaluations), log-log, one line per solver. What to see: "
            "the lowest curve is the cheapest solver for a given accuracy; the slope is -order.",
            tab[[c for c in ("solver", "h", "tol", "n_rhs", "wall_s", "err_ref", "delta_E")
                 if c in tab.columns]], [cmd]))
    return blocks


def case_section(ctx, name: str) -> Section:
    cc = CaseContext(ctx, name)
    ctx.case = name
    before = set(ctx.runs)
    sec = Section(f"{name}: {cc.plan['title']}", intro=cc.obj.description)
    steps = [("Model", model_blocks), ("Checking function", checking_blocks),
             ("Discontinuity instants", zoom_blocks)]
    steps += [(title, section_builder(fn)) for title, fn in cc.plan.get("sections", ())]
    if cc.plan.get("switch_timing"):
        steps.append(("What C cannot see (switch timing)", switch_timing_blocks))
    for title, fn in steps:
        ctx.progress(f"{name}: {title.lower()}")
        sub = Section(title, blocks=fn(cc))
        if sub.blocks:
            sec.subsections.append(sub)
    sec.subsections.append(Section("Runs", blocks=runs_table(cc, before)))
    sec.subsections.append(Section("Convergence, damping, work-precision", blocks=sweep_blocks(cc)))
    return sec


def mutation_section(ctx) -> Section:
    """The mutation detection matrix (harness.mutation)."""
    ctx.case = "mutation"
    sec = Section("Mutation detection matrix")
    mod = optional_module("harness.mutation")
    if mod is None:
        sec.blocks.append(missing("harness.mutation", "the mutation detection matrix"))
        return sec
    n = mutation_trees(ctx)
    pending = getattr(ctx, "mutation_futures", None)
    if pending:
        if getattr(ctx, "pool", None) is not None:
            # the trees still queued behind the background worker go to the (now idle) report pool
            pending = [ctx.pool.submit(_mutation_trial, MUTATION_SEED + k) if f.cancel() else f
                       for k, f in enumerate(pending)]
        ctx.progress(f"mutation detection matrix: waiting for {n} random trees")
        df = mod.summarize(pd.concat([f.result() for f in pending], ignore_index=True))
    else:
        ctx.progress(f"mutation detection matrix: {n} random trees")
        df = mod.detection_matrix(n, MUTATION_SEED)
    df = df.reset_index() if not isinstance(df.index, pd.RangeIndex) else df
    cmd = f"python -c \"from harness.mutation import detection_matrix; print(detection_matrix({n}, {MUTATION_SEED}))\""
    sec.blocks.append(Table(key="mutation-matrix", title="Detection matrix", data=df,
                            caption=f"Seeded errors (rows) injected into the equations of motion of "
                                    f"{n} random body trees (seed {MUTATION_SEED}) and which check "
                                    f"detects them. What to see: C catches every error that does "
                                    f"work along q'; a power-free one needs the second formulation.",
                            commands=["python -m harness report --cases mutation", cmd],
                            shown=shown_frame(df[[c for c in df.columns if not c.startswith("max_clean")]])))
    return sec


def mutation_trees(ctx) -> int:
    return MUTATION_TREES[1] if ctx.quick else MUTATION_TREES[0]


def start_mutation(ctx, pool):
    """Submit the mutation trees to ``pool`` (they run while the case sections are built); the
    trees are independent: ``harness.mutation.trials`` per tree, summarized by the module itself
    (the same matrix as ``detection_matrix(n, seed)``)."""
    mod = optional_module("harness.mutation")
    if mod is None or not hasattr(mod, "trials") or not hasattr(mod, "summarize"):
        return
    ctx.mutation_futures = [pool.submit(_mutation_trial, MUTATION_SEED + k)
                            for k in range(mutation_trees(ctx))]


def _mutation_trial(seed):
    from harness.mutation import trials

    return trials(1, seed)
