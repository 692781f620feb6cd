"""The compiled numeric problem every solver sees.

First-order form ``y' = F(t, y)`` with ``y = [q, q', Z_T, Z]`` (for RK4 and the ``solve_ivp`` methods)
and second-order form ``M(q,t) q'' = r(q, q', t)`` with the Jacobians ``dr/dq``, ``dr/dq'`` and
``d(M a)/dq`` (for the Newmark family).

Two things are *modes* of an evaluation, not of the problem:

* the contact states ``J`` of the unilateral springs: either given (frozen inside a segment, as an
  event-locating solver does) or ``None`` = taken from the state itself (``J_i = 1`` iff ``u_i > 0``);
* the law pieces: ``select=None`` evaluates every law at ``t`` (right-continuous at a breakpoint,
  with :data:`harness.laws.BREAKPOINT_TOL`), ``select=s`` takes the pieces containing ``s`` (one-sided
  values inside a segment or a breakpoint-aware step).
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Sequence

import numpy as np
import sympy as sp

from .codegen import compile_source, emit_block, emit_spd_solve, make_function
from .model import Model
from .nielsen import Equations, derive
from .protocol import Balance
from solvers.errors import SingularMassMatrix  # noqa: F401 (re-exported: harness.problem.SingularMassMatrix)




@dataclass
class Problem:
    """Numeric functions of one model, generated from its :class:`harness.nielsen.Equations`."""

    model: Model
    eq: Equations
    n: int
    names: list
    contact_names: list
    _accel: object = field(repr=False, default=None)
    _eom: object = field(repr=False, default=None)
    _post: object = field(repr=False, default=None)
    _gaps: object = field(repr=False, default=None)
    _jac: object = field(repr=False, default=None)
    output_names: list = field(default_factory=list)
    stop_names: list = field(default_factory=list)
    stop_status: list = field(default_factory=list)
    generation_s: float = 0.0
    #: namespace of the generated fused functions (:mod:`harness.fast.source`), None if unavailable
    _fast: object = field(repr=False, default=None)
    #: numba module source (:func:`harness.fast.source.numba_module`) and the disk-cache key text
    _numba_src: object = field(repr=False, default=None)
    _cache_text: object = field(repr=False, default=None)
    _step_fns: object = field(repr=False, default=None)
    #: derived objects computed once per problem, keyed by their owner: the compiled module of each
    #: step kernel (``compiled_modules``), the numba Jacobian kernel (``numba_jac``), the body-mass
    #: function (``masses``), a case's static solution (``crane_static``, ``excavator_static``);
    #: never shared by ``dataclasses.replace``
    memo: dict = field(init=False, repr=False, compare=False, default_factory=dict)
    cache_hit: bool = False

    @property
    def finished_statuses(self) -> tuple:
        """The statuses of a run that ended as the case intends: ``ok`` and those of the stop
        conditions declared ``finished`` (:class:`harness.model.StopCondition`)."""
        stops = [s.status for s in self.model.stops if getattr(s, "finished", True)]
        return tuple(dict.fromkeys(["ok", *stops]))

    # -- what was generated ---------------------------------------------------------------------
    @property
    def generated(self) -> dict | None:
        """Namespace of the generated plain-Python module (:func:`harness.fast.source.python_module`),
        None if the model has a law without generated form."""
        return self._fast

    @property
    def numba_source(self) -> str | None:
        """Source of the model's numba kernels (:func:`harness.fast.source.numba_module`), or None."""
        return self._numba_src

    @property
    def cache_key_text(self) -> str | None:
        """The code cache's key text of this problem (:func:`harness.cache.model_key_text`), or None."""
        return self._cache_text

    @classmethod
    def from_equations(cls, model: Model, eq: Equations, share: "Problem | None" = None) -> "Problem":
        """A problem from given equations of ``model`` (e.g. seeded errors of
        :func:`harness.mutation.mutate_equations`), compiled without the disk cache.

        ``share``: a problem of the same model whose post-processing, gap and ``eom`` functions are
        reused (they depend on the correct ``T, V, f`` only, apart from ``M`` in ``T_rel``), so that
        only the acceleration function is generated anew."""
        import time

        t0 = time.perf_counter()
        n = len(eq.S.q)
        p = cls(model=model, eq=eq, n=n, names=[s.name for s in model.q],
                contact_names=[c.name for c in model.contacts],
                output_names=list(model.outputs), stop_names=[s.name for s in model.stops],
                stop_status=[s.status for s in model.stops])
        p._accel = _compile_accel(eq, n)
        if share is not None:
            p._eom, p._post, p._gaps = share._eom, share._post, share._gaps
        else:
            p._eom = _compile_eom(eq, n)
            p._post = _compile_post(eq, model, n)
            p._gaps = _compile_gaps(eq, model, n) if model.contacts else None
        p.generation_s = time.perf_counter() - t0
        return p

    # -- laws and contacts ---------------------------------------------------------------------

    def law_values(self, t: float, select: float | None = None) -> list:
        """``[L..., L'..., L''...]`` of every law at ``t`` (pieces chosen at ``select``)."""
        if self._fast is not None:
            return self._fast["laws"](t, t if select is None else select)
        vals = [ls.law.evaluate(t, select) for ls in self.model.laws]
        return [v[0] for v in vals] + [v[1] for v in vals] + [v[2] for v in vals]

    def gaps(self, t: float, y: Sequence[float], lv=None) -> list:
        """Deformations ``u_i`` of the unilateral springs (compression positive), in contact order."""
        if not self.contact_names:
            return []
        if lv is None and self._fast is not None:
            return self._fast["gaps_at"](t, _floats(y), t)
        lv = self.law_values(t) if lv is None else lv
        return list(self._gaps(t, y, lv))

    def contact_state(self, t, y, lv=None) -> list:
        """``J_i = 1.0`` iff ``u_i > 0`` at the state."""
        return [1.0 if u > 0.0 else 0.0 for u in self.gaps(t, y, lv)]

    def describe_state(self, y) -> str:
        """``name=value`` of every coordinate and velocity of ``y`` (for stop and failure messages)."""
        n = self.n
        return ", ".join([f"{nm}={float(y[i]):.6g}" for i, nm in enumerate(self.names)]
                         + [f"{nm}_dot={float(y[n + i]):.6g}" for i, nm in enumerate(self.names)])

    def breakpoints(self, t0: float, t1: float) -> list:
        return self.model.breakpoints(t0, t1)

    def step_functions(self):
        """The model's functions in the kernel form of :class:`solvers.base.StepKernel`, interpreted
        (plain Python on the generated code; numpy's ``solve``).  Built once per problem."""
        if self._step_fns is None:
            self._step_fns = _step_functions(self)
        return self._step_fns

    # -- first-order form ----------------------------------------------------------------------
    def accel(self, t, y, lv, J):
        """``(q'', Z_T', Z')`` at state ``y`` (``q, q'`` first) with law values ``lv``, contacts ``J``."""
        try:
            return self._accel(t, y, lv, J)
        except (ValueError, ZeroDivisionError) as exc:  # a negative or zero Cholesky pivot
            raise SingularMassMatrix(f"mass matrix not positive definite at t = {t:.6g} s") from exc

    def rhs(self, t: float, y, J=None, select=None) -> np.ndarray:
        """``F(t, y)`` for ``y = [q, q', Z_T, Z]``; ``J``/``select`` as in the module docstring."""
        if self._fast is not None:
            try:
                return np.array(self._fast["rhs"](t, _floats(y), t if select is None else select,
                                                  J, J is None))
            except (ValueError, ZeroDivisionError) as exc:  # a negative or zero Cholesky pivot
                raise SingularMassMatrix(f"mass matrix not positive definite at t = {t:.6g} s") from exc
        lv = self.law_values(t, select)
        if J is None:
            J = [1.0 if u > 0.0 else 0.0 for u in self._gaps(t, y, lv)] if self.contact_names else ()
        n = self.n
        qdd, zt, z = self.accel(t, y, lv, J)
        out = np.empty(2 * n + 2)
        out[:n] = y[n:2 * n]
        out[n:2 * n] = qdd
        out[2 * n] = zt
        out[2 * n + 1] = z
        return out

    def jacobian(self, t, y, J=None, select=None) -> np.ndarray:
        """``dF/dy`` for implicit solvers: exact for the ``q, q'`` rows; the ``Z_T, Z`` rows are left
        zero (they are quadratures: nothing depends on them, so Newton converges without them)."""
        n = self.n
        q, v = np.asarray(y[:n]), np.asarray(y[n:2 * n])
        lv = self.law_values(t, select)
        if J is None:
            J = self.contact_state(t, y, lv)
        qdd, _, _ = self.accel(t, y, lv, J)
        M, dr_dq, dr_dv, dMa_dq = self.second_order_jacobians(t, q, v, qdd, lv, J)
        Jm = np.zeros((2 * n + 2, 2 * n + 2))
        Jm[:n, n:2 * n] = np.eye(n)
        Jm[n:2 * n, :n] = np.linalg.solve(M, dr_dq - dMa_dq)
        Jm[n:2 * n, n:2 * n] = np.linalg.solve(M, dr_dv)
        return Jm

    # -- second-order form ---------------------------------------------------------------------
    def mass_matrix_and_rhs(self, t, q, v, lv=None, J=None):
        """``(M, r)`` at ``(q, q', t)`` as ndarrays, ``M`` of shape (n, n)."""
        lv = self.law_values(t) if lv is None else lv
        y = list(q) + list(v)
        if J is None:
            J = self.contact_state(t, y, lv)
        b = Balance.split(self._eom(t, y, lv, J), self.n)
        return np.array(b.M).reshape(self.n, self.n), np.array(b.r)

    def rates(self, t, q, v, a, lv=None, J=None):
        """``(Z_T', Z')`` at ``(q, q', q'')``: the checking-function rates (paper eqs. 3, 4)."""
        lv = self.law_values(t) if lv is None else lv
        y = list(q) + list(v)
        if J is None:
            J = self.contact_state(t, y, lv)
        b = self.balance_terms(t, y, lv, J)
        return b.ZT0 + float(np.dot(b.ZT_coef, a)), b.Z_rate

    def balance_terms(self, t, y, lv, J):
        """``(M, r, Z_T'_0, c, Z')`` at the state ``y = [q, q', ...]`` from one evaluation: the
        equations ``M q'' = r`` (M row-major, a flat tuple of n*n) and the rates, ``Z_T' = Z_T'_0 +
        c . q''`` [W] and ``Z'`` [W] (for callers that batch the solve, e.g. harness check)."""
        return Balance.split(self._eom(t, y, lv, J), self.n)

    def second_order_jacobians(self, t, q, v, a, lv=None, J=None):
        """``(M, dr/dq, dr/dq', d(M a)/dq)`` at ``(q, q', a, t)``, each (n, n)."""
        if self._jac is None:
            self._jac = _cached_jacobians(self)
        lv = self.law_values(t) if lv is None else lv
        y = list(q) + list(v)
        if J is None:
            J = self.contact_state(t, y, lv)
        out = np.array(self._jac(t, y, list(a), lv, J))
        n = self.n
        return tuple(out[k * n * n:(k + 1) * n * n].reshape(n, n) for k in range(4))

    # -- post-processing -----------------------------------------------------------------------
    def post(self, t, y, qdd, lv, J):
        """``(T, V, V_g, V_s, outputs..., stops...)`` at one state."""
        return self._post(t, y, qdd, lv, J)

    def stop_values(self, t, y, lv=None) -> list:
        if not self.stop_names:
            return []
        if lv is None and self._fast is not None:
            return self._fast["stops_at"](t, _floats(y), t)
        lv = self.law_values(t) if lv is None else lv
        J = self.contact_state(t, y, lv)
        n = self.n
        out = self._post(t, y, [0.0] * n, lv, J)
        return list(out[4 + len(self.output_names):])

    def first_nonpositive_mass(self, t0: float, t1: float):
        """``(what, time)`` of the first body mass or inertia law reaching <= 0 in [t0, t1] (a
        spatial inertia tensor: its first leading principal minor to do so)."""
        fn, labels = _mass_function(self)
        return first_nonpositive(fn, labels, self.law_values, self.breakpoints(t0, t1), t0, t1)


def first_nonpositive(fn, labels, law_values, breakpoints, t0: float, t1: float):
    """``(label, time)`` of the first of the values ``fn(t, lv)`` (labelled ``labels``) to reach
    <= 0 in ``[t0, t1]``: 401 samples per law piece (``breakpoints`` inside), then bisection."""
    edges = [t0] + list(breakpoints) + [t1]
    for a, b in zip(edges[:-1], edges[1:]):
        ts = np.linspace(a, b, 401)
        for k, s in enumerate(ts):
            vals = fn(s, law_values(s, select=0.5 * (a + b)))
            for i, val in enumerate(vals):
                if val <= 0.0:
                    if k == 0:
                        return labels[i], float(s)
                    lo, hi = ts[k - 1], s
                    for _ in range(100):
                        mid = 0.5 * (lo + hi)
                        if fn(mid, law_values(mid, 0.5 * (a + b)))[i] <= 0.0:
                            hi = mid
                        else:
                            lo = mid
                    return labels[i], float(hi)
    return None


_ARITH = (ValueError, ZeroDivisionError, OverflowError)


def _zeros(n):
    return [0.0] * n


def _zeros2(r, c):
    return [[0.0] * c for _ in range(r)]


def _copy(a):
    return _floats(a) if isinstance(a, np.ndarray) else list(a)


#: work vectors of the interpreted backend: lists of floats (indexed element by element, several
#: times faster than numpy arrays in plain Python); a 2-d one is a list of rows, indexed ``K[i][j]``
VECTORS = {"zeros": _zeros, "zeros2": _zeros2, "copy": _copy}


def _step_functions(p: Problem):
    """:meth:`Problem.step_functions`: wrappers writing into ``out`` and returning a code (1: the
    evaluation failed, ``out`` nan)."""
    from types import SimpleNamespace

    from .fast.linalg import solve_interpreted

    n, nc, ns = p.n, len(p.contact_names), len(p.stop_names)
    fast = p._fast

    def contacts(t, y, lv, J, jfree):
        return p.contact_state(t, y, lv) if jfree else list(J)

    if fast is not None:
        f_rhs, f_eom, f_gaps, f_stops = fast["rhs"], fast["eom_at"], fast.get("gaps_at"), fast.get("stops_at")

        def rhs_v(t, y, sel, J, jfree):
            return f_rhs(t, _floats(y), sel, None if jfree else list(J), jfree)

        def eom_v(t, y, sel, J, jfree):
            return f_eom(t, _floats(y), sel, None if jfree else list(J), jfree)

        def gaps_v(t, y, sel):
            return f_gaps(t, _floats(y), sel)

        def stops_v(t, y, sel):
            return f_stops(t, _floats(y), sel)
    else:
        def rhs_v(t, y, sel, J, jfree):
            return p.rhs(t, np.asarray(y, dtype=float), None if jfree else list(J), sel)

        def eom_v(t, y, sel, J, jfree):
            lv = p.law_values(t, sel)
            return p._eom(t, _floats(y), lv, contacts(t, y, lv, J, jfree))

        def gaps_v(t, y, sel):
            return p.gaps(t, y, p.law_values(t, sel))

        def stops_v(t, y, sel):
            return p.stop_values(t, y, p.law_values(t, sel))

    def jac_v(t, y, a, sel, J, jfree):
        if p._jac is None:
            p._jac = _cached_jacobians(p)
        lv = p.law_values(t, sel)
        yl = list(y[:2 * n])
        return p._jac(t, yl, list(a), lv, contacts(t, yl, lv, J, jfree))

    def fill(fn):
        def kernel_form(*args):
            out = args[-1]
            try:
                out[:] = fn(*args[:-1])
            except (SingularMassMatrix, *_ARITH):
                out[:] = [math.nan] * len(out)
                return 1
            return 0
        return kernel_form

    def gaps(t, y, sel, out):
        if nc:
            out[:nc] = gaps_v(t, y, sel)
        return 0

    def stops(t, y, sel, out):
        if ns:
            out[:ns] = stops_v(t, y, sel)
        return 0

    return SimpleNamespace(rhs=fill(rhs_v), eom=fill(eom_v), jac=fill(jac_v), gaps=gaps, stops=stops,
                           solve=solve_interpreted, n=n, m=2 * n + 2, nc=nc, ns=ns, **VECTORS)


def _mass_function(p: Problem):
    """``(masses(t, lv), labels)``: every body mass and non-zero inertia (a spatial tensor by its
    leading principal minors, all positive iff it is positive definite), compiled on first use."""
    if p.memo.get("masses") is None:
        S = p.eq.S
        exprs, labels = [], []
        for b in p.model.bodies:
            exprs.append(b.mass)
            labels.append(f"mass of body {b.name!r}")
        for b in p.model.bodies:
            if b.is_particle:
                continue
            if b.spatial:
                I = sp.Matrix(b.inertia)
                minors = [I[0, 0], I[:2, :2].det(method="berkowitz"), I.det(method="berkowitz")]
                exprs += minors
                labels += [f"inertia tensor of body {b.name!r} (not positive definite)"] * 3
            else:
                exprs.append(b.inertia)
                labels.append(f"inertia of body {b.name!r}")
        fn = make_function("masses", [[], S.laws_all], ["t", "lv"], exprs, "masses")
        p.memo["masses"] = (fn, labels)
    return p.memo["masses"]


def _compile_accel(eq: Equations, n: int):
    """``accel(t, y, lv, J) -> (q'' list, Z_T', Z')``: one cse block, unrolled Cholesky."""
    S = eq.S
    exprs = Balance.of(eq).flat()
    lines, res, _ = emit_block([S.state, S.laws_all, S.J], ["y[:%d]" % (2 * n), "lv", "J"], exprs)
    m_names, r_names, zt0, coef, z = Balance.split(res, n)
    lines += emit_spd_solve(n, m_names, r_names)
    acc = [f"a_{i}" for i in range(n)]
    zt = " + ".join([zt0] + [f"{c}*{a}" for c, a in zip(coef, acc)])
    lines.append(f"return [{', '.join(acc)}], {zt}, {z}")
    src = "def accel(t, y, lv, J):\n    " + "\n    ".join(lines) + "\n"
    return compile_source(src, "accel", "accel")


def _compile_eom(eq: Equations, n: int):
    """``eom(t, y, lv, J) -> M (row-major), r, Z_T0, Z_T coefficients, Z'`` as one flat tuple (the
    order of :class:`harness.protocol.Balance`)."""
    S = eq.S
    exprs = Balance.of(eq).flat()
    lines, res, _ = emit_block([S.state, S.laws_all, S.J], ["y[:%d]" % (2 * n), "lv", "J"], exprs)
    lines.append(f"return ({', '.join(res)},)")
    src = "def eom(t, y, lv, J):\n    " + "\n    ".join(lines) + "\n"
    return compile_source(src, "eom", "eom")


def _compile_post(eq: Equations, model: Model, n: int):
    S = eq.S
    en = eq.en
    exprs = [en.T, en.V, en.V_g, en.V_s] + list(model.outputs.values()) + [s.expr for s in model.stops]
    lines, res, _ = emit_block([S.state, S.qdd, S.laws_all, S.J],
                               ["y[:%d]" % (2 * n), "qdd", "lv", "J"], exprs)
    lines.append(f"return ({', '.join(res)},)")
    src = "def post(t, y, qdd, lv, J):\n    " + "\n    ".join(lines) + "\n"
    return compile_source(src, "post", "post")


def _compile_gaps(eq: Equations, model: Model, n: int):
    S = eq.S
    exprs = [c.deformation for c in model.contacts]
    lines, res, _ = emit_block([S.q, S.laws_all], ["y[:%d]" % n, "lv"], exprs)
    lines.append(f"return ({', '.join(res)},)")
    src = "def gaps(t, y, lv):\n    " + "\n    ".join(lines) + "\n"
    return compile_source(src, "gaps", "gaps")


def _compile_jacobians(eq: Equations):
    S = eq.S
    n = len(S.q)
    a = S.qdd
    Ma = [sum((eq.M[i, j] * a[j] for j in range(n)), sp.S.Zero) for i in range(n)]
    dr_dq = [sp.diff(eq.r[i], S.q[j]) for i in range(n) for j in range(n)]
    dr_dv = [sp.diff(eq.r[i], S.qd[j]) for i in range(n) for j in range(n)]
    dMa = [sp.diff(Ma[i], S.q[j]) for i in range(n) for j in range(n)]
    exprs = list(eq.M) + dr_dq + dr_dv + dMa
    lines, res, _ = emit_block([S.state, S.qdd, S.laws_all, S.J],
                               ["y[:%d]" % (2 * n), "a", "lv", "J"], exprs)
    lines.append(f"return ({', '.join(res)},)")
    src = "def jac(t, y, a, lv, J):\n    " + "\n    ".join(lines) + "\n"
    return compile_source(src, "jac", "jac")


def _floats(y):
    """Python floats for the generated code (numpy scalars are several times slower in it)."""
    return y.tolist() if isinstance(y, np.ndarray) else y


class _LazyEquations(Equations):
    """The :class:`Equations` of a model whose code came from the disk cache, derived on first use.

    ``S`` (the symbols) and ``en`` (``T``, ``V``, ``f``) are cheap and made alone; any other field
    runs :func:`harness.nielsen.derive` once.  It is an ``Equations`` (``dataclasses.replace`` works).
    """

    def __init__(self, model, form):  # noqa: D107 (fields come lazily)
        self.__dict__["_lazy"] = (model, form)
        self.__dict__["form"] = form  # a dataclass default would shadow __getattr__

    def __getattr__(self, name):
        if name.startswith("__") or "_lazy" not in self.__dict__:
            raise AttributeError(name)
        from .nielsen import energies, make_symbols

        model, form = self.__dict__["_lazy"]
        if name == "S":
            self.__dict__["S"] = make_symbols(model)
            return self.__dict__["S"]
        if name == "en":
            self.__dict__["en"] = energies(model, self.S)
            return self.__dict__["en"]
        if name in self.__dataclass_fields__:
            eq = derive(model, form=form)
            for f in self.__dataclass_fields__:
                self.__dict__[f] = getattr(eq, f)
            return self.__dict__[name]
        raise AttributeError(name)


def _cached_jacobians(p: Problem):
    """The second-order Jacobians, from the disk cache when the problem's entry has them."""
    from . import cache

    entry = cache.load(p._cache_text) if p._cache_text else None
    if entry and entry.get("jac"):
        return compile_source(entry["jac"], "jac", "jac")
    fn = _compile_jacobians(p.eq)
    if p._cache_text and entry is not None:
        cache.store(p._cache_text, {**{k: v for k, v in entry.items() if k != "key_text"},
                                    "jac": fn.__source__})
    return fn


def compile_model(model: Model, form: str = "nielsen") -> Problem:
    """Derive (:func:`harness.nielsen.derive`) and compile ``model`` into a :class:`Problem`.

    The generated source is cached on disk (:mod:`harness.cache`): a second process compiling the
    same model skips derivation and code generation; its ``eq`` is then derived on first use.
    """
    import time

    from . import cache
    from .fast import source

    t0 = time.perf_counter()
    try:
        text = cache.model_key_text(model, form)
    except Exception:  # an expression srepr cannot print: no caching, nothing else changes
        text = None
    entry = cache.load(text)
    if entry is not None:
        model.validate()
        eq = _LazyEquations(model, form)
    else:
        eq = derive(model, form=form)
    n = len(model.q)
    p = Problem(model=model, eq=eq, n=n, names=[s.name for s in model.q],
                contact_names=[c.name for c in model.contacts],
                output_names=list(model.outputs), stop_names=[s.name for s in model.stops],
                stop_status=[s.status for s in model.stops])
    p._cache_text = text
    if entry is None:
        try:
            blocks = source.Blocks(eq, model)
            entry = {"python": source.python_module(blocks),
                     "numba": source.numba_module(blocks)}
            cache.store(text, entry)
        except source.Unsupported:
            entry = None
    else:
        p.cache_hit = True
    if entry is not None:
        ns = {}
        exec(compile(entry["python"], f"<generated {model.name}>", "exec"), ns)
        p._fast = ns
        p._accel, p._eom, p._post = ns["accel"], ns["eom"], ns["post"]
        p._gaps = ns.get("gaps")
        p._numba_src = entry["numba"]
    else:
        p._accel = _compile_accel(eq, n)
        p._eom = _compile_eom(eq, n)
        p._post = _compile_post(eq, model, n)
        p._gaps = _compile_gaps(eq, model, n) if model.contacts else None
    p.generation_s = time.perf_counter() - t0
    return p
