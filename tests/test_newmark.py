"""The Newmark family (solvers/newmark.py) against linear theory and the exact oscillator."""
import math

import numpy as np
import pytest

from harness.case import InputError, get_case
from harness.simulate import Evaluator, run
from solvers import amplification as A
from solvers import make_solver
from solvers.base import SettingsError, StepState
from solvers.newmark import GenAlpha

W = 10.0  # oscillator: k = 100 N/m, m0 = 1 kg
OMEGAS = (0.1, 0.5, 1.0, 2.0)
#: (solver spec, theory scheme, theory parameters)
SCHEMES = [
    ("newmark-avg", "newmark-avg", {}),
    ("newmark-linear", "newmark-linear", {}),
    ("newmark:beta=0.3:gamma=0.5", "newmark", {"beta": 0.3, "gamma": 0.5}),
    ("newmark-damped", "newmark-damped", {}),
    ("newmark-damped:gamma=0.8", "newmark-damped", {"gamma": 0.8}),
    ("hht", "hht", {}),
    ("hht:alpha=-0.3", "hht", {"alpha": -0.3}),
    ("genalpha", "genalpha", {}),
    ("genalpha:rho_inf=0.5", "genalpha", {"rho_inf": 0.5}),
    ("genalpha:rho_inf=0", "genalpha", {"rho_inf": 0.0}),
]


@pytest.fixture(scope="module")
def sdof():
    """The undamped oscillator x'' + w^2 x = 0 (case oscillator, mu = 0) and an evaluator on it."""
    case = get_case("oscillator")
    setup = case.setup({"mu": 0.0})
    return case, Evaluator(setup.problem)


def step_map(spec, Omega, ev):
    """The stepper's one-step matrix on X = [x, h x', h^2 a], measured column by column."""
    s = make_solver(spec)
    h = Omega / W
    cols = []
    for d, hv, h2a in np.eye(3):
        st = StepState(np.array([d, hv / h, 0.0, 0.0]), {"a": np.array([h2a / h**2]), "qdd": None,
                                                          "h": None, "jerk": None})
        new = s.step(ev, 0.0, st, h)
        cols.append([new.y[0], h * new.y[1], h * h * new.extra["a"][0]])
    return np.array(cols).T


def prony_roots(x, p):
    """Roots of the order-``p`` linear recurrence fitted to the samples ``x`` (least squares)."""
    X = np.column_stack([x[p - 1 - j:len(x) - 1 - j] for j in range(p)])
    c, *_ = np.linalg.lstsq(X, x[p:], rcond=None)
    return np.roots(np.concatenate([[1.0], -c]))


def measured_response(case, spec, Omega, steps=60):
    """Principal root measured on the free response x_n of a full run (the driver, Newton, model)."""
    h = Omega / W
    r = run(case, spec, h=h, t_end=steps * h, params={"mu": 0.0})
    assert r.status == "ok"
    p = 2 if spec.startswith("newmark") else 3  # Newmark's third root is 0 (a_n is slaved to x_n)
    return A.principal_root(prony_roots(r.q[:, 0], p))


@pytest.mark.parametrize("spec,scheme,par", SCHEMES, ids=[s[0] for s in SCHEMES])
def test_spectral_properties_match_theory(sdof, spec, scheme, par):
    case, ev = sdof
    for Om in OMEGAS:
        if A.spectral_radius(scheme, Om, **par) > 1 + 1e-12:
            continue
        lam_map = np.linalg.eigvals(step_map(spec, Om, ev))
        assert np.max(np.abs(lam_map)) == pytest.approx(A.spectral_radius(scheme, Om, **par), abs=1e-6)
        lam = measured_response(case, spec, Om)
        assert abs(A.damping_ratio_of(lam) - A.damping_ratio(scheme, Om, **par)) < 1e-6, (spec, Om)
        assert abs(A.period_error_of(lam, Om) - A.period_error(scheme, Om, **par)) < 1e-6, (spec, Om)


def test_spectral_check_can_fail(sdof):
    # seeded failure: the measured average-acceleration response against linear-acceleration theory
    case, _ = sdof
    lam = measured_response(case, "newmark-avg", 1.0)
    assert abs(A.period_error_of(lam, 1.0) - A.period_error("newmark-linear", 1.0)) > 1e-3
    lam = measured_response(case, "genalpha", 2.0)
    assert abs(A.damping_ratio_of(lam) - A.damping_ratio("genalpha", 2.0, rho_inf=0.5)) > 1e-3


def test_known_values_measured(sdof):
    case, _ = sdof
    lam = measured_response(case, "newmark-avg", 0.1)
    assert abs(abs(lam) - 1.0) < 1e-12  # no algorithmic damping
    assert A.period_error_of(lam, 0.1) == pytest.approx(0.1**2 / 12, rel=0.01)


# -- order of convergence on the exact oscillator (m = m0 - mu t, Bessel solution) ---------------
HS = [0.02, 0.01, 0.005, 0.0025]


def observed_order(solver, hs=HS, t_end=1.0, params=None):
    case = get_case("oscillator")
    p = case.resolve(params or {})
    exact = case.exact(p)
    errs = []
    for h in hs:
        r = run(case, solver, h=h, t_end=t_end, params=params)
        assert r.status == "ok"
        x, v = exact(r.t[-1])
        errs.append(max(abs(r.q[-1, 0] - x), abs(r.qd[-1, 0] - v) / W))
    return float(np.polyfit(np.log(hs), np.log(errs), 1)[0]), errs


@pytest.mark.parametrize("spec,expected", [
    ("newmark-avg", 2), ("newmark-linear", 2), ("newmark:beta=0.3", 2), ("hht", 2),
    ("hht:alpha=-0.3", 2), ("genalpha", 2), ("genalpha:rho_inf=0.5", 2), ("newmark-damped", 1),
])
def test_observed_order(spec, expected):
    # the first-order scheme's O(h) term is small: finer steps to leave the pre-asymptotic range
    order, _ = observed_order(spec, hs=HS if expected == 2 else [h / 2 for h in HS])
    assert abs(order - expected) < 0.1, order
    assert make_solver(spec).order == expected


def test_declared_order_follows_gamma():
    assert make_solver("newmark:gamma=0.6").order == 1
    assert make_solver("newmark:beta=0.3:gamma=0.5").order == 2
    order, _ = observed_order("newmark:gamma=0.6:beta=0.3025", hs=[h / 2 for h in HS])
    assert abs(order - 1) < 0.1, order


class RederivedAcceleration(GenAlpha):
    """Seeded pitfall: the acceleration re-derived from the equations of motion at every step."""

    def step(self, ev, t, state, h):
        ex = dict(state.extra, a=np.array(state.extra["qdd"]), h=None)
        return super().step(ev, t, StepState(state.y, ex), h)


def test_rederived_acceleration_is_first_order():
    # the twin of the order test: the known pitfall drops generalized-alpha to order 1
    order, _ = observed_order(RederivedAcceleration(rho_inf=0.0), hs=[0.01, 0.005, 0.0025, 0.00125])
    assert order < 1.3, order
    good, _ = observed_order(make_solver("genalpha:rho_inf=0"), hs=[0.01, 0.005, 0.0025, 0.00125])
    assert abs(good - 2) < 0.1


def test_carried_acceleration_is_shifted_in_time():
    # a_n approximates q''(t_n + (alpha_m - alpha_f) h) to O(h^2), q''(t_n) only to O(h)
    case = get_case("oscillator")
    p = case.resolve({})
    exact = case.exact(p)
    setup = case.setup({})
    ev = Evaluator(setup.problem)
    s = make_solver("genalpha:rho_inf=0")
    c = s.coef
    delta = c.alpha_m - c.alpha_f

    def true_qdd(t):
        x, v = exact(t)
        m, mdot = p["m0"] - p["mu"] * t, -p["mu"]
        return (-p["k"] * x - mdot * v) / m

    errs_shift, errs_plain = [], []
    for h in (0.004, 0.002, 0.001):
        st = s.start(ev, 0.0, np.array([p["x0"], p["v0"], 0.0, 0.0]))
        t = 0.0
        for _ in range(int(round(0.5 / h))):
            st = s.step(ev, t, st, h)
            t += h
        a = st.extra["a"][0]
        errs_shift.append(abs(a - true_qdd(t + delta * h)))
        errs_plain.append(abs(a - true_qdd(t)))
    o_shift = np.polyfit(np.log([4, 2, 1]), np.log(errs_shift), 1)[0]
    o_plain = np.polyfit(np.log([4, 2, 1]), np.log(errs_plain), 1)[0]
    assert o_shift > 1.8 and abs(o_plain - 1) < 0.2, (o_shift, o_plain)


def test_checking_function_is_second_order():
    # Z_T and Z by the trapezoidal rule: delta_E falls as h^2 on the oscillator with mass flow
    dE = [run("oscillator", "genalpha", h=h, t_end=2.0).delta_E for h in (0.01, 0.005, 0.0025)]
    order = np.polyfit(np.log([4, 2, 1]), np.log(dE), 1)[0]
    assert abs(order - 2) < 0.15, order


def test_energy_conserved_by_average_acceleration():
    # constant mass, trapezoidal rule: E is conserved to round-off (and C with it)
    r = run("oscillator", "newmark-avg", h=0.05, t_end=5.0, params={"mu": 0.0})
    assert r.delta_E < 1e-12
    r = run("oscillator", "newmark-damped", h=0.05, t_end=5.0, params={"mu": 0.0})
    assert r.delta_E > 1e-3  # the damped scheme loses energy: C shows it


# -- settings and failures -------------------------------------------------------------------------
@pytest.mark.parametrize("spec,key", [
    ("newmark:beta=0", "beta"), ("newmark:beta=-0.1", "beta"), ("newmark:gamma=0.4", "gamma"),
    ("newmark-damped:gamma=0.5", "gamma"), ("newmark-damped:gamma=0.3", "gamma"),
    ("hht:alpha=0.1", "alpha"), ("hht:alpha=-0.5", "alpha"), ("genalpha:rho_inf=1.5", "rho_inf"),
    ("genalpha:rho_inf=-0.1", "rho_inf"), ("genalpha:tol=0", "tol"), ("hht:max_iter=0", "max_iter"),
    ("newmark-avg:beta=0.3", "beta"),
])
def test_bad_settings(spec, key):
    with pytest.raises(SettingsError) as exc:
        make_solver(spec)
    msg = str(exc.value)
    assert "\n" not in msg and key in msg
    with pytest.raises(InputError):
        run("oscillator", spec, h=0.01, t_end=0.1)


def test_newton_failure_is_a_status():
    r = run("pendulum", "genalpha:tol=1e-300:max_iter=2", h=0.01, t_end=1.0)
    assert r.status == "failed"
    assert "Newton did not converge" in r.message and "t = 0 s" in r.message
    assert r.t_stop == 0.0


def test_newton_iterations_reported():
    r = run("pendulum", "hht", h=0.01, t_end=1.0)
    st = r.stats
    assert r.status == "ok" and st["newton_steps"] == st["n_steps"] == 100
    assert 1 <= st["newton_iterations"] / st["newton_steps"] <= 4
    # a linear problem needs one Newton update a step
    r = run("oscillator", "hht", h=0.01, t_end=1.0)
    assert r.stats["newton_iterations"] == r.stats["n_steps"]


def test_pendulum_second_order_against_reference():
    # nonlinear, T0/T1/T2 and dV/dt non-zero: order 2 against a tight Radau reference
    ref = run("pendulum", "Radau:rtol=1e-11:atol=1e-12", t_end=2.0)
    errs = []
    hs = [0.02, 0.01, 0.005]
    for h in hs:
        r = run("pendulum", "genalpha", h=h, t_end=2.0)
        errs.append(abs(r.q[-1, 0] - ref.q[-1, 0]))
    order = np.polyfit(np.log(hs), np.log(errs), 1)[0]
    assert abs(order - 2) < 0.15, order
    assert math.isfinite(r.delta_E) and r.delta_E < 1e-4


# -- an independent hand-written scheme for the linear oscillator, and the time-varying-mass pitfall --
def hand_alpha(p, h, t_end, c, inertia):
    """Generalized alpha on ``m(t) x'' = -k x - m' x'`` (m = m0 - mu t), solved in closed form.

    ``inertia='intermediate'``: the whole balance at ``t_{n+1-alpha_f}`` (the stepper's form);
    ``'separate'``: ``(1-am) m_{n+1} a_{n+1} + am m_n a_n = (1-af) r_{n+1} + af r_n`` (the pitfall).
    """
    m0, mu, k = p["m0"], p["mu"], p["k"]
    md = -mu
    am, af, b, g = c.alpha_m, c.alpha_f, c.beta, c.gamma
    x, v = p["x0"], p["v0"]
    a = (-k * x - md * v) / m0
    N = int(round(t_end / h))
    for n in range(N):
        t = n * h
        X0 = x + h * v + h * h * (0.5 - b) * a
        V0 = v + h * (1 - g) * a
        if inertia == "intermediate":
            mt = m0 - mu * (t + (1 - af) * h)
            coef = mt * (1 - am) + (1 - af) * (k * h * h * b + md * h * g)
            rhs = -mt * am * a - k * ((1 - af) * X0 + af * x) - md * ((1 - af) * V0 + af * v)
        else:
            coef = (1 - am) * (m0 - mu * (t + h)) + (1 - af) * (k * h * h * b + md * h * g)
            rhs = (-am * (m0 - mu * t) * a + (1 - af) * (-k * X0 - md * V0)
                   + af * (-k * x - md * v))
        a1 = rhs / coef
        x, v, a = X0 + h * h * b * a1, V0 + h * g * a1, a1
    return N * h, x, v


def test_stepper_equals_hand_written_scheme():
    case = get_case("oscillator")
    p = case.resolve({"mu": 0.08})
    for spec in ("genalpha:rho_inf=0", "hht:alpha=-0.3", "newmark-linear"):
        s = make_solver(spec)
        r = run(case, s, h=0.01, t_end=1.0, params={"mu": 0.08})
        t, x, v = hand_alpha(p, 0.01, 1.0, s.coef, "intermediate")
        assert r.t[-1] == pytest.approx(t)
        assert abs(r.q[-1, 0] - x) < 1e-10 and abs(r.qd[-1, 0] - v) < 1e-9, spec


def test_separately_weighted_inertia_is_first_order():
    # the twin: weighting m(t_{n+1}) a_{n+1} and m(t_n) a_n separately loses an order with mass flow
    # (its O(h) term goes as m'/m: a slow oscillator with a fast mass loss makes it dominate)
    case = get_case("oscillator")
    p = case.resolve({"mu": 0.3, "k": 4.0})
    exact = case.exact(p)
    c = make_solver("genalpha:rho_inf=0").coef
    hs = [0.004, 0.002, 0.001, 0.0005]
    orders = {}
    for form in ("intermediate", "separate"):
        errs = []
        for h in hs:
            t, x, v = hand_alpha(p, h, 2.0, c, form)
            xe, ve = exact(t)
            errs.append(max(abs(x - xe), abs(v - ve) / 2.0))
        orders[form] = np.polyfit(np.log(hs), np.log(errs), 1)[0]
    assert abs(orders["intermediate"] - 2) < 0.1 and orders["separate"] < 1.3, orders
