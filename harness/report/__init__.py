"""``python -m harness report [--out reports/] [--quick]``: one self-contained HTML page plus CSVs.

The page (``index.html``) embeds every figure as base64 PNG, needs no network and no JavaScript; the
data behind each table and figure is written as CSV in ``data/`` beside it.  The whole folder is
written to a temporary sibling and renamed at the end, so an interrupted report leaves the previous
one intact.  Progress goes to stderr.

Sections: a header (gate verdict per threshold, versions, machine, date), then one section per case
(model, checking function, discontinuity instants, responses, the case's own subsections (its plan's ``sections``),
runs, convergence/damping/work-precision from ``harness.sweep``) and the mutation detection matrix
(``harness.mutation``).  A section whose source module is not in this build says so.

Scheduling (``jobs > 1``): the models are compiled first, then one process pool of ``jobs`` workers
gets every sweep's reference and grid runs and every run the sections will ask for, the longest
first (:meth:`Context.prefetch`); a section run that is also a sweep task runs once.  The main
process builds the sections in page order and takes back any run still queued when it needs it;
the mutation trees run in a background worker from the start.  Where a run is computed never
changes a number (only the ``wall`` columns).
"""
from __future__ import annotations

import datetime as _dt
import os
import platform
import sys
import time
from pathlib import Path

import pandas as pd

from ..case import case_names, get_case
from ..errors import InputError
from ..progress import add_arguments as add_progress_arguments
from ..progress import wanted
from .blocks import Context, Figure, Section, Table, slug

def add_arguments(parser):
    parser.add_argument("--out", default="reports", help="output folder (default reports/)")
    parser.add_argument("--quick", action="store_true",
                        help="fewer step sizes in the sweeps (a fast look; same page)")
    parser.add_argument("--cases", help="comma list of sections: case names, model files "
                        "(path.py:Class), module:Class, 'mutation'; default all registered")
    parser.add_argument("--jobs", type=int, default=None, help="worker processes of the sweeps")
    parser.add_argument("--no-gate", action="store_true", help="leave the gate out of the header")
    add_progress_arguments(parser)


def main(args) -> int:
    t0 = time.perf_counter()
    cases = args.cases.split(",") if args.cases else None
    path = build_report(args.out, quick=args.quick, cases=cases, jobs=args.jobs,
                        gate=not args.no_gate, progress=wanted(args))
    print(f"wrote {path} ({time.perf_counter() - t0:.1f} s)")
    return 0


def available_sections() -> list[str]:
    """The report's sections in reading order: the registered cases (built-in and plugins) that are
    shown in reports, by their declared ``order``, then the mutation matrix."""
    shown = [c for c in case_names() if get_case(c).in_report]
    return shown + ["mutation"]


def build_report(out="reports", quick=False, cases=None, jobs=None, gate=True, progress=None,
                 gate_config=None) -> Path:
    """Build the report into ``out`` (atomically); return the path of ``index.html``.

    ``cases``: sections to include (case names and ``"mutation"``; default all); ``jobs``: worker
    processes of the sweeps and of the mutation trees (default: the number of CPUs); ``gate``:
    evaluate the gate thresholds for the header (``gate_config``: a TOML file instead of the
    project's ``[tool.harness.gate]``); ``progress``: the stage on stderr, None (only on a
    terminal), True or False (:mod:`harness.progress`).
    """
    from . import sections as S
    from .html import page

    valid = available_sections()
    if cases is None:
        cases = valid
    for c in cases:
        if c != "mutation":
            try:
                get_case(c)
            except InputError as exc:
                raise InputError(f"--cases: {exc}; or 'mutation'") from None
    if jobs is not None and jobs < 1:
        raise InputError(f"--jobs {jobs} must be >= 1")
    if jobs is None:
        jobs = os.cpu_count() or 1
    check_out(out)
    checks = _gate_checks(gate_config) if gate else None
    ctx = Context(quick=quick, jobs=jobs, progress=progress)
    t0 = time.perf_counter()
    secs: list[Section] = []
    pool = None
    if "mutation" in cases and jobs > 1:
        # the mutation trees run in the background (one worker) while the case sections are built
        from ..processes import new_pool

        pool = new_pool(max(1, jobs - 1))
        S.start_mutation(ctx, pool)
    try:
        if jobs > 1:
            ctx.prefetch([c for c in cases if c != "mutation"], S.planned_runs, S.sweep_inputs,
                         S.planned_sweeps)
        for c in cases:
            tc = time.perf_counter()
            if c == "mutation":
                secs.append(S.mutation_section(ctx))
            else:
                secs.append(S.case_section(ctx, c))
            ctx.timings[c] = time.perf_counter() - tc
    except BaseException:
        from ..processes import kill_pool

        ctx.close(kill=True)
        if pool is not None:
            kill_pool(pool)
        raise
    ctx.close()
    if pool is not None:
        pool.shutdown(wait=False, cancel_futures=True)
    gate_html, gate_table = _gate(ctx, gate, checks)
    header = _header(ctx, quick, cases, gate_html, time.perf_counter() - t0)
    if gate_table is not None:
        secs.insert(0, Section("Gate", blocks=[gate_table]))
    csvs = _collect(secs)
    names = {k: f"data/{slug(k)}.csv" for k in csvs}
    text = page("Verification report: machines with time-varying mass", header, secs, names)
    ctx.progress("writing")
    path = _write_atomic(Path(out), text, {names[k]: df for k, df in csvs.items()})
    ctx.progress(f"done: {path}")
    ctx.status.close()
    return path


def _collect(secs) -> dict:
    out = {}

    def walk(s):
        for b in s.blocks:
            if isinstance(b, (Figure, Table)) and b.data is not None:
                out[b.key] = b.data
        for sub in s.subsections:
            walk(sub)
    for s in secs:
        walk(s)
    return out


#: the gate's checks when no configuration was found (the header says so, the rest runs)
NO_GATE_CONFIG = object()


def _gate_checks(config=None):
    """The gate's checks, loaded before the work: a configuration that cannot be used is bad input
    (``None``: this build has no ``harness.gate``)."""
    try:
        from .. import gate
    except ModuleNotFoundError:
        return None
    try:
        return gate.load_config(config)
    except gate.NoConfig as exc:
        if config is not None:
            raise
        print(f"report: {exc}; the report leaves the gate out", file=sys.stderr)
        return NO_GATE_CONFIG
    except InputError as exc:
        raise InputError(f"{exc} (the report's header runs the gate; --no-gate leaves it out)") from None


def _gate(ctx, enabled, checks):
    """The gate's verdict per threshold (``harness.gate``) as header HTML and a table."""
    if not enabled:
        return "<p>Gate: not run (<code>--no-gate</code>).</p>", None
    if checks is None:
        return '<p class="note missing">Source module <code>harness.gate</code> is not in this build.</p>', None
    if checks is NO_GATE_CONFIG:
        return ("<p>Gate: not run (no <code>[tool.harness.gate]</code> configuration found from the "
                "working directory upwards).</p>"), None
    from .. import gate
    from .html import esc

    ctx.progress("gate")
    res = gate.evaluate(checks)
    df = gate.results_frame(res)
    from .sections import shown_frame

    shown = shown_frame(df.drop(columns=["case", "solver"]))
    shown["passed"] = ["pass" if v else "FAIL" for v in df["passed"]]
    classes = pd.DataFrame("", index=shown.index, columns=shown.columns)
    classes["passed"] = ["pass" if v else "fail" for v in df["passed"]]
    n_fail = int((~df["passed"]).sum())
    t = Table(key="gate", title="Gate thresholds", data=df, shown=shown, classes=classes,
              caption="Each threshold of <code>[tool.harness.gate]</code> in pyproject.toml: "
                      "measured <= bound for *_max, >= for *_min; by = measured / bound.",
              commands=["python -m harness gate"])
    verdict = (f'<span class="verdict pass">gate: all {len(df)} thresholds pass</span>' if n_fail == 0
               else f'<span class="verdict fail">gate: {n_fail} of {len(df)} thresholds FAIL</span>')
    rows = "".join(f'<li><span class="{"pass" if p else "fail"}">{"pass" if p else "FAIL"}</span> '
                   f"{esc(c)} {esc(s)}: {esc(q)} = {m:.3e} (bound {b:.3g})</li>"
                   for c, s, q, m, b, p in zip(df["check"], df["setting"], df["quantity"],
                                               df["measured"], df["bound"], df["passed"]))
    return f'<p>{verdict} (<a href="#gate">table</a>)</p><ul>{rows}</ul>', t


def _header(ctx, quick, cases, gate_html, wall) -> str:
    from ..version import versions
    from .html import esc

    v = versions()
    for mod in ("pandas", "matplotlib"):
        try:
            v.setdefault(mod, __import__(mod).__version__)
        except ImportError:
            pass
    vers = ", ".join(f"{k} {x}" for k, x in v.items())
    now = _dt.datetime.now(_dt.timezone.utc).strftime("%Y-%m-%d %H:%M UTC")
    cmd = "python -m harness report" + (" --quick" if quick else "")
    if cases != available_sections():
        cmd += " --cases " + ",".join(cases)
    times = ", ".join(f"{k} {t:.1f} s" for k, t in ctx.timings.items())
    rows = [("command", f"<code>{esc(cmd)}</code>" + (" (quick: fewer step sizes)" if quick else "")),
            ("date", esc(now)), ("versions", esc(vers)),
            ("machine", esc(f"{platform.platform()}, {platform.machine()}, "
                            f"{os.cpu_count()} CPUs, Python {platform.python_version()}")),
            ("build time", esc(f"{wall:.1f} s ({times}); sweeps with {ctx.jobs} jobs")),
            ("datum", "potential-energy datum z = 0 at ground level in every delta_E")]
    meta = "".join(f"<tr><th>{k}</th><td>{v}</td></tr>" for k, v in rows)
    return f'{gate_html}<table class="meta">{meta}</table>'


#: the top-level names of a report's output set
REPORT_FILES = ("index.html", "data")


def check_out(out) -> Path:
    """``report --out`` checked before the work (:func:`harness.outputs.check_target`)."""
    from ..outputs import check_target

    return check_target(out, files=REPORT_FILES, kind="report")


def _write_atomic(out: Path, text: str, csvs: dict) -> Path:
    """Write ``index.html`` and the CSVs as the output set ``out``, swapped in as a whole."""
    from ..outputs import fault_point, write_set

    def write(folder: Path) -> list:
        (folder / "data").mkdir()
        for i, (name, df) in enumerate(csvs.items()):
            df.to_csv(folder / name, index=False, float_format="%.10g")
            if i == 0:
                fault_point("mid-write")
        (folder / "index.html").write_text(text, encoding="utf-8")
        return ["index.html", *csvs]

    return write_set(out, "report", write, files=REPORT_FILES) / "index.html"
