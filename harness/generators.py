"""Which generator turns a case into its numeric problem: ``nielsen``, ``recursive`` or ``auto``.

* ``nielsen``: Nielsen's equations generated with sympy (:mod:`harness.nielsen`), then compiled;
  every case;
* ``recursive``: Newton-Euler and the articulated-body algorithm over a joint tree
  (:mod:`harness.recursive`), nothing generated per model; only cases built from a
  :class:`harness.tree.Tree` (a case with ``build_tree``: the MJCF/URDF files and Python trees);
* ``auto`` (the default): ``recursive`` for a tree of more than :data:`AUTO_BODIES` bodies with
  mass, ``nielsen`` otherwise.

The choice is a process setting: ``--generator`` on ``run``, ``sweep``, ``check``, ``report`` and
``gate`` puts it in ``$HARNESS_GENERATOR`` for the command (:func:`using`; worker processes
inherit it), and :meth:`harness.case.Case.setup` reads it unless given ``generator=`` itself.
"""
from __future__ import annotations

import contextlib
import os

from .errors import InputError

GENERATORS = ("nielsen", "recursive", "auto")
ENV = "HARNESS_GENERATOR"
#: ``auto`` takes the recursive generator above this many bodies with mass: there Nielsen's
#: generated code takes longer to compile than a run (docs/performance.md, bench_recursive.py)
AUTO_BODIES = 8
#: the deepest chain of a tree that Nielsen's generator is given (its sympy expressions of the
#: chained rotations: 16 levels expand in 0.9 s, 32 in more than 120 s)
NIELSEN_DEPTH = 20


def add_argument(parser) -> None:
    """The ``--generator`` option of a subcommand."""
    parser.add_argument("--generator", choices=GENERATORS, default=None,
                        help=f"equations: nielsen (sympy, every case), recursive (joint trees: "
                             f"MJCF/URDF files, harness.tree) or auto (recursive above "
                             f"{AUTO_BODIES} bodies; the default, or ${ENV})")


@contextlib.contextmanager
def using(generator: str | None):
    """The process's choice set to ``generator`` inside the block (None: left as it is), restored
    after it; worker processes started inside inherit it (a gate check's ``generator`` key)."""
    if generator is None:
        yield
        return
    old = os.environ.get(ENV)
    os.environ[ENV] = generator
    try:
        yield
    finally:
        if old is None:
            os.environ.pop(ENV, None)
        else:
            os.environ[ENV] = old


def current() -> str:
    """The process's choice (``$HARNESS_GENERATOR``, default ``auto``); a bad value is bad input."""
    g = os.environ.get(ENV, "auto").strip() or "auto"
    if g not in GENERATORS:
        raise InputError(f"${ENV}={g!r} is not one of {', '.join(GENERATORS)}")
    return g


def resolve(case, p: dict, generator: str | None, form: str) -> tuple[str, object]:
    """``(generator, tree or None)`` for ``case`` at parameters ``p``: ``auto`` decided, and the
    recursive generator refused with one line where it does not apply."""
    g = current() if generator is None else generator
    if g not in GENERATORS:
        raise InputError(f"generator {g!r} is not one of {', '.join(GENERATORS)}")
    tree = case.tree(p)
    if g == "nielsen":
        if tree is not None and tree.depth > NIELSEN_DEPTH:
            raise InputError(f"case {case.name!r}: a chain of {tree.depth} bodies is beyond Nielsen's "
                             f"generator (its expressions of chained rotations grow with each "
                             f"level: 16 take a second, 32 more than minutes); use --generator "
                             f"recursive or auto")
        return g, None
    if tree is None:
        if g == "recursive":
            raise InputError(f"case {case.name!r} is not a joint tree (it has no build_tree); the "
                             f"recursive generator runs trees (MJCF/URDF files, harness.tree): use "
                             f"--generator nielsen")
        return "nielsen", None
    if g == "auto":
        g = "recursive" if tree.n_moving > AUTO_BODIES and form == "nielsen" else "nielsen"
    if g == "recursive" and form != "nielsen":
        raise InputError(f"form={form!r} is a form of Nielsen's generator; the recursive generator "
                         f"has one form (use --generator nielsen)")
    return g, tree
