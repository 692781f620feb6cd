"""Energy-controlled RK4 (solvers/energy_adaptive.py): reaches delta_E <= eps without a step size."""
import math

import numpy as np
import pytest

from harness.case import InputError, get_case
from harness.simulate import run
from solvers import make_solver
from solvers.base import SettingsError
from solvers.energy_adaptive import HermiteDense
from closed_forms import Pendulum, oracle, rk4_replay
from testmodels import BouncingBall, bounce_times


def fixed_rk4_steps_for(case, target, t_end=10.0):
    """Fewest steps N for which fixed-step RK4 (h = t_end / N) has delta_E <= target."""
    N = 100
    for _ in range(5):
        d = run(case, "rk4", h=t_end / N, t_end=t_end).delta_E
        N = max(2, int(math.ceil(N * (d / target) ** 0.25)))
    while run(case, "rk4", h=t_end / N, t_end=t_end).delta_E > target:
        N += 1
    while N > 2 and run(case, "rk4", h=t_end / (N - 1), t_end=t_end).delta_E <= target:
        N -= 1
    return N


@pytest.mark.parametrize("case", ["oscillator", "pendulum"])
@pytest.mark.parametrize("eps", [1e-2, 1e-3])
def test_reaches_eps_without_step_size(case, eps):
    r = run(case, f"rk4-energy:eps={eps}")
    assert r.status == "ok" and r.t_stop == pytest.approx(10.0)
    assert r.delta_E <= eps
    # what the controller saw is what the driver reports
    assert r.stats["energy_measure"] == pytest.approx(r.delta_E, rel=1e-9)
    assert len(r.step_sizes) == r.stats["n_steps"] and np.ptp(r.step_sizes) > 0
    n_same = fixed_rk4_steps_for(case, r.delta_E)
    n_eps = fixed_rk4_steps_for(case, eps)
    print(f"\n{case} eps={eps:g}: rk4-energy delta_E={r.delta_E:.3e} steps={r.stats['n_steps']} "
          f"rejected={r.stats['n_rejected']} h=[{r.stats['h_used_min']:.3g}, {r.stats['h_used_max']:.3g}] s; "
          f"fixed rk4 for the same delta_E: {n_same} steps, for delta_E = eps: {n_eps} steps")
    # a sanity bound, not a target: the energy control costs about what the best fixed step does
    assert r.stats["n_steps"] < 2 * n_same


def test_fixed_step_can_miss_eps():
    # the twin: a fixed step chosen a priori can fail the same target the controller meets
    assert run("oscillator", "rk4", h=0.05).delta_E > 1e-2
    assert run("oscillator", "rk4-energy:eps=1e-2").delta_E <= 1e-2


def test_delta_K_measure():
    # on the pendulum delta_E is small because of the static gravity energy; delta_K is not
    rE = run("pendulum", "rk4-energy:eps=1e-3")
    rK = run("pendulum", "rk4-energy:eps=1e-3:measure=delta_K")
    assert rK.delta_K <= 1e-3
    assert rE.delta_K > 1e-3  # controlling delta_E does not bound delta_K here
    assert rK.stats["n_steps"] > rE.stats["n_steps"]
    assert rK.stats["energy_measure"] == pytest.approx(rK.delta_K, rel=1e-9)


def test_accuracy_follows_eps():
    case = get_case("oscillator")
    exact = case.exact(case.resolve({}))
    errs = []
    for eps in (1e-3, 1e-5):
        r = run(case, f"rk4-energy:eps={eps}")
        x, _ = exact(r.t)
        errs.append(np.max(np.abs(r.q[:, 0] - x)))
    assert errs[1] < 0.1 * errs[0]


def test_dense_output_on_output_grid():
    case = get_case("oscillator")
    exact = case.exact(case.resolve({}))
    r = run(case, "rk4-energy:eps=1e-5", output_dt=0.05)
    assert len(r.t) == 201
    x, v = exact(r.t)
    assert np.max(np.abs(r.q[:, 0] - x)) < 1e-4
    assert np.max(np.abs(r.qd[:, 0] - v)) < 1e-3


def test_hermite_dense_is_cubic_exact():
    # a cubic y(t) = t^3 is reproduced exactly from values and slopes at the step ends
    ts = [0.0, 0.5, 1.5]
    ys = [np.array([t**3]) for t in ts]
    fs = [np.array([3 * t**2]) for t in ts]
    d = HermiteDense(ts, ys, fs)
    for s in (0.1, 0.7, 1.2, 1.5):
        assert d(s)[0] == pytest.approx(s**3, rel=1e-13)


Ball = BouncingBall


def test_contact_events_located():
    exact = bounce_times()
    r = run(Ball(), "rk4-energy:eps=1e-5")
    assert r.status == "ok"
    assert [e["kind"] for e in r.events] == ["closing", "opening", "closing"]
    for e, te in zip(r.events, exact):
        assert abs(e["t"] - te) < 1e-7
    assert r.delta_E <= 1e-5


def test_stop_event_terminal_with_direction():
    # z = 0.5 + 2 t - g t^2 / 2 reaches 0.6 m (upwards) at t = (2 - sqrt(4 - 0.2 g)) / g
    r = run(Ball(), "rk4-energy:eps=1e-6", params={"v0": 2.0})
    g = 9.81
    assert r.status == "escaped"
    assert r.t_stop == pytest.approx((2 - math.sqrt(4 - 0.2 * g)) / g, abs=1e-9)
    # thrown less high: the stop condition's zero is never crossed upwards
    r = run(Ball(), "rk4-energy:eps=1e-6", params={"v0": 0.5})
    assert r.status == "ok"


@pytest.mark.parametrize("spec,key", [("rk4-energy:eps=0", "eps"), ("rk4-energy:eps=-1e-3", "eps"),
                                      ("rk4-energy:measure=delta_X", "measure"),
                                      ("rk4-energy:h0=0", "h0"), ("rk4-energy:safety=2", "safety")])
def test_bad_settings(spec, key):
    with pytest.raises(SettingsError) as exc:
        make_solver(spec)
    assert "\n" not in str(exc.value) and key in str(exc.value)
    with pytest.raises(InputError):
        run("oscillator", spec)


def test_unreachable_eps_is_a_status():
    r = run("oscillator", "rk4-energy:eps=1e-15:h_min=1e-4")
    assert r.status != "ok" and "h_min" in r.message
    assert r.t_stop < 10.0


def test_no_step_size_accepted():
    with pytest.raises(InputError, match="adaptive"):
        run("oscillator", "rk4-energy", h=0.01)


def test_delta_E_against_hand_written_pendulum():
    """The reported ``C`` and ``delta_E`` against an independent oracle: the pendulum's equations,
    energies and rates ``Z_T'``, ``Z'`` written by hand (tests/closed_forms.py, no harness code),
    integrated by a textbook RK4 on the run's own step times (the controller's choice, taken as
    given).  Two RK4s on the same steps agree to round-off (measured 2e-12 relative in
    ``delta_E``), so 1e-6 relative is far above any CPU's round-off and far below what a wrong
    oracle or model does (seeded: ``C`` without ``Z`` is 4e3 times too large; the harness run with
    a mass rate of 0.49 instead of 0.5 kg/s differs by 1.2e-2).  The controller's promise
    ``delta_E <= eps`` is checked on the independent oracle too."""
    r = run("pendulum", "rk4-energy:eps=1e-3")
    assert r.status == "ok" and r.t[-1] == pytest.approx(10.0)
    pend = Pendulum()
    ref = oracle(pend, r.step_t, rk4_replay(pend.F, r.step_t, [0.3, 0.0, 0.0, 0.0]))
    assert ref["delta_E"] <= 1e-3
    assert r.delta_E == pytest.approx(ref["delta_E"], rel=1e-6)
    assert np.max(np.abs(r.step_C - ref["C"])) < 1e-6 * ref["max_abs_C"]
    # the output columns (here the steps: output_dt is None) are the same oracle
    assert np.max(np.abs(r.columns["C"] - ref["C"])) < 1e-6 * ref["max_abs_C"]
    assert np.max(np.abs(r.columns["E"] - ref["E"])) < 1e-9 * np.max(np.abs(ref["E"]))
