"""Common sub-expressions of a set of sympy expressions, printed as straight-line Python on floats.

Why not :func:`sympy.cse`: its search for common sub-sums and sub-products (``opt_cse``) rebuilds
sympy objects, and every rebuilt product asks its new coefficients for their assumptions; on a
16-link chain it was two thirds of the whole generation.  This module never builds a sympy
expression.  It hash-conses the expression DAG into nodes keyed by their children's node numbers,
with each product split into its numeric coefficient and the product of the rest, so that
``16.0*sin(q1)*sin(q2)`` and ``-1.0*sin(q1)*sin(q2)`` share ``sin(q1)*sin(q2)``.  A node used more than
once is computed once, into a numbered temporary; a node used once is written inline.

The printed arithmetic is that of :data:`printer` (sympy's Python code printer with ``math``
functions, floats printed with all 17 digits, integer powers 2 to 4 as products), and multiplying
by ``1.0`` or ``-1.0`` is left out or written as a sign (both exact in IEEE arithmetic).  Sums and
products are evaluated left to right in the order of sympy's arguments.  The traversal is iterative:
expressions of any depth.
"""
from __future__ import annotations

import re
from typing import Sequence

import sympy as sp
from sympy.printing.pycode import PythonCodePrinter


class _Printer(PythonCodePrinter):
    def _print_Float(self, expr):
        # all 17 significant digits: sympy's default 15 would perturb constants by ~1e-16
        return repr(float(expr))

    def _print_Integer(self, expr):
        return self._print_Rational(expr)

    def _print_Rational(self, expr):
        # the generator's numbers are exact (harness.nielsen.exact_numbers): a fraction is printed
        # as the double nearest to it (its integers may be too large for numba's int64)
        if expr.q == 1 and abs(expr.p) < 2 ** 53:
            return str(expr.p)
        return repr(float(expr))

    def _print_Pow(self, expr, rational=False):
        b, e = expr.as_base_exp()
        if e in (2, 3, 4):
            # products, not pow(): the same rounding in Python and in numba (whose x**3 is not libm's)
            s = self._print(b)
            return "*".join([f"({s})" if not b.is_Symbol else s] * int(e))
        if e == -1:
            return f"1.0/({self._print(b)})"
        if e == sp.Rational(1, 2):
            return f"math.sqrt({self._print(b)})"
        return super()._print_Pow(expr, rational=rational)


#: ``order="none"`` prints an Add's terms in their stored (canonical) order instead of sorting them
#: for display: the same code, ~20 % less printing time for a 6-body tree
printer = _Printer({"fully_qualified_modules": True, "standard": "python3", "order": "none"})


#: the deepest nesting of a printed expression before it is cut into a temporary
_MAX_DEPTH = 40

# precedence of a printed text: what a parent must parenthesise
_ATOM, _MUL, _NEG, _ADD = 3, 2, 1, 0


def _unit(c) -> int:
    """1 or -1 if the number ``c`` is exactly one or minus one (Integer or Float), else 0."""
    v = float(c)
    if v in (1.0, -1.0) and (c.is_Float or c.is_Integer):
        return int(v)
    return 0


class _Graph:
    """The hash-consed DAG: node ``k`` is ``nodes[k] = [kind, data, children]`` (children: node ids),
    one node per distinct ``(kind, data, children)``."""

    def __init__(self, names: dict):
        self.names = names          # sympy Symbol -> Python name
        self.ids: dict = {}         # (kind, data, children) -> node id
        self.of_expr: dict = {}     # sympy expression -> node id
        self.nodes: list = []

    def intern(self, kind, data, children) -> int:
        key = (kind, data, children)
        k = self.ids.get(key)
        if k is None:
            k = self.ids[key] = len(self.nodes)
            self.nodes.append([kind, data, children])
        return k

    def add(self, root) -> int:
        """The node id of ``root`` (iterative post-order over its not yet seen sub-expressions)."""
        of = self.of_expr
        stack = [(root, False)]
        while stack:
            e, ready = stack.pop()
            if e in of:
                continue
            if not ready and e.args:
                stack.append((e, True))
                stack.extend((a, False) for a in e.args if a not in of)
                continue
            of[e] = self._node(e)
        return of[root]

    def _node(self, e) -> int:
        of = self.of_expr
        if e.is_Symbol:
            nm = self.names.get(e)
            return self.intern("atom", nm if nm is not None else printer.doprint(e), ())
        if e.is_Number:
            return self.intern("num", e, ())
        if e.is_Mul:
            return self._product(e)
        if e.is_Add:
            return self._sum(tuple(of[a] for a in e.args))
        if e.is_Pow and e.exp.is_Integer and e.exp in (2, 3, 4, -1):
            return self.intern("pow", int(e.exp), (of[e.base],))
        if e.is_Pow and e.exp == sp.S.Half:
            return self.intern("call", "math.sqrt", (of[e.base],))
        if e.is_Function and len(e.args) == 1 and e.func in (sp.sin, sp.cos):
            return self.intern("call", f"math.{e.func.__name__}", (of[e.args[0]],))
        # anything else (other powers and functions, relations, constants): printed by the code
        # printer, its arguments replaced by placeholders for their values
        return self.intern("other", e, tuple(of[a] for a in e.args))

    def _product(self, e) -> int:
        """A product as ``mul`` of its factors, its sign outside (``neg``): a coefficient of one is
        left out and minus one is only the sign (both exact); another coefficient is a factor like
        the rest, which the sub-product search may share (``3.0*sin(q1)``)."""
        c, rest = (e.args[0], e.args[1:]) if e.args[0].is_Number else (sp.S.One, e.args)
        negative = c.is_negative
        if negative:
            c = -c
        ids = tuple(self.of_expr[a] for a in rest)
        if _unit(c) != 1:
            ids = (self.intern("num", c, ()),) + ids
        base = ids[0] if len(ids) == 1 else self.intern("mul", None, ids)
        return self.negated(base) if negative else base

    def negated(self, k: int) -> int:
        kind, data, ch = self.nodes[k]
        if kind == "neg":
            return ch[0]
        if kind == "num":
            return self.intern("num", -data, ())
        return self.intern("neg", None, (k,))

    def _magnitude(self, k: int):
        """``(node of |term|, sign)``."""
        kind, data, ch = self.nodes[k]
        if kind == "neg":
            return ch[0], -1
        if kind == "num" and data.is_negative:
            return self.intern("num", -data, ()), -1
        return k, 1

    def _sum(self, terms: tuple) -> int:
        """A sum with a canonical sign: ``S`` and ``-S`` (sympy distributes the sign over the terms)
        become one ``add`` node, the sum whose terms are mostly positive (a tie: the term of lowest
        node number positive), the other its ``neg``."""
        mags = [self._magnitude(t) for t in terms]
        neg = sum(1 for _, sg in mags if sg < 0)
        flip = 2 * neg > len(mags) or (2 * neg == len(mags) and min(mags)[1] < 0)
        if not flip:
            return self.intern("add", None, terms)
        flipped = tuple(m if sg < 0 else self.negated(m) for m, sg in mags)
        return self.negated(self.intern("add", None, flipped))

    def share_common_args(self, kind: str) -> None:
        """Common sub-sums (``kind="add"``) or sub-products (``"mul"``): for every pair of nodes of
        ``kind`` with two or more children in common, the common part becomes one node that both (and
        every other node containing all of it) use.  Nodes are taken smallest first, so that a whole
        sum met inside larger ones is used as it is (a chain's partial sums of link velocities)."""
        nodes = self.nodes
        funcs = sorted((k for k, nd in enumerate(nodes)
                        if nd[0] == kind and len(set(nd[2])) == len(nd[2])),
                       key=lambda k: (len(nodes[k][2]), k))
        args = [set(nodes[k][2]) for k in funcs]
        order = {k: list(nodes[k][2]) for k in funcs}      # children in their printed order
        holders: dict = {}                                   # child id -> indices of funcs holding it
        for i, a in enumerate(args):
            for c in a:
                holders.setdefault(c, set()).add(i)

        def update(i, common, new):
            k = funcs[i]
            for c in common:
                holders[c].discard(i)
            args[i] -= common
            args[i].add(new)
            holders.setdefault(new, set()).add(i)
            rest = [c for c in order[k] if c not in common]
            order[k] = [c for c in rest if nodes[c][0] == "num"] + [new] + [c for c in rest if nodes[c][0] != "num"]

        for i in range(len(funcs)):
            counts: dict = {}
            for c in args[i]:
                for j in holders[c]:
                    if j > i:
                        counts[j] = counts.get(j, 0) + 1
            cands = sorted((j for j, v in counts.items() if v >= 2), key=lambda j: (counts[j], j))
            pending = set(cands)
            for j in cands:
                if j not in pending:
                    continue
                pending.discard(j)
                common = args[i] & args[j]
                if len(common) <= 1:
                    continue
                if args[i] - common:
                    new = self.intern(kind, None, tuple(sorted(common, key=lambda c: (nodes[c][0] != "num", c))))
                    update(i, common, new)
                else:
                    new = funcs[i]
                for k in [j] + [k for k in pending if common <= args[k]]:
                    pending.discard(k)
                    update(k, common, new)
            for c in args[i]:
                holders[c].discard(i)
        for k in funcs:
            nodes[k][2] = tuple(order[k])


class _Emitter:
    """Texts of the nodes reachable from the roots; the temporaries' lines in dependency order."""

    def __init__(self, g: _Graph, roots: Sequence[int], prefix: str):
        self.g = g
        nodes = g.nodes
        uses = [0] * len(nodes)
        post = []                                  # reachable nodes, children before parents
        state = [0] * len(nodes)                   # 0 new, 1 expanded, 2 done
        for r in roots:
            uses[r] += 1
            stack = [r]
            while stack:
                k = stack[-1]
                if state[k] == 0:
                    state[k] = 1
                    for c in nodes[k][2]:
                        uses[c] += 1
                    stack.extend(c for c in reversed(nodes[k][2]) if state[c] == 0)
                else:
                    stack.pop()
                    if state[k] == 1:
                        state[k] = 2
                        post.append(k)
        self.text: list = [None] * len(nodes)    # (text, precedence) of each node's value
        self.lines: list[str] = []
        depth = [0] * len(nodes)                   # nesting of a node's inline text
        count = 0
        for k in post:
            t, p = self.value(k)
            ch = nodes[k][2]
            depth[k] = 1 + max((depth[c] for c in ch), default=0)
            # a node used twice is computed once; a deep inline text is cut (Python's parser
            # refuses more than 200 nested parentheses)
            if (uses[k] >= 2 or depth[k] > _MAX_DEPTH) and nodes[k][0] not in ("atom", "num"):
                depth[k] = 0
                name = f"{prefix}{count}"
                count += 1
                self.lines.append(f"{name} = {t}")
                t, p = name, _ATOM
            self.text[k] = (t, p)

    def _sum(self, terms, negate: bool) -> str:
        """The sum of ``terms`` (negated if ``negate``), each term's sign written as ``+``/``-``:
        ``a - b`` rather than ``a + (-b)``, the same value with one operation less (IEEE rounding
        is symmetric in the sign, so a distributed sign changes no bit either)."""
        signed = []
        for c in terms:
            t, p = self.text[c]
            minus = p == _NEG and t[0] == "-"
            signed.append((minus != negate, t[1:] if minus else (t if p > _ADD else f"({t})")))
        if len(signed) > 1 and signed[0][0] and not signed[1][0]:
            signed[0], signed[1] = signed[1], signed[0]   # -a + b as b - a: the first sum commutes
        parts = [f"-{signed[0][1]}" if signed[0][0] else signed[0][1]]
        parts += [f" - {b}" if m else f" + {b}" for m, b in signed[1:]]
        return "".join(parts)

    def ref(self, k: int, need: int) -> str:
        t, p = self.text[k]
        return t if p >= need else f"({t})"

    def value(self, k: int):
        kind, data, ch = self.g.nodes[k]
        ref = self.ref
        if kind == "atom":
            return data, _ATOM
        if kind == "num":
            # an integer in float arithmetic is written as a float: the same value (the conversion
            # is exact), and CPython multiplies two floats faster than an int and a float
            s = repr(float(data)) if data.is_Integer and abs(data.p) < 2 ** 53 else printer.doprint(data)
            return s, (_ATOM if s[0] != "-" and "/" not in s else _NEG)
        if kind == "call":
            return f"{data}({ref(ch[0], _ADD)})", _ATOM
        if kind == "mul":
            t, p = self.text[ch[0]]
            first = t if p >= _MUL or self.g.nodes[ch[0]][0] == "num" else f"({t})"
            return "*".join([first] + [ref(c, _ATOM) for c in ch[1:]]), _MUL
        if kind == "neg":
            t, p = self.text[ch[0]]
            # -(3.0*x) written (-3.0)*x: the same value (rounding is symmetric in the sign)
            inner = self.g.nodes[ch[0]]
            if p == _MUL and inner[0] == "mul" and self.g.nodes[inner[2][0]][0] == "num":
                return f"-{t}", _NEG
            if p == _ADD:   # -(a + b - c) written -a - b + c: the same value, one op less
                return self._sum(inner[2], negate=True), _ADD
            return f"-{ref(ch[0], _ATOM)}", _NEG
        if kind == "add":
            return self._sum(ch, negate=False), _ADD
        if kind == "pow":
            if data == -1:
                return f"1.0/{ref(ch[0], _ATOM)}", _MUL
            return "*".join([ref(ch[0], _ATOM)] * data), _MUL
        # "other": the original node printed with placeholders for its arguments
        e = data
        if not ch:
            return printer.doprint(e), _ATOM
        ph = [sp.Symbol(f"__arg{i}__") for i in range(len(ch))]
        try:
            s = printer.doprint(e.func(*ph, evaluate=False))
        except TypeError:
            s = printer.doprint(e.func(*ph))

        def arg(c):
            # a number as the printer writes it (an integer exponent stays an integer)
            return f"({printer.doprint(self.g.nodes[c][1])})" if self.g.nodes[c][0] == "num" else ref(c, _ATOM)

        s = re.sub(r"__arg(\d+)__", lambda mt: arg(ch[int(mt.group(1))]), s)
        return f"({s})", _ATOM


def cse_lines(exprs: Sequence, names: dict, prefix: str = "c_", out: str | None = None):
    """``(lines, result_names)``: Python statements computing ``exprs`` and the names of their values.

    ``names`` maps sympy symbols to the Python names holding their values (other symbols are printed
    by name).  Temporaries are ``{prefix}0, {prefix}1, ...``; the results ``{out}0, {out}1, ...``
    (default ``{prefix}out``).
    """
    g = _Graph(names)
    roots = [g.add(sp.sympify(e)) for e in exprs]
    g.share_common_args("add")
    g.share_common_args("mul")
    em = _Emitter(g, roots, prefix)
    out = f"{prefix}out" if out is None else out
    lines = em.lines
    results = []
    for k, r in enumerate(roots):
        nm = f"{out}{k}"
        lines.append(f"{nm} = {em.text[r][0]}")
        results.append(nm)
    return lines, results
