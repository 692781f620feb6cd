"""Memoised symbolic differentiation for the equation generator, and a DAG text of expressions.

``sympy.diff`` re-walks the free symbols of every sub-expression each time it builds a derivative,
and the generator differentiates the same sub-expressions (body velocities, rotation terms) many
times: w.r.t. every ``q``, ``q'``, ``q''`` and law symbol.  :class:`Differentiator` differentiates by
the elementary rules on ``Add``, ``Mul``, ``Pow`` and the functions of one argument with a memo of
``(expr, symbol) -> derivative`` and of the free symbols of each sub-expression, and falls back to
``sympy.diff`` for anything else.  The results are ordinary sympy expressions, mathematically equal
to ``sympy.diff``'s (tests/test_symdiff.py checks them against it).
"""
from __future__ import annotations

import sympy as sp

_ZERO = sp.S.Zero
_ONE = sp.S.One


class Differentiator:
    """``D.diff(expr, x)`` = ``d expr / d x`` with memoisation (one instance per derivation)."""

    def __init__(self):
        self._memo: dict = {}
        self._free: dict = {}

    def free(self, e) -> frozenset:
        """Free symbols of ``e``, memoised."""
        try:
            return self._free[e]
        except KeyError:
            pass
        if e.is_Symbol:
            fs = frozenset((e,))
        elif e.is_Atom:
            fs = frozenset()
        else:
            fs = frozenset().union(*(self.free(a) for a in e.args))
        self._free[e] = fs
        return fs

    def diff(self, e, x):
        e = sp.sympify(e)
        if x not in self.free(e):
            return _ZERO
        key = (e, x)
        try:
            return self._memo[key]
        except KeyError:
            pass
        d = self._diff(e, x)
        self._memo[key] = d
        return d

    def _diff(self, e, x):
        if e is x:
            return _ONE
        if e.is_Add:
            return sp.Add(*[self.diff(a, x) for a in e.args])
        if e.is_Mul:
            args = e.args
            terms = []
            for i, a in enumerate(args):
                if x not in self.free(a):
                    continue
                da = self.diff(a, x)
                if da != 0:
                    terms.append(sp.Mul(*(args[:i] + (da,) + args[i + 1:])))
            return sp.Add(*terms)
        if e.is_Pow:
            b, p = e.args
            if x not in self.free(p):
                return p * b ** (p - 1) * self.diff(b, x)
            return sp.diff(e, x)
        if isinstance(e, sp.Function) and len(e.args) == 1:
            a = e.args[0]
            if isinstance(e, sp.sin):
                outer = sp.cos(a)
            elif isinstance(e, sp.cos):
                outer = -sp.sin(a)
            else:
                outer = e.fdiff(1)
            return outer * self.diff(a, x)
        return sp.diff(e, x)

    def gradient(self, e, xs):
        return [self.diff(e, x) for x in xs]


class Replacer:
    """``R(e)`` = ``e.xreplace(mapping)`` (symbols to values), memoised across calls: sub-expressions
    shared by many expressions (the equations of one model) are rebuilt once, and one free of the
    mapped symbols is returned as it is.  The result is the expression ``xreplace`` builds (the same
    ``func(*args)`` rebuild), not only an equal one, except that a product with a factor mapped to 0
    is 0 at once, its other factors unvisited (``xreplace`` gives ``nan`` if another factor becomes
    infinite, e.g. ``x * (1/x)``; the generator's factors are finite).  ``free``: a memoised
    free-symbols function to share (e.g. :meth:`Differentiator.free`)."""

    def __init__(self, mapping: dict, free=None):
        self.mapping = {sp.sympify(k): sp.sympify(v) for k, v in mapping.items()}
        self.keys = frozenset(self.mapping)
        self._zeros = frozenset(k for k, v in self.mapping.items() if v == 0)
        self._free = free or Differentiator().free
        self._memo: dict = {}

    def __call__(self, e):
        e = sp.sympify(e)
        if not (self._free(e) & self.keys):
            return e
        try:
            return self._memo[e]
        except KeyError:
            pass
        out = self.mapping.get(e) if e.is_Symbol else None
        if out is None and e.is_Mul and any(a in self._zeros for a in e.args):
            out = _ZERO
        if out is None:
            out = e.func(*[self(a) for a in e.args])
        self._memo[e] = out
        return out


class ExpressionText:
    """A canonical text of sympy expressions that grows with their DAG, not with their tree.

    ``W(e)`` returns a reference ``#k`` to ``e`` and records, once per distinct sub-expression, a
    definition line ``#k = Func(#i,#j,...)`` (atoms as ``srepr``, assumptions included); ``W.text()``
    is all definitions.  ``srepr`` prints a sub-expression each time it occurs and recurses with the
    depth of the expression; this walks the DAG iteratively (no recursion limit) and prints each
    node once.  Two expressions get the same reference iff they are built the same way: nodes are
    identified by their type and their arguments' references (``Float(1.0)`` and ``1`` hash alike
    in sympy but get different definitions).  Lists and tuples give ``[refs]``.
    """

    def __init__(self):
        self._by_key: dict = {}
        self._by_obj: dict = {}   # id(expr) -> ref, with the expressions kept alive in _keep
        self._keep: list = []
        self.lines: list = []

    def __call__(self, e) -> str:
        if isinstance(e, (list, tuple)):
            return "[" + ",".join(self(x) for x in e) + "]"
        e = sp.sympify(e)
        stack = [e]
        while stack:
            x = stack[-1]
            if id(x) in self._by_obj:
                stack.pop()
                continue
            pending = [a for a in x.args if id(a) not in self._by_obj]
            if pending:
                stack.extend(pending)
                continue
            stack.pop()
            key = sp.srepr(x) if not x.args else (type(x).__name__,) + tuple(self._by_obj[id(a)] for a in x.args)
            ref = self._by_key.get(key)
            if ref is None:
                ref = f"#{len(self.lines)}"
                body = key if isinstance(key, str) else f"{key[0]}({','.join(key[1:])})"
                self.lines.append(f"{ref} = {body}")
                self._by_key[key] = ref
            self._by_obj[id(x)] = ref
            self._keep.append(x)
        return self._by_obj[id(e)]

    def text(self) -> str:
        return "\n".join(self.lines)
