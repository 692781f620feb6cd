"""The numeric problem of a joint tree from the recursive generator (:mod:`.kernels`).

It implements :class:`harness.protocol.NumericProblem`, so every solver, the driver, the oracle
and ``harness check`` run on it as on Nielsen's :class:`harness.problem.Problem`:

* ``q''`` by the articulated-body algorithm, O(n) per evaluation;
* ``M`` (Newmark, the implicit solvers, ``harness check``) by the composite-rigid-body algorithm,
  O(n d) for a tree of depth d; ``r = -(Newton-Euler residual at q'' = 0)``;
* the Jacobians ``dr/dq``, ``dr/dq'``, ``d(M a)/dq`` by complex steps of the Newton-Euler
  residual, one pass per column: O(n^2), exact to round-off;
* the oracle's ``T, V``, ``T_rel`` and rates ``Z_T', Z'`` from one more pass of the kinematics
  (:func:`.kernels.rates`), so ``C(t)`` is there for every run.

Nothing is generated per model: the kernels are compiled once per machine (numba's disk cache).
"""
from __future__ import annotations

import numpy as np

from ..protocol import Balance
from ..tree import Tree
from . import kernels as K
from .data import pack
from solvers.errors import SingularMassMatrix


class RecursiveProblem:
    """:class:`harness.protocol.NumericProblem` of a :class:`harness.tree.Tree`."""

    def __init__(self, tree: Tree):
        import time

        t0 = time.perf_counter()
        tree.validate()
        self.model = tree
        self.tree = tree
        self.n = len(tree.coordinates)
        self.names = list(tree.coordinates)
        self.contact_names = [c.name for c in tree.joint_contacts]
        self.output_names, self.stop_names, self.stop_status = [], [], []
        self.memo = {}
        self.data = pack(tree)
        #: the arrays the equations are solved on; the oracle's rates always use ``data`` (a
        #: seeded error puts another tree's arrays here: EOM wrong, rates right)
        self.data_equations = self.data
        self.nl = len(tree.laws)
        self._no_laws = np.zeros(0)
        from ..fast.source import Unsupported, law_function

        try:
            self._laws = law_function(tree.laws) if self.nl else None
        except Unsupported:
            self._laws = None
        self.cache_hit = False
        self._J0 = np.zeros(len(self.contact_names))
        self._fast = None  # no generated module: harness.problem._step_functions' interpreted path
        self.generation_s = time.perf_counter() - t0

    # -- sizes, names, what was generated -------------------------------------------------------
    finished_statuses = ("ok",)
    numba_source = None
    cache_key_text = None

    @property
    def generated(self):
        """The post-processing's one-call row function (no generated module otherwise)."""
        return {"post_at": self._post_row}

    # -- laws, contacts, stops ------------------------------------------------------------------
    def law_values(self, t: float, select: float | None = None):
        """``[L..., L'..., L''...]`` at ``t`` (pieces chosen at ``select``): the generated law
        function of :func:`harness.fast.source.law_function` where every law has a form."""
        if self._laws is not None:
            return self._laws(t, t if select is None else select)
        vals = [ls.law.evaluate(t, select) for ls in self.tree.laws]
        return [v[0] for v in vals] + [v[1] for v in vals] + [v[2] for v in vals]

    def _lv(self, t, lv, select=None):
        if lv is None and not self.nl:
            return self._no_laws
        return np.asarray(self.law_values(t, select) if lv is None else lv, float)

    def breakpoints(self, t0: float, t1: float) -> list:
        return self.tree.breakpoints(t0, t1)

    def gaps(self, t, y, lv=None) -> list:
        if not self.contact_names:
            return []
        out = np.empty(len(self.contact_names))
        K.gaps(self.data, np.asarray(y[:self.n], float), out)
        return out.tolist()

    def contact_state(self, t, y, lv=None) -> list:
        return [1.0 if u > 0.0 else 0.0 for u in self.gaps(t, y, lv)]

    def _J(self, t, y, J):
        if J is None:
            return np.array(self.contact_state(t, y), float)
        return np.asarray(J, float) if len(J) else self._J0

    def stop_values(self, t, y, lv=None) -> list:
        return []

    def first_nonpositive_mass(self, t0: float, t1: float):
        from ..problem import first_nonpositive

        fn, labels = self._masses()
        return first_nonpositive(fn, labels, self.law_values, self.breakpoints(t0, t1), t0, t1)

    def _masses(self):
        """``(fn(t, lv), labels)``: each law-valued mass and the leading principal minors of each
        tensor with a law entry (constant ones are checked when the tree is built)."""
        rows, labels = [], []
        for i, b in enumerate(self.tree.bodies):
            if isinstance(b.mass, str):
                rows.append((i, 0))
                labels.append(f"mass of body {b.name!r}")
            if any(isinstance(e, str) for r in b.inertia for e in r):
                rows += [(i, k) for k in (1, 2, 3)]
                labels += [f"inertia tensor of body {b.name!r} (not positive definite)"] * 3
        fb, ib, _, _, _, sz, _ = self.data
        cbuf, Ibuf = np.zeros((3, 3)), np.zeros((2, 3, 3))

        def fn(t, lv):
            lv = np.asarray(lv, float)
            out = []
            for i, k in rows:
                m, _ = K.body_params(fb, ib, sz, i, lv, 0.0, cbuf, Ibuf)
                out.append(m if k == 0 else float(np.linalg.det(Ibuf[0, :k, :k])))
            return out
        return fn, labels

    def body_view(self, t: float, q):
        """``(bodies, parents)`` at ``(t, q)`` for a listing or a schematic: each body with mass as
        a namespace ``name, position`` (its mass centre, ground axes [m]), ``mass`` [kg],
        ``inertia`` (3x3 about the mass centre, body axes [kg m^2]), ``mass_flow``; ``parents``
        ``{body: the nearest ancestor with mass, or None}``."""
        from types import SimpleNamespace

        fb, ib, _, _, _, sz, _ = self.data
        nb = len(self.tree.bodies)
        lv = self._lv(t, None)
        Rabs, pabs = np.empty((nb, 3, 3)), np.empty((nb, 3))
        K.poses(self.data, np.asarray(q, float), lv, Rabs, pabs)
        cbuf, Ibuf = np.zeros((3, 3)), np.zeros((2, 3, 3))
        bodies, parents, moving = [], {}, set()
        with_mass = {id(b) for b in self.tree.moving_bodies}
        for i, b in enumerate(self.tree.bodies):
            m, _ = K.body_params(fb, ib, sz, i, lv, 0.0, cbuf, Ibuf)
            if id(b) in with_mass:
                moving.add(i)
                bodies.append(SimpleNamespace(name=b.name, position=tuple(pabs[i] + Rabs[i] @ cbuf[0]),
                                              mass=float(m), inertia=Ibuf[0].copy(),
                                              mass_flow=b.mass_flow))
                k = b.parent
                while k >= 0 and k not in moving:
                    k = self.tree.bodies[k].parent
                parents[b.name] = self.tree.bodies[k].name if k >= 0 else None
        return bodies, parents

    def describe_state(self, y) -> str:
        from ..problem import Problem

        return Problem.describe_state(self, y)

    # -- the equations -------------------------------------------------------------------------
    def _accel(self, t, y, lv, J):
        n = self.n
        q = np.asarray(y[:n], float)
        v = np.asarray(y[n:2 * n], float)
        qdd = np.empty(n)
        if not K.aba(self.data_equations, q, v, lv, J, qdd):
            raise SingularMassMatrix(f"mass matrix not positive definite at t = {t:.6g} s")
        out = np.empty(6)
        K.rates(self.data, q, v, qdd, lv, J, out)
        return qdd, out[0], out[1]

    def accel(self, t, y, lv, J):
        """``(q'' list, Z_T', Z')`` at state ``y`` with law values ``lv``, contacts ``J``."""
        qdd, zt, z = self._accel(t, y, self._lv(t, lv), self._J(t, y, J))
        return qdd.tolist(), float(zt), float(z)

    def rhs(self, t: float, y, J=None, select=None) -> np.ndarray:
        """``F(t, y)``: one call of the compiled :func:`.kernels.rhs` (the articulated-body
        algorithm and the oracle's rates)."""
        lv = self._lv(t, None, select)
        out = np.empty(2 * self.n + 2)
        jfree = J is None
        Jw = self._J0 if jfree or not len(J) else np.asarray(J, float)
        if self.data_equations is not self.data:
            err = self._seeded_rhs(t, y, lv, J, out)
        else:
            err = K.rhs(self.data, np.asarray(y, float), lv, Jw, jfree, out)
        if err:
            raise SingularMassMatrix(f"mass matrix not positive definite at t = {t:.6g} s")
        return out

    def _seeded_rhs(self, t, y, lv, J, out) -> int:
        """:meth:`rhs` with the equations of ``data_equations`` and the rates of ``data``."""
        n = self.n
        qdd, zt, z = self._accel(t, y, lv, self._J(t, y, J))
        out[:n], out[n:2 * n], out[2 * n], out[2 * n + 1] = y[n:2 * n], qdd, zt, z
        return 0

    def jacobian(self, t, y, J=None, select=None) -> np.ndarray:
        from ..problem import Problem

        return Problem.jacobian(self, t, y, J, select)

    def _eom(self, t, y, lv, J):
        """``[*M, *r, Z_T0, *Z_T coefficients, Z']`` (the order of :class:`Balance`)."""
        n = self.n
        lv, J = np.asarray(lv, float), self._J(t, y, J)
        q = np.asarray(y[:n], float)
        v = np.asarray(y[n:2 * n], float)
        M = np.empty((n, n))
        K.mass_matrix(self.data_equations, q, lv, J, M)
        res = np.empty(n)
        K.rnea(self.data_equations, q, v, np.zeros(n), lv, J, 0.0, False, res)
        b = np.empty(n)
        K.momentum_b(self.data, q, lv, b)
        rt = np.empty(6)
        K.rates(self.data, q, v, np.zeros(n), lv, J, rt)
        return [*M.ravel().tolist(), *(-res).tolist(), float(rt[0]), *(-b).tolist(), float(rt[1])]

    def mass_matrix_and_rhs(self, t, q, v, lv=None, J=None):
        n = self.n
        b = Balance.split(self._eom(t, list(q) + list(v), self._lv(t, lv), J), n)
        return np.array(b.M).reshape(n, n), np.array(b.r)

    def balance_terms(self, t, y, lv, J) -> Balance:
        return Balance.split(self._eom(t, y, lv, J), self.n)

    def rates(self, t, q, v, a, lv=None, J=None):
        from ..problem import Problem

        return Problem.rates(self, t, q, v, a, lv, J)

    def _jac(self, t, y, a, lv, J):
        """``[*M, *dr/dq, *dr/dq', *d(M a)/dq]`` (row-major): complex steps of the Newton-Euler
        residual ``rho = M a - r`` along each ``q_j`` and ``q'_j``, and of the inertia-only pass
        ``M a`` along ``q_j``."""
        n = self.n
        lv, J = np.asarray(lv, float), self._J(t, y, J)
        q = np.asarray(y[:n], complex)
        v = np.asarray(y[n:2 * n], complex)
        ac = np.asarray(a, complex)
        lvc, Jc = lv.astype(complex), J.astype(complex)
        M = np.empty((n, n))
        d = self.data_equations
        K.mass_matrix(d, q.real.copy(), lv, J, M)
        drho_dq, drho_dv, dMa_dq = np.empty((n, n)), np.empty((n, n)), np.empty((n, n))
        col = np.empty(n, complex)
        for j in range(n):
            q[j] += 1j * K.H
            K.rnea(d, q, v, ac, lvc, Jc, 0j, False, col)
            drho_dq[:, j] = col.imag / K.H
            K.rnea(d, q, np.zeros(n, complex), ac, lvc, Jc, 0j, True, col)
            dMa_dq[:, j] = col.imag / K.H
            q[j] -= 1j * K.H
            v[j] += 1j * K.H
            K.rnea(d, q, v, ac, lvc, Jc, 0j, False, col)
            drho_dv[:, j] = col.imag / K.H
            v[j] -= 1j * K.H
        return [*M.ravel(), *(dMa_dq - drho_dq).ravel(), *(-drho_dv).ravel(), *dMa_dq.ravel()]

    def second_order_jacobians(self, t, q, v, a, lv=None, J=None):
        n = self.n
        out = np.array(self._jac(t, list(q) + list(v), a, self._lv(t, lv), J))
        return tuple(out[k * n * n:(k + 1) * n * n].reshape(n, n) for k in range(4))

    def step_functions(self):
        """The kernel form of :class:`solvers.base.StepKernel`, interpreted around the compiled
        recursion."""
        if "step_functions" not in self.memo:
            from ..problem import _step_functions

            self.memo["step_functions"] = _step_functions(self)
        return self.memo["step_functions"]

    # -- the oracle ------------------------------------------------------------------------------
    def post(self, t, y, qdd, lv, J):
        """``(T, V, V_g, V_s)`` at one state."""
        n = self.n
        out = self._rates(t, np.asarray(y[:n], float), np.asarray(y[n:2 * n], float),
                          np.asarray(qdd, float), self._lv(t, lv), self._J(t, y, J))
        return (float(out[2]), float(out[3] + out[4]), float(out[3]), float(out[4]))

    def _rates(self, t, q, v, qdd, lv, J):
        out = np.empty(6)
        K.rates(self.data, q, v, qdd, lv, J, out)
        return out

    def _post_row(self, t, y):
        """``[T, V, V_g, V_s, T_rel]`` at one sample (laws at ``t``, contacts from the state)."""
        n = self.n
        out = self._rates(t, np.asarray(y[:n], float), np.asarray(y[n:2 * n], float), np.zeros(n),
                          self._lv(t, None), self._J(t, y, None))
        return [float(out[2]), float(out[3] + out[4]), float(out[3]), float(out[4]), float(out[5])]
