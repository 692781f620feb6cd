"""Memoised symbolic differentiation for the equation generator.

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
