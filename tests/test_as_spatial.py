"""Every planar case rewritten as a spatial model (:func:`harness.spatial.as_spatial`) has the same
equations: ``M`` and ``r`` (and the checking-function rates ``Z_T'``, ``Z'``) at random states to
1e-12 relative, and a fixed-step RK4 run of the spatial copy reproduces the planar run's samples
(coordinates, velocities, ``E`` and ``C``, contact events) to 1e-12 relative, i.e. to round-off.

The cases are the registry's (:func:`harness.case.case_names`; a spatial one is skipped), the
unregistered chain, and :class:`spatial_models.PlanarForced` (a point force and a torque, which no
built-in case has), each at its defaults and at the variants listed in :data:`VARIANTS` (those a
case declares).  The seeded twins show the comparisons resolve far less than 1e-9: a spatial copy
whose mass centres' ``y`` is stretched by ``1 + 1e-9``, whose rotations turn about ``-x`` (the
torques' work reversed) or whose point forces' components are misplaced fails them.

Both problems are compiled to plain Python and integrated by the interpreted fixed-step driver
(``backend="python"``): no JIT, each case takes well under a second.
"""
from __future__ import annotations

import copy
from dataclasses import replace

import numpy as np
import pytest

from harness.case import case_names, get_case
from harness.problem import compile_model
from harness.simulate import run
from harness.spatial import as_spatial, rot_x
from cases.chain import ChainOnCart
from spatial_models import PlanarForced

#: relative agreement demanded of the planar and spatial equations and runs (round-off is ~1e-15
#: on the equations and ~1e-13 on a few hundred RK4 steps)
TOL = 1e-12
#: random states per case, RK4 steps per run
N_STATES, N_STEPS = 12, 300

CHAIN = ChainOnCart()
FORCED = PlanarForced()

#: parameter variants beyond the defaults that change the equations (kept when the case declares
#: every key); random trees: seeds, both mass-flow laws, a floating base on pads
VARIANTS = {
    "crane": [{"mass_flow": "comoving"}, {"load": "constant"}],
    "excavator": [{"example": "B"}, {"example": "B", "discharge": "comoving"},
                  {"example": "B", "discharge": "ejection", "exit_velocity": 2.0}],
    "rocket": [{"flow": "paper"}, {"flow": "comoving"}],
    "random-tree": [{"seed": 1}, {"seed": 2}, {"seed": 5, "base": "yes"},
                    {"seed": 7, "mass_flow": "comoving"}, {"seed": 8, "mass_flow": "mixed", "base": "yes"}],
    "chain": [{"links": 2, "m_link": 2.0}],
}
SLOW_VARIANTS = {
    "random-tree": [{"seed": s, "mass_flow": f} for s in range(10, 40)
                    for f in ("paper", "comoving", "mixed")][::2],
    "chain": [{"links": 8}],
}


def _variants(table):
    out = []
    for spec in [*case_names(), CHAIN, FORCED]:
        case = get_case(spec)
        extra = table.get(case.name, [])
        declared = [v for v in extra if all(k in case.params for k in v)]
        for params in ([{}] if table is VARIANTS else []) + declared:
            label = f"{case.name}[{','.join(f'{k}={v}' for k, v in params.items()) or 'defaults'}]"
            out.append(pytest.param(spec, params, id=label))
    return out


def _pair(spec, params):
    """``(case, planar setup, spatial problem)``; a spatial case is skipped."""
    case = get_case(spec)
    if case.build_model(case.resolve(params)).dimension != 2:
        pytest.skip(f"{case.name} is spatial")
    setup = case.setup(params)
    planar = setup.problem
    return case, setup, compile_model(as_spatial(planar.model))


def _states(problem, q0, t_end, rng, k=N_STATES):
    """``k`` random ``(t, q, q', J)``: q = q0 + N(0, 0.3), q' ~ N(0, 1), t in [0, t_end], J in {0, 1}."""
    n = problem.n
    return [(float(rng.uniform(0.0, t_end)), np.asarray(q0) + rng.normal(0.0, 0.3, n),
             rng.normal(0.0, 1.0, n), [float(rng.integers(0, 2)) for _ in problem.contact_names])
            for _ in range(k)]


def equation_mismatch(pa, pb, states) -> dict:
    """Largest relative differences of ``M``, ``r`` and of ``(Z_T', Z')`` (at ``q'' = M^-1 r``,
    relative to ``max|Z'| + |q'| |r|``) between problems ``pa`` (reference) and ``pb`` over
    ``states``."""
    out = {"M": 0.0, "r": 0.0, "rates": 0.0}
    for t, q, v, J in states:
        la, lb = pa.law_values(t), pb.law_values(t)
        assert np.array_equal(la, lb), "the copy's laws differ"
        Ma, ra = pa.mass_matrix_and_rhs(t, q, v, la, J)
        Mb, rb = pb.mass_matrix_and_rhs(t, q, v, lb, J)
        out["M"] = max(out["M"], float(np.max(np.abs(Ma - Mb)) / np.max(np.abs(Ma))))
        out["r"] = max(out["r"], float(np.max(np.abs(ra - rb)) / max(np.max(np.abs(ra)), 1e-300)))
        a = np.linalg.solve(Ma, ra)
        za, zb = np.array(pa.rates(t, q, v, a, la, J)), np.array(pb.rates(t, q, v, a, lb, J))
        # a power scale: the rates are sums that cancel, so not their own size but |q'| |r| [W]
        power = float(np.max(np.abs(za)) + np.linalg.norm(v) * np.linalg.norm(ra))
        out["rates"] = max(out["rates"], float(np.max(np.abs(za - zb)) / max(power, 1e-300)))
    return out


def run_mismatch(case, setup, spatial, n_steps=N_STEPS) -> dict:
    """RK4 at the case's step for ``n_steps`` steps, planar and spatial: the largest difference of
    each coordinate's and velocity's samples relative to that column's largest value, of ``E`` and
    ``C`` relative to the run's energy scale, and whether the contact events agree."""
    h = float(case.h)
    t_end = n_steps * h
    a = run(case, "rk4", h=h, t_end=t_end, setup=replace(setup, t_end=t_end), backend="python")
    b = run(case, "rk4", h=h, t_end=t_end, setup=replace(setup, problem=spatial, t_end=t_end),
            backend="python")
    assert a.status == b.status and a.t.shape == b.t.shape

    def rel(x, y):
        scale = np.maximum(np.max(np.abs(x), axis=0), 1e-300)
        return float(np.max(np.max(np.abs(x - y), axis=0) / scale))
    scale = a.max_scale
    return {"q": rel(a.q, b.q), "qd": rel(a.qd, b.qd),
            "E": float(np.max(np.abs(a.columns["E"] - b.columns["E"])) / scale),
            "C": float(np.max(np.abs(a.C - b.C)) / scale),
            "events": [(e["kind"], e["contact"]) for e in a.events]
            == [(e["kind"], e["contact"]) for e in b.events]
            and np.allclose([e["t"] for e in a.events], [e["t"] for e in b.events], rtol=0, atol=1e-12),
            "n_events": len(a.events), "status": a.status}


def _check(spec, params, runs=True):
    case, setup, spatial = _pair(spec, params)
    rng = np.random.default_rng(20261221)
    eqs = equation_mismatch(setup.problem, spatial, _states(setup.problem, setup.q0, setup.t_end, rng))
    assert max(eqs.values()) <= TOL, eqs
    if runs:
        rk = run_mismatch(case, setup, spatial)
        assert rk["events"], rk
        assert max(rk["q"], rk["qd"], rk["E"], rk["C"]) <= TOL, rk


@pytest.mark.parametrize("spec,params", _variants(VARIANTS))
def test_spatial_copy_has_the_planar_equations_and_run(spec, params):
    _check(spec, params)


@pytest.mark.slow
@pytest.mark.parametrize("spec,params", _variants(SLOW_VARIANTS))
def test_spatial_copy_has_the_planar_equations_and_run_more_variants(spec, params):
    _check(spec, params)


def test_the_registry_lists_the_planar_cases_this_file_names():
    """The cases the brief names are all covered: a renamed case would otherwise drop silently."""
    names = set(case_names())
    assert {"pendulum", "oscillator", "crane", "excavator", "random-tree"} <= names


# -- seeded twins: wrong spatial copies fail the same comparisons ---------------------------------
EPS = 1e-9


def stretched(model, eps=EPS):
    """``as_spatial(model)`` with every mass centre's ``y`` scaled by ``1 + eps``."""
    m = as_spatial(model)
    m.bodies = [replace(b, position=(b.position[0], (1 + eps) * b.position[1], b.position[2]))
                for b in m.bodies]
    return m


def turned_about_minus_x(model):
    """``as_spatial(model)`` with each body turned by ``rot_x(-angle)``: the same ``T`` (an
    isotropic inertia), the torques' generalized forces reversed."""
    m = as_spatial(model)
    m.bodies = [replace(s, rotation=rot_x(-p.angle)) for s, p in zip(m.bodies, model.bodies)]
    return m


def misplaced_forces(model):
    """``as_spatial(model)`` with each point force lifted as ``(F_y, F_z, 0)`` instead of
    ``(0, F_y, F_z)``."""
    m = as_spatial(model)
    m.point_forces = [replace(s, force=(*p.force, 0)) for s, p in zip(m.point_forces, model.point_forces)]
    return m


TWIN_SPECS = ["pendulum", "oscillator", CHAIN, "crane", "excavator", "random-tree"]


@pytest.mark.parametrize("spec", TWIN_SPECS)
def test_a_stretched_copy_fails_both_comparisons(spec):
    case = get_case(spec)
    setup = case.setup({})
    wrong = compile_model(stretched(setup.problem.model))
    rng = np.random.default_rng(20261221)
    eqs = equation_mismatch(setup.problem, wrong, _states(setup.problem, setup.q0, setup.t_end, rng))
    assert eqs["M"] > 100 * TOL, eqs
    rk = run_mismatch(case, setup, wrong)
    assert max(rk["q"], rk["qd"]) > 100 * TOL, rk


@pytest.mark.parametrize("make,what", [(turned_about_minus_x, "torque"), (misplaced_forces, "force")])
def test_a_wrong_lift_of_torques_or_point_forces_fails(make, what):
    setup = FORCED.setup({})
    wrong = compile_model(make(setup.problem.model))
    rng = np.random.default_rng(20261221)
    eqs = equation_mismatch(setup.problem, wrong, _states(setup.problem, setup.q0, setup.t_end, rng))
    assert eqs["M"] <= TOL, eqs  # the kinetic energy is right ...
    assert eqs["r"] > 1e-3, eqs  # ... the generalized force of the wrong lift is not
    rk = run_mismatch(FORCED, setup, wrong)
    assert max(rk["q"], rk["qd"]) > 1e-3, rk


def test_copy_is_a_copy():
    """``as_spatial`` leaves the planar model as it was (its bodies and forces still planar)."""
    setup = FORCED.setup({})
    model = setup.problem.model
    before = copy.deepcopy([(b.position, b.angle, b.inertia) for b in model.bodies])
    as_spatial(model)
    assert model.dimension == 2
    assert [(b.position, b.angle, b.inertia) for b in model.bodies] == before
    assert all(len(p.point) == 2 for p in model.point_forces)
