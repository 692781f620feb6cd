"""Generated source of one model: time laws, gaps, equations of motion and solve in one module.

Two texts come out of one set of blocks of common sub-expressions (:mod:`harness.cse`):

* :func:`python_module` - plain Python on floats (``math``), executed by :mod:`harness.problem`:
  the lv-taking functions of the :class:`~harness.problem.Problem` API (``accel, eom, post, gaps``)
  and the *fused* functions that evaluate the laws themselves (``laws, rhs, eom_at, gaps_at,
  stops_at``), so that one ``F(t, y)`` is one Python call without lists of law values;
* :func:`numba_module` - the same statements as ``@njit(cache=True)`` functions writing into arrays
  (the compiled time loops come from :mod:`harness.fast.skeleton` and the methods' step kernels).

Conventions of the fused functions (the same as :meth:`harness.problem.Problem.rhs`): ``sel`` is the
time whose law pieces apply (the plain convention passes ``sel = t``), ``jfree`` true takes the
contact states from the state (``J_i = 1`` iff ``u_i > 0``), false takes them from ``J``.

Law pieces are if-chains on ``sel + BREAKPOINT_TOL`` with the same comparisons as
:meth:`harness.laws.TimeLaw.piece_index` on the law's public description (:meth:`harness.laws.TimeLaw.form`)
and the same arithmetic as its ``evaluate``, so the
generated code reproduces the law objects to the last bit (PiecewisePolynomial) or to round-off
(Smooth, printed from its sympy expression).
"""
from __future__ import annotations

import sympy as sp

from ..codegen import pyname, emit_spd_solve
from ..cse import cse_lines, printer
from ..laws import BREAKPOINT_TOL
from ..protocol import Balance
from ..symdiff import Replacer

#: bump when the generated text changes (part of the disk-cache key)
GENERATOR_VERSION = 9


class Unsupported(Exception):
    """The model uses something the generator cannot write out (e.g. a user-defined TimeLaw)."""


def _lit(x: float) -> str:
    return repr(float(x))


def _smooth_lines(form, x, d1, d2) -> list[str]:
    tsym = sp.Symbol("t")
    e = form.expr.xreplace({form.t_symbol: tsym})
    return [f"{name} = float({printer.doprint(ex)})" if ex.free_symbols else f"{name} = {_lit(float(ex))}"
            for name, ex in ((x, e), (d1, sp.diff(e, tsym)), (d2, sp.diff(e, tsym, 2)))]


def _forms(model) -> list:
    """Every law's :class:`harness.laws.LawForm` (``Unsupported`` if one has none)."""
    out = []
    for ls in model.laws:
        form = ls.law.form()
        if form is None:
            raise Unsupported(f"law {ls.name!r} of type {type(ls.law).__name__} has no generated form")
        out.append(form)
    return out


def law_lines(model, S, sel: str = "sel", memo: dict | None = None) -> list[str]:
    """Statements assigning every law's value and rates from ``t`` and the selection time ``sel``
    (``memo``: a dict kept between calls for the same model, holding the smooth laws' lines, which
    do not depend on ``sel``)."""
    memo = {} if memo is None else memo
    lines = []
    for i, form in enumerate(_forms(model)):
        x, d1, d2 = pyname(S.law[i]), pyname(S.law_d[i]), pyname(S.law_dd[i])
        if form.kind == "constant":
            lines += [f"{x} = {_lit(form.c)}", f"{d1} = 0.0", f"{d2} = 0.0"]
        elif form.kind == "piecewise":
            def piece(k, ind):
                cs = form.coeffs[k]
                o = _lit(form.origins[k])
                tx = ["0.0"] + [f"{_lit(c)} * ps_**{j}" for j, c in enumerate(cs)]
                t1 = ["0.0"] + [f"{j} * {_lit(c)} * ps_**{j - 1}" for j, c in enumerate(cs) if j >= 1]
                t2 = ["0.0"] + [f"{j * (j - 1)} * {_lit(c)} * ps_**{j - 2}"
                                for j, c in enumerate(cs) if j >= 2]
                return [ind + f"ps_ = t - {o}", ind + f"{x} = {' + '.join(tx)}",
                        ind + f"{d1} = {' + '.join(t1)}", ind + f"{d2} = {' + '.join(t2)}"]
            if not form.breaks:
                lines += piece(0, "")
            else:
                lines.append(f"ks_ = {sel} + {_lit(BREAKPOINT_TOL)}")
                for k, b in enumerate(form.breaks):
                    lines.append(("if" if k == 0 else "elif") + f" ks_ < {_lit(b)}:")
                    lines += piece(k, "    ")
                lines.append("else:")
                lines += piece(len(form.breaks), "    ")
        else:
            if i not in memo:
                memo[i] = _smooth_lines(form, x, d1, d2)
            lines += memo[i]
    return lines


def law_function(laws):
    """``fn(t, sel) -> [L..., L'..., L''...]`` generated for the :class:`harness.model.LawSymbol`
    list ``laws`` (the same statements as a model's ``laws``); ``Unsupported`` if a law has no
    generated form."""
    from types import SimpleNamespace

    from ..codegen import compile_source

    S = SimpleNamespace(law=[ls.symbol for ls in laws],
                        law_d=[sp.Symbol(ls.name + "_dot", real=True) for ls in laws],
                        law_dd=[sp.Symbol(ls.name + "_ddot", real=True) for ls in laws])
    names = [pyname(s) for s in S.law + S.law_d + S.law_dd]
    body = law_lines(SimpleNamespace(laws=laws), S) + [f"return [{', '.join(names)}]"]
    return compile_source("def laws(t, sel):\n" + _body(body), "laws", "laws")


def folded_laws(model, S) -> dict:
    """Law symbols with a known value for every t: a Constant's value and its zero rates, the zero
    second derivative of piecewise-linear laws (and the zero rates of piecewise-constant ones).
    Substituted before ``cse``, they remove every term they multiply (the loaded bucket's ``mL'``
    of example A, the constant arm and bucket angles' rates, ...)."""
    fold = {}
    for i, ls in enumerate(model.laws):
        form = ls.law.form()
        if form is None:
            continue
        if form.kind == "constant":
            fold.update({S.law[i]: sp.Float(float(form.c)), S.law_d[i]: sp.S.Zero, S.law_dd[i]: sp.S.Zero})
        elif form.kind == "piecewise":
            if form.degree <= 1:
                fold[S.law_dd[i]] = sp.S.Zero
            if form.degree <= 0:
                fold[S.law_d[i]] = sp.S.Zero
    return fold


class Blocks:
    """The blocks of common sub-expressions of one model (generated once, printed into both modules)."""

    def __init__(self, eq, model):
        S = eq.S
        self.S, self.n, self.model = S, len(S.q), model
        n = self.n
        self.nc = len(model.contacts)
        self.nl = len(model.laws)
        self.no = len(model.outputs)
        self.ns = len(model.stops)
        syms = S.state + S.qdd + S.laws_all + S.J
        self.names = {s: pyname(s) for s in syms}
        memo = {}
        self.laws = law_lines(model, S, memo=memo)
        fold = folded_laws(model, S)
        self.laws_loop = law_lines(model, S, "sel_", memo)
        self.unpack_y = [f"{pyname(s)} = y[{i}]" for i, s in enumerate(S.state)]
        self.unpack_q = self.unpack_y[:n]
        self.unpack_lv = [f"{pyname(s)} = lv[{i}]" for i, s in enumerate(S.laws_all)]
        self.unpack_J = [f"{pyname(s)} = J[{i}]" for i, s in enumerate(S.J)]
        self.unpack_qdd = [f"{pyname(s)} = qdd[{i}]" for i, s in enumerate(S.qdd)]
        self.J_names = [pyname(s) for s in S.J]
        self.lv_names = [pyname(s) for s in S.laws_all]
        # gaps (q and laws only)
        folded = Replacer(fold)
        self.gap_lines, self.gap_res = cse_lines([folded(c.deformation) for c in model.contacts],
                                                 self.names, "g_") if self.nc else ([], [])
        self.J_from_gaps = [f"{j} = 1.0 if {g} > 0.0 else 0.0" for j, g in zip(self.J_names, self.gap_res)]
        # equations of motion and rates: M (row-major), r, Z_T0, Z_T coefficients, Z'
        ex = [folded(e) for e in Balance.of(eq).flat()]
        self.eom_lines, res = cse_lines(ex, self.names, "c_")
        self.eom_res = res
        self.m_names, self.r_names, self.zt0, self.coef, self.z = Balance.split(res, n)
        self.solve = emit_spd_solve(n, self.m_names, self.r_names, zero=[e == 0 for e in ex[:n * n]])
        acc = [f"a_{i}" for i in range(n)]
        self.acc = acc
        self.zt = " + ".join([self.zt0] + [f"{c}*{a}" for c, a in zip(self.coef, acc)])
        # post-processing: T, V, V_g, V_s, outputs, stops
        en = eq.en
        pex = [en.T, en.V, en.V_g, en.V_s] + list(model.outputs.values()) + [s.expr for s in model.stops]
        pex = [folded(e) for e in pex]
        self.post_lines, self.post_res = cse_lines(pex, self.names, "p_")
        zero_qdd = {a: 0 for a in S.qdd}
        sex = [folded(sp.sympify(s.expr).xreplace(zero_qdd)) for s in model.stops]
        self.stop_lines, self.stop_res = cse_lines(sex, self.names, "z_") if sex else ([], [])

    def unpack(self, arr: str, k: int | None = None) -> list[str]:
        k = 2 * self.n if k is None else k
        return [f"{pyname(s)} = {arr}[{i}]" for i, s in enumerate(self.S.state[:k])]

    def contacts(self, ind="    "):
        """Contact-state statements of a fused function (``jfree`` / given ``J``)."""
        if not self.nc:
            return []
        out = [ind + "if jfree:"]
        out += [ind + "    " + ln for ln in self.gap_lines + self.J_from_gaps]
        out += [ind + "else:"]
        out += [ind + "    " + ln for ln in self.unpack_J]
        return out


def _body(lines):
    return "\n".join("    " + ln for ln in lines) + "\n"


def python_module(B: Blocks) -> str:
    """Plain-Python source (floats and lists) of the model's functions."""
    n = B.n
    parts = ["import math\n"]
    lvret = "[" + ", ".join(B.lv_names) + "]"
    parts.append("def laws(t, sel):\n" + _body(B.laws + [f"return {lvret}"]))
    parts.append("def accel(t, y, lv, J):\n" + _body(
        B.unpack_y + B.unpack_lv + B.unpack_J + B.eom_lines + B.solve
        + [f"return [{', '.join(B.acc)}], {B.zt}, {B.z}"]))
    parts.append("def eom(t, y, lv, J):\n" + _body(
        B.unpack_y + B.unpack_lv + B.unpack_J + B.eom_lines + [f"return ({', '.join(B.eom_res)},)"]))
    parts.append("def post(t, y, qdd, lv, J):\n" + _body(
        B.unpack_y + B.unpack_qdd + B.unpack_lv + B.unpack_J + B.post_lines
        + [f"return ({', '.join(B.post_res)},)"]))
    if B.nc:
        parts.append("def gaps(t, y, lv):\n" + _body(
            B.unpack_q + B.unpack_lv + B.gap_lines + [f"return ({', '.join(B.gap_res)},)"]))
        parts.append("def gaps_at(t, y, sel):\n" + _body(
            B.unpack_q + B.laws + B.gap_lines + [f"return [{', '.join(B.gap_res)}]"]))
    vel = [f"y[{n + i}]" for i in range(n)]
    ctc = [ln[4:] for ln in B.contacts()]
    parts.append("def rhs(t, y, sel, J, jfree):\n" + _body(
        B.unpack_y + B.laws + ctc + B.eom_lines + B.solve
        + [f"return [{', '.join(vel + B.acc)}, {B.zt}, {B.z}]"]))
    parts.append("def eom_at(t, y, sel, J, jfree):\n" + _body(
        B.unpack_y + B.laws + ctc + B.eom_lines + [f"return ({', '.join(B.eom_res)},)"]))
    # post-processing of one sample, T_rel last (a ValueError: singular M, the caller falls back)
    jl = (B.gap_lines + B.J_from_gaps) if B.nc else []
    body = ["sel = t"] + B.unpack_y + B.laws + jl + B.eom_lines + ["trel_ = 0.0"]
    for i in range(n):
        row = " + ".join(f"{B.m_names[i * n + j]} * y[{n + j}]" for j in range(n))
        body.append(f"trel_ += y[{n + i}] * ({row})")
    body += B.solve + [f"{pyname(a)} = a_{i}" for i, a in enumerate(B.S.qdd)] + B.post_lines
    parts.append("def post_at(t, y):\n" + _body(body + [f"return [{', '.join(B.post_res)}, 0.5 * trel_]"]))
    if B.ns:
        jl = (B.gap_lines + B.J_from_gaps) if B.nc else []
        parts.append("def stops_at(t, y, sel):\n" + _body(
            B.unpack_y + B.laws + jl + B.stop_lines + [f"return [{', '.join(B.stop_res)}]"]))
    return "\n\n".join(parts)


def _guarded_solve(B: Blocks, err="return 1"):
    """The unrolled Cholesky with a non-positive pivot reported instead of raised."""
    out = []
    for ln in B.solve:
        if "= math.sqrt(" in ln:
            name, arg = ln.split(" = math.sqrt(", 1)
            arg = arg[:-1]
            out += [f"piv_ = {arg}", "if piv_ <= 0.0:", f"    {err}", f"{name} = math.sqrt(piv_)"]
        else:
            out.append(ln)
    return out


def numba_module(B: Blocks) -> str:
    """``@njit(cache=True)`` source of the model's kernels: ``rhs_nb``, ``eom_nb``, ``gaps_nb``,
    ``stops_nb`` (array-writing forms of the fused functions) and ``post_all`` (the
    post-processing of every sample).  The time loops are not generated: :mod:`harness.fast.compiled`
    appends an entry point that runs :mod:`harness.fast.skeleton` with a method's kernel."""
    n = B.n
    nj = "@njit(cache=True, error_model='numpy')\n"
    parts = ["import math\nimport numpy as np\nfrom numba import njit\n",
             f"N_Q = {n}\nN_C = {B.nc}\nN_S = {B.ns}\nN_O = {B.no}\nN_L = {B.nl}\n"]
    ctc = [ln[4:] for ln in B.contacts()]
    outs = [f"out[{i}] = y[{n + i}]" for i in range(n)] + [f"out[{n + i}] = a_{i}" for i in range(n)]
    outs += [f"out[{2 * n}] = {B.zt}", f"out[{2 * n + 1}] = {B.z}"]
    parts.append(nj + "def rhs_nb(t, y, sel, J, jfree, out):\n" + _body(
        B.unpack_y + B.laws + ctc + B.eom_lines + _guarded_solve(B) + outs + ["return 0"]))
    eo = [f"out[{i}] = {v}" for i, v in enumerate(B.eom_res)]
    parts.append(nj + "def eom_nb(t, y, sel, J, jfree, out):\n" + _body(
        B.unpack_y + B.laws + ctc + B.eom_lines + eo + ["return 0"]))
    if B.nc:
        go = [f"out[{i}] = {g}" for i, g in enumerate(B.gap_res)]
        parts.append(nj + "def gaps_nb(t, y, sel, out):\n" + _body(
            B.unpack_q + B.laws + B.gap_lines + go + ["return 0"]))
    else:
        parts.append(nj + "def gaps_nb(t, y, sel, out):\n    return 0\n")
    jl = (B.gap_lines + B.J_from_gaps) if B.nc else []
    if B.ns:
        so = [f"out[{i}] = {s}" for i, s in enumerate(B.stop_res)]
        parts.append(nj + "def stops_nb(t, y, sel, out):\n" + _body(
            B.unpack_y + B.laws + jl + B.stop_lines + so + ["return 0"]))
    else:
        parts.append(nj + "def stops_nb(t, y, sel, out):\n    return 0\n")
    # post-processing of every sample: T, V, V_g, V_s, outputs, stops, T_rel (laws at t, contacts
    # from the state; a non-positive pivot gives q'' = nan)
    po = [f"out[k, {i}] = {v}" for i, v in enumerate(B.post_res)]
    body = B.unpack("yk") + B.laws_loop + jl + B.eom_lines + ["trel_ = 0.0"]
    for i in range(n):
        row = " + ".join(f"{B.m_names[i * n + j]} * yk[{n + j}]" for j in range(n))
        body.append(f"trel_ += yk[{n + i}] * ({row})")
    body += [f"out[k, {len(B.post_res)}] = 0.5 * trel_", "sing_ = False"]
    body += _guarded_solve(B, "sing_ = True")
    body += ["if sing_:"] + [f"    a_{i} = math.nan" for i in range(n)]
    body += [f"{pyname(a)} = a_{i}" for i, a in enumerate(B.S.qdd)]
    body += B.post_lines + po
    parts.append(nj + "def post_all(ts, ys, out):\n"
                 + '    """Per sample: T, V, V_g, V_s, outputs, stops, T_rel."""\n'
                 + "    for k in range(ts.shape[0]):\n        t = ts[k]\n        sel_ = t\n        yk = ys[k]\n"
                 + "\n".join(" " * 8 + ln for ln in body) + "\n")
    return "\n\n".join(parts)


def jacobian_kernel(eq, model) -> str:
    """``jac_nb(t, y, a, sel, J, jfree, out)``: ``M, dr/dq, dr/dq', d(M a)/dq`` (row-major, each n x n)
    with the laws written in and the contact states from the state (as ``eom_nb``)."""
    B = Blocks.__new__(Blocks)
    S = eq.S
    n = len(S.q)
    fold = folded_laws(model, S)
    names = {s: pyname(s) for s in S.state + S.qdd + S.laws_all + S.J}
    a = S.qdd
    Ma = [sum((eq.M[i, j] * a[j] for j in range(n)), sp.S.Zero) for i in range(n)]
    ex = (list(eq.M) + [sp.diff(eq.r[i], S.q[j]) for i in range(n) for j in range(n)]
          + [sp.diff(eq.r[i], S.qd[j]) for i in range(n) for j in range(n)]
          + [sp.diff(Ma[i], S.q[j]) for i in range(n) for j in range(n)])
    ex = [sp.sympify(e).xreplace(fold) for e in ex]
    lines, res = cse_lines(ex, names, "j_")
    unpack = ([f"{pyname(s)} = y[{i}]" for i, s in enumerate(S.state)]
              + [f"{pyname(s)} = a[{i}]" for i, s in enumerate(S.qdd)])
    if model.contacts:
        glines, gres = cse_lines([sp.sympify(c.deformation).xreplace(fold) for c in model.contacts],
                                 names, "g_")
        ctc = (["if jfree:"] + ["    " + ln for ln in glines]
               + [f"    {pyname(j)} = 1.0 if {g} > 0.0 else 0.0" for j, g in zip(S.J, gres)]
               + ["else:"] + [f"    {pyname(j)} = J[{i}]" for i, j in enumerate(S.J)])
    else:
        ctc = []
    del B
    outs = [f"out[{i}] = {v}" for i, v in enumerate(res)]
    return ("@njit(cache=True, error_model='numpy')\ndef jac_nb(t, y, a, sel, J, jfree, out):\n"
            + _body(unpack + law_lines(model, S) + ctc + lines + outs + ["return 0"]))
