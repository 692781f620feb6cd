"""Mutation tests: the oracle catches realistic coding errors in the equations of motion.

The claim under test (method.md): ``C(t)`` flags every error that does power along ``q'`` and is
blind to a power-free one (``q'^T e = 0``), which the second formulation (Lagrange's form of the
correct model) catches.  Fast: the whole catalogue on one fixed tree (floating base on pads, a
varying mass, a moving mass centre).  Slow: the detection matrix on random trees.
"""
from __future__ import annotations

import math

import numpy as np
import pandas as pd
import pytest

from cases.random_tree import build_model, random_spec
from harness import mutation as mu
from harness import nielsen
from harness.case import get_case
from harness.problem import compile_model

#: a small tree on which every mutation of the catalogue changes the equations
FIXED = {"seed": 18, "bodies": 2, "base": "yes", "t_end": 1.0}


@pytest.fixture(scope="module")
def fixed_rows():
    rows = pd.DataFrame(mu.tree_trial(FIXED["seed"], params={k: v for k, v in FIXED.items() if k != "seed"}))
    return rows.set_index("mutation")


def test_every_mutation_changes_the_fixed_tree(fixed_rows):
    assert not fixed_rows.inert.any(), fixed_rows[fixed_rows.inert].index.tolist()


def test_clean_tree_passes_both_oracles(fixed_rows):
    clean = fixed_rows.loc["clean"]
    assert clean.status == "ok" and clean.delta_E < 1e-9
    assert clean.second_form_diff < mu.SECOND_FORM_TOL


@pytest.mark.parametrize("name", [n for n, m in mu.CATALOGUE.items() if not m.power_free])
def test_power_doing_error_caught_by_C(fixed_rows, name):
    clean = fixed_rows.loc["clean"].delta_E
    row = fixed_rows.loc[name]
    thr = mu.THRESHOLD_FACTOR * clean
    assert row.delta_E > 1e3 * thr, f"{name}: delta_E {row.delta_E:.3e} vs clean {clean:.3e}"
    assert row.second_form_diff > mu.SECOND_FORM_TOL


@pytest.mark.parametrize("name", [n for n, m in mu.CATALOGUE.items() if m.power_free])
def test_power_free_error_invisible_to_C_caught_by_second_formulation(fixed_rows, name):
    """The seeded-failure twin of the C checks: C stays at the integration error."""
    clean = fixed_rows.loc["clean"].delta_E
    row = fixed_rows.loc[name]
    assert row.delta_E < mu.THRESHOLD_FACTOR * clean, f"{name}: delta_E {row.delta_E:.3e} vs clean {clean:.3e}"
    assert row.second_form_diff > 1e3 * mu.SECOND_FORM_TOL


def test_power_free_errors_do_no_power():
    """``q'^T e = 0`` at random states: the reason C cannot see them (theory, checked numerically)."""
    case = get_case("random-tree")
    su = case.setup(FIXED)
    p = su.problem
    rng = np.random.default_rng(1)
    G = mu.skew_matrix(p.n, 1.0, rng)
    for name in ("skew", "transposed_jacobian", "drop_dT_dq"):
        eq = mu.mutate_equations(p.eq, p.model, name, skew=G)
        pm = mu.compile_equations(p.model, eq, share=p)
        powers = []
        for t, y, lv, J in mu.random_states(p, su.q0, 1.0, 5, rng):
            q, v = y[:p.n], y[p.n:]
            _, r0 = p.mass_matrix_and_rhs(t, q, v, lv, J)
            r1 = _r(pm, t, y, lv, J)
            powers.append(abs(float(np.dot(v, r1 - r0))) / max(float(np.abs(r0).max() * np.abs(v).max()), 1e-12))
        if mu.CATALOGUE[name].power_free:
            assert max(powers) < 1e-12, (name, powers)
        else:
            assert max(powers) > 1e-3, (name, powers)  # the twin: a power-doing error


def _r(pm, t, y, lv, J):
    """``r`` of an EOM-level mutated problem: ``M q''`` (``M`` unchanged, ``eom`` shared with the clean one)."""
    n = pm.n
    qdd = np.asarray(pm.accel(t, y, lv, J)[0])
    M, _ = pm.mass_matrix_and_rhs(t, y[:n], y[n:], lv, J)
    return M @ qdd


def test_mutations_match_their_descriptions():
    """Each EOM-level mutation against its description built independently: gravity_sign is the
    correct equations of the model with ``-g``; nielsen_factor_1 and drop_dT_dq are Lagrange's
    ``r`` less ``dT/dq`` and ``2 dT/dq`` (``T`` differentiated by sympy, not the generator's
    body-by-body ``dT/dq``); skew subtracts ``G q'``."""
    import dataclasses

    import sympy as sp

    spec = random_spec(FIXED["seed"], FIXED["bodies"], FIXED["base"])
    model = build_model(spec)
    clean = compile_model(model)
    S = clean.eq.S
    rng = np.random.default_rng(3)
    states = mu.random_states(clean, [0.0, 0.2, 0.0, 0.3], 1.0, 6, rng)
    G = mu.skew_matrix(clean.n, 1.0, rng)
    lag = nielsen.derive(model, form="lagrange")
    dT_dq = [sp.diff(lag.en.T, q) for q in S.q]
    flipped = build_model(spec)
    flipped.g = -flipped.g
    expected = {
        "gravity_sign": nielsen.derive(flipped),
        "nielsen_factor_1": dataclasses.replace(lag, r=[r - d for r, d in zip(lag.r, dT_dq)]),
        "drop_dT_dq": dataclasses.replace(lag, r=[r - 2 * d for r, d in zip(lag.r, dT_dq)]),
        "skew": dataclasses.replace(lag, r=[r - sum(G[i][j] * S.qd[j] for j in range(clean.n))
                                            for i, r in enumerate(lag.r)]),
    }
    for name, eq in expected.items():
        ours = mu.compile_equations(model, mu.mutate_equations(clean.eq, model, name, skew=G), share=clean)
        independent = mu.compile_equations(model, eq, share=clean)
        assert mu.accel_difference(ours, independent, states) < 1e-9, name
        assert mu.accel_difference(ours, clean, states) > 1e-6, name  # the mutation acts here
    # the twin: another mutation's equations are far from this description
    wrong = mu.compile_equations(model, mu.mutate_equations(clean.eq, model, "drop_dT_dq"), share=clean)
    assert mu.accel_difference(wrong, mu.compile_equations(model, expected["nielsen_factor_1"],
                                                           share=clean), states) > 1e-6


def test_seeded_setup_runs_like_the_catalogue():
    """``seeded_setup`` gives the problem ``tree_trial`` judges: the same delta_E."""
    from harness.simulate import run

    p = {"seed": FIXED["seed"], "bodies": FIXED["bodies"], "base": FIXED["base"], "t_end": 1.0}
    r = run("random-tree", mu.SOLVER, setup=mu.seeded_setup("random-tree", "gravity_sign", p))
    clean = run("random-tree", mu.SOLVER, params=p)
    assert r.delta_E > 1e4 * clean.delta_E
    with pytest.raises(ValueError, match="unknown mutation 'nope'"):
        mu.seeded_setup("random-tree", "nope", p)


def test_drop_mass_rate_touches_only_mass_rates():
    """On a constant-mass tree with a moving mass centre the N q' mutation is inert."""
    case = get_case("random-tree")
    for seed in range(40):
        spec = random_spec(seed, bodies=2, masses="constant")
        if any(b.offset_motion is not None for b in spec.bodies):
            break
    su = case.setup({**spec.params()})
    p = su.problem
    assert mu.mass_rate_symbols(p.model, p.eq.S) == []
    eq = mu.mutate_equations(p.eq, p.model, "drop_mass_rate")
    pm = mu.compile_equations(p.model, eq, share=p)
    states = mu.random_states(p, su.q0, 2.0, 4, np.random.default_rng(0))
    assert mu.accel_difference(pm, p, states) < 1e-14


def test_unknown_mutation_is_refused():
    case = get_case("random-tree")
    p = case.setup(FIXED).problem
    with pytest.raises(ValueError, match="unknown mutation"):
        mu.mutate_equations(p.eq, p.model, "no_such_error")


@pytest.mark.slow
def test_detection_matrix_on_random_trees(tmp_path):
    """The issue's expectation, on 40 random trees: power-doing errors caught by C in essentially
    all applicable trees, power-free ones not, the second formulation catching all."""
    out = tmp_path / "detection_matrix.csv"
    mat = mu.write_detection_matrix(out, 40, seed=500).set_index("mutation")
    assert out.exists()
    assert mat.loc["clean", "C_detect"] == 0.0 and mat.loc["clean", "second_detect"] == 0.0
    for name, m in mu.CATALOGUE.items():
        row = mat.loc[name]
        if row.n_applicable == 0:
            continue
        assert row.second_detect >= 0.97, name
        if m.power_free:
            assert row.C_detect <= 0.03, name
        else:
            # over the trees where the error acted on the run: an ungated damper on pads that never
            # open changes nothing along that trajectory, and no oracle on the run can see it
            # (docs/mutations.md); the second formulation, which samples open contacts, does
            assert row.C_detect_exercised >= 0.95, name
            assert row.n_exercised >= 0.5 * row.n_applicable, name
