"""``python -m harness gate``: the CI gate's command line (exit 0 pass, 1 a threshold failed, 2 bad
configuration).  The checks and their evaluation are :mod:`harness.gate`; the JUnit XML, Markdown
and JSON files :mod:`harness.gate_output`."""
from __future__ import annotations

from . import gate_output
from .gate import format_table, load_config
from .progress import add_arguments as add_progress_arguments
from .progress import wanted


def add_arguments(parser):
    parser.add_argument("--config", metavar="FILE",
                        help="TOML file with the thresholds (default: [tool.harness.gate] in pyproject.toml)")
    add_progress_arguments(parser, quiet_help="print only the failures; no progress")
    gate_output.add_arguments(parser)


def main(args) -> int:
    paths = gate_output.targets(args)            # an unusable output path: exit 2 before any run
    checks = load_config(args.config)
    rep = gate_output.evaluate_all(checks, progress=wanted(args), config=args.config or "")
    results = rep.results
    failed = [r for r in results if not r.passed]
    if not getattr(args, "quiet", False):
        print(format_table(results))
        print()
    said, unwritten = gate_output.write(rep, paths)
    for line in said:
        print(line)
    n = len(rep.thresholds)          # a run that did not finish: its row "status" is no threshold
    if failed:
        print(f"gate FAILED: {rep.count('failed')} failed, {rep.count('error')} errors of {n} "
              f"thresholds ({rep.wall_s:.1f} s)")
        # the failures again at the end of the output, where a CI log's tail shows them, under
        # their own heading (the full table above has every threshold)
        print("the failed thresholds:")
        print(format_table(failed))
    else:
        print(f"gate passed: {n} thresholds in {len(checks)} checks ({rep.wall_s:.1f} s)")
    if unwritten:
        raise gate_output.write_failure(rep, unwritten)     # exit 1, one line
    return 1 if failed else 0
