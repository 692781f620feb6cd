"""The problem as a solver sees it (:class:`solvers.base.Evaluator`): the interpreted evaluator the
driver hands a solver, with the current segment's mode (frozen contact states, law pieces of one
side of a breakpoint) applied and the evaluations counted.  The compiled backend's evaluator
(:class:`harness.fast.dispatch.CompiledEvaluator`) is a subclass.
"""
from __future__ import annotations

from contextlib import contextmanager

import numpy as np

from . import checking


class Evaluator:
    """The problem as a solver sees it (:class:`solvers.base.Evaluator`): the current segment's
    mode applied, evaluations counted.

    ``J``: contact states frozen for the segment (None: from each stage's state); ``select``: the
    time whose law pieces apply (None: each evaluation at its own time).
    """

    def __init__(self, problem):
        """``problem``: a :class:`harness.problem.Problem`."""
        self.problem = problem
        self.n = problem.n
        self.n_contacts = len(problem.contact_names)
        self.J = None
        self.select = None
        self.dense = True
        self.n_rhs = 0
        self.n_jac = 0

    def F(self, t, y):
        self.n_rhs += 1
        return self.problem.rhs(t, y, self.J, self.select)

    def jac(self, t, y):
        self.n_jac += 1
        return self.problem.jacobian(t, y, self.J, self.select)

    def _lv_J(self, t, q, v):
        lv = self.problem.law_values(t, self.select)
        J = self.J
        if J is None:
            J = self.problem.contact_state(t, list(q) + list(v), lv)
        return lv, J

    def mass_matrix_and_rhs(self, t, q, v):
        self.n_rhs += 1
        lv, J = self._lv_J(t, q, v)
        return self.problem.mass_matrix_and_rhs(t, q, v, lv, J)

    def second_order_jacobians(self, t, q, v, a):
        self.n_jac += 1
        lv, J = self._lv_J(t, q, v)
        return self.problem.second_order_jacobians(t, q, v, a, lv, J)

    def rates(self, t, q, v, a):
        lv, J = self._lv_J(t, q, v)
        return self.problem.rates(t, q, v, a, lv, J)

    def gaps(self, t, y):
        return self.problem.gaps(t, y, self.problem.law_values(t, self.select))

    def contact_state(self, t, q, v):
        """Contact states in force at a state: the frozen ones, or ``u_i > 0`` from the state."""
        if self.J is not None:
            return list(self.J)
        return self.problem.contact_state(t, list(q) + list(v), self.problem.law_values(t, self.select))

    @contextmanager
    def contacts_frozen(self, J):
        """Freeze the contact states (e.g. across the Newton iterations of an implicit step, whose
        iterates must not switch a contact back and forth); restores the previous mode after."""
        prev = self.J
        self.J = list(J) if J is not None else None
        try:
            yield
        finally:
            self.J = prev

    def stop_values(self, t, y):
        return self.problem.stop_values(t, y, self.problem.law_values(t, self.select))

    def energies(self, t, y, qdd, relative=False):
        """``(T, V, V_g, V_s, T_rel)`` [J] in the segment's mode (not counted)."""
        p, n = self.problem, self.n
        lv, J = self._lv_J(t, y[:n], y[n:2 * n])
        T, V, Vg, Vs = (float(x) for x in p.post(t, y, list(qdd), lv, J)[:4])
        Trel = 0.0
        if relative:
            M, _ = p.mass_matrix_and_rhs(t, y[:n], y[n:2 * n], lv, J)
            v = np.asarray(y[n:2 * n])
            Trel = 0.5 * float(v @ M @ v)
        return T, V, Vg, Vs, Trel

    @staticmethod
    def dynamic_energy_scale(T_rel):
        return checking.dynamic_energy_scale(T_rel)

    def step_functions(self):
        return self.problem.step_functions()

    def count(self, rhs=0, jac=0):
        self.n_rhs += rhs
        self.n_jac += jac
