"""Property tests of the harness on random planar body trees (cases/random_tree.py).

Each property is checked against something independent of the generator under test:

* ``delta_E`` stays below ``DELTA_E_BOUND`` with a tight solver (the checking function's claim);
* Nielsen's form gives the same ``M`` and ``r`` as Lagrange's form (a second formulation);
* for constant-mass trees, ``M`` and ``r`` agree with ``sympy.physics.mechanics`` (tests/tree_mechanics.py,
  built from the tree's numbers only);
* ``C`` and the trajectory do not depend on the order in which bodies and coordinates are listed;
* ``delta_E`` falls with the step size at RK4's order 4 (step sizes scaled by the tree's spectral radius).

Each has a seeded-failure twin (a mutated equation, model or listing that the same check rejects).
Profiles: the default (fast) runs a few trees per property inside the default suite; the
``slow`` tests (``pytest -m slow tests/test_random_tree.py``) run the same checks on many more
(``RANDOM_TREE_SLOW_EXAMPLES``, default 500 trees for the delta_E bound, a fifth of that for
Nielsen = Lagrange and a tenth for each of the others).
A failing example prints ``TreeSpec(seed=..., ...; rebuild: python -m harness run random-tree --set seed=...)``.
"""
from __future__ import annotations

import math
import os
import sys

import numpy as np
import pytest
from hypothesis import HealthCheck, example, given, settings

sys.path.insert(0, os.path.dirname(__file__))

from cases.random_tree import TIGHT_SOLVER, build_model, initial_state, random_spec, tree_specs  # noqa: E402
from harness.case import get_case  # noqa: E402
from harness.mutation import accel_difference, compile_equations, mutate_equations, random_states  # noqa: E402
from harness.nielsen import derive  # noqa: E402
from harness.problem import compile_model  # noqa: E402
from harness.simulate import run  # noqa: E402

#: the bound on delta_E of a correct tree under TIGHT_SOLVER (the issue's 1e-7)
DELTA_E_BOUND = 1e-7
#: relative agreement of two formulations' M and r (round-off of the generated code)
FORM_TOL = 1e-9
#: RK4's order and the shortfall allowed for a two-point estimate in the asymptotic range
RK4_ORDER, ORDER_SLACK = 4.0, 0.5

SLOW_N = int(os.environ.get("RANDOM_TREE_SLOW_EXAMPLES", "500"))
_common = dict(deadline=None, database=None, print_blob=True,
               suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large])
settings.register_profile("random-tree-fast", max_examples=3, derandomize=True, **_common)
settings.register_profile("random-tree-slow", max_examples=SLOW_N, **_common)
FAST = settings(settings.get_profile("random-tree-fast"))


def slow(n=None):
    return settings(settings.get_profile("random-tree-slow"), max_examples=n or SLOW_N)


CASE = get_case("random-tree")


def _setup(spec, **extra):
    return CASE.setup({**spec.params(), **extra})


# ---------------------------------------------------------------------------------------------
# properties (plain functions; the fast and slow tests call them)
def check_delta_E(spec):
    su = _setup(spec)
    r = run(CASE, TIGHT_SOLVER, setup=su)
    assert r.status == "ok", f"{spec}: {r.summary_line()}"
    assert r.delta_E < DELTA_E_BOUND, f"{spec}: delta_E = {r.delta_E:.3e} >= {DELTA_E_BOUND:g}"
    return r


def check_nielsen_lagrange(spec, nielsen_problem=None):
    pn = nielsen_problem or _setup(spec).problem
    # derived here, not through compile_model's disk cache: the second form is surely Lagrange's
    ml = build_model(spec)
    eq_l = derive(ml, form="lagrange")
    assert eq_l.form == "lagrange"
    pl = compile_equations(ml, eq_l)
    rng = np.random.default_rng(spec.seed)
    q0 = [initial_state(spec)[nm][0] for nm in pn.names]
    d = 0.0
    for t, y, lv, J in random_states(pn, q0, 2.0, 6, rng):
        Mn, rn = pn.mass_matrix_and_rhs(t, y[:pn.n], y[pn.n:], lv, J)
        Ml, rl = pl.mass_matrix_and_rhs(t, y[:pn.n], y[pn.n:], lv, J)
        d = max(d, np.max(np.abs(Mn - Ml)) / np.max(np.abs(Ml)),
                np.max(np.abs(rn - rl)) / max(np.max(np.abs(rl)), 1e-9))
    assert d < FORM_TOL, f"{spec}: Nielsen and Lagrange differ by {d:.3e} (relative)"
    return d


def check_mechanics(spec, problem=None):
    from tree_mechanics import compare_with_problem

    p = problem or compile_model(build_model(spec))
    d = compare_with_problem(spec, p, seed=spec.seed)
    assert d < FORM_TOL, f"{spec}: harness and sympy.physics.mechanics differ by {d:.3e} (relative)"
    return d


def _run_listing(spec, order, t_end=1.0, h=0.002):
    su = _setup(spec, order=order)
    return run(CASE, "rk4", h=h, t_end=t_end, setup=su)


def check_order_invariance(spec, order=5):
    ra, rb = _run_listing(spec, 0), _run_listing(spec, order)
    idx = [ra.names.index(nm) for nm in rb.names]
    dq = float(np.max(np.abs(ra.q[:, idx] - rb.q)))
    dC = float(np.max(np.abs(ra.C - rb.C)))
    assert dq < 1e-9, f"{spec}: trajectories differ by {dq:.3e} when listed in order {order}"
    assert dC < 1e-9 * ra.max_scale, f"{spec}: C differs by {dC:.3e} J (scale {ra.max_scale:.3e} J)"
    return dq, dC


def observed_order(spec, problem=None, t_end=0.5, rho_h=0.0125):
    """``(order, h, delta_E pair)`` of RK4 between ``h`` and ``h/2``, ``h = rho_h / rho`` with ``rho``
    the spectral radius of the first-order Jacobian at the start.

    ``rho h = 0.0125`` puts the pair in the asymptotic range: at ``rho h = 0.05`` a smooth one-body
    tree still shows 3.3 (seed 7701: 3.30, 3.74, 3.89 for ``rho h`` = 0.05, 0.025, 0.0125; a 6-body
    tree, seed 44: 2.51, 3.58, 3.82), the two-point estimate's deviation from 4 shrinking like ``h``.
    ``h`` is doubled (up to ``rho h = 0.1``) while ``delta_E(h/2)`` sits near round-off (< 1e-13);
    ``t_end`` is cut to 2000 steps of ``h``.
    """
    su = _setup(spec)
    if problem is not None:
        import dataclasses
        su = dataclasses.replace(su, problem=problem)
    y0 = np.concatenate([su.q0, su.qd0, [0.0, 0.0]])
    rho = float(np.max(np.abs(np.linalg.eigvals(su.problem.jacobian(0.0, y0)))))
    h = min(rho_h / max(rho, 1e-6), 0.01)
    t_end = min(t_end, 2000 * h)
    h = t_end / math.ceil(t_end / h)
    for _ in range(3):
        d = [run(CASE, "rk4", h=hh, t_end=t_end, setup=su, breakpoint_aware=True).delta_E
             for hh in (h, h / 2)]
        if d[1] >= 1e-13 or rho * h > 0.1:
            break
        h *= 2
    return math.log2(d[0] / d[1]), h, d


def check_convergence(spec):
    order, h, d = observed_order(spec)
    assert order > RK4_ORDER - ORDER_SLACK, (f"{spec}: delta_E {d[0]:.3e} -> {d[1]:.3e} from h = {h:.3g} "
                                             f"to h/2: observed order {order:.2f} < {RK4_ORDER - ORDER_SLACK}")
    return order


# ---------------------------------------------------------------------------------------------
# the generator itself
def test_tree_reproducible_from_seed():
    a, b = random_spec(123), random_spec(123)
    assert repr(a) == repr(b) and a.bodies == b.bodies and a.base == b.base
    assert "seed=123" in repr(a) and "--set seed=123" in repr(a)
    assert random_spec(124).bodies != a.bodies


def test_tree_ranges():
    """Masses and inertias stay positive; body counts and joint kinds cover the class."""
    counts, kinds, bases = set(), set(), 0
    for s in range(60):
        spec = random_spec(s)
        counts.add(spec.n_bodies)
        bases += spec.base is not None
        for b in spec.bodies:
            kinds.add((b.joint, b.free, b.mass.kind))
            for ls in (b.mass, b.inertia):
                if ls is not None:
                    assert ls.law().first_nonpositive(0.0, 2.0) is None
    assert counts == {1, 2, 3, 4, 5, 6}
    assert 5 < bases < 40
    assert {k[:2] for k in kinds} == {("revolute", True), ("revolute", False),
                                      ("prismatic", True), ("prismatic", False)}
    assert {k[2] for k in kinds} == {"constant", "linear", "piecewise", "smooth"}


def test_case_registered_and_cli_params():
    from harness.case import InputError

    su = CASE.setup({"seed": "7"})
    assert su.problem.n == len(initial_state(random_spec(7)))
    with pytest.raises(InputError, match="bodies"):
        CASE.resolve({"bodies": 9})


# ---------------------------------------------------------------------------------------------
# fast profile (default suite)
@FAST
@given(tree_specs(max_bodies=4))
def test_delta_E_below_bound(spec):
    check_delta_E(spec)


@FAST
@given(tree_specs(max_bodies=4))
def test_nielsen_equals_lagrange(spec):
    check_nielsen_lagrange(spec)


@settings(FAST, max_examples=2)
@given(tree_specs(max_bodies=3, masses="constant"))
def test_constant_mass_matches_sympy_mechanics(spec):
    check_mechanics(spec)


@settings(FAST, max_examples=2)
@given(tree_specs(max_bodies=4))
def test_C_invariant_to_body_order(spec):
    check_order_invariance(spec)


@settings(FAST, max_examples=2)
@given(tree_specs(max_bodies=3, base="no"))
def test_delta_E_falls_at_rk4_order(spec):
    check_convergence(spec)


# ---------------------------------------------------------------------------------------------
# seeded-failure twins: the same checks reject a wrong equation, model or listing
TWIN = random_spec(5, bodies=3)


def test_twin_delta_E_bound_fails_on_mutated_eom():
    su = _setup(TWIN)
    eq = mutate_equations(su.problem.eq, su.problem.model, "drop_dT_dq")
    import dataclasses
    bad = dataclasses.replace(su, problem=compile_equations(su.problem.model, eq, share=su.problem))
    r = run(CASE, TIGHT_SOLVER, setup=bad)
    assert r.delta_E > 10 * DELTA_E_BOUND


def test_twin_second_formulation_fails_on_factor_1():
    su = _setup(TWIN)
    ml = build_model(TWIN)
    pl = compile_equations(ml, derive(ml, form="lagrange"))
    eq = mutate_equations(su.problem.eq, su.problem.model, "nielsen_factor_1")
    bad = compile_equations(su.problem.model, eq, share=su.problem)
    states = random_states(su.problem, su.q0, 2.0, 6, np.random.default_rng(0))
    assert accel_difference(bad, pl, states) > 1e3 * FORM_TOL
    assert accel_difference(su.problem, pl, states) < FORM_TOL


def test_twin_mechanics_fails_on_wrong_offset_frame():
    spec = random_spec(1, bodies=3, masses="constant")
    with pytest.raises(AssertionError, match="mechanics differ"):
        check_mechanics(spec, compile_model(build_model(spec, offset_frame="parent")))


def test_twin_order_check_fails_on_positional_state():
    """Mapping the initial state by position instead of by name (a real listing bug) is caught."""
    spec = random_spec(4, bodies=4, base="no")
    ra = _run_listing(spec, 0, t_end=0.5)
    su = _setup(spec, order=5)
    st = initial_state(spec)
    names = [nm for nm in st]  # generation order, not the problem's order
    assert names != su.problem.names
    import dataclasses
    bad = dataclasses.replace(su, q0=np.array([st[nm][0] for nm in names]),
                              qd0=np.array([st[nm][1] for nm in names]))
    rb = run(CASE, "rk4", h=0.002, t_end=0.5, setup=bad)
    idx = [ra.names.index(nm) for nm in rb.names]
    assert np.max(np.abs(ra.q[:, idx] - rb.q)) > 1e-3


def test_twin_convergence_fails_on_mutated_eom():
    """A mutated EOM's delta_E converges to the defect, not to zero: the order check rejects it."""
    spec = random_spec(2, bodies=3, base="no")
    su = _setup(spec)
    eq = mutate_equations(su.problem.eq, su.problem.model, "gravity_sign")
    order, _, _ = observed_order(spec, compile_equations(su.problem.model, eq, share=su.problem))
    assert order < RK4_ORDER - ORDER_SLACK


# ---------------------------------------------------------------------------------------------
# slow profile: pytest -m slow tests/test_random_tree.py
@pytest.mark.slow
@slow()
@given(tree_specs())
def test_slow_delta_E_below_bound(spec):
    _record("delta_E", spec, check_delta_E(spec).delta_E)


@pytest.mark.slow
@slow(max(SLOW_N // 5, 10))
@given(tree_specs())
def test_slow_nielsen_equals_lagrange(spec):
    _record("lagrange", spec, check_nielsen_lagrange(spec))


@pytest.mark.slow
@slow(max(SLOW_N // 10, 10))
@given(tree_specs(max_bodies=5, masses="constant"))
def test_slow_constant_mass_matches_sympy_mechanics(spec):
    _record("mechanics", spec, check_mechanics(spec, _setup(spec).problem))


@pytest.mark.slow
@slow(max(SLOW_N // 10, 10))
@given(tree_specs())
def test_slow_C_invariant_to_body_order(spec):
    _record("order", spec, check_order_invariance(spec)[1])


@pytest.mark.slow
@slow(max(SLOW_N // 10, 10))
@given(tree_specs(base="no"))
@example(random_spec(7701, 1, "no"))  # order 3.31 at rho h = 0.05 (the first slow run's failure)
def test_slow_delta_E_falls_at_rk4_order(spec):
    _record("convergence", spec, check_convergence(spec))


_RECORD = os.environ.get("RANDOM_TREE_RECORD")


def _record(prop, spec, value):
    """Append ``prop, seed, bodies, value`` to $RANDOM_TREE_RECORD (figures for the report)."""
    if _RECORD:
        with open(_RECORD, "a") as fh:
            fh.write(f"{prop},{spec.seed},{spec.n_bodies},{int(spec.base is not None)},{value!r}\n")
