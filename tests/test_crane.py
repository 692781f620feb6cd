"""Tests of the ``crane`` case against its specification (docs/cases/crane.md).

Independent references: the published check values of spec section 9 (to 4 significant digits),
the spec's expected behaviour (section 8), Newton's laws evaluated on the *outputs* (pad forces,
cord force, momentum from the kinematics), and the mass-flow theory (the swing of a pendulum of
decreasing mass grows under ``d(m v)/dt = F`` and stays under ``m dv/dt = F``).  Every oracle test has
a seeded-failure twin.  The tight runs are computed once per module (``tight`` fixture).
"""
from __future__ import annotations

import math

import numpy as np
import pytest

from cases.crane import linearised_frequencies
from harness.case import InputError, get_case
from harness.mutation import seeded_setup
from harness.simulate import run
from solvers.rk4 import RK4
from solvers.scipy_ivp import DOP853

G = 9.81
M123 = 10000.0 + 6000.0 + 2000.0
#: the tight reference solver (spec section 6: variable step, event location)
TIGHT = dict(rtol=1e-12, atol=1e-14)
#: output grid of the tight runs [s] (a divisor of every RK4 step tested)
DT_OUT = 0.001


def sig4(x):
    """``x`` rounded to 4 significant digits."""
    return float(f"{x:.3e}")


def tight_run(params=None, t_end=None, setup=None, output_dt=DT_OUT):
    return run("crane", DOP853(**TIGHT), params=params, t_end=t_end, setup=setup,
               output_dt=output_dt)


@pytest.fixture(scope="module")
def tight():
    """Runs V (variable mass), C (constant mass) and V with the comoving mass-flow law."""
    return {"V": tight_run(), "C": tight_run({"load": "constant"}),
            "V_comoving": tight_run({"mass_flow": "comoving"})}


@pytest.fixture(scope="module")
def setup_V():
    return get_case("crane").setup()


# -- section 9: check values -------------------------------------------------------------------
def test_static_initial_state(setup_V):
    y0, z0, phi0, gamma0 = setup_V.q0
    assert sig4(y0) == 9.449e-4
    assert sig4(z0) == -5.173e-3
    assert sig4(phi0) == -1.247e-3
    assert gamma0 == pytest.approx(math.radians(-20.0), abs=1e-15)
    assert np.all(setup_V.qd0 == 0.0)


def test_initial_outputs_and_accelerations(tight, setup_V):
    c = {k: v[0] for k, v in tight["V"].columns.items()}
    assert sig4(c["R_L"]) == 3.859e4
    assert sig4(c["R_R"]) == 1.683e5
    assert sig4(c["Q"]) == 1.104e4
    assert c["Q"] == pytest.approx(-c["S"] * math.sin(math.radians(-20.0)), rel=1e-9)
    assert sig4(c["S"]) == 3.226e4
    assert sig4(c["E"]) == 5.507e5
    pr = setup_V.problem
    y = np.concatenate([setup_V.q0, setup_V.qd0, [0.0, 0.0]])
    lv = pr.law_values(0.0)
    qdd, _, _ = pr.accel(0.0, y, lv, pr.contact_state(0.0, y, lv))
    assert sig4(qdd[3]) == 0.4793
    assert qdd[3] == pytest.approx(-(G / 7.0) * math.sin(math.radians(-20.0)), rel=1e-10)
    # the static state: the base starts at rest (spec: round-off)
    assert np.max(np.abs(qdd[:3])) < 1e-9


def test_linearised_frequencies(setup_V):
    f = linearised_frequencies(setup_V.problem, setup_V.q0)
    assert [sig4(x) for x in f] == [0.1823, 3.612, 5.550, 8.013]


def test_linearised_frequencies_twin(setup_V):
    """The check discriminates at the 4th digit: the full linearisation (with d(M a)/dq of the
    non-zero gamma'') and the undeformed state q = 0 both miss a published value."""
    pr = setup_V.problem
    full = [sig4(x) for x in linearised_frequencies(pr, setup_V.q0, with_dM=True)]
    assert full != [0.1823, 3.612, 5.550, 8.013]
    q_flat = np.array([0.0, 0.0, 0.0, setup_V.q0[3]])
    flat = [sig4(x) for x in linearised_frequencies(pr, q_flat)]
    assert flat != [0.1823, 3.612, 5.550, 8.013]


def test_first_lift_off_times(tight):
    for run_name, t_ref in (("V", 1.708), ("C", 1.321)):
        first = tight[run_name].events[0]
        assert (first["contact"], first["kind"]) == ("L", "opening")
        assert sig4(first["t"]) == t_ref


# -- section 8: behaviour of the tight runs ----------------------------------------------------
def test_tight_runs_conserve_C(tight):
    for name in ("V", "C", "V_comoving"):
        assert tight[name].delta_E < 1e-12, (name, tight[name].delta_E)


def test_run_V_lift_off_cluster(tight):
    r = tight["V"]
    assert r.status == "ok" and r.t_stop == pytest.approx(8.0)
    ev = r.events
    assert all(e["contact"] == "L" and e["located"] for e in ev)
    kinds = [e["kind"] for e in ev]
    assert kinds == ["opening", "closing"] * 7
    ts = np.array([e["t"] for e in ev])
    assert ts[0] >= 1.70 and ts[-1] <= 2.09
    assert np.sum(ts[1::2] - ts[0::2]) < 0.3
    assert np.max(np.abs(r.q[:, 2])) < 2.1e-3
    assert r.q[-1, 3] == pytest.approx(0.785, abs=5e-3)
    # lift-off intervals from the outputs: u_L <= 0 exactly inside the located intervals
    uL, t = r.columns["u_L"], r.t
    inside = np.zeros_like(t, bool)
    for a, b in zip(ts[0::2], ts[1::2]):
        inside |= (t > a + 1e-9) & (t < b - 1e-9)
    near = np.min(np.abs(t[:, None] - ts[None, :]), axis=1) < 1e-9
    assert np.all(uL[inside] <= 0) and np.all(uL[~inside & ~near] > 0)


def test_run_C_tips(tight):
    r = tight["C"]
    assert [(e["contact"], e["kind"]) for e in r.events] == [("L", "opening")]
    assert r.status == "tipped"
    assert r.t_stop == pytest.approx(4.0, abs=0.05)
    assert abs(r.step_y[-1, 2]) == pytest.approx(0.3, abs=1e-9)     # the located stop state
    assert "tip" in r.message and "tipped" in r.summary_line()
    assert r.summary()["status"] == "tipped" and r.summary()["n_events"] == 1


# -- physical consistency from the outputs -----------------------------------------------------
def test_static_balance_at_t0(tight):
    """Bodies 1-3 at t = 0: pad forces + weights + cord force at B balance (forces and moment)."""
    res, scale = _static_residual({k: v[0] for k, v in tight["V"].columns.items()})
    assert np.max(np.abs(res)) / scale < 1e-6


def test_static_balance_twin(tight):
    """Without the cord force the same balance is off by far more than its tolerance."""
    c = {k: v[0] for k, v in tight["V"].columns.items()}
    c["S"] = 0.0
    res, scale = _static_residual(c)
    assert np.max(np.abs(res)) / scale > 1e-2


def _static_residual(c):
    g0 = math.radians(-20.0)
    cord = (c["S"] * math.sin(g0), -c["S"] * math.cos(g0))        # pull on B along +e_r
    forces = [((c["P_L_y"], c["P_L_z"]), (c["H_L"], c["R_L"])),
              ((c["P_R_y"], c["P_R_z"]), (c["H_R"], c["R_R"])),
              ((c["r1_y"], c["r1_z"]), (0.0, -10000.0 * G)),
              ((c["r2_y"], c["r2_z"]), (0.0, -6000.0 * G)),
              ((c["r3_y"], c["r3_z"]), (0.0, -2000.0 * G)),
              ((c["rB_y"], c["rB_z"]), cord)]
    Fy = sum(F[0] for _, F in forces)
    Fz = sum(F[1] for _, F in forces)
    Mx = sum((P[0] - c["r1_y"]) * F[1] - (P[1] - c["r1_z"]) * F[0] for P, F in forces)
    scale = M123 * G
    return np.array([Fy, Fz, Mx / 2.6]), scale


def _momentum_residual(r, with_flow_term=True):
    """``dP/dt - F_ext`` [N] (central differences on the output grid), events +- 2 dt excluded.

    ``F_ext`` = pad forces + gravity (+ ``m4' v4`` under the comoving law: the shed mass carries
    the load's momentum away).  ``with_flow_term=False`` compares ``sum m_k a_k`` instead of ``dP/dt``
    (seeded failure: forgets the mass-flow term of ``d(m v)/dt``).
    """
    c, t = r.columns, r.t
    dt = t[1] - t[0]
    mtot = M123 + c["m4"]
    F = np.stack([c["Q"], c["R_L"] + c["R_R"] - mtot * G], axis=1)
    if r.params["mass_flow"] == "comoving":
        F += c["m4_dot"][:, None] * np.stack([c["v4_y"], c["v4_z"]], axis=1)
    P = np.stack([c["P_y"], c["P_z"]], axis=1)
    dP = (P[2:] - P[:-2]) / (2 * dt)
    if not with_flow_term:
        dP -= c["m4_dot"][1:-1, None] * np.stack([c["v4_y"], c["v4_z"]], axis=1)[1:-1]
    res = dP - F[1:-1]
    tm = t[1:-1]
    ev = np.array([e["t"] for e in r.events] + [r.t_stop])
    keep = np.min(np.abs(tm[:, None] - ev[None, :]), axis=1) > 2.5 * dt
    return res[keep], M123 * G


@pytest.mark.parametrize("name", ["V", "V_comoving", "C"])
def test_momentum_balance(tight, name):
    res, scale = _momentum_residual(tight[name])
    assert np.max(np.abs(res)) / scale < 2e-4


@pytest.mark.parametrize("name", ["V", "V_comoving"])
def test_momentum_balance_twin(tight, name):
    res, scale = _momentum_residual(tight[name], with_flow_term=False)
    if name == "V":
        assert np.max(np.abs(res)) / scale > 2e-3
    else:  # comoving: m dv/dt = F, so forgetting m4' v4 in dP/dt is right and the F side is wrong
        res_ok, _ = _momentum_residual(tight[name])
        assert np.max(np.abs(res)) / scale > 10 * np.max(np.abs(res_ok)) / scale


# -- mass-flow law -----------------------------------------------------------------------------
def swing_amplitudes(r):
    """``max |gamma|`` [rad] of each half-swing (between zero crossings of gamma); the last one may
    be incomplete."""
    g = r.q[:, 3]
    zc = np.nonzero(np.sign(g[1:]) != np.sign(g[:-1]))[0] + 1
    edges = [0, *zc, len(g)]
    return [float(np.max(np.abs(g[a:b]))) for a, b in zip(edges[:-1], edges[1:])]


def test_swing_grows_under_paper_law_and_not_comoving(tight):
    paper = swing_amplitudes(tight["V"])[:3]          # complete half-swings in [0, 8] s
    comov = swing_amplitudes(tight["V_comoving"])[:3]
    assert all(b > 1.1 * a for a, b in zip(paper, paper[1:])), paper
    assert all(abs(a / abs(math.radians(-20.0)) - 1) < 5e-3 for a in comov), comov


def test_comoving_changes_the_motion(tight):
    """Twin: the two laws are distinguishable (the check above is not vacuous)."""
    assert abs(tight["V"].q[-1, 3] - tight["V_comoving"].q[-1, 3]) > 0.3


# -- fixed-step RK4 ----------------------------------------------------------------------------
H_LIST = (0.005, 0.01, 0.02, 0.03)
#: an accuracy a user may ask for ("delta <= eps"); both measures pass the accurate h = 0.005
EPS_USER = 1e-5


@pytest.fixture(scope="module")
def rk4_runs():
    return {h: run("crane", RK4(), h=h) for h in H_LIST}


def test_rk4_delta_E_grows_with_h(rk4_runs):
    dE = [rk4_runs[h].delta_E for h in H_LIST]
    assert all(b > a for a, b in zip(dE, dE[1:])), dE
    assert dE[-1] / dE[0] > 50
    assert 1e-7 < dE[-1] < 1e-5            # spec: "near 1e-6 at h = 0.03"
    assert rk4_runs[0.03].t_stop == pytest.approx(8.01)   # N = round(8/0.03) = 267


def test_delta_K_flags_the_large_step(rk4_runs, tight):
    """At eps = 1e-5, delta_E accepts every h; delta_K rejects h = 0.03 (only).

    Both measures share the numerator sup|C|, so delta_K / delta_E is one factor per run (~36 here:
    E ~ 5.5e5 J of mostly gravity energy against ~1.5e4 J of kinetic energy of the swing); what
    differs is where a tolerance cuts.  Independent confirmation against the tight run, before the
    first lift-off: h = 0.03 misses the base heave z by more than eps of its range, h = 0.005 does
    not.  (h = 0.01 and 0.02 miss it by more than eps too, 4e-5 and 6e-4, and are not flagged by
    either measure: the base vibration carries too little energy to dominate either scale.)
    """
    assert all(rk4_runs[h].delta_E < EPS_USER for h in H_LIST)
    assert [rk4_runs[h].delta_K > EPS_USER for h in H_LIST] == [False, False, False, True]
    ref = tight["V"]
    pre = ref.t < 1.7
    rng = np.ptp(ref.q[pre, 1])
    errs = []
    for h in H_LIST:
        r = rk4_runs[h]
        m = r.t < 1.7
        idx = np.rint(r.t[m] / DT_OUT).astype(int)
        errs.append(np.max(np.abs(r.q[m, 1] - ref.q[idx, 1])) / rng)
    assert errs[-1] > 10 * EPS_USER and errs[0] < EPS_USER, errs
    assert all(b > a for a, b in zip(errs, errs[1:])), errs


def test_rk4_plain_events_and_land_on_events(rk4_runs, tight):
    """Plain RK4 records switches between step points (not located); with land_on_events at
    h = 0.005 it lands on the same 14 switches as the tight run, each within h/10 of it."""
    assert all(not e["located"] for e in rk4_runs[0.005].events)
    r = run("crane", RK4(), h=0.005, land_on_events=True)
    ref = [(e["kind"], e["t"]) for e in tight["V"].events]
    got = [(e["kind"], e["t"]) for e in r.events]
    assert [k for k, _ in got] == [k for k, _ in ref]
    assert np.max(np.abs(np.array([s for _, s in got]) - [s for _, s in ref])) < 0.1 * 0.005
    assert r.delta_E < rk4_runs[0.005].delta_E


# -- guards and seeded failures ----------------------------------------------------------------
def test_mass_reaching_zero_is_refused():
    with pytest.raises(InputError, match=r"t = 10 s"):
        run("crane", RK4(), h=0.01, t_end=12.0)
    with pytest.raises(InputError, match=r"t = 10 s"):
        run("crane", DOP853(), t_end=12.0)
    # the constant-mass run has no such limit: 12 s is accepted (it tips before)
    r = run("crane", RK4(), h=0.02, t_end=12.0, params={"load": "constant"})
    assert r.status == "tipped"


def test_bad_parameters_are_input_errors():
    case = get_case("crane")
    for bad in ({"load": "heavy"}, {"mass_flow": "jet"}, {"h_cord": -1}, {"b_L": 1.0},
                {"beta_law": "40 + x"}, {"nope": 1}):
        with pytest.raises(InputError):
            case.resolve(bad)


@pytest.mark.parametrize("mutation", ["gravity_sign", "drop_mass_rate"])
def test_seeded_eom_errors_raise_delta_E(mutation, tight):
    r = tight_run(t_end=2.0, setup=seeded_setup("crane", mutation), output_dt=None)
    assert r.delta_E > 1e4 * tight["V"].delta_E, (mutation, r.delta_E)


def test_prescribed_jib_law_is_accepted():
    """A moving jib (beta(t) law, in deg): C still at round-off with the tight solver."""
    r = run("crane", DOP853(**TIGHT), t_end=1.0, params={"beta_law": "40 + 2*sin(3*t)"})
    assert r.status == "ok" and r.delta_E < 1e-12


def test_tip_over_summary_names_time_and_state():
    """Issue 3: the run ends with status tipped, the time and the state, and the summary line says so."""
    from harness.simulate import run

    r = run("crane", "rk4", h=0.01, params={"load": "constant"})
    line = r.summary_line()
    assert r.status == "tipped" and "status=tipped" in line
    assert "t = 4.02 s" in line and "phi=-0.30" in line and "gamma_dot=" in line
