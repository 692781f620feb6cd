"""Convergence sweeps (harness/sweep.py, harness/orders.py, harness/damping.py).

Independent oracles: the oscillator's exact Bessel solution (orders), the amplification-matrix
theory of each scheme (damping, period), the excavator spec's published RK4 table (machine contrast).
Every check has a twin that shows it can fail.
"""
from __future__ import annotations

import math

import numpy as np
import pandas as pd
import pytest

from harness import sweep as S
from harness.cli import main as cli_main
from harness.damping import DampingSpec, fit_mode, measure
from harness.orders import fit_order, observed_orders

FIXED = ("rk4", "newmark-avg", "newmark-linear", "newmark-damped", "hht", "genalpha")
DECLARED = {"rk4": 4, "newmark-avg": 2, "newmark-linear": 2, "newmark-damped": 1, "hht": 2, "genalpha": 2}


@pytest.fixture(scope="module")
def cache(tmp_path_factory):
    return tmp_path_factory.mktemp("refcache")


@pytest.fixture(scope="module")
def osc(cache):
    """The oscillator's default sweep (mu = 0.05: a time-varying mass, exact Bessel reference)."""
    return S.sweep("oscillator", jobs=2, cache=cache)


# --- orders --------------------------------------------------------------------------------------
@pytest.mark.parametrize("solver", FIXED)
def test_declared_order_on_the_exact_oscillator(osc, solver):
    p = osc.order(solver, "err_ref")
    assert abs(p - DECLARED[solver]) <= 0.2, (solver, p)


def test_order_check_can_fail(osc):
    # twin: the same +-0.2 criterion separates first from second order
    assert abs(osc.order("newmark-damped") - 2) > 0.2
    assert abs(osc.order("rk4") - 2) > 0.2


def test_dop853_tolerance_proportionality(osc):
    o = osc.orders
    row = o[(o.solver == "DOP853") & (o.quantity == "err_ref")].iloc[0]
    assert row["versus"] == "tol"
    assert abs(row["order"] - 1.0) <= 0.2
    assert row["n_points"] >= 3


def test_delta_E_has_its_own_order(osc):
    # RK4's energy error on the oscillator falls faster than its coordinate error (h^5 vs h^4)
    p_E = osc.order("rk4", "delta_E")
    assert 4.6 <= p_E <= 5.4, p_E
    assert p_E > osc.order("rk4", "err_ref") + 0.5
    for s in ("newmark-avg", "newmark-linear", "genalpha"):
        assert abs(osc.order(s, "delta_E") - 2) <= 0.3


def test_h_actually_used_is_recorded(cache):
    # 10 s / 0.03 s is not an integer: the grid is t_n = n h, N = round(t_end / h) = 333
    sw = S.sweep("oscillator", ["rk4"], [0.03], params={"t_end": 10.0}, jobs=1, cache=cache, check=False)
    r = sw.table.iloc[0]
    assert r["h"] == 0.03 and r["n_steps"] == 333
    assert r["t_last"] == pytest.approx(333 * 0.03, abs=1e-12)


def test_order_fit_least_squares_not_log2():
    h = np.array([0.1, 0.07, 0.03, 0.011, 0.004])
    e = 3.0 * h**2.5
    fit = fit_order(h, e)
    assert fit.order == pytest.approx(2.5, abs=1e-12) and fit.n == 5
    orders, notes = observed_orders(h, e)
    assert np.allclose(orders[1:], 2.5) and notes[0] == "coarsest"
    # twin: a fixed log2 ratio (assumes halving) gets these pairs wrong
    log2 = np.log2(e[:-1] / e[1:])
    assert np.all(np.abs(log2 - 2.5) > 0.3)


def test_round_off_pairs_are_flagged_not_ordered():
    h = np.array([0.08, 0.04, 0.02, 0.01, 0.005])
    e = 1e-3 * h**4
    e[3:] = [3e-13, 2e-13]                    # the last two hit the floor
    orders, notes = observed_orders(h, e, floor=1e-13)
    assert notes[3] == "round-off" and notes[4] == "round-off" and np.isnan(orders[3:]).all()
    assert np.allclose(orders[1:3], 4.0)
    fit = fit_order(h, e, floor=1e-13)
    assert fit.order == pytest.approx(4.0, abs=1e-9) and fit.x_min == 0.02
    # twin: without the floor the stagnating pair would be reported with a meaningless order
    bogus, _ = observed_orders(h, e, floor=0.0)
    assert np.isfinite(bogus[4]) and bogus[4] < 1.0


def test_pre_asymptotic_points_are_left_out():
    h = np.array([0.2, 0.1, 0.05, 0.025, 0.0125])
    e = np.minimum(1e-2 * h**2, 2e-4)        # saturated at the largest h
    fit = fit_order(h, e)
    assert fit.order == pytest.approx(2.0, abs=1e-9) and fit.x_max == 0.1 and fit.n == 4


# --- damping against theory ----------------------------------------------------------------------
@pytest.fixture(scope="module")
def sdof(cache):
    """Linear SDOF (mu = 0): every fixed-step scheme at Omega = 1, 0.5, 0.2."""
    return S.sweep("oscillator", list(FIXED), [0.1, 0.05, 0.02], params={"mu": 0, "t_end": 10.0},
                   jobs=2, cache=cache, check=False)


def _rel(a, b):
    return np.abs(np.asarray(a, float) / np.asarray(b, float) - 1.0)


def test_measured_damping_equals_theory(sdof):
    t = sdof.table
    assert len(t) == 18 and t["amp_ratio_theory"].notna().all()
    assert np.all(t["Omega"].values == pytest.approx(10.0 * t["h"].values))
    # decay of the fitted mode over the run vs |lambda|^n of the amplification matrix
    assert np.max(_rel(t["amp_decay"], t["amp_ratio_theory"])) < 1e-3
    # the amplitude itself also carries the scheme's start-up amplitude (its first step)
    assert np.max(_rel(t["amp_ratio"], t["amp_ratio_theory"] * t["amp_start_theory"])) < 1e-3
    assert np.max(_rel(t["rho_meas"], t["rho"])) < 1e-3
    pe = t["period_err_theory"].values
    assert np.max(_rel(t["period_err"], pe)) < 1e-3
    # damping-free schemes show none; the dissipative ones do
    free = t[t.solver.isin(["newmark-avg", "newmark-linear"])]
    assert np.allclose(free["amp_ratio"], 1.0, atol=1e-9)
    assert (t[t.solver == "newmark-damped"]["amp_ratio"] < 0.4).all()


def test_damping_check_can_fail(sdof):
    # twin: the theory of a neighbouring parameter (HHT alpha -0.1 instead of -0.05, RK4 at 1 % larger
    # Omega) is rejected by the same 1e-3 criterion
    from solvers.amplification import theory_columns

    r = sdof.table[(sdof.table.solver == "hht") & (sdof.table.h == 0.05)].iloc[0]
    wrong = theory_columns("hht", r["Omega"], alpha=-0.1)["amp_ratio"] ** round(10 / 0.05)
    assert _rel(r["amp_decay"], wrong) > 1e-3
    r = sdof.table[(sdof.table.solver == "rk4") & (sdof.table.h == 0.05)].iloc[0]
    wrong = theory_columns("rk4", 1.01 * r["Omega"])
    assert _rel(r["period_err"], wrong["period_err"]) > 1e-3


def test_rk4_large_h_damps_and_delta_K_flags_it(sdof):
    t = sdof.table[sdof.table.solver == "rk4"].set_index("h")
    assert t.loc[0.1, "amp_ratio"] < 0.6 and t.loc[0.02, "amp_ratio"] > 0.999
    assert t.loc[0.1, "delta_K"] > 100 * t.loc[0.02, "delta_K"]


def test_fit_mode_on_a_synthetic_damped_mode():
    n = np.arange(200)
    lam = 0.995 * np.exp(0.3j)
    x = np.real((0.2 - 0.05j) * lam**n)
    m = fit_mode(0.01 * n, x)
    assert abs(m.lam - lam) < 1e-12 and abs(m.c - (0.2 - 0.05j)) < 1e-12
    assert m.period == pytest.approx(2 * math.pi * 0.01 / 0.3, rel=1e-12)
    spec = DampingSpec("x", window=("last", 0.5))
    ref = np.real((0.2 - 0.05j) * np.exp(0.3j * n))
    out = measure(spec, 0.01 * n, x, ref, 0.01 * 199)
    assert out["amp_ratio"] == pytest.approx(0.995**199, rel=1e-10)


# --- jobs, failures, bad input, cache --------------------------------------------------------------
def _csv_without_wall(path):
    df = pd.read_csv(path)
    return df.drop(columns=[c for c in df.columns if c == "wall_s"])


def test_jobs_1_and_2_give_identical_tables(cache, tmp_path):
    kw = dict(solvers=["rk4", "newmark-avg", "DOP853"], hs=[0.04, 0.02, 0.01], tols=[1e-6, 1e-8],
              params={"t_end": 2.0}, cache=cache)
    S.sweep("oscillator", jobs=1, out=tmp_path / "j1", **kw)
    S.sweep("oscillator", jobs=2, out=tmp_path / "j2", **kw)
    for name in ("convergence.csv", "work_precision.csv"):
        a, b = _csv_without_wall(tmp_path / "j1" / name), _csv_without_wall(tmp_path / "j2" / name)
        pd.testing.assert_frame_equal(a, b, check_exact=True)
    assert (tmp_path / "j1" / "orders.csv").read_text() == (tmp_path / "j2" / "orders.csv").read_text()
    # twin: the comparison sees a one-ulp change
    a = _csv_without_wall(tmp_path / "j1" / "convergence.csv")
    b = a.copy()
    b.loc[0, "err_ref"] = np.nextafter(b.loc[0, "err_ref"], 1.0)
    with pytest.raises(AssertionError):
        pd.testing.assert_frame_equal(a, b, check_exact=True)


def test_contract_columns(osc):
    need = ["case", "solver", "h", "delta_E", "max_abs_C", "err_ref", "order", "amp_ratio",
            "period_err", "n_rhs", "wall_s", "status", "delta_K", "tol"]
    assert all(c in osc.table.columns for c in need)
    assert osc.reference["kind"] == "exact"
    assert osc.reference["agreement"] < 1e-9      # DOP853 tight against the Bessel solution


def test_failed_run_is_a_row_not_the_end(cache):
    # Newton capped at one iteration cannot converge on the (nonlinear) pendulum
    sw = S.sweep("pendulum", ["newmark-avg:max_iter=1", "rk4"], [0.05, 0.025], jobs=2, cache=cache,
                 check=False)
    t = sw.table
    assert (t[t.solver == "newmark-avg:max_iter=1"]["status"] == "failed").all()
    assert (t[t.solver == "rk4"]["status"] == "ok").all() and t[t.solver == "rk4"]["err_ref"].notna().all()


def test_exception_in_a_run_is_recorded(cache, monkeypatch):
    import harness.simulate as sim

    real = sim.run

    def flaky(case, solver, h=None, **kw):
        if h == 0.02:
            raise RuntimeError("boom")
        return real(case, solver, h=h, **kw)

    monkeypatch.setattr(sim, "run", flaky)
    sw = S.sweep("oscillator", ["rk4"], [0.04, 0.02, 0.01], jobs=1, cache=cache, check=False)
    t = sw.table.set_index("h")
    assert t.loc[0.02, "status"] == "error" and "boom" in t.loc[0.02, "message"]
    assert t.loc[0.04, "status"] == "ok" and t.loc[0.01, "status"] == "ok"
    assert np.isnan(t.loc[0.01, "order"])         # its neighbour failed: no order


@pytest.mark.parametrize("argv", [
    ["--solvers", "rk4,nosuchsolver", "--h", "0.01"],
    ["--solvers", "rk4", "--h", ""],
    ["--solvers", "rk4", "--h", "0.01,-0.005"],
    ["--solvers", "rk4", "--h", "0"],
    ["--solvers", "rk4", "--h", "0.01,abc"],
    ["--solvers", "rk4", "--h", "0.01", "--jobs", "0"],
    ["--solvers", "rk4", "--h", "0.01", "--set", "nokey=1"],
    ["--solvers", "DOP853", "--tols", "1e-6,0"],
    ["--solvers", "rk4", "--h", "0.01", "--executor", "dask"],
    ["--solvers", "rk4", "--h", "0.01", "--executor", "spark"],
    ["--solvers", "rk4,rk4", "--h", "0.01"],
])
def test_bad_input_exits_2_and_writes_nothing(tmp_path, monkeypatch, capsys, argv):
    monkeypatch.setenv("HARNESS_CACHE", str(tmp_path / "cache"))
    out = tmp_path / "out"
    assert cli_main(["sweep", "oscillator", *argv, "--out", str(out)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("error:")
    assert not out.exists() and not (tmp_path / "cache").exists()


def test_cli_writes_the_files(tmp_path, monkeypatch, capsys):
    monkeypatch.setenv("HARNESS_CACHE", str(tmp_path / "cache"))
    out = tmp_path / "out"
    rc = cli_main(["sweep", "oscillator", "--solvers", "rk4,DOP853", "--h", "0.02,0.01",
                   "--tols", "1e-6,1e-7", "--jobs", "1", "--set", "t_end=2", "--out", str(out), "--quiet"])
    assert rc == 0
    for f in ("convergence.csv", "orders.csv", "work_precision.csv", "reference.json", "sweep.json"):
        assert (out / f).exists()
    df = pd.read_csv(out / "convergence.csv")
    assert list(df["solver"]) == ["rk4", "rk4", "DOP853", "DOP853"]
    assert "fitted orders" in capsys.readouterr().out


def test_reference_cache_key(tmp_path):
    from harness.case import get_case

    case = get_case("pendulum")          # no exact solution: a tight DOP853 reference
    a = S.get_reference(case, {"t_end": 2.0}, 2.0, 0.01, cache=tmp_path, check=False)
    assert a.kind == "solver" and a.info["cache"]["hit"] is False and a.status == "ok"
    assert a.info["delta_E"] < 1e-12
    b = S.get_reference(case, {"t_end": 2.0}, 2.0, 0.01, cache=tmp_path, check=False)
    assert b.info["cache"]["hit"] is True and np.array_equal(a.q, b.q)
    # a different parameter, interval or grid is a different entry
    c = S.get_reference(case, {"t_end": 2.0, "mu": 0.4}, 2.0, 0.01, cache=tmp_path, check=False)
    assert c.info["cache"]["hit"] is False and not np.array_equal(a.q, c.q)
    assert len(list(tmp_path.glob("ref-pendulum-*.npz"))) == 2
    # the key stored in the file is verified: a tampered entry is recomputed, not used
    path = a.info["cache"]["path"]
    with np.load(path) as z:
        data = {k: z[k] for k in z.files}
    data["key"] = np.array(str(data["key"]).replace('"harness"', '"harnesX"'))
    data["q"] = data["q"] * 0
    np.savez(path, **data)
    d = S.get_reference(case, {"t_end": 2.0}, 2.0, 0.01, cache=tmp_path, check=False)
    assert d.info["cache"]["hit"] is False and np.array_equal(d.q, a.q)
    assert S.reference_key(case, case.resolve({}), 2.0, 0.01, False)["harness"]


def test_common_grid():
    assert S.common_grid([0.03, 0.02, 0.01, 0.005, 0.0025]) == pytest.approx(0.0025)
    assert S.common_grid([0.04, 0.03]) == pytest.approx(0.01)
    assert S.common_grid([0.1, 0.1 / 3]) == pytest.approx(0.1 / 3)


# --- dask ------------------------------------------------------------------------------------------
def test_dask_executor_matches_local(cache):
    distributed = pytest.importorskip("distributed", reason="dask.distributed not installed "
                                                            "(pip install 'harness[dask]')")
    kw = dict(solvers=["rk4", "DOP853"], hs=[0.04, 0.02], tols=[1e-6], params={"t_end": 2.0},
              cache=cache, check=False)
    local = S.sweep("oscillator", jobs=1, **kw).table
    with distributed.LocalCluster(n_workers=1, threads_per_worker=1, processes=False, protocol="tcp",
                                  host="127.0.0.1", dashboard_address=None) as cl:
        remote = S.sweep("oscillator", executor="dask", scheduler=cl.scheduler_address, **kw).table
    pd.testing.assert_frame_equal(local.drop(columns="wall_s"), remote.drop(columns="wall_s"),
                                  check_exact=True)


# --- machine cases (slow) --------------------------------------------------------------------------
@pytest.mark.slow
def test_excavator_reproduces_the_spec_table(cache):
    sw = S.sweep("excavator", ["rk4"], [0.03, 0.02, 0.01, 0.005], jobs=2, cache=cache, check=False)
    t = sw.table.set_index("h")
    # spec: delta_E 1.1e-8 / 9.5e-9 / 2.5e-9 / 9.5e-11; y-amplitude ratio 0.75 / 0.83 / 0.998 / 1.000
    for h, dE, amp in ((0.03, 1.1e-8, 0.75), (0.02, 9.5e-9, 0.83), (0.01, 2.5e-9, 0.998),
                       (0.005, 9.5e-11, 1.000)):
        assert t.loc[h, "delta_E"] == pytest.approx(dE, rel=0.06)
        assert t.loc[h, "amp_ratio"] == pytest.approx(amp, abs=0.006 if amp < 0.9 else 0.0015)
    assert t.loc[0.03, "delta_E"] > 10 * t.loc[0.005, "delta_E"]
    assert t.loc[0.03, "delta_K"] > 10 * t.loc[0.005, "delta_K"]
    assert t.loc[0.03, "err_ref"] > 10 * t.loc[0.005, "err_ref"]


@pytest.mark.slow
def test_crane_contrast(cache):
    sw = S.sweep("crane", ["rk4"], [0.03, 0.005], jobs=2, cache=cache, check=False)
    t = sw.table.set_index("h")
    assert (t["status"] == "ok").all()
    assert t.loc[0.03, "delta_E"] > 10 * t.loc[0.005, "delta_E"]
    assert t.loc[0.03, "amp_ratio"] < t.loc[0.005, "amp_ratio"]
    assert abs(t.loc[0.005, "amp_ratio"] - 1) < 1e-3


# --- each solver's own tolerance settings (solvers.base.Param.tolerance) -----------------------------
def test_sweep_varies_each_solvers_declared_tolerance(cache):
    """rk4-energy's tolerance is ``eps`` (no rtol/atol; the sweep crashed on it with a KeyError):
    the sweep varies it, and rk4-energy's own claim holds at each (delta_E <= eps, within a factor
    30 of it: measured 0.34-0.35 eps); DOP853 gets rtol = tol and atol = atol_ratio * tol."""
    sw = S.sweep("oscillator", ["rk4-energy", "DOP853"], tols=[1e-5, 1e-7], params={"t_end": 2.0},
                 jobs=1, cache=cache, check=False)
    t = sw.table
    e, d = t[t.solver == "rk4-energy"], t[t.solver == "DOP853"]
    assert list(e.tol) == [1e-5, 1e-7] and list(e.rtol) == [1e-5, 1e-7] and e.atol.isna().all()
    assert all(e.status == "ok") and all(e.delta_E <= e.tol) and all(e.delta_E > e.tol / 30)
    assert list(d.rtol) == [1e-5, 1e-7] and list(d.atol) == pytest.approx([1e-8, 1e-10])
    one = S.sweep("oscillator", ["rk4-energy:eps=1e-6"], tols=[1e-5, 1e-7], params={"t_end": 2.0},
                  jobs=1, cache=cache, check=False).table        # a spec with its own eps: one run
    assert list(one.tol) == [1e-6]


def test_cli_sweep_of_rk4_energy(tmp_path, monkeypatch, capsys):
    monkeypatch.setenv("HARNESS_CACHE", str(tmp_path / "cache"))
    rc = cli_main(["sweep", "oscillator", "--solvers", "rk4-energy", "--tols", "1e-5,1e-6", "--jobs",
                   "1", "--set", "t_end=2", "--out", str(tmp_path / "out"), "--quiet"])
    assert rc == 0 and "Traceback" not in capsys.readouterr().err


def test_solver_tolerance_roles():
    """Declared roles, the solve_ivp naming convention as the fallback, and a role a solver lacks
    as one SettingsError line."""
    from solvers import make_solver
    from solvers.base import SettingsError

    assert make_solver("rk4-energy").tolerance_settings() == {"eps": "relative"}
    assert make_solver("DOP853").tolerance_settings() == {"rtol": "relative", "atol": "absolute"}
    assert make_solver("rk4").tolerance_settings() == {}
    assert make_solver("rk4-energy").with_tolerances(1e-6).spec == "rk4-energy:eps=1e-06"
    assert make_solver("Radau:rtol=1e-5").scaled_tolerances(0.01).spec == "Radau:rtol=1e-07:atol=1e-12"
    with pytest.raises(SettingsError, match="no absolute tolerance for atol") as exc:
        make_solver("rk4-energy").with_tolerances(atol=1e-9)
    assert "\n" not in str(exc.value) and "eps (relative)" in str(exc.value)


def test_a_sweep_says_when_its_orders_are_degraded_by_unlanded_switches(capsys):
    """Issue 32 item 1: the runs' stepping warnings reach the sweep's table, convergence.csv, the
    fitted orders and the printed table; landed steps carry none."""
    from harness.sweep.cli import format_table
    from testmodels import BouncingBall

    plain = S.sweep(BouncingBall(), solvers="rk4", hs=[0.004, 0.002, 0.001], jobs=1, cache=False,
                  check=False, progress=False)
    assert all("contact switch(es) fall inside fixed steps" in w for w in plain.table["warnings"])
    o = plain.orders.set_index("quantity").loc["err_ref"]
    assert o["n_warned"] == 3 and "not the method's order" in o["note"] and o["order"] < 2.5
    text = format_table(plain)
    assert "WARNING: 3 of 3 runs step across" in text
    assert "WARNING (rk4 0.004, rk4 0.002, rk4 0.001): 3 contact switch(es)" in text
    landed = S.sweep(BouncingBall(), solvers="rk4", hs=[0.004, 0.002, 0.001], jobs=1, cache=False,
                   check=False, progress=False, land_on_events=True)
    assert not any(landed.table["warnings"]) and "WARNING" not in format_table(landed)
    assert landed.orders.set_index("quantity").loc["err_ref", "order"] > 3.5
