"""Mutation tests of the oracle on spatial models: coding errors of 3D rotation.

The claim under test (method.md, docs/mutations.md): ``C' = q'^T e`` along the mutated motion, so
``C`` flags a spatial error exactly where it does power.  The gyroscopic errors (``drop_gyroscopic``,
``rate_ground_axes``: ``e_i = +-om_i . (w x I w)``) do the power ``-+w_drive . (w x I w)``, zero on a
model whose rotations depend on ``q`` only and non-zero where a rotation is prescribed; the wrong
inertia frame (``inertia_ground_axes``) and the transposed rotation (``transposed_rotation_3d``)
change ``T`` itself and do power on every model.  The second formulation (Lagrange's form of the
correct model) catches all of them.  Fast: the spatial catalogue on three models
(``tests/spatial_mutation_models.py``); slow: both catalogues on five models, the measured table of
docs/mutations.md.
"""
from __future__ import annotations

import numpy as np
import pandas as pd
import pytest
import sympy as sp

from harness import mutation as mu
from harness import nielsen
from harness.spatial import vee
from spatial_mutation_models import DoublePendulum, FixedPointBody, TurretArm

#: the models of the fast test, and the spatial mutations the theory says do no power on each
MODELS = {
    "fixed-point": (FixedPointBody, {}),
    "turret-prescribed": (TurretArm, {}),
    "turret-free": (TurretArm, {"slew": "free"}),
}
POWER_FREE = {
    "fixed-point": {"drop_gyroscopic", "rate_ground_axes"},      # scleronomic
    "turret-prescribed": set(),                                  # psi(t) prescribed
    "turret-free": {"drop_gyroscopic", "rate_ground_axes"},      # forced by a torque, scleronomic
}
SPATIAL = list(mu.SPATIAL_CATALOGUE)


@pytest.fixture(scope="module")
def matrix():
    rows = []
    for key, (cls, params) in MODELS.items():
        for row in mu.case_trial(cls(), params, mutations=SPATIAL):
            rows.append({**row, "key": key})
    df = pd.DataFrame(rows)
    mat = mu.case_matrix(df.drop(columns="key"))
    mat["key"] = df["key"].values
    return mat.set_index(["key", "mutation"])


def test_theory_predicts_the_power_free_errors():
    """:func:`harness.mutation.power_free_on` (a prescribed rotation or not) agrees with the table
    above, which says where the gyroscopic torque does power."""
    for key, (cls, params) in MODELS.items():
        cs = cls()
        model = cs.build_model(cs.resolve(params))
        assert {n for n in SPATIAL if mu.power_free_on(n, model)} == POWER_FREE[key], key
        assert mu.driven_rotation(model) == (key == "turret-prescribed"), key


def test_clean_models_pass_both_oracles(matrix):
    for key in MODELS:
        clean = matrix.loc[(key, "clean")]
        assert clean.status == "ok" and clean.delta_E < 1e-9, (key, clean.delta_E)
        assert clean.second_form_diff < mu.SECOND_FORM_TOL, (key, clean.second_form_diff)


def test_every_spatial_mutation_changes_every_model(matrix):
    for key in MODELS:
        for name in SPATIAL:
            row = matrix.loc[(key, name)]
            assert row.applicable and row.eq_change > 1e3 * mu.INERT_TOL, (key, name, row.status)
            assert row.status == "ok", (key, name, row.status)  # every mutated run reached t_end


@pytest.mark.parametrize("key,name", [(k, n) for k in MODELS for n in SPATIAL
                                      if n not in POWER_FREE[k]])
def test_power_doing_spatial_error_caught_by_C(matrix, key, name):
    """Where the error does power (``q'^T e`` of the order of ``|q'| |e|``), ``delta_E`` is far
    above the threshold (THRESHOLD_FACTOR x the clean run's)."""
    clean = matrix.loc[(key, "clean")].delta_E
    row = matrix.loc[(key, name)]
    assert row.power > 1e-3, (key, name, row.power)
    assert row.delta_E > 1e3 * mu.THRESHOLD_FACTOR * clean, (key, name, row.delta_E, clean)
    assert row.second_form_diff > mu.SECOND_FORM_TOL, (key, name, row.second_form_diff)


@pytest.mark.parametrize("key,name", [(k, n) for k in MODELS for n in sorted(POWER_FREE[k])])
def test_power_free_spatial_error_invisible_to_C_caught_by_second_formulation(matrix, key, name):
    """The seeded-failure twin of the C checks: the same error that C flags on the turret with a
    prescribed slew leaves C at the integration error here, where it does no power."""
    clean = matrix.loc[(key, "clean")].delta_E
    row = matrix.loc[(key, name)]
    assert row.power < 1e-10, (key, name, row.power)
    assert row.delta_E < mu.THRESHOLD_FACTOR * clean, (key, name, row.delta_E, clean)
    assert row.second_form_diff > 1e3 * mu.SECOND_FORM_TOL, (key, name, row.second_form_diff)


# -- the theory behind the table, checked numerically ------------------------------------------------
def _problem(cls, params=None):
    cs = cls()
    su = cs.setup(params or {})
    states = mu.random_states(su.problem, su.q0, su.t_end, 6, np.random.default_rng(7))
    return su.problem, states


def _mutated(p, name):
    return mu.compile_equations(p.model, mu.mutate_equations(p.eq, p.model, name), share=p)


def _residual_power(p, pm, t, y, lv, J):
    """``q'^T M (q''_mutated - q''_clean)``: ``C'`` along the mutated motion [W]."""
    n = p.n
    a0, a1 = (np.asarray(x.accel(t, y, lv, J)[0]) for x in (p, pm))
    M, _ = p.mass_matrix_and_rhs(t, y[:n], y[n:], lv, J)
    return float(np.asarray(y[n:]) @ (np.asarray(M) @ (a1 - a0)))


def _drive_power(model):
    """``(q, q', laws, law rates, t) -> sum_k w_drive_k . (w_k x I_k w_k)`` [W], built with sympy's
    own ``diff`` from each body's ``R``: ``w = vee(R^T R')``, ``w_drive`` = ``w`` at ``q' = 0``."""
    S = nielsen.make_symbols(model)
    total = sp.S.Zero
    for b in model.bodies:
        if b.is_particle:
            continue
        R = sp.Matrix(b.rotation)
        Rd = sp.diff(R, S.t) + sum((sp.diff(R, x) * xd for x, xd in zip(S.q + S.law, S.qd + S.law_d)),
                                   sp.zeros(3, 3))
        w = sp.Matrix(vee(R.T * Rd))
        w_drive = w.subs({v: 0 for v in S.qd})
        total += w_drive.dot(w.cross(sp.Matrix(b.inertia) * w))
    return sp.lambdify([S.q, S.qd, S.law, S.law_d, S.t], total, "math")


@pytest.mark.parametrize("cls,params", [(TurretArm, {}), (TurretArm, {"slew": "free"}),
                                        (FixedPointBody, {})])
def test_gyroscopic_error_power_is_the_drive_power(cls, params):
    """``C' = q'^T e = -w_drive . (w x I w)`` for ``drop_gyroscopic`` and ``+w_drive . (w x I w)`` for
    ``rate_ground_axes`` (the gyroscopic torque counted twice), summed over the bodies, at random
    states: the measured power of the error against the formula built independently from ``R``.
    On the scleronomic models both sides vanish; on the prescribed slew they do not (the twin)."""
    p, states = _problem(cls, params)
    drive = _drive_power(p.model)
    nl = len(p.model.laws)
    worst, largest = 0.0, 0.0
    for name, sign in (("drop_gyroscopic", -1.0), ("rate_ground_axes", 1.0)):
        pm = _mutated(p, name)
        for t, y, lv, J in states:
            n = p.n
            expected = sign * drive(list(y[:n]), list(y[n:]), lv[:nl], lv[nl:2 * nl], t)
            measured = _residual_power(p, pm, t, y, lv, J)
            worst = max(worst, abs(measured - expected))
            largest = max(largest, abs(expected))
    assert worst < 1e-9 * max(largest, 1.0), (worst, largest)
    if mu.driven_rotation(p.model):
        assert largest > 1e-3, largest  # the prescribed slew: the error does power [W]
    else:
        assert largest < 1e-12, largest


def test_gyroscopic_errors_are_mirror_images():
    """``drop_gyroscopic`` removes ``w x I w`` and ``rate_ground_axes`` adds it once more: with
    ``M`` unchanged, ``q''_drop + q''_rate = 2 q''_clean`` at random states; the twin: each alone is
    far from the clean ``q''``."""
    p, states = _problem(TurretArm)
    drop, rate = _mutated(p, "drop_gyroscopic"), _mutated(p, "rate_ground_axes")
    for t, y, lv, J in states:
        a0, a1, a2 = (np.asarray(x.accel(t, y, lv, J)[0]) for x in (p, drop, rate))
        scale = float(np.max(np.abs(a0)))
        assert np.max(np.abs(a1 + a2 - 2 * a0)) < 1e-9 * scale
    assert mu.accel_difference(drop, p, states) > 1e-4


def test_transposed_rotation_is_ground_axes_inertia_unless_a_torque_acts():
    """``vee((R^T)^T (R^T)') = -R w_B``: a transposed rotation gives the rotational energy
    ``1/2 w_G^T I w_G`` of the ground-axes inertia ``R^T I R``, two different wrong models with the
    same ``T``.  Their equations agree on the fixed-point body (no torque); on the turret arm the
    luff damper is a torque, taken to body axes by ``R`` instead of ``R^T``, and they differ (the
    twin).  The q-dependent inertia ``R^T I R`` also checks the generator: the wrong model's
    Nielsen and Lagrange forms agree."""
    p, states = _problem(FixedPointBody)
    a, b = _mutated(p, "inertia_ground_axes"), _mutated(p, "transposed_rotation_3d")
    assert mu.accel_difference(a, b, states) < 1e-9
    assert mu.accel_difference(a, p, states) > 1e-3  # both far from the correct equations
    wrong = mu.inertia_in_ground_axes(p.model)
    assert any(sp.sympify(e).free_symbols & set(p.model.q) for e in wrong.bodies[0].inertia)
    nielsen_form = mu.compile_equations(wrong, nielsen.derive(wrong))
    lagrange_form = mu.compile_equations(wrong, nielsen.derive(wrong, form="lagrange"))
    assert mu.accel_difference(nielsen_form, lagrange_form, states) < 1e-12
    pt, states_t = _problem(TurretArm)
    at, bt = _mutated(pt, "inertia_ground_axes"), _mutated(pt, "transposed_rotation_3d")
    assert mu.accel_difference(at, bt, states_t) > 1e-3


# -- where the spatial errors have nothing to act on ---------------------------------------------------
def test_planar_model_skips_spatial_mutations():
    """A planar model: every spatial mutation's row says ``not applicable`` (no flag, no run), and
    seeding one by hand is refused with the reason; a planar mutation on the same model acts."""
    rows = pd.DataFrame(mu.case_trial(DoublePendulum(), {}, mutations=SPATIAL + ["skew"]))
    mat = mu.case_matrix(rows).set_index("mutation")
    for name in SPATIAL:
        row = mat.loc[name]
        assert row.status.startswith("not applicable: planar model"), (name, row.status)
        assert not row.applicable and not row.C_flag and not row.second_flag
    assert mat.loc["skew"].applicable and mat.loc["skew"].second_flag  # the twin
    with pytest.raises(mu.NotApplicable, match="planar model"):
        mu.seeded_setup(DoublePendulum(), "drop_gyroscopic")
    p = DoublePendulum().setup({}).problem
    with pytest.raises(mu.NotApplicable, match="planar model"):
        mu.mutate_equations(p.eq, p.model, "transposed_rotation_3d")


def test_spatial_mutations_inert_on_planar_motion_written_spatially():
    """``as_spatial`` of the planar double pendulum: isotropic inertia ``j 1`` and rotations about
    ``x`` make ``w x (j w) = 0``, ``R^T (j 1) R = j 1`` and ``|R w_B| = |w_B|``: all four spatial
    errors leave the equations as they are (rows ``inert``); the same errors change the
    fixed-point body's (:func:`test_every_spatial_mutation_changes_every_model`)."""
    rows = pd.DataFrame(mu.case_trial(DoublePendulum(), {"dimension": "spatial"}, mutations=SPATIAL))
    rows = rows.set_index("mutation")
    for name in SPATIAL:
        assert rows.loc[name].status == "inert" and rows.loc[name].eq_change <= mu.INERT_TOL, name


def test_seeded_setup_runs_a_spatial_mutation():
    from harness.simulate import run

    clean = run(TurretArm(), mu.SOLVER)
    r = run(TurretArm(), mu.SOLVER, setup=mu.seeded_setup(TurretArm(), "drop_gyroscopic"))
    assert r.delta_E > 1e4 * clean.delta_E, (r.delta_E, clean.delta_E)


def test_case_specs_and_unknown_names():
    assert mu.parse_case_spec("tests/m.py:TurretArm:slew=free:t_end=1") == (
        "tests/m.py:TurretArm", {"slew": "free", "t_end": "1"})
    assert mu.parse_case_spec("random-tree:seed=3") == ("random-tree", {"seed": "3"})
    assert mu.parse_case_spec("pendulum") == ("pendulum", {})
    assert mu.case_label(TurretArm(), {"slew": "free"}) == "spatial-turret-arm:slew=free"
    assert not set(mu.SPATIAL_CATALOGUE) & set(mu.CATALOGUE)  # the planar matrix is unchanged
    p = FixedPointBody().setup({}).problem
    with pytest.raises(ValueError, match="unknown mutation 'no_such'.*drop_gyroscopic"):
        mu.mutate_equations(p.eq, p.model, "no_such")


# -- the measurement of docs/mutations.md -------------------------------------------------------------
#: the models of the measured table (docs/detection_matrix_spatial.csv)
MEASURED = [(FixedPointBody, {}), (FixedPointBody, {"inertia": "varying"}), (TurretArm, {}),
            (TurretArm, {"slew": "free"}), (DoublePendulum, {"dimension": "spatial"})]


@pytest.mark.slow
def test_spatial_detection_matrix(tmp_path):
    """Both catalogues on five models: on every applicable row the second formulation flags the
    error, and C flags it exactly when the theory says it does power (global threshold of
    :func:`harness.mutation.case_matrix`: THRESHOLD_FACTOR x the largest clean delta_E)."""
    rows = []
    for cls, params in MEASURED:
        rows += mu.case_trial(cls(), params)
    mat = mu.case_matrix(pd.DataFrame(rows))
    mat.to_csv(tmp_path / "detection_matrix_spatial.csv", index=False)
    clean = mat[mat.mutation == "clean"]
    assert not clean.C_flag.any() and not clean.second_flag.any()
    acting = mat[(mat.mutation != "clean") & mat.applicable]
    assert len(acting) >= 40
    assert acting.second_flag.all(), acting[~acting.second_flag][["model", "mutation"]]
    wrong = acting[acting.C_flag == acting.power_free]
    assert wrong.empty, wrong[["model", "mutation", "delta_E", "power_free"]]
    spatial = acting[acting.mutation.isin(SPATIAL)]
    assert spatial.power_free.any() and (~spatial.power_free).any()
