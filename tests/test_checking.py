import numpy as np
import pytest

from harness import checking


def test_checking_function_and_delta_E_by_hand():
    E = np.array([10.0, 9.0, 8.5])
    ZT = np.array([0.0, 0.5, 0.75])
    Z = np.array([0.0, 0.5, 0.70])
    C = checking.checking_function(E, ZT, Z)
    assert C == pytest.approx([0.0, 0.0, -0.05])
    assert checking.delta_E(C, E, ZT, Z) == pytest.approx(0.05 / 10.0)
    assert checking.energy_scale(E, ZT, Z) == 10.0


def test_delta_E_depends_on_the_datum_and_the_variants_do_not():
    E = np.array([1.0, 1.2, 0.8, 1.1, 1.0])
    ZT = np.zeros(5)
    Z = -(E - E[0]) + np.array([0, 1e-3, -2e-3, 0, 1e-3])
    C = checking.checking_function(E, ZT, Z)
    shifted = E + 100.0  # a datum 100 J lower: C unchanged
    assert np.allclose(checking.checking_function(shifted, ZT, Z), C)
    assert checking.delta_E(C, shifted, ZT, Z) < checking.delta_E(C, E, ZT, Z) / 10
    assert checking.delta_P(C, shifted, ZT, Z) == pytest.approx(checking.delta_P(C, E, ZT, Z))


def test_non_finite_run_is_never_correct():
    C = np.array([0.0, np.nan])
    assert checking.delta_E(C, np.ones(2), np.zeros(2), np.zeros(2)) == np.inf
    assert checking.delta_K(C, np.ones(2)) == np.inf
