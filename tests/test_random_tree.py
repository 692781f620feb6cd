"""Property tests of the harness on random planar body trees (cases/random_tree.py).

Each property is checked against something independent of the generator under test:

* ``delta_E`` stays below ``DELTA_E_BOUND`` with a tight solver (the checking function's claim);
* Nielsen's form gives the same ``M`` and ``r`` as Lagrange's form (a second formulation);
* for constant-mass trees, ``M`` and ``r`` agree with ``sympy.physics.mechanics`` (tests/tree_mechanics.py,
  built from the tree's numbers only);
* ``C`` and the trajectory do not depend on the order in which bodies and coordinates are listed;
* under the ``comoving`` mass-flow law (``m dv/dt = F``) ``q''`` is the paper law's with the comoving
  bodies' mass and inertia rates set to zero (the harness adds the law as a force instead);
* ``delta_E`` falls with the step size at the solver's declared order: RK4's 4 and the Newmark
  family's 2 (1 for ``newmark-damped``); step sizes scaled by the tree's spectral radius, the order
  from a two-term expansion fit (see :func:`observed_order`).

Each has a seeded-failure twin (a mutated equation, model, mass-flow law or listing that the same
check rejects).

Profiles: the default (fast) checks the ``delta_E`` bound on the 32 explicit trees of
:data:`FAST_TREES` (seeds 1000-1031: 1-8 bodies, the ``paper``, ``comoving`` and per-body ``mixed``
mass-flow laws, floating bases on pads, prescribed joints; :func:`test_fast_trees_cover_the_class`
says what the set must span), Nielsen = Lagrange on 16 of them, the listing order on 8 others, the
comoving law's second derivation on those of the 8 with comoving bodies and the costlier properties on
a few (measured 45-50 s of CPU for the file with an empty code cache, 32-39 s with a warm one, on 2
shared cores).  The ``slow`` tests (``pytest -m slow tests/test_random_tree.py``) run the same
checks on hypothesis-drawn trees of all three mass-flow laws (``RANDOM_TREE_SLOW_EXAMPLES``, default
500 trees of 1-8 bodies for the delta_E bound, a fifth of that for Nielsen = Lagrange and a tenth for
each of the others).
A failing tree prints ``TreeSpec(seed=..., ...; rebuild: python -m harness run random-tree --set seed=...)``.
"""
from __future__ import annotations

import math
import os
import sys

import numpy as np
import pytest
from hypothesis import HealthCheck, example, given, settings
from hypothesis import strategies as st

sys.path.insert(0, os.path.dirname(__file__))

from cases.random_tree import MAX_BODIES, TIGHT_SOLVER, build_model, initial_state, random_spec, tree_specs  # noqa: E402
from harness.case import get_case  # noqa: E402
from harness.mutation import accel_difference, compile_equations, mutate_equations, random_states  # noqa: E402
from harness.nielsen import derive  # noqa: E402
from harness.orders import FLOOR_FACTOR, fit_expansion_order  # noqa: E402
from harness.problem import compile_model  # noqa: E402
from harness.simulate import run  # noqa: E402
from solvers import make_solver  # noqa: E402
from solvers.base import StepState  # noqa: E402
from solvers.rk4 import RK4  # noqa: E402

#: the bound on delta_E of a correct tree under TIGHT_SOLVER (the issue's 1e-7)
DELTA_E_BOUND = 1e-7
#: relative agreement of two formulations' M and r (round-off of the generated code)
FORM_TOL = 1e-9
#: RK4's order and the shortfall allowed for the fitted order of delta_E (any solver)
RK4_ORDER, ORDER_SLACK = 4.0, 0.5
#: fixed-step second-order schemes whose delta_E order is checked like RK4's (declared orders 2, 2,
#: 2, 2, 1); their ladder stops after NEWMARK_HALVINGS (order 2 reaches round-off only after ~20)
NEWMARK_FAMILY = ("newmark-avg", "newmark-linear", "hht", "genalpha", "newmark-damped")
NEWMARK_HALVINGS = 4
#: the smallest round-off floor of delta_E assumed under compensated RK4 (measured 1.5e-15..5e-15
#: over up to 3e4 steps on most trees); a tree's floor is the larger of it and FLOOR_SOLVER's
#: delta_E on the same run (1.2e-14 on seed 314598, where RK4's ladder levels off at 2.3e-14);
#: samples below FLOOR_FACTOR times the floor are left out of the order fit
ROUNDOFF_FLOOR = 3e-15
FLOOR_SOLVER = "DOP853:rtol=1e-13:atol=1e-15"
#: a FLOOR_SOLVER delta_E above this is not round-off: the equations do not keep C constant
MAX_FLOOR = 1e-12
#: samples above this are left out of the fit: a run whose C reaches a quarter of the energy scale is
#: in no asymptotic range (first-order newmark-damped reaches 0.1 at rho h = 0.1 and is already at
#: order 1 there)
PRE_ASYMPTOTIC = 0.25

#: the fixed-step runs here are interpreted: ``backend="auto"`` JIT-compiles a tree's loop (about
#: 5 s of CPU a tree) when 5 timed RHS calls predict a longer interpreted run, which a loaded
#: machine's wall clock does (the compiled loop's equality with the interpreted one is
#: tests/test_fast.py's)
FIXED_STEP_BACKEND = "python"

SLOW_N = int(os.environ.get("RANDOM_TREE_SLOW_EXAMPLES", "500"))
_common = dict(deadline=None, database=None, print_blob=True,
               suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large])
settings.register_profile("random-tree-slow", max_examples=SLOW_N, **_common)


def slow(n=None):
    return settings(settings.get_profile("random-tree-slow"), max_examples=n or SLOW_N)


CASE = get_case("random-tree")

#: the largest tree of the fast set and of the slow profile's delta_E, Lagrange and listing checks
TREE_BODIES = 8
#: the fast profile's trees: explicit seeds, the same trees on every run and hypothesis version
#: (derandomized draws start from the smallest example: seed 0 with one body).  Tree ``k``: seed
#: ``1000 + k``, ``1 + k % 8`` bodies, mass flow paper / comoving / mixed by ``k % 3``, a floating
#: base on two pads (unilateral contacts) when ``k % 5`` is 2 or 4 (a one-body tree with a base has
#: two bodies); the rest (joint kinds, prescribed motions, mass laws) is drawn from the seed.
FAST_FLOWS = ("paper", "comoving", "mixed")
FAST_TREES = [random_spec(1000 + k, 1 + k % TREE_BODIES, base="yes" if k % 5 in (2, 4) else "no",
                          mass_flow=FAST_FLOWS[k % 3]) for k in range(32)]
#: Nielsen = Lagrange on one half of the set (every body count twice), the listing order (a second
#: model and two runs a tree) on the first eight of the other half (every body count once)
_HALF = [(k % TREE_BODIES + k // TREE_BODIES) % 2 for k in range(len(FAST_TREES))]
LAGRANGE_TREES = [s for s, h in zip(FAST_TREES, _HALF) if h == 0]
ORDER_TREES = [s for s, h in zip(FAST_TREES, _HALF) if h == 1][:TREE_BODIES]
#: the comoving law derived a second way (check_mass_flow) on the comoving and mixed trees of those
MASS_FLOW_TREES = [s for s in ORDER_TREES if s.mass_flows != {"paper"}]
#: the convergence ladders (dozens of runs a tree) on the set's small trees without a base: RK4 on
#: the first two, one tree for each Newmark-family scheme on the next five
_SMALL = [s for s in FAST_TREES if s.base is None and s.n_bodies <= 3]
RK4_TREES = _SMALL[:2]
NEWMARK_TREES = list(zip(_SMALL[2:], NEWMARK_FAMILY))
#: constant-mass trees for sympy.physics.mechanics (costly: about 1.3 s a tree)
MECHANICS_TREES = [random_spec(1040, 2, masses="constant"), random_spec(1041, 3, masses="constant")]


def _id(spec):
    flow = spec.options.get("mass_flow", "paper")
    return f"s{spec.seed}-{spec.n_bodies}b{'-base' if spec.base is not None else ''}-{flow}"


def _varying(b):
    return b.mass.kind != "constant" or (b.inertia is not None and b.inertia.kind != "constant")


def _setup(spec, **extra):
    return CASE.setup({**spec.params(), **extra})


# ---------------------------------------------------------------------------------------------
# properties (plain functions; the fast and slow tests call them)
def check_delta_E(spec, setup=None):
    su = setup or _setup(spec)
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


def check_mass_flow(spec, problem=None):
    """The comoving law, derived a second way: ``m dv/dt = F`` is ``d(m v)/dt = F`` with the body's
    mass and inertia rates ``m', j'`` set to zero, so the accelerations of ``problem`` (default: the
    tree's) equal those of the same tree under the paper law with the rates of its comoving bodies'
    mass and inertia laws zeroed in ``r`` (the harness adds the comoving law as a generalized force
    ``m' (dG/dq)^T v + j' (dth/dq) w`` instead, which the checking function and Lagrange's form
    share with the equations of motion: neither of them can see an error in it)."""
    import dataclasses

    from harness import nielsen

    pn = problem or _setup(spec).problem
    comoving = {b.name for b in spec.bodies if b.mass_flow == "comoving"}
    paper = dataclasses.replace(spec, bodies=[dataclasses.replace(b, mass_flow="paper") for b in spec.bodies])
    mp = build_model(paper)
    eq = derive(mp)
    zero = {sd: 0 for ls, sd in zip(mp.laws, eq.S.law_d)
            if ls.name in {f"{k}_{nm}" for nm in comoving for k in ("m", "j")}}
    fields = {f.name: getattr(eq, f.name) for f in dataclasses.fields(nielsen.Equations)}
    pz = compile_equations(mp, nielsen.Equations(**{**fields, "r": [ri.xreplace(zero) for ri in eq.r]}))
    rng = np.random.default_rng(spec.seed)
    q0 = [initial_state(spec)[nm][0] for nm in pn.names]
    d = accel_difference(pn, pz, random_states(pn, q0, 2.0, 6, rng))
    assert d < FORM_TOL, f"{spec}: mass flow: q'' differs from the paper law's without m', j' by {d:.3e} (relative)"
    return d


def check_mechanics(spec, problem=None):
    from tree_mechanics import compare_with_problem

    p = problem or compile_model(build_model(spec))
    d = compare_with_problem(spec, p, seed=spec.seed)
    assert d < FORM_TOL, f"{spec}: harness and sympy.physics.mechanics differ by {d:.3e} (relative)"
    return d


def _run_listing(spec, order, t_end=1.0, h=0.002):
    su = _setup(spec, order=order)
    return run(CASE, "rk4", h=h, t_end=t_end, setup=su, backend=FIXED_STEP_BACKEND)


def check_order_invariance(spec, order=5):
    ra, rb = _run_listing(spec, 0), _run_listing(spec, order)
    idx = [ra.names.index(nm) for nm in rb.names]
    dq = float(np.max(np.abs(ra.q[:, idx] - rb.q)))
    dC = float(np.max(np.abs(ra.C - rb.C)))
    assert dq < 1e-9, f"{spec}: trajectories differ by {dq:.3e} when listed in order {order}"
    assert dC < 1e-9 * ra.max_scale, f"{spec}: C differs by {dC:.3e} J (scale {ra.max_scale:.3e} J)"
    return dq, dC


def _setup_with(spec, problem=None):
    su = _setup(spec)
    if problem is not None:
        import dataclasses
        su = dataclasses.replace(su, problem=problem)
    return su


def _t_end(su, t_end):
    """``t_end`` cut to ``2000 * 0.0125 / rho`` (stiff trees) and ``rho`` [1/s], the spectral radius
    of the first-order Jacobian at the start."""
    y0 = np.concatenate([su.q0, su.qd0, [0.0, 0.0]])
    rho = max(float(np.max(np.abs(np.linalg.eigvals(su.problem.jacobian(0.0, y0))))), 1e-6)
    return min(t_end, 25.0 / rho), rho


def delta_E_ladder(spec, problem=None, t_end=0.5, guard=FLOOR_FACTOR * ROUNDOFF_FLOOR, rho_h0=0.1,
                   halvings=8, solver="rk4"):
    """``(h, delta_E)`` of ``solver`` (breakpoint-aware) at ``rho h = rho_h0 / 2^(k/2)``,
    ``k = 0, 1, ...`` (see :func:`_t_end`; two samples per halving: RK4's delta_E falls by 16-32
    per halving, so a tree whose error is small at ``rho_h0`` reaches round-off in 3 halvings),
    until ``delta_E`` is below ``guard``, after ``halvings``, or once two halvings have cut it by
    less than 2 (slower than order 1/2: a defect, not truncation)."""
    su = _setup_with(spec, problem)
    t_end, rho = _t_end(su, t_end)
    hs, ds = [], []
    for k in range(2 * halvings + 1):
        h = t_end / math.ceil(t_end * rho * 2 ** (k / 2) / rho_h0)
        hs.append(h)
        ds.append(run(CASE, solver, h=h, t_end=t_end, setup=su, breakpoint_aware=True,
                      backend=FIXED_STEP_BACKEND).delta_E)
        if not ds[-1] >= guard or (k >= 4 and not ds[-1] < ds[-5] / 2):
            break
    return np.array(hs), np.array(ds)


def roundoff_floor(spec, problem=None, t_end=0.5) -> float:
    """The tree's round-off floor of ``delta_E``: ``max(ROUNDOFF_FLOOR, FLOOR_SOLVER's delta_E)``."""
    su = _setup_with(spec, problem)
    r = run(CASE, FLOOR_SOLVER, t_end=_t_end(su, t_end)[0], setup=su)
    return max(ROUNDOFF_FLOOR, r.delta_E)


def observed_order(spec, problem=None, solver="rk4", halvings=8):
    """``(fit, h, delta_E, floor)``: the order of RK4's ``delta_E`` from the two-term expansion fit
    (:func:`harness.orders.fit_expansion_order`) over the ladder's samples between the round-off
    guard (``FLOOR_FACTOR`` times :func:`roundoff_floor`) and ``PRE_ASYMPTOTIC``; a ladder that
    reached the guard with fewer than 4 such samples is run again over 2 s (the error grows with
    the run's length, the round-off floor hardly).

    Why not the slope between two step sizes: on these trees ``delta_E ~ |a h^4 + b h^5|`` with the
    two terms of opposite sign and comparable size over the usable range: the two-point orders swing
    (seed 2, one body: 5.2, 5.9, 5.3, 2.6, 3.6, 3.8 from ``rho h = 0.1``; seed 137, six bodies: 2.6,
    3.6, 3.8, 3.9; seed 107: 5.3, 6.7, 3.1, 3.2, 3.7, 3.8) and a straight-line fit over any fixed
    range reads 3.3-3.5 on a few trees in 65.  The two-term fit on this ladder reads 3.66-5.06,
    median 4.0, over 87 trees (seeds 100-159, 200-219 and the earlier counterexamples).
    """
    for t_end in (0.5, 2.0):
        floor = roundoff_floor(spec, problem, t_end)
        if floor > MAX_FLOOR:
            return None, None, None, floor
        h, d = delta_E_ladder(spec, problem, t_end=t_end, guard=FLOOR_FACTOR * floor, solver=solver,
                              halvings=halvings)
        use = d < PRE_ASYMPTOTIC
        fit = fit_expansion_order(h[use], d[use], floor=floor, floor_factor=FLOOR_FACTOR)
        if fit.n >= 4 or d[-1] >= FLOOR_FACTOR * floor:
            break
    return fit, h, d, floor


def check_convergence(spec, problem=None, solver="rk4", halvings=8):
    """The fitted order of ``solver``'s ``delta_E`` exceeds its declared order less ``ORDER_SLACK``."""
    slv = make_solver(solver) if isinstance(solver, str) else solver
    fit, h, d, floor = observed_order(spec, problem, slv, halvings)
    assert floor <= MAX_FLOOR, (f"{spec}: {FLOOR_SOLVER} reaches delta_E = {floor:.3e} > {MAX_FLOOR:g}: "
                                f"not round-off, the equations do not keep C constant")
    ladder = ", ".join(f"{x:.2e}" for x in d)
    assert fit.n >= 4, (f"{spec}: only {fit.n} samples of delta_E between the round-off guard "
                        f"{FLOOR_FACTOR * floor:.2g} and {PRE_ASYMPTOTIC:g} ({ladder})")
    assert fit.order > slv.order - ORDER_SLACK, (
        f"{spec}: {slv.spec} delta_E {ladder} from h = {h[0]:.3g} s by sqrt(2): fitted order "
        f"{fit.order:.2f} < {slv.order - ORDER_SLACK} (rms {fit.rms:.2f})")
    return fit.order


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
    assert CASE.resolve({"bodies": MAX_BODIES})["bodies"] == MAX_BODIES
    with pytest.raises(InputError, match="bodies"):
        CASE.resolve({"bodies": MAX_BODIES + 1})


# ---------------------------------------------------------------------------------------------
# fast profile (default suite)
def test_fast_trees_cover_the_class():
    """What the fast set spans: 1-8 bodies; varying masses under both mass-flow laws, and trees with
    both laws; floating bases (contacts); prescribed joints of both kinds and both motion laws; every
    mass law, moving mass centres, particles; each property's subset is spread over it too."""
    T = FAST_TREES
    assert len({repr(s) for s in T}) == len(T) >= 25
    assert {s.n_bodies for s in T} == set(range(1, TREE_BODIES + 1))
    for flow in ("paper", "comoving"):
        n = sum(any(b.mass_flow == flow and _varying(b) for b in s.bodies) for s in T)
        assert n >= 10, f"{n} trees with a varying mass under {flow}"
    assert sum(s.mass_flows == {"paper", "comoving"} for s in T) >= 5
    assert sum(s.base is not None for s in T) >= 10
    assert sum(any(not b.free for b in s.bodies) for s in T) >= 16
    bodies = [b for s in T for b in s.bodies]
    assert {(b.joint, b.free) for b in bodies} == {(j, f) for j in ("revolute", "prismatic") for f in (True, False)}
    assert {b.motion.kind for b in bodies if not b.free} == {"smooth", "trapezoidal"}
    assert {b.mass.kind for b in bodies} == {"constant", "linear", "piecewise", "smooth"}
    assert any(b.offset_motion is not None for b in bodies) and any(b.inertia is None for b in bodies)
    assert not {repr(s) for s in LAGRANGE_TREES} & {repr(s) for s in ORDER_TREES}
    for sub in (LAGRANGE_TREES, ORDER_TREES):
        assert {s.n_bodies for s in sub} == set(range(1, TREE_BODIES + 1))
        assert {s.options.get("mass_flow", "paper") for s in sub} == set(FAST_FLOWS)
        assert sum(s.base is not None for s in sub) >= 3
    assert len(MASS_FLOW_TREES) >= 5 and {s.options["mass_flow"] for s in MASS_FLOW_TREES} == {"comoving", "mixed"}
    assert sum(any(b.mass_flow == "comoving" and _varying(b) for b in s.bodies) for s in MASS_FLOW_TREES) >= 4
    assert len(RK4_TREES) == 2 and [sol for _, sol in NEWMARK_TREES] == list(NEWMARK_FAMILY)
    assert {s.options.get("mass_flow", "paper") for s in RK4_TREES + [s for s, _ in NEWMARK_TREES]} == set(FAST_FLOWS)


@pytest.mark.parametrize("spec", FAST_TREES, ids=_id)
def test_delta_E_below_bound(spec):
    r = check_delta_E(spec)
    # what the set is for, not a property: its floating bases do switch contact within the run
    assert spec.base is None or r.events, f"{spec}: no contact switch (the fast set should exercise contacts)"


@pytest.mark.parametrize("spec", LAGRANGE_TREES, ids=_id)
def test_nielsen_equals_lagrange(spec):
    check_nielsen_lagrange(spec)


@pytest.mark.parametrize("spec", ORDER_TREES, ids=_id)
def test_C_invariant_to_body_order(spec):
    check_order_invariance(spec)


@pytest.mark.parametrize("spec", MASS_FLOW_TREES, ids=_id)
def test_comoving_is_paper_without_mass_rates(spec):
    check_mass_flow(spec)


@pytest.mark.parametrize("spec", MECHANICS_TREES, ids=_id)
def test_constant_mass_matches_sympy_mechanics(spec):
    check_mechanics(spec)


@pytest.mark.parametrize("spec", RK4_TREES, ids=_id)
def test_delta_E_falls_at_rk4_order(spec):
    check_convergence(spec)


@pytest.mark.parametrize("spec,solver", NEWMARK_TREES, ids=[f"{_id(s)}-{sol}" for s, sol in NEWMARK_TREES])
def test_delta_E_falls_at_newmark_order(spec, solver):
    check_convergence(spec, solver=solver, halvings=NEWMARK_HALVINGS)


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


def _with_equations_of(spec, eom_model):
    """The setup of ``spec`` whose ``M q'' = r`` are derived from ``eom_model`` (same coordinates),
    the checking function's rates left those of ``spec``'s correct model.  Compiled without
    ``share=``: a shared problem keeps the clean problem's ``mass_matrix_and_rhs`` (only its
    accelerations are the given equations')."""
    import dataclasses

    from harness import nielsen

    su = _setup(spec)
    eq, wrong = su.problem.eq, derive(eom_model)
    fields = {f.name: getattr(eq, f.name) for f in dataclasses.fields(nielsen.Equations)}
    bad = nielsen.Equations(**{**fields, "M": wrong.M, "r": list(wrong.r)})
    return dataclasses.replace(su, problem=compile_equations(su.problem.model, bad))


def test_twin_comoving_tree_fails_with_paper_equations():
    """A comoving tree whose equations of motion were derived under the paper law (the shed mass's
    momentum ``m' v`` forgotten): the delta_E bound and Nielsen = Lagrange both reject it."""
    spec = random_spec(1010, 3, base="no", mass_flow="comoving")
    assert spec in FAST_TREES and any(_varying(b) for b in spec.bodies)
    paper = random_spec(1010, 3, base="no")
    assert [b.mass_flow for b in paper.bodies] == ["paper"] * 3
    bad = _with_equations_of(spec, build_model(paper))
    with pytest.raises(AssertionError, match="delta_E = .* >= 1e-07"):
        check_delta_E(spec, bad)
    with pytest.raises(AssertionError, match="Nielsen and Lagrange differ"):
        check_nielsen_lagrange(spec, bad.problem)
    with pytest.raises(AssertionError, match="mass flow: q'' differs"):
        check_mass_flow(spec, bad.problem)


def test_twin_delta_E_bound_fails_on_ungated_pad_dampers():
    """Contacts: pad dampers left acting while the pad is off the ground (a tree of the fast set
    whose base lifts off) break the delta_E bound."""
    import dataclasses

    spec = FAST_TREES[9]
    assert spec.base is not None and spec.base.pad_damping > 0
    su = _setup(spec)
    eq = mutate_equations(su.problem.eq, su.problem.model, "ungated_dampers")
    bad = dataclasses.replace(su, problem=compile_equations(su.problem.model, eq, share=su.problem))
    with pytest.raises(AssertionError, match="delta_E = .* >= 1e-07"):
        check_delta_E(spec, bad)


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
    rb = run(CASE, "rk4", h=0.002, t_end=0.5, setup=bad, backend=FIXED_STEP_BACKEND)
    idx = [ra.names.index(nm) for nm in rb.names]
    assert np.max(np.abs(ra.q[:, idx] - rb.q)) > 1e-3


class StaleStageTimeRK4(RK4):
    """RK4 with a real slip: the middle stages evaluated at the step's start time (the state is
    advanced, the time laws are not).  Exact on autonomous models, first order on these trees."""

    def step(self, ev, t, state, h):
        y = state.y
        k1 = ev.F(t, y)
        k2 = ev.F(t, y + 0.5 * h * k1)
        k3 = ev.F(t, y + 0.5 * h * k2)
        k4 = ev.F(t + h, y + h * k3)
        return StepState(y + (h / 6.0) * (k1 + 2.0 * k2 + 2.0 * k3 + k4))


def test_twin_convergence_fails_on_stale_stage_times():
    """An integrator slip that keeps C consistent at every step size but costs order: the order
    check rejects it on a tree with time laws (and passes the correct RK4 on the same tree)."""
    spec = random_spec(2, bodies=3, base="no")
    assert check_convergence(spec) > RK4_ORDER - ORDER_SLACK
    h, d = delta_E_ladder(spec, solver=StaleStageTimeRK4(), halvings=3)
    fit = fit_expansion_order(h, d)
    assert fit.order == pytest.approx(1.0, abs=0.2), fit


class Kutta3DeclaredRK4(RK4):
    """A wrong tableau: Kutta's third-order method under RK4's name and declared order 4."""

    def step(self, ev, t, state, h):
        y = state.y
        k1 = ev.F(t, y)
        k2 = ev.F(t + 0.5 * h, y + 0.5 * h * k1)
        k3 = ev.F(t + h, y - h * k1 + 2.0 * h * k2)
        return StepState(y + (h / 6.0) * (k1 + 4.0 * k2 + k3))


def test_twin_convergence_fails_one_order_short():
    """The slack of 0.5 still tells 3 from 4: a third-order tableau declared as RK4 fits 2.98 on
    the tree on which RK4 fits 4.0, and the check rejects it."""
    spec = random_spec(2, bodies=3, base="no")
    with pytest.raises(AssertionError, match=r"fitted order (2\.9|3\.0)\d < 3\.5"):
        check_convergence(spec, solver=Kutta3DeclaredRK4(), halvings=NEWMARK_HALVINGS)


def test_twin_newmark_order_fails_on_rederived_acceleration():
    """The generalized-alpha pitfall (acceleration re-derived from the EOM each step, see
    tests/test_newmark.py) costs an order on a tree too; the same check rejects it."""
    from test_newmark import RederivedAcceleration

    spec = random_spec(2, bodies=3, base="no")
    assert check_convergence(spec, solver="genalpha:rho_inf=0", halvings=NEWMARK_HALVINGS) > 1.9
    with pytest.raises(AssertionError, match=r"fitted order (0\.9|1\.0)\d < 1\.5"):
        check_convergence(spec, solver=RederivedAcceleration(rho_inf=0.0), halvings=NEWMARK_HALVINGS)


def test_twin_convergence_fails_on_mutated_eom():
    """A mutated EOM's delta_E converges to the defect, not to zero: the order check rejects it."""
    spec = random_spec(2, bodies=3, base="no")
    su = _setup(spec)
    eq = mutate_equations(su.problem.eq, su.problem.model, "gravity_sign")
    bad = compile_equations(su.problem.model, eq, share=su.problem)
    with pytest.raises(AssertionError, match="delta_E"):
        check_convergence(spec, bad)
    h, d = delta_E_ladder(spec, bad)  # RK4 alone: delta_E stalls at the defect, it does not converge
    assert len(d) == 5 and fit_expansion_order(h, d).order < 0.5


# ---------------------------------------------------------------------------------------------
# slow profile: pytest -m slow tests/test_random_tree.py
@pytest.mark.slow
@slow()
@given(tree_specs(max_bodies=TREE_BODIES))
@example(random_spec(1751, 3))  # a 4.6 ms lift-off inside one DOP853 step (tests/test_events.py)
def test_slow_delta_E_below_bound(spec):
    _record("delta_E", spec, check_delta_E(spec).delta_E)


@pytest.mark.slow
@slow(max(SLOW_N // 5, 10))
@given(tree_specs(max_bodies=TREE_BODIES))
def test_slow_nielsen_equals_lagrange(spec):
    _record("lagrange", spec, check_nielsen_lagrange(spec))


@pytest.mark.slow
@slow(max(SLOW_N // 10, 10))
@given(tree_specs(max_bodies=5, masses="constant"))
def test_slow_constant_mass_matches_sympy_mechanics(spec):
    _record("mechanics", spec, check_mechanics(spec, _setup(spec).problem))


@pytest.mark.slow
@slow(max(SLOW_N // 10, 10))
@given(tree_specs(max_bodies=TREE_BODIES))
def test_slow_C_invariant_to_body_order(spec):
    _record("order", spec, check_order_invariance(spec)[1])


@pytest.mark.slow
@slow(max(SLOW_N // 25, 10))
@given(tree_specs(base="no"), st.sampled_from(NEWMARK_FAMILY))
@example(random_spec(0, 2, "no"), "newmark-damped")  # delta_E 0.11 -> 6.9e-3: all above the first cut, 1e-2
def test_slow_delta_E_falls_at_newmark_order(spec, solver):
    _record(f"convergence-{solver}", spec, check_convergence(spec, solver=solver, halvings=NEWMARK_HALVINGS))


@pytest.mark.slow
@slow(max(SLOW_N // 10, 10))
@given(tree_specs(base="no"))
@example(random_spec(7701, 1, "no"))  # two-point order 3.31 at rho h = 0.05 (the first slow run)
@example(random_spec(2, 1, "no"))  # two-point orders 5.0, 2.7, 3.7, 3.0 (later slow runs' failures)
@example(random_spec(44, 6, "no"))
@example(random_spec(139226, 6, "no"))
@example(random_spec(910558, 1, "no"))  # the pair at rho h = 0.0125 ended at 1.7e-13 (round-off)
def test_slow_delta_E_falls_at_rk4_order(spec):
    _record("convergence", spec, check_convergence(spec))


_RECORD = os.environ.get("RANDOM_TREE_RECORD")


#: the large trees of the slow profile (issue 18): (seed, bodies, base); the RK4-order check runs
#: on the trees without a base (as the drawn profile's), generation times go to $RANDOM_TREE_RECORD
LARGE_TREES = [(1, 12, "no"), (2, 14, "yes"), (3, 16, "no"), (4, 18, "yes"), (5, 20, "no")]


@pytest.mark.slow
@pytest.mark.parametrize("seed,bodies,base", LARGE_TREES, ids=[f"s{s}-{b}{base[0]}" for s, b, base in LARGE_TREES])
def test_slow_large_tree(seed, bodies, base, monkeypatch):
    """12-20 bodies: the generated code (timed, disk cache off) passes Nielsen = Lagrange and
    ``delta_E`` below the bound under the tight solver, and without a base RK4's order."""
    import time

    spec = random_spec(seed, bodies, base)
    assert spec.n_bodies == bodies
    monkeypatch.setenv("HARNESS_CODE_CACHE", "off")
    t0 = time.perf_counter()
    pn = compile_model(build_model(spec))
    gen_s = time.perf_counter() - t0
    _record("generation_s", spec, gen_s)
    _record("lagrange", spec, check_nielsen_lagrange(spec, pn))
    _record("delta_E", spec, check_delta_E(spec).delta_E)
    if base == "no":
        _record("convergence", spec, check_convergence(spec))


def _record(prop, spec, value):
    """Append ``prop, seed, bodies, value`` to $RANDOM_TREE_RECORD (figures for the report)."""
    if _RECORD:
        with open(_RECORD, "a") as fh:
            fh.write(f"{prop},{spec.seed},{spec.n_bodies},{int(spec.base is not None)},{value!r}\n")
