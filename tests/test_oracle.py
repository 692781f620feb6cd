"""The checking function on correct runs, and its seeded-failure twins (errors in the EOM only).

Each mutation changes the generated equations of motion; the oracle (T, V, f and the rates of C)
is built from the correct model, so a correct oracle must flag every power-doing error.
"""
import pytest

from harness.mutation import seeded_setup
from harness.simulate import run

TIGHT = "DOP853:rtol=1e-11:atol=1e-13"


@pytest.mark.parametrize("case", ["oscillator", "pendulum"])
def test_checking_function_stays_zero_on_a_tight_run(case):
    r = run(case, TIGHT)
    assert r.status == "ok"
    assert r.delta_E < 1e-9
    assert r.max_abs_C < 1e-8 * r.max_scale


@pytest.mark.parametrize("case,mutation", [
    ("oscillator", "drop_mass_rate"),   # the m' x' term
    ("pendulum", "gravity_sign"),
    ("pendulum", "nielsen_factor_1"),   # factor 1 instead of 2 before dT/dq
    ("pendulum", "drop_mass_rate"),
])
def test_seeded_error_raises_delta_E_by_orders_of_magnitude(case, mutation):
    clean = run(case, TIGHT)
    bad = run(case, TIGHT, setup=seeded_setup(case, mutation))
    assert bad.delta_E > 1e4 * clean.delta_E, (clean.delta_E, bad.delta_E)
    assert bad.delta_E > 1e-4


def test_constant_mass_oscillator_conserves_energy():
    r = run("oscillator", TIGHT, params={"mu": 0})
    E = r.columns["E"]
    assert abs(E - E[0]).max() < 1e-10 * E[0]
    assert abs(r.columns["Z_T"]).max() < 1e-14 and abs(r.columns["Z"]).max() == 0.0
