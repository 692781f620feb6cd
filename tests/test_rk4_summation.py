"""RK4's compensated summation (solvers/rk4.py): the same method, a lower round-off floor.

* ``summation=plain`` is the textbook update, bit for bit (checked against a loop written here);
* compensated and plain runs agree to round-off where truncation dominates;
* where truncation is negligible (pendulum, h = 1e-4 s, 5e4 steps) compensated summation keeps
  ``delta_E`` near eps while plain summation's floor is several times higher (the twin);
* the compiled loop follows the interpreted one in both modes.
"""
import numpy as np
import pytest

from harness.case import get_case
from harness.simulate import run
from solvers import make_solver
from solvers.base import SettingsError


def test_plain_is_the_textbook_update():
    case = get_case("pendulum")
    su = case.setup({})
    y = np.concatenate([su.q0, su.qd0, [0.0, 0.0]])
    h, F = 0.01, su.problem.rhs
    for k in range(100):
        t, hh = k * h, (k + 1) * h - k * h   # the driver's grid t_n = n h
        k1 = F(t, y)
        k2 = F(t + 0.5 * hh, y + 0.5 * hh * k1)
        k3 = F(t + 0.5 * hh, y + 0.5 * hh * k2)
        k4 = F(t + hh, y + hh * k3)
        y = y + (hh / 6.0) * (k1 + 2.0 * k2 + 2.0 * k3 + k4)
    r = run(case, "rk4:summation=plain", h=h, t_end=100 * h, setup=su, backend="python")
    assert np.array_equal(r.step_y[-1], y)
    c = run(case, "rk4", h=h, t_end=100 * h, setup=su, backend="python")
    assert not np.array_equal(c.step_y[-1], y) and np.max(np.abs(c.step_y[-1] - y)) < 1e-13


def test_compensated_and_plain_agree_where_truncation_dominates():
    a = run("oscillator", "rk4", h=0.01)
    b = run("oscillator", "rk4:summation=plain", h=0.01)
    assert abs(a.delta_E - b.delta_E) < 1e-9 * a.delta_E
    assert np.max(np.abs(a.q - b.q)) < 1e-13


def test_compensated_summation_lowers_the_floor():
    kw = dict(h=1e-4, t_end=5.0, backend="python")
    comp = run("pendulum", "rk4", **kw)
    plain = run("pendulum", "rk4:summation=plain", **kw)
    assert comp.stats["n_steps"] == 50_000
    assert comp.delta_E < 1e-15                 # measured 4.2e-16
    assert plain.delta_E > 3 * comp.delta_E     # measured 2.2e-15: the plain floor (the twin)


@pytest.mark.parametrize("summation", ["compensated", "plain"])
def test_compiled_loop_follows_interpreted(summation):
    pytest.importorskip("numba")
    kw = dict(h=1e-3, t_end=2.0)
    a = run("pendulum", f"rk4:summation={summation}", backend="python", **kw)
    b = run("pendulum", f"rk4:summation={summation}", backend="numba", **kw)
    assert b.stats["backend"] == "numba"
    assert np.array_equal(a.step_y, b.step_y)


def test_bad_summation_is_one_line():
    with pytest.raises(SettingsError, match="summation='kahan' is not one of compensated, plain"):
        make_solver("rk4:summation=kahan")
    assert make_solver("rk4:summation=plain").spec == "rk4:summation=plain"
    assert make_solver("rk4").spec == "rk4"
