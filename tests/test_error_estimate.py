"""harness.error_estimate and the stepping warnings of harness.blind_spots.

Oracles: the oscillator's exact Bessel solution (``cases/oscillator.py``) and the theory of step
doubling (``|q_h - q_{h/2}| = (1 - 2^-p) e(h)`` for a method of order ``p`` on a smooth problem); on
the crane, the tight located reference has 14 switches and the switch count of a plain run is
recounted from the pad compressions on its steps.  Twins: an estimate that reuses the same step
(``H_FACTOR = 1``) or the same tolerances (``TOL_FACTOR = 1``) fails the same predicates; a warning
that counts located switches too fails on the landed run.
"""
import dataclasses
import json

import numpy as np
import pytest

from harness import blind_spots, error_estimate
from harness.case import get_case
from harness.error_estimate import coordinate_units, estimate, events_agree
from harness.simulate import run

CRANE_H = 0.0025


def warned_switches(r) -> int:
    """The switch count the stepping warning states (0 without one)."""
    for w in r.warnings:
        if "contact switch(es) fall inside fixed steps" in w:
            return int(w.split()[0])
    return 0


def gap_sign_changes(r) -> int:
    """Switches recounted from the run's arrays: sign changes of the pad compressions between
    consecutive step points (an independent count of what the run crossed inside steps)."""
    n = 0
    for col in ("u_L", "u_R"):
        u = np.asarray(r.columns[col])
        n += int(np.count_nonzero((u[1:] > 0) != (u[:-1] > 0)))
    return n


def plain_is_flagged(est) -> bool:
    """The issue's demand on plain RK4 at h = 0.0025 on the crane."""
    return (warned_switches(est.run) > 0 and est.err_est > 1e-6 and not est.events_agree)


def landed_is_trusted(est) -> bool:
    return warned_switches(est.run) == 0 and est.err_est < 1e-7 and est.events_agree


def oscillator_ratios(hs, solver="rk4"):
    """``err_est / true error`` (max over the run's points, against the Bessel solution)."""
    case = get_case("oscillator")
    sol = case.exact(case.resolve({}))
    out = []
    for h in hs:
        est = estimate(case, solver, h=h, backend="python") if h else estimate(case, solver)
        x, _ = sol(est.run.t)
        out.append(est.err_est / float(np.max(np.abs(est.run.q[:, 0] - x))))
    return out


# -- the crane: plain against landed RK4 -------------------------------------------------------
@pytest.fixture(scope="module")
def crane_plain():
    return estimate("crane", "rk4", h=CRANE_H, backend="python")


@pytest.fixture(scope="module")
def crane_landed():
    return estimate("crane", "rk4", h=CRANE_H, land_on_events=True)


def test_crane_plain_rk4_is_warned_and_flagged(crane_plain):
    est = crane_plain
    assert plain_is_flagged(est), est.run.summary_line()
    # the warning states what the run crossed: recounted from its own pad compressions
    assert warned_switches(est.run) == gap_sign_changes(est.run) == 18
    assert est.refined["n_events"] == 14 and est.refined["h"] == CRANE_H / 2
    assert est.err_est_by_coord["y"]["unit"] == "m" and est.err_est_by_coord["phi"]["unit"] == "rad"
    assert est.err_est == max(v["value"] for v in est.err_est_by_coord.values())
    line = est.run.summary_line()
    assert "err_est=" in line and "events_agree=False" in line and "WARNING: 18 contact" in line
    # non-converging: delta_E falls far less than RK4's 2^4 when h halves, and it says so
    assert est.delta_E_ratio < 8 and any("asymptotic" in w for w in est.run.warnings)


def test_crane_landed_rk4_is_not_warned_and_trusted(crane_landed):
    est = crane_landed
    assert landed_is_trusted(est), est.run.summary_line()
    assert len(est.run.events) == est.refined["n_events"] == 14
    assert est.run.warnings == []
    assert est.delta_E_ratio > 8


def test_twin_an_estimate_at_the_same_h_misses_the_plain_run(monkeypatch, crane_plain):
    """Seeded failure: the 'finer' run at the same h is the run itself: err_est = 0, the events
    agree, and the plain run is no longer flagged."""
    monkeypatch.setattr(error_estimate, "H_FACTOR", 1.0)
    twin = estimate("crane", "rk4", h=CRANE_H, backend="python",
                    coarse=dataclasses.replace(crane_plain.run, warnings=[], error_estimate=None))
    assert twin.err_est == 0.0 and twin.events_agree
    assert not plain_is_flagged(twin)


def test_twin_a_warning_that_counts_located_switches_fails_on_the_landed_run(crane_landed):
    """Seeded failure: a stepping warning that ignores ``located`` warns on the landed run."""
    r = crane_landed.run
    seeded = dataclasses.replace(r, events=[{**e, "located": False} for e in r.events], warnings=[])
    seeded.warnings = blind_spots.stepping_warnings(seeded.events, seeded.stats, seeded.t_stop,
                                                    lambda a, b: [])
    assert warned_switches(seeded) == 14
    assert not landed_is_trusted(dataclasses.replace(crane_landed, run=seeded))


# -- the oscillator: smooth, exact ---------------------------------------------------------------
def test_oscillator_estimate_is_step_doubling_theory():
    """Within a factor 2 of the true error at three step sizes, and at RK4's (1 - 2^-4) = 15/16."""
    ratios = oscillator_ratios([0.02, 0.01, 0.005])
    assert all(0.5 <= q <= 2.0 for q in ratios), ratios
    assert np.allclose(ratios, 15 / 16, rtol=0.01), ratios


def test_second_order_estimate_is_three_quarters():
    """Newmark average acceleration (order 2): the estimate is (1 - 2^-2) of the error."""
    ratios = oscillator_ratios([0.01, 0.005], "newmark-avg")
    assert np.allclose(ratios, 3 / 4, rtol=0.01), ratios


def test_twin_an_estimate_at_the_same_h_fails_on_the_oscillator(monkeypatch):
    monkeypatch.setattr(error_estimate, "H_FACTOR", 1.0)
    ratios = oscillator_ratios([0.02, 0.01, 0.005])
    assert not all(0.5 <= q <= 2.0 for q in ratios), ratios


def test_adaptive_estimate_tightens_the_tolerances(monkeypatch):
    (q,) = oscillator_ratios([None], "DOP853:rtol=1e-6:atol=1e-8")
    assert 0.5 <= q <= 2.0, q
    est = estimate("oscillator", "DOP853:rtol=1e-6:atol=1e-8")
    assert est.fine.settings["rtol"] == pytest.approx(1e-8) and est.fine.settings["atol"] == pytest.approx(1e-10)
    monkeypatch.setattr(error_estimate, "TOL_FACTOR", 1.0)          # twin: the same tolerances
    (q_twin,) = oscillator_ratios([None], "DOP853:rtol=1e-6:atol=1e-8")
    assert not 0.5 <= q_twin <= 2.0


def oscillator_true_error(solver, **kw) -> float:
    """``max |x - x_exact|`` of the oscillator run with ``solver`` and ``kw`` on its output points,
    against the Bessel solution: the independent source of the ``err_est`` values below."""
    case = get_case("oscillator")
    r = run(case, solver, **kw)
    x, _ = case.exact(case.resolve({}))(r.t)
    return float(np.max(np.abs(r.q[:, 0] - x)))


#: RK4's step-doubling estimate is (1 - 2^-4) of the true error on a smooth problem (measured at
#: h = 0.01 on the oscillator: 0.93749); 1 % allows the next order's term and still rejects an
#: estimate against h/4 (255/256, 6 % off) or at the same h (0)
RK4_ESTIMATE = 15 / 16

# -- events_agree, units ---------------------------------------------------------------------------
class _R:
    def __init__(self, events, h=0.01):
        self.events = [{"t": t, "contact": c, "kind": k} for t, c, k in events]
        self.stats = {"h": h}
        self.step_t = np.arange(0, 1.0001, h if h else 0.05)


def test_events_agree_within_one_coarse_step():
    a = _R([(0.500, "L", "opening"), (0.700, "L", "closing")])
    assert events_agree(a, _R([(0.505, "L", "opening"), (0.691, "L", "closing")], 0.005))
    assert not events_agree(a, _R([(0.515, "L", "opening"), (0.700, "L", "closing")], 0.005))
    assert not events_agree(a, _R([(0.500, "R", "opening"), (0.700, "L", "closing")], 0.005))
    assert not events_agree(a, _R([(0.500, "L", "opening")], 0.005))
    adaptive = _R([(0.52, "L", "opening")], None)           # steps of 0.05 s around the event
    assert events_agree(adaptive, _R([(0.56, "L", "opening")], None))
    assert not events_agree(adaptive, _R([(0.58, "L", "opening")], None))


def test_coordinate_units_from_the_model():
    units = {c: coordinate_units(get_case(c).setup({}).problem.model) for c in ("crane", "oscillator", "pendulum")}
    assert units["crane"] == {"y": "m", "z": "m", "phi": "rad", "gamma": "rad"}
    assert units["oscillator"] == {"x": "m"} and units["pendulum"] == {"theta": "rad"}


# -- the stepping warning on both backends, breakpoints, modes --------------------------------------
def test_stepping_warning_is_the_same_on_both_backends():
    pytest.importorskip("numba")
    from test_fast import Bouncer    # breakpoints 0.3, 0.6 s, a unilateral spring, a stop at 0.8 s

    a = run(Bouncer(), "rk4", backend="python")
    b = run(Bouncer(), "rk4", backend="numba")
    assert b.stats["backend"] == "numba" and a.warnings == b.warnings
    assert warned_switches(a) == len(a.events) > 0
    assert any(w.startswith("2 law breakpoint(s)") for w in a.warnings)
    aware = run(Bouncer(), "rk4", breakpoint_aware=True, backend="python")
    assert warned_switches(aware) > 0 and not any("breakpoint(s)" in w for w in aware.warnings)
    for r in (run(Bouncer(), "rk4", land_on_events=True), run(Bouncer(), "DOP853")):
        assert warned_switches(r) == 0 and not any("breakpoint(s)" in w for w in r.warnings)


# -- CLI and gate ------------------------------------------------------------------------------------
def test_cli_error_estimate_writes_the_keys(tmp_path, capsys):
    """The CLI's err_est (line and summary.json) is RK4's step-doubling estimate of the run's true
    error, which the Bessel solution gives (``RK4_ESTIMATE`` of it, to 1 %)."""
    from harness.cli import main

    out = tmp_path / "o"
    assert main(["run", "oscillator", "--h", "0.01", "--error-estimate", "--out", str(out)]) == 0
    line = capsys.readouterr().out.splitlines()[0]
    s = json.loads((out / "summary.json").read_text())
    true = oscillator_true_error("rk4", h=0.01)
    assert s["err_est"] == pytest.approx(RK4_ESTIMATE * true, rel=1e-2) and s["events_agree"] is True
    assert f"err_est={s['err_est']:.3e}" in line and "events_agree=True" in line
    assert s["err_est_by_coord"] == {"x": {"value": s["err_est"], "unit": "m"}}
    assert s["err_est_refined_run"]["h"] == 0.005 and s["delta_E_ratio"] > 16


@pytest.mark.parametrize("args,needle", [
    (["--solver", "DOP853:rtol=1e-13"], "below the"),
    (["--solver", "DOP853:rtol=1e-10:atol=nan"], "atol"),
])
def test_cli_error_estimate_bad_input(tmp_path, capsys, args, needle):
    from harness.cli import main

    out = tmp_path / "never"
    assert main(["run", "oscillator", *args, "--error-estimate", "--out", str(out)]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and needle in err and "Traceback" not in err
    assert not out.exists()


def test_refined_output_grid_that_does_not_fit_is_bad_input(monkeypatch):
    """An output grid the finer run cannot write (a refinement to 0.4 h with output_dt = h) is one
    InputError naming the finer run."""
    from harness.case import InputError

    monkeypatch.setattr(error_estimate, "H_FACTOR", 0.4)
    with pytest.raises(InputError, match="finer run.*multiple"):
        estimate("oscillator", "rk4", h=0.01, output_dt=0.01)


def _gate_file(tmp_path, bound, extra=""):
    f = tmp_path / "gate.toml"
    f.write_text(f'[[check]]\ncase = "oscillator"\nsolver = "rk4"\nh = 0.01\nerr_est_max = {bound}\n{extra}')
    return f


def test_gate_err_est_max(tmp_path):
    from harness import gate

    res = gate.evaluate(gate.load_config(_gate_file(tmp_path, 1e-4)))
    r = [x for x in res if x.quantity == "err_est"][0]
    # the gate measures RK4's estimate of the true error (Bessel solution): RK4_ESTIMATE of it
    assert r.passed and r.measured == pytest.approx(
        RK4_ESTIMATE * oscillator_true_error("rk4", h=0.01), rel=1e-2)
    res = gate.evaluate(gate.load_config(_gate_file(tmp_path, 1e-5)))       # twin: a bound below it
    assert not [x for x in res if x.quantity == "err_est"][0].passed


def test_gate_err_est_max_adaptive(tmp_path):
    """An adaptive check: compared on the case's grid (the gate's run has none), tolerances / 100.

    The finer run is far more accurate than the run, so the estimate is the run's true error on
    the case's grid ``t = k h`` (Bessel solution) to 5 % (measured 1 %: the finer run's own error;
    an estimate against tolerances / 10 is off by 9 %)."""
    from harness import gate

    solver = "DOP853:rtol=1e-6:atol=1e-8"
    f = tmp_path / "gate.toml"
    f.write_text(f'[[check]]\ncase = "oscillator"\nsolver = "{solver}"\nerr_est_max = 1e-5\n')
    (r,) = [x for x in gate.evaluate(gate.load_config(f)) if x.quantity == "err_est"]
    true = oscillator_true_error(solver, output_dt=get_case("oscillator").h)
    assert r.passed and r.measured == pytest.approx(true, rel=5e-2)


@pytest.mark.parametrize("bound,extra,needle", [(-1, "", "must be > 0"),
                                                (1e-4, "err_ref_max = 1e-3\n", "check of its own")])
def test_gate_err_est_max_bad_config(tmp_path, bound, extra, needle):
    from harness import gate
    from harness.case import InputError

    with pytest.raises(InputError, match=needle):
        gate.load_config(_gate_file(tmp_path, bound, extra))
