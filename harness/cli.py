"""Command line: ``python -m harness cases|solvers|run|sweep|report|gate|check`` (docs/usage.md); the
``harness`` console script is the same (:func:`console_main`).

Exit codes: 0 success; 1 a run or gate failed its criterion; 2 bad input (one line on stderr saying
what is wrong and what would be right; nothing written).
"""
from __future__ import annotations

import argparse
import importlib
import sys
import threading

from .argtypes import parse_sets, positive_float  # noqa: F401 (harness.cli.parse_sets)
from .case import case_names, case_origin, get_case
from .errors import BAD_INPUT, InputError, OutputError
from .progress import Bar, wanted
from .version import __version__
from . import generators
from .progress import add_arguments as add_progress_arguments

#: what ``--help`` says first
DESCRIPTION = ("Verification and benchmarks for machines whose mass changes while they move: run a case "
               "with a solver and judge it by the checking function C(t) and delta_E.")

#: subcommands implemented in their own modules: name -> (module, help)
EXTERNAL = {
    "sweep": ("harness.sweep.cli", "convergence table of (solver, h) runs on one case"),
    "report": ("harness.report", "HTML + CSV report on the built-in cases"),
    "gate": ("harness.gate_cli", "CI gate: bounds on delta_E, delta_K, err_ref, orders and statuses; "
                                 "exit 0 pass, 1 fail, 2 bad config"),
    "check": ("harness.trajectory_check", "judge a trajectory computed elsewhere: C(t), delta_E, "
              "delta_K; exit 0, 1 a bound exceeded, 2 bad input"),
}


class _Parser(argparse.ArgumentParser):
    def error(self, message):
        raise InputError(f"{self.prog}: {message}")


def _with_unit(case, key) -> str:
    """``key=default unit`` (``key=default`` for a string or a dimensionless or undeclared parameter)."""
    v, unit = case.params[key], case.param_unit(key)
    return f"{key}={v}" + (f" {unit}" if unit and not isinstance(v, str) else "")


def _model_lines(case) -> list:
    """The model at the default parameters: its coordinates with units (the names a trajectory
    for ``check`` uses), its bodies, laws and contacts."""
    from .mass_flow import as_mass_flow
    from .model import coordinate_units

    try:
        p = case.resolve({})
        m = case.tree(p) or case.build_model(p)   # a tree is listed as it is, not expanded
    except NotImplementedError:
        return []                   # a case that builds no model (a listing-only stub)
    except InputError as exc:
        return [f"model at the defaults: not built ({exc})"]
    units = coordinate_units(m)
    kind = {2: "planar", 3: "spatial"}.get(m.dimension, "")
    flows = sorted({str(as_mass_flow(b.mass_flow if b.mass_flow is not None else m.mass_flow))
                    for b in m.bodies})
    out = [f"model at the defaults ({kind}, g = {m.g:g} m/s^2, datum z = {m.datum:g} m):",
           "  coordinates: " + ", ".join(f"{q} [{units[str(q)]}]" for q in m.q)
           + " (velocities <name>_dot)",
           f"  bodies: {', '.join(b.name for b in getattr(m, 'moving_bodies', m.bodies))} "
           f"(mass flow: {', '.join(flows)})"]
    if m.laws:
        out.append("  laws: " + "; ".join(f"{ls.name} ({ls.kind}) {ls.law.describe()}"
                                          for ls in m.laws))
    if m.contacts:
        out.append("  contacts: " + ", ".join(c.name for c in m.contacts)
                   + " (states J_<name> in outputs)")
    return out


def cmd_cases(args):
    if args.name:
        c = get_case(args.name)
        origin = case_origin(c)
        print(f"{c.name}: {c.description}" + ("" if origin in ("", "built-in") else f" [{origin}]"))
        rows = [("parameter", "default", "unit", "meaning")]
        rows += [(k, str(v) if v != "" else "''", c.param_unit(k), c.param_meaning(k))
                 for k, v in c.params.items()]
        wk, wv, wu = (max(len(r[i]) for r in rows) for i in range(3))
        for k, v, u, m in rows:
            print(f"  {k:{wk}s}  {v:{wv}s}  {u:{wu}s}  {m}".rstrip())
        for line in _model_lines(c):
            print(line)
        return 0
    for name in case_names():
        c = get_case(name)
        origin = case_origin(name)
        print(f"{name:12s} {c.description}" + ("" if origin == "built-in" else f" [{origin}]"))
        ps = ", ".join(_with_unit(c, k) for k in c.params)
        print(f"{'':12s} parameters: {ps}")
    return 0


def cmd_solvers(args):
    from solvers import load_all, origin, registry

    load_all()
    for name, cls in registry.items():
        kind = "adaptive" if cls.adaptive else "fixed-step"
        if cls.implicit:
            kind += ", implicit"
        where = "" if origin.get(name, "built-in") == "built-in" else f" [{origin[name]}]"
        print(f"{name:16s} order {cls.order:<2d} {kind:22s} {cls.description}{where}")
        roles = cls.tolerance_settings()
        for k, p in cls.params.items():
            role = {"relative": " [--rtol; a sweep's tol]",
                    "absolute": " [--atol; a sweep's atol_ratio * tol]"}.get(roles.get(k), "")
            print(f"{'':16s} {f'{k}={p.default}':22s} {p.doc or '-'}{role}")
        if not cls.params:
            print(f"{'':16s} (no settings)")
    return 0


def cmd_run(args):
    from .io import check_run_out, write_run
    from .simulate import run

    case = get_case(args.case)
    out = args.out or f"runs/{case.name}"
    check_run_out(out)
    kw = dict(h=args.h, t_end=args.t_end, params=parse_sets(args.set), output_dt=args.output_dt,
              rtol=args.rtol, atol=args.atol, breakpoint_aware=args.breakpoint_aware,
              land_on_events=args.land_on_events, backend=args.backend)
    if args.error_estimate:
        from .error_estimate import estimate

        r = estimate(case, args.solver, **kw).run
    else:
        with Bar(desc=f"run {case.name}", enabled=wanted(args), unit="s") as clock:
            r = run(case, args.solver, progress=clock if clock.enabled else None, **kw)
    write_run(r, out)
    print(r.summary_line())
    print(f"wrote {out}/trajectory.csv, summary.json, events.csv")
    return 0 if r.finished else 1


def build_parser(prog: str = "python -m harness") -> argparse.ArgumentParser:
    p = _Parser(prog=prog, description=DESCRIPTION)
    p.add_argument("--version", action="version", version=f"harness {__version__}")
    sub = p.add_subparsers(dest="command", parser_class=_Parser)
    cs = sub.add_parser("cases", help="list the cases; with NAME: its parameters, units and meanings")
    cs.add_argument("name", nargs="?", metavar="NAME",
                    help="one case: a line per parameter (name, default, unit, meaning)")
    sub.add_parser("solvers", help="list the solvers and their settings",
                   description="The registered solvers (built-in and plugins'): order, kind, and a "
                               "line per setting with its default and meaning.")
    r = sub.add_parser("run", help="run one case with one solver")
    r.add_argument("case", help="a case name (see `cases`), FILE.py:CLASS or module:CLASS")
    r.add_argument("--solver", default="rk4", help="NAME[:KEY=VALUE]... (see `solvers`; default rk4)")
    r.add_argument("--h", type=positive_float("--h"),
                   help="step size [s] (fixed-step solvers; default: the case's)")
    r.add_argument("--rtol", type=positive_float("--rtol"),
                   help="the adaptive solver's relative tolerance (rtol, rk4-energy's eps)")
    r.add_argument("--atol", type=positive_float("--atol"),
                   help="the adaptive solver's absolute tolerance")
    r.add_argument("--t-end", type=positive_float("--t-end"), help="end time [s]")
    r.add_argument("--output-dt", type=positive_float("--output-dt"), help="output grid spacing [s]")
    r.add_argument("--set", action="append", metavar="KEY=VALUE", help="case parameter")
    r.add_argument("--breakpoint-aware", action="store_true",
                   help="fixed step: split steps at law breakpoints (jumps of m', p'')")
    r.add_argument("--land-on-events", action="store_true",
                   help="fixed step: cut steps at breakpoints and located contact switches")
    r.add_argument("--error-estimate", action="store_true",
                   help="repeat the run at h/2 (adaptive: tolerances/100) and report err_est, "
                        "events_agree and the delta_E ratio (docs/limits.md)")
    r.add_argument("--out", help="output folder (default runs/CASE)")
    r.add_argument("--backend", choices=("auto", "python", "numba"), default="auto",
                   help="fixed step: compiled (numba) time loop or the interpreted driver (default auto)")
    add_progress_arguments(r)
    generators.add_argument(r)
    for name, (mod, hlp) in EXTERNAL.items():
        sp = sub.add_parser(name, help=hlp)
        try:
            m = importlib.import_module(mod)
        except ModuleNotFoundError as exc:
            if exc.name != mod:
                raise
            sp.set_defaults(_missing=mod)
            continue
        m.add_arguments(sp)
        generators.add_argument(sp)
        sp.set_defaults(_func=m.main)
    return p


def main(argv=None, prog: str = "python -m harness") -> int:
    import contextlib
    import os

    from .interrupts import raise_if_interrupted
    from .processes import exit_code, handle_termination

    if threading.current_thread() is threading.main_thread():
        handle_termination()
    try:
        from .outputs import lock_wait_s

        if sys.stdout is None:                 # started with stdout closed (>&-): refused up front,
            sys.stdout = open(os.devnull, "w")  # and fd 1 taken, so that no output file gets it
            raise InputError("standard output is closed; give it a file or /dev/null "
                             "(> /dev/null), not >&-")
        lock_wait_s()                          # a bad $HARNESS_LOCK_WAIT: one line, before any work
        parser = build_parser(prog)
        args = parser.parse_args(argv)
        if args.command is None:
            parser.print_help()
            return 2
        if getattr(args, "_missing", None):
            raise InputError(f"subcommand {args.command!r} is not available in this build")
        # --generator holds for this command only (main may be called again in one process)
        with generators.using(getattr(args, "generator", None)):
            generators.current()               # a bad $HARNESS_GENERATOR: one line, before any work
            if hasattr(args, "_func"):
                code = int(args._func(args) or 0)
            else:
                code = {"cases": cmd_cases, "solvers": cmd_solvers, "run": cmd_run}[args.command](args)
        sys.stdout.flush()                     # a stdout that cannot be written fails here, in the try
        raise_if_interrupted()
        return code
    except BAD_INPUT as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    except OutputError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 1
    except KeyboardInterrupt as exc:
        print(f"interrupted ({str(exc) or 'SIGINT'}); no partial output left", file=sys.stderr)
        return exit_code(exc)
    except BrokenPipeError:
        raise                                  # the reader went away: console_main, exit 141
    except OSError as exc:
        try:
            os.getcwd()
        except FileNotFoundError:
            where = os.environ.get("PWD", "")
            print(f"error: the working directory {where + ' ' if where else ''}no longer exists; "
                  f"cd to an existing folder (or give absolute paths)", file=sys.stderr)
            return 2
        if exc.filename is not None:
            raise                              # a file's error: not stdout's
        try:
            # a failed write of stdout drops its buffer, so only a new write tells whether it was
            # stdout that failed (it fails again; on a working stdout it is a stray empty line)
            sys.stdout.write("\n")
            sys.stdout.flush()
        except OSError:
            with contextlib.suppress(OSError, ValueError, AttributeError):
                # what is still buffered goes nowhere, so that the flush at exit does not fail again
                os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
            print(f"error: cannot write to standard output ({exc.strerror or exc}); what the "
                  f"command printed there is lost", file=sys.stderr)
            return 1
        raise


def console_main() -> int:
    """The ``harness`` console script and ``python -m harness``: :func:`main`, plus a quiet end when
    the reader of stdout goes away (``harness cases | head -1``: exit 141, as for SIGPIPE)."""
    import os

    prog = "harness" if os.path.splitext(os.path.basename(sys.argv[0]))[0] == "harness" \
        else "python -m harness"
    try:
        code = main(prog=prog)
        sys.stdout.flush()
    except BrokenPipeError:
        # silence the flush at exit too
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        code = 141
    return code
