"""Functions of a model derived beyond its equations (a case's static balance, say), generated once
per machine: the source sympy's ``lambdify`` writes is kept in the code cache (:mod:`harness.cache`)
under the model's key, so that a later process skips the differentiation and the printing.
"""
from __future__ import annotations

import math

import sympy as sp


def cached_function(problem, tag: str, args, build) -> callable:
    """``sympy.lambdify(args, build(), "math")`` for ``problem``'s model, generated once per machine
    (e.g. a case's static balance): the source lambdify writes is kept in the code cache
    (:mod:`harness.cache`) under the problem's key and ``tag``, and ``build()`` is called only when
    it is not there; the function evaluates the same expressions in the same order as lambdify's.
    ``tag`` names the function and must change with the code that builds the expressions (the
    problem's key covers the model and the generator only)."""
    import inspect

    from . import cache

    text = None if problem.cache_key_text is None else f"{problem.cache_key_text}\nderived: {tag}"
    entry = cache.load(text, kind="derived")
    src = (entry or {}).get("python")
    if not isinstance(src, str):
        src = inspect.getsource(sp.lambdify(args, build(), "math"))
        cache.store(text, {"python": src}, kind="derived")
    ns = dict(vars(math))
    exec(compile(src, f"<derived {tag}>", "exec"), ns)
    return ns["_lambdifygenerated"]


def source_tag(*functions) -> str:
    """A short digest of the source of ``functions`` (the code that builds a cached function's
    expressions: an edit to it makes a new cache entry)."""
    import hashlib
    import inspect

    text = "".join(inspect.getsource(f) for f in functions)
    return hashlib.sha256(text.encode()).hexdigest()[:16]
