"""What a solver, the oracle and the driver need from a problem: one small protocol, named fields.

:class:`harness.problem.Problem` (the numeric functions generated from Nielsen's equations) is the
implementation today; a second generator (the recursive one of a later issue) implements the same
members.  The interpreted evaluator (:mod:`harness.evaluator`), the compiled backend
(:mod:`harness.fast`), the driver (:mod:`harness.simulate`) and ``harness check``
(:mod:`harness.trajectory_check`) use only these (``tests/test_protocol.py`` checks it).

Conventions: states ``y = [q, q', Z_T, Z]`` (SI units: m, rad, m/s, rad/s, J), times in s; ``lv``
the law values ``[L..., L'..., L''...]`` of :meth:`NumericProblem.law_values`; ``J`` the contact
states (1.0 closed, 0.0 open; None: from the state); ``select`` the time whose law pieces apply
(None: each evaluation at its own time).
"""
from __future__ import annotations

from typing import Any, NamedTuple, Protocol, Sequence, runtime_checkable


class Balance(NamedTuple):
    """The equations ``M q'' = r`` and the checking-function rates at one state, by name: ``M``
    (row-major, ``n * n`` entries), ``r`` (``n``), and ``Z_T' = ZT0 + ZT_coef . q''`` [W], ``Z_rate
    = Z'`` [W].  The generated ``eom`` returns them as one flat sequence in this order."""

    M: Sequence
    r: Sequence
    ZT0: Any
    ZT_coef: Sequence
    Z_rate: Any

    @classmethod
    def of(cls, eq) -> "Balance":
        """The expressions of equations ``eq`` (fields ``M, r, ZT0, ZT_coef, Z_rate``)."""
        return cls(list(eq.M), list(eq.r), eq.ZT0, list(eq.ZT_coef), eq.Z_rate)

    def flat(self) -> list:
        """``[*M, *r, ZT0, *ZT_coef, Z_rate]``: the order of the generated ``eom``."""
        return [*self.M, *self.r, self.ZT0, *self.ZT_coef, self.Z_rate]

    @classmethod
    def split(cls, flat: Sequence, n: int) -> "Balance":
        """The named parts of a flat ``[*M, *r, ZT0, *ZT_coef, Z_rate]`` of ``n`` coordinates."""
        nn = n * n
        return cls(flat[:nn], flat[nn:nn + n], flat[nn + n], flat[nn + n + 1:nn + 2 * n + 1], flat[-1])


@runtime_checkable
class NumericProblem(Protocol):
    """The numeric problem of one model, as the solvers, the oracle and the driver see it."""

    # -- sizes and names
    model: Any                  #: the description (:class:`harness.model.Model`): datum, laws, stops
    n: int                      #: number of coordinates
    names: list                 #: coordinate names, in state order
    contact_names: list         #: unilateral contacts, in the order of ``gaps`` and ``J``
    output_names: list          #: the case's outputs (columns of a trajectory)
    stop_names: list            #: stop conditions, in the order of ``stop_values``
    stop_status: list           #: the run status each stop condition gives
    memo: dict                  #: derived objects computed once per problem, keyed by their owner

    @property
    def finished_statuses(self) -> tuple: ...

    # -- laws, contacts, stops (the driver)
    def law_values(self, t: float, select: float | None = None) -> list: ...

    def breakpoints(self, t0: float, t1: float) -> list: ...

    def gaps(self, t: float, y: Sequence[float], lv=None) -> list: ...

    def contact_state(self, t, y, lv=None) -> list: ...

    def stop_values(self, t, y, lv=None) -> list: ...

    def first_nonpositive_mass(self, t0: float, t1: float): ...

    def describe_state(self, y) -> str: ...

    # -- the equations (the solvers, through the evaluator)
    def rhs(self, t: float, y, J=None, select=None): ...

    def jacobian(self, t, y, J=None, select=None): ...

    def accel(self, t, y, lv, J): ...

    def mass_matrix_and_rhs(self, t, q, v, lv=None, J=None): ...

    def second_order_jacobians(self, t, q, v, a, lv=None, J=None): ...

    def step_functions(self): ...

    # -- the oracle
    def rates(self, t, q, v, a, lv=None, J=None): ...

    def balance_terms(self, t, y, lv, J) -> Balance: ...

    def post(self, t, y, qdd, lv, J): ...

    # -- the compiled backend
    @property
    def generated(self) -> dict | None: ...

    @property
    def numba_source(self) -> str | None: ...

    @property
    def cache_key_text(self) -> str | None: ...
