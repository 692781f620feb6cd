"""The gate's verdicts for CI: JUnit XML, a Markdown job summary and JSON
(``python -m harness gate --junit-xml FILE --summary-md FILE --json FILE``).

A *threshold* is one row of the gate's table: one bound of one check on one run setting
(``delta_E_max`` at ``h=0.01``).  Each is one JUnit ``<testcase>`` (``classname``: the check's
label; ``name``: the bound's key and the setting, e.g. ``delta_E_max h=0.01``) with one verdict:

- passed;
- failed (``<failure>``): the measured value is on the wrong side of its bound, or the run ended
  with another status than the check's expected ``status``;
- error (``<error>``): the run did not finish, so its bound measured nothing (diverged, refused, a
  sweep worker that died; with an expected ``status``: any other status), or evaluating the check
  raised (the exception and its traceback are in the text).

A failure's text is :func:`harness.testing.assert_delta_E`'s message where the gate has the run
(measured ``delta_E``, bound, ratio, where ``|C|`` peaked, the run's setting and status), plus the
check's place in the configuration; each testcase also carries ``case, solver, params, setting,
quantity, kind, bound, measured, ratio, status, verdict, config_key`` as ``<properties>``.

The Markdown table has the text table's rows and cells (:func:`harness.gate.format_table`) and a
verdict column.  Every file is written atomically (:mod:`harness.io`); a path that is a directory
or not a regular file, or lies in a folder where no file can be written (read-only, full, no
permission), is refused before any run; a write that fails after the checks is one line (exit 1).  Without ``--summary-md``, the Markdown is
appended to ``$GITHUB_STEP_SUMMARY`` when that is set (GitHub Actions' job summary).
"""
from __future__ import annotations

import datetime as _dt
import json
import math
import os
import platform
import re
import sys
import time
import traceback
from dataclasses import dataclass, field
from pathlib import Path
from xml.etree import ElementTree as ET

from .errors import BAD_INPUT, InputError, OutputError
from .gate import BOUNDS, Check, Result, setting_label, evaluate, table_cells
from .io import atomic_write_text, summary_json
from .verdict import delta_E_message

#: bound (quantity, kind) -> its configuration key ("delta_E", "max") -> "delta_E_max"
KEY_OF = {v: k for k, v in BOUNDS.items()}
OUTPUTS = {"junit_xml": "--junit-xml", "summary_md": "--summary-md", "json": "--json"}
SUFFIX = {"junit_xml": ".xml", "summary_md": ".md", "json": ".json"}


def add_arguments(parser):
    """The output options of ``harness gate``."""
    parser.add_argument("--junit-xml", metavar="FILE",
                        help="write the verdicts as JUnit XML: one <testcase> per threshold, a "
                             "failed bound a <failure>, a run that did not finish an <error>")
    parser.add_argument("--summary-md", metavar="FILE",
                        help="write the table as Markdown for a CI job summary (default: appended "
                             "to $GITHUB_STEP_SUMMARY when that is set)")
    parser.add_argument("--json", metavar="FILE", help="write the verdicts as JSON")


# ---------------------------------------------------------------------------------------------
@dataclass
class CheckOutcome:
    """One check evaluated: the gate's rows for it, the runs behind them, or the exception."""

    index: int
    check: Check
    results: list
    runs: dict = field(default_factory=dict)     # setting ("h=0.01", "adaptive") -> Run
    wall_s: float = 0.0
    error: str = ""                              # "Type: message" when the check raised
    traceback: str = ""


@dataclass
class Threshold:
    """One threshold's verdict (``"passed"``, ``"failed"`` or ``"error"``) and its texts."""

    outcome: CheckOutcome
    result: Result
    verdict: str
    reason: str = ""          # why the run does not count (errors)
    classname: str = ""
    name: str = ""

    @property
    def key(self) -> str:
        """The bound's configuration key (``delta_E_max``), or ``status``."""
        r = self.result
        return KEY_OF.get((r.quantity, r.kind), r.quantity)

    @property
    def ratio(self) -> float:
        r = self.result
        if r.quantity == "status" or not (math.isfinite(r.measured) and r.bound):
            return math.nan
        return r.measured / r.bound

    @property
    def message(self) -> str:
        """One line: what was measured against what, where."""
        r, c = self.result, self.outcome.check
        where = f"{c.case} {c.solver} {r.setting}"
        if self.verdict == "error":
            return f"{self.reason} ({where}): {self.key} not measured"
        if r.quantity == "status":
            return f"{r.note or f'status {r.status!r}'} ({where})"
        rel = "<=" if r.kind == "max" else ">="
        return (f"{r.quantity} = {r.measured:.3e}, bound {rel} {r.bound:.3e} ({r.by}) "
                f"({where}, status {r.status})")

    @property
    def text(self) -> str:
        """The full failure or error text (the pytest item's message)."""
        o, r = self.outcome, self.result
        run = o.runs.get(r.setting)
        if o.error:
            body = f"evaluating the check raised {o.error}\n{o.traceback}".rstrip()
        elif self.verdict == "error":
            body = self.message
            if run is not None and run.message:
                body += f"\n  message: {run.message}"
        elif run is not None and r.quantity in ("delta_E", "delta_K"):
            lines = delta_E_message(run, r.bound).splitlines()
            body = "\n".join(lines if r.quantity == "delta_E" else [self.message] + lines[1:])
        else:
            body = self.message
        return f"{body}\n  gate: {o.check.key}: {self.key} at {r.setting} ({o.check.label})"

    def properties(self) -> dict:
        """Name -> value (strings) for JUnit's ``<properties>`` and pytest's user properties."""
        r, c = self.result, self.outcome.check
        return {"case": c.case, "solver": c.solver, "params": json.dumps(c.params, sort_keys=True),
                "setting": r.setting, "quantity": r.quantity, "kind": r.kind,
                "bound": _num(r.bound), "measured": _num(r.measured), "ratio": _num(self.ratio),
                "status": r.status, "verdict": self.verdict, "config_key": c.key}


def _num(v: float) -> str:
    return "" if isinstance(v, float) and math.isnan(v) else repr(float(v))


def planned(check: Check) -> list[tuple]:
    """The thresholds a check will have, ``(setting, quantity, kind, bound)``, before it runs (an
    observed order has none at the coarsest ``h``); the gate's rows are matched to these."""
    out = []
    coarsest = max((h for h in check.hs if h is not None), default=None)
    for h in check.hs:
        if check.status is not None:
            out.append((setting_label(h), "status", "eq", math.nan))
        for qty, (kind, bound) in check.bounds.items():
            if qty == "order" and h == coarsest:
                continue
            out.append((setting_label(h), qty, kind, bound))
    return out


def evaluate_check(check: Check, index: int = 0) -> CheckOutcome:
    """:func:`harness.gate.evaluate` on one check, keeping its runs; an exception other than bad
    input becomes an outcome whose thresholds are errors (the gate goes on with the next check)."""
    runs = {}
    t0 = time.perf_counter()
    try:
        res = evaluate([check], on_run=lambda c, h, r: runs.__setitem__(setting_label(h), r))
    except BAD_INPUT:
        raise
    except Exception as exc:  # noqa: BLE001  (a crashed check is an <error>, not the end of CI)
        err = f"{type(exc).__name__}: {exc}".splitlines()[0]
        base = dict(check=check.label, case=check.case, solver=check.solver, status="error")
        res = [Result(**base, setting=s, quantity="status", kind="eq", bound=math.nan,
                      measured=math.nan, passed=False, note=f"error: {err}")
               for s in dict.fromkeys(p[0] for p in planned(check))]
        res += [Result(**base, setting=s, quantity=q, kind=k, bound=b, measured=math.nan,
                       passed=False) for s, q, k, b in planned(check) if q != "status"]
        return CheckOutcome(index, check, res, runs, time.perf_counter() - t0, err,
                            traceback.format_exc())
    return CheckOutcome(index, check, res, runs, time.perf_counter() - t0)


def verdicts(outcome: CheckOutcome) -> list[tuple]:
    """``(result, verdict, reason, is_threshold)`` for every row of ``outcome``.

    A row ``status`` that the gate adds for a run that did not finish (no ``status`` expected) is
    not a threshold of its own: it makes the thresholds of that setting errors, and stands alone
    only where that setting has none (an order at the coarsest ``h``)."""
    c = outcome.check
    bad = {r.setting: r.note or f"run {r.status}" for r in outcome.results
           if r.quantity == "status" and (c.status is None or outcome.error)}
    if c.status is not None and not outcome.error:
        bad.update({r.setting: f"run {r.status}, expected {c.status}" for r in outcome.results
                    if r.status != c.status})
    with_bounds = {r.setting for r in outcome.results if r.quantity != "status"}
    out = []
    for r in outcome.results:
        implicit = r.quantity == "status" and (c.status is None or outcome.error)
        if implicit:
            out.append((r, "error", bad[r.setting], r.setting not in with_bounds))
        elif r.quantity == "status":
            out.append((r, "passed" if r.passed else "failed", "", True))
        elif r.setting in bad:
            out.append((r, "error", bad[r.setting], True))
        else:
            out.append((r, "passed" if r.passed else "failed", "", True))
    return out


def thresholds(outcome: CheckOutcome) -> list[Threshold]:
    """The JUnit testcases of one check (see :func:`verdicts`)."""
    return [Threshold(outcome, r, v, reason, outcome.check.label, f"{_key(r)} {r.setting}")
            for r, v, reason, is_thr in verdicts(outcome) if is_thr]


def _key(r: Result) -> str:
    return KEY_OF.get((r.quantity, r.kind), r.quantity)


def unique_names(items: list) -> list:
    """``(classname, name)`` pairs made unique (``#2``, ``#3`` on repeats: two checks with one label)."""
    seen, out = {}, []
    for cn, n in items:
        k = seen[(cn, n)] = seen.get((cn, n), 0) + 1
        out.append((cn, n if k == 1 else f"{n} #{k}"))
    return out


@dataclass
class GateReport:
    """The gate's outcome on a configuration: every check, in order."""

    outcomes: list
    wall_s: float
    config: str = ""

    @property
    def results(self) -> list[Result]:
        """The rows of the text table (:func:`harness.gate.format_table`)."""
        return [r for o in self.outcomes for r in o.results]

    @property
    def thresholds(self) -> list[Threshold]:
        ths = [t for o in self.outcomes for t in thresholds(o)]
        for t, (cn, n) in zip(ths, unique_names([(t.classname, t.name) for t in ths])):
            t.classname, t.name = cn, n
        return ths

    def count(self, verdict: str) -> int:
        return sum(t.verdict == verdict for t in self.thresholds)

    @property
    def passed(self) -> bool:
        return all(r.passed for r in self.results)


def evaluate_all(checks: list[Check], progress: bool | None = None, config: str = "") -> GateReport:
    """Evaluate every check (:func:`evaluate_check`) with a progress bar (:mod:`harness.progress`)."""
    from .progress import Bar

    t0 = time.perf_counter()
    outs = []
    with Bar(len(checks), "gate", enabled=progress, unit="check") as bar:
        for i, c in enumerate(checks):
            outs.append(evaluate_check(c, i))
            bar.update(c.label)
    # a check's key starts with its file ("path: tool.harness.gate.check[0]")
    config = config or (checks[0].key.rsplit(": ", 1)[0] if checks else "")
    return GateReport(outs, time.perf_counter() - t0, config)


# ---------------------------------------------------------------------------------------------
_XML_BAD = re.compile("[\x00-\x08\x0b\x0c\x0e-\x1f]")


def _x(text) -> str:
    """Text without the control characters XML 1.0 cannot carry."""
    return _XML_BAD.sub("?", str(text))


def junit_xml(rep: GateReport) -> str:
    """JUnit XML of ``rep``: ``<testsuites>`` with one ``<testsuite name="harness gate">``."""
    ths = rep.thresholds
    n_per = {}
    for t in ths:
        n_per[t.outcome.index] = n_per.get(t.outcome.index, 0) + 1
    counts = {"tests": str(len(ths)), "failures": str(rep.count("failed")),
              "errors": str(rep.count("error")), "skipped": "0", "time": f"{rep.wall_s:.3f}"}
    root = ET.Element("testsuites", name="harness gate", **counts)
    suite = ET.SubElement(root, "testsuite", name="harness gate", **counts,
                          timestamp=_dt.datetime.now().isoformat(timespec="seconds"),
                          hostname=_x(platform.node()))
    props = ET.SubElement(suite, "properties")
    from .version import versions

    for k, v in {"config": rep.config, **versions()}.items():
        ET.SubElement(props, "property", name=k, value=_x(v))
    for t in ths:
        # a check's runs serve all its thresholds: its wall time is shared out evenly
        tc = ET.SubElement(suite, "testcase", classname=_x(t.classname), name=_x(t.name),
                           time=f"{t.outcome.wall_s / n_per[t.outcome.index]:.3f}")
        tp = ET.SubElement(tc, "properties")
        for k, v in t.properties().items():
            ET.SubElement(tp, "property", name=k, value=_x(v))
        if t.verdict != "passed":
            kind = "failure" if t.verdict == "failed" else "error"
            typ = ("threshold" if kind == "failure" else
                   t.outcome.error.split(":")[0] if t.outcome.error else "run not finished")
            el = ET.SubElement(tc, kind, message=_x(t.message), type=_x(typ))
            el.text = _x(t.text)
    ET.indent(root)
    return '<?xml version="1.0" encoding="utf-8"?>\n' + ET.tostring(root, encoding="unicode") + "\n"


def _md(cell) -> str:
    return str(cell).replace("\\", "\\\\").replace("|", "\\|").replace("\n", " ")


def markdown(rep: GateReport) -> str:
    """A Markdown summary: the verdict, the counts and the gate's table with a verdict column."""
    n, nf, ne = len(rep.thresholds), rep.count("failed"), rep.count("error")
    head = "passed" if rep.passed else "FAILED"
    lines = [f"### harness gate: {head}", "",
             f"{n} thresholds in {len(rep.outcomes)} checks: {n - nf - ne} passed, {nf} failed, "
             f"{ne} errors ({rep.wall_s:.1f} s)" + (f"; config {_md(rep.config)}" if rep.config else ""),
             "", "| check | setting | quantity | measured | bound | by | verdict |",
             "|---|---|---|---|---|---|---|"]
    shown = {"passed": "pass", "failed": "**FAIL**", "error": "**ERROR**"}
    for o in rep.outcomes:
        for r, v, _, _ in verdicts(o):
            lines.append("| " + " | ".join(_md(c) for c in (*table_cells(r), shown[v])) + " |")
    return "\n".join(lines) + "\n"


def json_text(rep: GateReport) -> str:
    """The verdicts as JSON: counts, then one object per threshold (non-finite numbers as strings)."""
    from .version import versions

    ths = rep.thresholds
    return summary_json({
        "passed": rep.passed, "n_checks": len(rep.outcomes), "n_thresholds": len(ths),
        "n_passed": rep.count("passed"), "n_failed": rep.count("failed"),
        "n_errors": rep.count("error"), "wall_s": rep.wall_s, "config": rep.config,
        "versions": versions(),
        "thresholds": [{"check": t.outcome.check.label, "classname": t.classname, "name": t.name,
                        "key": t.key, "case": t.outcome.check.case, "solver": t.outcome.check.solver,
                        "params": t.outcome.check.params, "setting": t.result.setting,
                        "quantity": t.result.quantity, "kind": t.result.kind,
                        "bound": t.result.bound, "measured": t.result.measured, "ratio": t.ratio,
                        "status": t.result.status, "verdict": t.verdict,
                        "message": "" if t.verdict == "passed" else t.message,
                        "config_key": t.outcome.check.key} for t in ths]})


# ---------------------------------------------------------------------------------------------
def targets(args) -> dict:
    """The output files asked for: ``{"junit_xml": Path, ...}``; an unusable path is bad input
    (checked before any run, so that nothing is computed or written in vain)."""
    out = {}
    for attr, opt in OUTPUTS.items():
        v = getattr(args, attr, None)
        if v is None:
            continue
        p = Path(v)
        if p.is_dir():
            raise InputError(f"{opt} {v}: is a directory; give a file name such as "
                             f"{p / ('gate' + SUFFIX[attr])}")
        if p.exists() and not p.is_file():
            raise InputError(f"{opt} {v}: exists and is not a regular file; give a file name")
        d = p.resolve().parent
        while not d.exists():                      # the folders still to be made must be makeable
            d = d.parent
        if not d.is_dir():
            raise InputError(f"{opt} {v}: {d} is not a directory")
        why = _unwritable(d)
        if why:
            raise InputError(f"{opt} {v}: cannot write in {d} ({why}); give a path in a writable "
                             f"folder with free space")
        out[attr] = p
    return out


def _unwritable(folder: Path) -> str:
    """Why a file cannot be written in ``folder`` (the errno's text: read-only file system, no
    space left, permission denied), or "": a one-byte temporary file is written, synced and
    removed, as the atomic write will."""
    import tempfile

    try:
        with tempfile.TemporaryFile(dir=folder) as fh:
            fh.write(b"\n")
            fh.flush()
            os.fsync(fh.fileno())
    except OSError as exc:
        return exc.strerror or type(exc).__name__
    return ""


def write(rep: GateReport, paths: dict) -> tuple[list[str], list[str]]:
    """Write the outputs in ``paths`` (:func:`targets`); returns the lines to print and the writes
    that failed (``"PATH: errno text"``, e.g. the disk filled during the checks): every output is
    tried (:func:`write_failure` is the error line)."""
    writers = {"junit_xml": (junit_xml, "JUnit XML"), "summary_md": (markdown, "Markdown summary"),
               "json": (json_text, "JSON")}
    said, failed = [], []
    for attr, p in paths.items():
        fn, what = writers[attr]
        try:
            atomic_write_text(p, fn(rep))
        except OSError as exc:
            failed.append(f"{p}: {exc.strerror or exc}")
            continue
        said.append(f"wrote {p} ({what})")
    step = os.environ.get("GITHUB_STEP_SUMMARY")
    if "summary_md" not in paths and step:
        try:
            with open(step, "a", encoding="utf-8") as fh:    # GitHub's file: append, never replace
                fh.write(markdown(rep))
            said.append("appended the Markdown summary to $GITHUB_STEP_SUMMARY")
        except OSError as exc:
            print(f"warning: cannot append to $GITHUB_STEP_SUMMARY ({exc})", file=sys.stderr)
    return said, failed


def write_failure(rep: GateReport, failed: list[str]) -> OutputError:
    """The one-line error of outputs that could not be written; it says the gate's own verdict."""
    verdict = "passed" if rep.passed else "FAILED"
    return OutputError(f"writing {'; '.join(failed)} (the gate itself {verdict}, "
                       f"{len(rep.thresholds)} thresholds)")
