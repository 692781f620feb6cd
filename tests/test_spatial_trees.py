"""Random spatial trees (cases/random_spatial_tree.py): Nielsen = Lagrange = sympy.physics.mechanics.

Each property is checked against something independent of the generator under test:

* (a) at random states ``(t, q, q', J)`` (laws at ``t``) the accelerations ``q''`` of the harness's
  Nielsen equations, of its Lagrange form (``derive(..., form="lagrange")``) and of
  ``KanesMethod`` (tests/spatial_kane.py, built from the tree's numbers alone) agree to
  ``ACCEL_TOL`` (relative, in the Euclidean norm), under the ``paper``, ``comoving`` and per-body
  ``mixed`` mass-flow laws;
* (b) seeded twins that the same comparison must reject: Nielsen's gyroscopic torque dropped or
  doubled (``derive(spatial_error=...)``), every inertia tensor given in ground axes or rotated
  the wrong way at the start pose (``inertia_frame=ground|transposed``), and the other mass-flow
  law;
* (c) a tight run (``harness.settings.REFERENCE_SOLVER``) of a correct tree keeps ``delta_E <=
  DELTA_E_BOUND``; its twin, a power-doing seeded error (EOM wrong, rates right), does not: the
  gyroscopic torque dropped on a tree with a prescribed rotation (``C' = q'^T e`` and ``q'^T e =
  w . (w x I w) = 0`` wherever the free coordinates carry all of ``w``: there ``C`` cannot see it);
* (d) the tight harness trajectory of a tree without contacts equals Kane's equations integrated by
  scipy's DOP853 (rtol 1e-12) to ``TRAJ_TOL``; its twin, the other mass-flow law, does not.

Profiles: the default runs (a) on the three explicit trees of :data:`FAST_TREES` and
``FAST_EXAMPLES`` hypothesis-drawn trees of 1-2 bodies (derandomized), (b) on trees of that set,
(c) on :data:`RUN_TREES` and (d) on the pad-free copies of :data:`TRAJ_TREES`; the Kane derivations
are shared (1.5-8 s of CPU each).  Measured 45 s of CPU (48 s wall) for the file with an empty
code cache on 2 shared cores.  ``pytest -m slow tests/test_spatial_trees.py`` draws
``SPATIAL_TREE_SLOW_EXAMPLES`` (default 20) trees of 1-``SLOW_KANE_BODIES`` bodies for (a) plus a 10-body tree (its Kane
derivation alone takes about 5 minutes), and as many trees of 1-10 bodies for (c).
A failing tree prints ``SpatialTreeSpec(seed=..., ...; rebuild: python -m harness run
random-spatial-tree --set seed=...)``.
"""
from __future__ import annotations

import dataclasses
import math
import os
import sys

import numpy as np
import pytest
from hypothesis import HealthCheck, example, given, settings

sys.path.insert(0, os.path.dirname(__file__))

from cases.random_spatial_tree import (INERTIA_ENTRIES, JOINTS, MAX_BODIES, T_DESIGN, build_model,  # noqa: E402
                                       initial_state, random_spec, spatial_tree_specs)
from cases.random_tree import LawSpec  # noqa: E402
from harness import nielsen  # noqa: E402
from harness.case import InputError, get_case  # noqa: E402
from harness.mutation import compile_equations  # noqa: E402
from harness.nielsen import derive  # noqa: E402
from harness.problem import compile_model  # noqa: E402
from harness.settings import REFERENCE_SOLVER  # noqa: E402
from harness.simulate import run  # noqa: E402
from spatial_kane import check_kane_forms_paper_law, kane_tree, trajectory  # noqa: E402

#: relative agreement of q'' (Euclidean norm) of two correct derivations: round-off of two
#: differently arranged evaluations (measured <= 4e-14)
ACCEL_TOL = 1e-12
#: a seeded error must move q'' by more than this (relative): 1e6 times the tolerance
TWIN_MIN = 1e-6
#: delta_E of a correct tree under REFERENCE_SOLVER
DELTA_E_BOUND = 1e-10
#: largest |q_harness - q_kane|, |q'_harness - q'_kane| [rad, m, rad/s, m/s] over the run
TRAJ_TOL = 1e-8
#: the twins of (c) and (d) must exceed their bound by this factor at least
TWIN_FACTOR = 100.0
N_STATES = 6
FAST_EXAMPLES = 2

CASE = get_case("random-spatial-tree")

#: (a)'s explicit trees: seed 6 (3 bodies: a free Euler z-x-z joint carrying a prescribed revolute
#: one, a free revolute joint, a pad) under the paper and the comoving law (the same numbers: the
#: mass-flow twins compare them crosswise) and seed 204 (4 bodies: a prescribed slide carrying an
#: Euler x-y-z joint, a universal joint, a free slide, two particles, two pads) with mixed flows
FAST_TREES = [random_spec(6, 3, "paper"), random_spec(6, 3, "comoving"), random_spec(204, 4, "mixed")]
#: (c)'s tight runs, and whether the run must switch contacts: FAST_TREES (seed 6's pad touches
#: down; seed 204's pads stay clear) and seed 39 (a universal joint on a prescribed revolute one,
#: four pads that switch 37 times)
RUN_TREES = [(FAST_TREES[0], True), (FAST_TREES[1], True), (FAST_TREES[2], False),
             (random_spec(39, 3, "mixed"), True)]
#: (d)'s trajectories: the pad-free copies of these (Kane's with every pad open)
TRAJ_TREES = FAST_TREES[:2]

SLOW_N = int(os.environ.get("SPATIAL_TREE_SLOW_EXAMPLES", "20"))
#: the largest drawn tree of the slow Kane comparison: Kane's derivation grows fast with the depth
#: of the tree (measured 0.2 s-2 min of CPU for 1-4 bodies, 20 s-11 min for 5-6 bodies)
SLOW_KANE_BODIES = 4
settings.register_profile("spatial-tree-slow", max_examples=SLOW_N, deadline=None, database=None,
                          print_blob=True,
                          suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large])


def _id(spec):
    return f"s{spec.seed}-{spec.n_bodies}b-{spec.options.get('mass_flow', 'paper')}"


# ---------------------------------------------------------------------------------------------
# shared derivations
_KANE: dict = {}
_PROBLEMS: dict = {}


def kane(spec, mass_flow_loads=True):
    key = (repr(spec), mass_flow_loads)
    if key not in _KANE:
        _KANE[key] = kane_tree(spec, mass_flow_loads)
    return _KANE[key]


def problem(spec, form="nielsen", spatial_error=None, inertia_frame="body"):
    """The harness's compiled equations of ``spec``: Nielsen's through the code cache; Lagrange's
    and the seeded errors derived here (so that the second form surely is Lagrange's)."""
    key = (repr(spec), form, spatial_error, inertia_frame)
    if key not in _PROBLEMS:
        m = build_model(spec, inertia_frame=inertia_frame)
        if form == "nielsen" and spatial_error is None:
            _PROBLEMS[key] = compile_model(m)
        else:
            eq = derive(m, form=form, spatial_error=spatial_error)
            assert eq.form == form
            _PROBLEMS[key] = compile_equations(m, eq)
    return _PROBLEMS[key]


def random_states(spec, k, rng):
    """``k`` random ``(t, q, q', J)``: ``t`` in ``[0, T_DESIGN]``, each coordinate within 0.3 of its
    start (the Euler angles stay away from their singularities), ``q' ~ N(0, 1)``, each pad open or
    closed (``J``: pad name -> 0 or 1)."""
    st = initial_state(spec)
    names = list(st)
    q0 = np.array([st[nm][0] for nm in names])
    out = []
    for _ in range(k):
        out.append((float(rng.uniform(0.0, T_DESIGN)), q0 + rng.uniform(-0.3, 0.3, len(q0)),
                    rng.normal(0.0, 1.0, len(q0)), {p.name: float(rng.integers(0, 2)) for p in spec.pads}))
    return names, out


def accelerations(p, names, state):
    """The harness problem's ``q''`` at ``state``, in the order of ``names``."""
    t, q, u, J = state
    idx = [names.index(nm) for nm in p.names]
    y = np.concatenate([q[idx], u[idx]])
    a = np.asarray(p.accel(t, y, p.law_values(t), [J[c] for c in p.contact_names])[0])
    out = np.empty(len(names))
    out[idx] = a
    return out


def kane_accelerations(kt, names, state):
    t, q, u, J = state
    idx = [names.index(nm) for nm in kt.names]
    out = np.empty(len(names))
    out[idx] = kt.accel(t, q[idx], u[idx], [J[c] for c in kt.contact_names])
    return out


def rel(a, b) -> float:
    return float(np.linalg.norm(a - b) / max(np.linalg.norm(b), 1e-300))


def worst_difference(p, kt, spec, n_states=N_STATES) -> float:
    """Largest relative difference of ``q''`` between harness problem ``p`` and Kane tree ``kt``."""
    names, states = random_states(spec, n_states, np.random.default_rng(spec.seed))
    return max(rel(accelerations(p, names, s), kane_accelerations(kt, names, s)) for s in states)


def check_agreement(spec, n_states=N_STATES) -> dict:
    """(a): Nielsen, Lagrange and Kane agree to ACCEL_TOL; returns the three differences."""
    pn, pl, kt = problem(spec), problem(spec, "lagrange"), kane(spec)
    names, states = random_states(spec, n_states, np.random.default_rng(spec.seed))
    d = {"nielsen-kane": 0.0, "lagrange-kane": 0.0, "nielsen-lagrange": 0.0}
    for s in states:
        an, al, ak = accelerations(pn, names, s), accelerations(pl, names, s), kane_accelerations(kt, names, s)
        assert np.all(np.isfinite(ak)), f"{spec}: Kane's q'' is not finite at t = {s[0]:.3g}"
        d["nielsen-kane"] = max(d["nielsen-kane"], rel(an, ak))
        d["lagrange-kane"] = max(d["lagrange-kane"], rel(al, ak))
        d["nielsen-lagrange"] = max(d["nielsen-lagrange"], rel(an, al))
    bad = {k: v for k, v in d.items() if not v < ACCEL_TOL}
    assert not bad, f"{spec}: q'' differ by {bad} (relative, > {ACCEL_TOL:g})"
    return d


def check_delta_E(spec):
    r = run(CASE, REFERENCE_SOLVER, params=spec.params())
    assert r.finished, f"{spec}: {r.summary_line()}"    # ok, or stopped near an Euler singularity
    assert r.delta_E <= DELTA_E_BOUND, f"{spec}: delta_E = {r.delta_E:.3e} > {DELTA_E_BOUND:g}"
    return r


# ---------------------------------------------------------------------------------------------
# the generator
def law_value(ls, t):
    """A law's value at the times ``t`` from its documented formula (cases/random_tree.LawSpec):
    ``x0``, ``x0 + rate t`` or ``x0 + amp (sin(omega t + phase) - sin(phase))``."""
    t = np.asarray(t, float)
    if ls.kind == "constant":
        return np.full_like(t, ls.x0)
    if ls.kind == "linear":
        return ls.x0 + ls.rate * t
    assert ls.kind == "smooth", ls.kind
    return ls.x0 + ls.amp * (np.sin(ls.omega * t + ls.phase) - math.sin(ls.phase))


def tensor_min_eigenvalue(b, ts) -> float:
    """The smallest eigenvalue [kg m^2] of body ``b``'s inertia tensor over the times ``ts``."""
    e = dict(zip(INERTIA_ENTRIES, (law_value(ls, ts) for ls in b.inertia)))
    I = np.stack([np.stack([e["xx"], e["xy"], e["xz"]], -1), np.stack([e["xy"], e["yy"], e["yz"]], -1),
                  np.stack([e["xz"], e["yz"], e["zz"]], -1)], -2)
    return float(np.min(np.linalg.eigvalsh(I)[:, 0]))


def test_reproducible_from_seed():
    a, b = random_spec(123, 3), random_spec(123, 3)
    assert repr(a) == repr(b) and a.bodies == b.bodies
    assert "seed=123" in repr(a) and "--set seed=123 --set n_bodies=3" in repr(a)
    assert random_spec(124, 3).bodies != a.bodies
    # mixed and pads=none change nothing else
    assert [dataclasses.replace(x, mass_flow="paper") for x in random_spec(123, 3, "mixed").bodies] == a.bodies
    assert [dataclasses.replace(x, pads=[]) for x in a.bodies] == random_spec(123, 3, pads="none").bodies


def test_masses_positive_and_tensors_positive_definite():
    """On ``[0, 2 T_DESIGN]`` (the case's largest t_end) every mass and every tensor's smallest
    eigenvalue stay above 40 % of their start value; the drawn trees cover the joint kinds."""
    ts = np.linspace(0.0, 2 * T_DESIGN, 81)
    kinds, n_tensors = set(), 0
    for seed in range(40):
        spec = random_spec(seed, 1 + seed % MAX_BODIES)
        for b in spec.bodies:
            kinds.add((b.joint, b.free))
            assert np.min(law_value(b.mass, ts)) > 0.4 * b.mass.x0, (spec, b.name)
            assert b.motion is None or b.motion.kind == "smooth"
            if b.inertia is not None:
                n_tensors += 1
                lam0 = tensor_min_eigenvalue(b, [0.0])
                assert tensor_min_eigenvalue(b, ts) > 0.4 * lam0 > 0, (spec, b.name)
    assert {k for k, _ in kinds} == set(JOINTS) and ("revolute", False) in kinds and ("prismatic", False) in kinds
    assert n_tensors > 50


def test_twin_an_indefinite_tensor_is_found():
    b = random_spec(6, 3).bodies[0]
    assert tensor_min_eigenvalue(b, [0.0, 1.0]) > 0
    d = b.inertia[0].x0
    bad = dataclasses.replace(b, inertia=(*b.inertia[:3], LawSpec("smooth", 0.0, amp=2 * d, omega=2.0),
                                          *b.inertia[4:]))
    assert tensor_min_eigenvalue(bad, np.linspace(0, 2 * T_DESIGN, 81)) < 0


def test_case_params():
    assert CASE.resolve({"n_bodies": MAX_BODIES})["n_bodies"] == MAX_BODIES
    for bad in ({"n_bodies": MAX_BODIES + 1}, {"t_end": 3 * T_DESIGN}, {"seed": -1}):
        with pytest.raises(InputError, match=next(iter(bad))):
            CASE.resolve(bad)
    spec = FAST_TREES[2]
    assert CASE.spec(CASE.resolve(spec.params())).bodies == spec.bodies


def test_fast_trees_cover_the_class():
    """What the explicit trees span: every joint kind, a prescribed revolute and a prescribed
    slide, both mass-flow laws in one tree, varying masses and tensor entries (products of inertia
    too), a moving mass centre, pads with gated dampers, applied forces and torques."""
    bodies = [b for s in FAST_TREES for b in s.bodies]
    assert {b.joint for b in bodies} == set(JOINTS)
    assert {(b.joint, b.free) for b in bodies} >= {("revolute", False), ("prismatic", False)}
    assert any(s.mass_flows == {"paper", "comoving"} for s in FAST_TREES)
    assert {s.options.get("mass_flow", "paper") for s in FAST_TREES} == {"paper", "comoving", "mixed"}
    assert any(b.mass.kind != "constant" for b in bodies)
    tensors = [b.inertia for b in bodies if b.inertia is not None]
    assert any(ls.kind != "constant" for t in tensors for ls in t[:3])
    assert any(ls.kind != "constant" for t in tensors for ls in t[3:])
    assert all(any(ls.x0 != 0 for ls in t[3:]) for t in tensors)
    assert any(b.offset_motion is not None for b in bodies)
    assert any(p.damping for b in bodies for p in b.pads)
    assert any(b.force for b in bodies) and any(b.torque for b in bodies)
    assert any(b.spring for b in bodies) and any(b.damper for b in bodies)


def test_kane_forms_the_paper_law():
    """sympy's KanesMethod with m(t), I(t) forms d(m v)/dt and d(I w)/dt|_B + w x I w."""
    assert check_kane_forms_paper_law() < 1e-12


def test_twin_kane_law_check_rejects_the_comoving_expectation():
    assert check_kane_forms_paper_law(expect="comoving") > 1e-3


# ---------------------------------------------------------------------------------------------
# (a) Nielsen = Lagrange = Kane
@pytest.mark.parametrize("spec", FAST_TREES, ids=_id)
def test_nielsen_lagrange_kane_agree(spec):
    check_agreement(spec)


@settings(max_examples=FAST_EXAMPLES)
@given(spec=spatial_tree_specs(max_bodies=2))
def test_nielsen_lagrange_kane_agree_drawn(spec):
    check_agreement(spec)


@pytest.mark.slow
@settings(settings.get_profile("spatial-tree-slow"))
@example(spec=random_spec(4, MAX_BODIES, "mixed"))
@given(spec=spatial_tree_specs(max_bodies=SLOW_KANE_BODIES))
def test_nielsen_lagrange_kane_agree_slow(spec):
    check_agreement(spec)


# ---------------------------------------------------------------------------------------------
# (b) twins: the comparison rejects wrong rotational terms, wrong tensors, the wrong mass-flow law
@pytest.mark.parametrize("error", nielsen.SPATIAL_ERRORS)
@pytest.mark.parametrize("spec", FAST_TREES[::2], ids=_id)
def test_twin_seeded_spatial_error_differs_from_kane(spec, error):
    d = worst_difference(problem(spec, spatial_error=error), kane(spec), spec)
    assert d > TWIN_MIN, f"{spec}: {error}: q'' moved by only {d:.3e}"


@pytest.mark.parametrize("frame", ["ground", "transposed"])
@pytest.mark.parametrize("spec", FAST_TREES[::2], ids=_id)
def test_twin_inertia_in_the_wrong_axes_differs_from_kane(spec, frame):
    d = worst_difference(problem(spec, inertia_frame=frame), kane(spec), spec)
    assert d > TWIN_MIN, f"{spec}: inertia_frame={frame}: q'' moved by only {d:.3e}"


def test_twin_the_other_mass_flow_law_differs_from_kane():
    paper, comoving = FAST_TREES[0], FAST_TREES[1]
    assert paper.seed == comoving.seed and paper.n_bodies == comoving.n_bodies
    for p_spec, k_spec in ((paper, comoving), (comoving, paper)):
        d = worst_difference(problem(p_spec), kane(k_spec), p_spec)
        assert d > TWIN_MIN, f"{p_spec} against Kane's {k_spec}: q'' moved by only {d:.3e}"


# ---------------------------------------------------------------------------------------------
# (c) tight runs keep delta_E small; a power-doing seeded error does not
@pytest.mark.parametrize("spec, switches", RUN_TREES, ids=[_id(s) for s, _ in RUN_TREES])
def test_tight_run_delta_E(spec, switches):
    r = check_delta_E(spec)
    assert bool(r.events) == switches, f"{spec}: {len(r.events)} contact switches"


def _seeded_setup(spec, error):
    """The case's setup with Nielsen's ``error`` in ``M q'' = r`` and the checking-function rates
    of the correct equations (a wrong generated EOM judged by a correct oracle)."""
    su = CASE.setup(spec.params())
    clean = su.problem
    wrong = derive(build_model(spec), spatial_error=error)
    fields = {f.name: getattr(clean.eq, f.name) for f in dataclasses.fields(nielsen.Equations)}
    eq = nielsen.Equations(**{**fields, "M": wrong.M, "r": wrong.r})
    return dataclasses.replace(su, problem=compile_equations(clean.model, eq, share=clean))


def test_twin_tight_run_with_dropped_gyroscopic_torque():
    """Dropping ``w x I w`` does no power through the free coordinates (``q'^T e = w . (w x I w) =
    0`` when ``w`` is spanned by ``q'``); it does through a prescribed rotation (``w`` has a part
    ``p'`` that no ``q'`` carries): seed 6's body b2, a rigid body, turns on a prescribed revolute
    joint."""
    spec = FAST_TREES[0]
    b2 = spec.bodies[2]
    assert not b2.free and b2.joint == "revolute" and b2.inertia is not None
    r = run(CASE, REFERENCE_SOLVER, setup=_seeded_setup(spec, "drop_gyroscopic"))
    assert not r.delta_E <= TWIN_FACTOR * DELTA_E_BOUND, f"{spec}: drop_gyroscopic: delta_E = {r.delta_E:.3e}"


@pytest.mark.slow
@settings(settings.get_profile("spatial-tree-slow"))
@given(spec=spatial_tree_specs(max_bodies=MAX_BODIES))
def test_tight_run_delta_E_slow(spec):
    check_delta_E(spec)


# ---------------------------------------------------------------------------------------------
# (d) the harness's trajectory is Kane's
def _pad_free(spec):
    return random_spec(spec.seed, spec.n_bodies, spec.options.get("mass_flow", "paper"), pads="none")


def trajectory_difference(h_spec, k_spec, t_end=T_DESIGN, dt=0.01):
    """Largest ``|q_h - q_k|`` and ``|q'_h - q'_k|`` on a ``dt`` grid between the tight harness run of
    the pad-free copy of ``h_spec`` and Kane's equations of ``k_spec`` with every pad open."""
    r = run(CASE, REFERENCE_SOLVER, params={**_pad_free(h_spec).params(), "t_end": t_end}, output_dt=dt)
    assert r.status == "ok" and not r.events, r.summary_line()
    kt = kane(k_spec)
    q, qd = trajectory(kt, r.t, rtol=1e-12, atol=1e-12)
    idx = [r.names.index(nm) for nm in kt.names]
    return float(np.max(np.abs(r.q[:, idx] - q))), float(np.max(np.abs(r.qd[:, idx] - qd))), r


@pytest.mark.parametrize("spec", TRAJ_TREES, ids=_id)
def test_trajectory_matches_kane(spec):
    dq, dqd, r = trajectory_difference(spec, spec)
    assert dq <= TRAJ_TOL and dqd <= TRAJ_TOL, f"{spec}: |dq| = {dq:.3e}, |dq'| = {dqd:.3e} over {r.t[-1]:g} s"


def test_twin_trajectory_of_the_other_mass_flow_law_differs():
    dq, dqd, _ = trajectory_difference(TRAJ_TREES[1], TRAJ_TREES[0])
    assert max(dq, dqd) > TWIN_FACTOR * TRAJ_TOL, f"comoving run against paper Kane: {dq:.3e}, {dqd:.3e}"
