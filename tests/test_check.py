"""Tests of ``harness check`` (harness/trajectory_check.py): the oracle on trajectories computed
elsewhere.

Independent references: trajectories of the variable-mass double pendulum from sympy.physics.mechanics'
KanesMethod + scipy DOP853 (``tests/kane_double_pendulum.py``, a formulation that shares nothing with
the harness's Nielsen generator), the harness's own runs (whose ``delta_E`` is integrated with the
solver), and Exudyn (a C++ engine) when it is installed.  Seeded failures: the other mass-flow law, a
velocity column scaled by 1.001, a model parameter off by 5 %, shuffled rows.
"""
from __future__ import annotations

import json
import os
import sys

import numpy as np
import pandas as pd
import pytest

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))

from kane_double_pendulum import trajectory  # noqa: E402

from examples.double_pendulum import DoublePendulum  # noqa: E402
from harness import check  # noqa: E402
from harness.case import InputError  # noqa: E402
from harness.cli import main as cli  # noqa: E402
from harness.simulate import run  # noqa: E402

CASE = DoublePendulum()
T_END = 5.0


@pytest.fixture(scope="module")
def kane():
    """KanesMethod trajectories on a 1 ms grid over 5 s: tight and loose under the paper's law,
    tight comoving."""
    return {"tight": trajectory(1e-12, "paper", t_end=T_END), "loose": trajectory(1e-5, "paper", t_end=T_END),
            "comoving": trajectory(1e-12, "comoving", t_end=T_END)}


@pytest.fixture(scope="module")
def tight_check(kane):
    return check(kane["tight"], CASE)


def test_independent_tight_trajectory_checks_to_round_off(tight_check):
    assert tight_check.delta_E < 1e-9
    assert tight_check.accelerations == "model"
    assert not tight_check.quadrature_limited


def test_loose_trajectory_is_graded_not_failed(kane):
    r = check(kane["loose"], CASE)
    assert 1e-8 < r.delta_E < 1e-3


def test_mass_flow_law_is_told_apart(kane):
    """A comoving trajectory is not a solution of the paper's law, and is one of the comoving law."""
    assert check(kane["comoving"], CASE).delta_E > 1e-3
    assert check(kane["comoving"], CASE, params={"mass_flow": "comoving"}).delta_E < 1e-9
    # and the other way round
    assert check(kane["tight"], CASE, params={"mass_flow": "comoving"}).delta_E > 1e-3


def test_scaled_velocity_column_is_flagged(kane, tight_check):
    """Twin: one velocity column 0.1 % off (a unit or export slip) is flagged at once."""
    bad = dict(kane["tight"])
    bad["theta2_dot"] = bad["theta2_dot"] * 1.001
    r = check(bad, CASE, max_delta_E=1e-9)
    assert r.delta_E > 1e4 * tight_check.delta_E
    assert not r.passed and r.exceeded[0][0] == "delta_E"
    assert check(kane["tight"], CASE, max_delta_E=1e-9).passed


def test_quadrature_estimate_below_measure_at_1ms_and_limit_at_50ms(kane, tight_check):
    r = tight_check
    assert r.quadrature_error < r.max_abs_C
    coarse = check({k: v[::50] for k, v in kane["tight"].items()}, CASE)
    assert coarse.quadrature_limited
    assert coarse.spacing_needed < 0.05
    assert coarse.quadrature_error > 0.1 * coarse.max_abs_C
    assert "LIMITED BY SAMPLING" in coarse.summary_line()


@pytest.fixture(scope="module")
def bumper_exports():
    """The bumper cart (``tests/testmodels.py``, 12 contacts of 31 ms in 5 s) run tight and exported
    every 0.5 ms, without and with the damper gated by the bumper: ``{d_b: (columns, check)}``."""
    from testmodels import BumperCart

    out = {}
    for d_b in (0.0, 20.0):
        r = run(BumperCart(), "DOP853:rtol=1e-12:atol=1e-14", output_dt=0.0005, params={"d_b": d_b})
        df = r.to_dataframe()
        cols = {c: df[c].to_numpy() for c in df.columns}
        out[d_b] = cols, check(cols, BumperCart(), params={"d_b": d_b})
    return out


def _actual_quadrature_error(exports, d_b, every):
    """``(check of every ``every``-th sample, its actual quadrature error [J])``: the largest
    difference of its ``C`` to that of the 0.5 ms export (whose own is below 1e-10 J)."""
    from testmodels import BumperCart

    cols, fine = exports[d_b]
    coarse = check({c: v[::every] for c, v in cols.items()}, BumperCart(), params={"d_b": d_b})
    return coarse, float(np.max(np.abs(coarse.C - fine.C[::every])))


@pytest.mark.parametrize("d_b", [0.0, 20.0])
def test_quadrature_estimate_covers_short_contact_segments(bumper_exports, d_b):
    """Issue 32 item 8: at 10 ms each contact holds three samples, fewer than the rule's six, and is
    integrated on interpolated states; the estimate is at least the actual quadrature error (a
    bound: measured 4.4x without the damper, 3.3x with it, where the rates jump at the switches)
    and at most 20x it.  Without the short-segment term it read 3.5e-7 J against 2.0e-4 J (and
    8.6e-2 J with the damper): the trajectory was not flagged."""
    from harness import quadrature

    coarse, actual = _actual_quadrature_error(bumper_exports, d_b, 20)
    splits = [e["t"] for e in coarse.switches]
    counts = np.bincount(quadrature.segment_ids(coarse.t, splits), minlength=len(splits) + 1)
    assert len(splits) >= 20 and counts[1:-1:2].max() < quadrature.ORDER  # the contacts are short
    assert actual > 0.1 * coarse.max_abs_C  # the sampling, not the trajectory, limits this C
    assert actual <= coarse.quadrature_error <= 20 * actual
    assert coarse.quadrature_limited


def test_quadrature_estimate_not_inflated_where_the_samples_resolve(bumper_exports, kane,
                                                                   tight_check):
    """The estimate stays within [1, 100] x the actual quadrature error where every segment holds
    enough samples: the bumper cart at 1 ms (contacts of 31 samples; measured 1.3x) and the smooth
    double pendulum at 5 ms (against its 1 ms export; measured 1.15x)."""
    coarse, actual = _actual_quadrature_error(bumper_exports, 0.0, 2)
    assert actual <= coarse.quadrature_error <= 100 * actual
    smooth = check({k: v[::5] for k, v in kane["tight"].items()}, CASE)
    actual = float(np.max(np.abs(smooth.C - tight_check.C[::5])))
    assert actual <= smooth.quadrature_error <= 100 * actual


def test_accelerations_from_columns(kane, tight_check):
    """``_ddot`` columns are used when present (here from Kane's equations, independent)."""
    from kane_double_pendulum import _rhs

    tr = dict(kane["tight"])
    x = np.column_stack([tr[k] for k in ("theta1", "theta2", "theta1_dot", "theta2_dot")])
    f = _rhs("paper")
    acc = np.array([f(t, xi)[2:] for t, xi in zip(tr["t"], x)])
    tr["theta1_ddot"], tr["theta2_ddot"] = acc[:, 0], acc[:, 1]
    r = check(tr, CASE)
    assert r.accelerations == "columns"
    assert r.delta_E < 1e-9


def test_file_formats_give_the_same_verdict(kane, tight_check, tmp_path):
    df = pd.DataFrame(kane["tight"])
    df.to_csv(tmp_path / "k.csv", index=False, float_format="%.17g")
    np.savez(tmp_path / "k.npz", **kane["tight"])
    for name in ("k.csv", "k.npz"):
        assert check(tmp_path / name, CASE).delta_E == pytest.approx(tight_check.delta_E, rel=1e-6)
    pytest.importorskip("pyarrow")
    df.to_parquet(tmp_path / "k.parquet")
    assert check(tmp_path / "k.parquet", CASE).delta_E == pytest.approx(tight_check.delta_E, rel=1e-6)


def test_differentiate_positions_only(kane):
    pos = {k: kane["tight"][k][:2000] for k in ("t", "theta1", "theta2")}
    with pytest.raises(InputError, match="--differentiate"):
        check(pos, CASE)
    r = check(pos, CASE, differentiate=True)
    assert r.differentiated and r.delta_E < 1e-8
    # positions exported with 6 decimals: worse, and the estimate says how much worse
    r6 = check({k: (v if k == "t" else np.round(v, 6)) for k, v in pos.items()}, CASE,
               differentiate=True)
    assert r6.delta_E > 100 * r.delta_E
    assert r6.differentiation_error > 0.3 * r6.max_abs_C
    assert "DIFFERENTIATED" in r6.summary_line()


def test_start_anywhere(kane):
    """The trajectory need not start at the case's initial state or at t = 0."""
    tail = {k: v[3000:] for k, v in kane["tight"].items()}  # 3 s to 5 s
    assert tail["t"][0] == pytest.approx(3.0)
    assert check(tail, CASE).delta_E < 1e-9


def test_harness_run_trajectory_reproduces_its_delta_E(tmp_path, capsys):
    out = tmp_path / "run"
    assert cli(["run", "pendulum", "--solver", "rk4", "--h", "0.01", "--out", str(out)]) == 0
    own = json.loads((out / "summary.json").read_text())["delta_E"]
    assert cli(["check", str(out / "trajectory.csv"), "--case", "pendulum",
                "--out", str(tmp_path / "chk")]) == 0
    s = json.loads((tmp_path / "chk" / "summary.json").read_text())
    assert s["delta_E"] == pytest.approx(own, rel=0.3)
    line = capsys.readouterr().out
    assert "delta_E=" in line and "delta_K=" in line and "max|C|=" in line and "quadrature=" in line
    cols = pd.read_csv(tmp_path / "chk" / "checking.csv").columns
    assert list(cols) == ["t", "T", "V", "E", "Z_T", "Z", "C"]
    # the run's own summary.json is never replaced
    assert cli(["check", str(out / "trajectory.csv"), "--case", "pendulum", "--out", str(out)]) == 2
    assert json.loads((out / "summary.json").read_text())["delta_E"] == own


def test_crane_tight_run_rechecked_with_its_contact_switches(tmp_path):
    r = run("crane", "DOP853:rtol=1e-12:atol=1e-14", output_dt=0.001)
    assert len(r.events) == 14
    df = r.to_dataframe()
    np.savez(tmp_path / "crane.npz", **{c: df[c].to_numpy() for c in df.columns})
    c = check(tmp_path / "crane.npz", "crane")
    assert len(c.switches) == 14
    np.testing.assert_allclose([e["t"] for e in c.switches], [e["t"] for e in r.events], atol=1e-8)
    assert c.delta_E < 10 * r.delta_E
    # twin: without the switches the quadrature straddles the kinks and the verdict is ~1e5 x worse
    from harness import quadrature

    nosplit = quadrature.cumulative(c.t, np.gradient(c.Z_T + c.Z, c.t), [])
    assert np.max(np.abs(nosplit - (c.Z_T + c.Z))) > 1e3 * c.max_abs_C


def _cli_rc(tmp_path, table, *extra):
    path = tmp_path / "bad.csv"
    pd.DataFrame(table).to_csv(path, index=False)
    out = tmp_path / "out"
    rc = cli(["check", str(path), "--case", "pendulum", "--out", str(out), *extra])
    return rc, out


def _pendulum_table(n=100):
    t = np.linspace(0.0, 1.0, n)
    return {"t": t, "theta": 0.3 * np.cos(2.2 * t), "theta_dot": -0.66 * np.sin(2.2 * t)}


@pytest.mark.parametrize("mutate, message", [
    (lambda d: d.update({k: np.random.default_rng(1).permutation(v) if k == "t" else v
                         for k, v in d.items()}), "strictly increasing"),
    (lambda d: d["t"].__setitem__(5, d["t"][4]), "repeated"),
    (lambda d: d["theta_dot"].__setitem__(7, np.nan), "NaN"),
    (lambda d: d.update(theta_dot=np.full_like(d["t"], np.inf)), "NaN or inf"),
    (lambda d: d.update(phi=d.pop("theta")), "missing column(s) theta"),
    (lambda d: d.pop("theta_dot"), "--differentiate"),
    (lambda d: [d.__setitem__(k, v[:10]) for k, v in list(d.items())], "at least 24"),
])
def test_bad_input_exits_2_and_writes_nothing(tmp_path, capsys, mutate, message):
    d = _pendulum_table()
    mutate(d)
    rc, out = _cli_rc(tmp_path, d)
    err = capsys.readouterr().err
    assert rc == 2 and not out.exists()
    assert message in err and len(err.strip().splitlines()) == 1


def test_shuffled_rows_exit_2(tmp_path, capsys):
    d = pd.DataFrame(_pendulum_table()).sample(frac=1.0, random_state=3)
    rc, out = _cli_rc(tmp_path, {c: d[c].to_numpy() for c in d.columns})
    assert rc == 2 and not out.exists()
    assert "t is decreasing" in capsys.readouterr().err


def test_span_past_a_mass_reaching_zero_is_refused(kane):
    tr = {k: v[:200] for k, v in kane["tight"].items()}
    tr["t"] = tr["t"] + 19.9  # m2 = 2 - 0.1 t reaches zero at t = 20 s
    with pytest.raises(InputError, match="reaches zero at t = 20"):
        check(tr, CASE)


def test_bounds_exit_1(tmp_path):
    d = _pendulum_table(200)
    rc, out = _cli_rc(tmp_path, d, "--max-delta-E", "1e-12")
    assert rc == 1 and (out / "summary.json").exists()
    s = json.loads((out / "summary.json").read_text())
    assert s["exceeded"] == ["delta_E"] and s["passed"] is False


def test_unknown_file_type_and_missing_file(tmp_path):
    with pytest.raises(InputError, match="unknown file type"):
        check(tmp_path / "x.txt", "pendulum")
    with pytest.raises(InputError, match="does not exist"):
        check(tmp_path / "x.csv", "pendulum")


def test_exudyn_generalized_alpha_end_to_end():
    """Exudyn's own generalized-alpha on a pendulum on a cart, judged against the harness twin."""
    pytest.importorskip("exudyn")
    from examples.cart_pendulum import CartPendulum
    from examples.exudyn_check import energy_decay, simulate

    d = {h: check(simulate(h, 0.5, t_end=5.0), CartPendulum()).delta_E for h in (0.02, 0.01)}
    order = np.log(d[0.02] / d[0.01]) / np.log(2.0)
    assert 1.5 < order < 3.5 and d[0.01] < 1e-3
    meas, theory = energy_decay(0.02, 0.5, 5.0)
    assert 1 - meas == pytest.approx(1 - theory, rel=0.05)
    # twin: the same export judged against a spring 5 % too stiff is rejected
    wrong = check(simulate(0.01, 0.5, t_end=5.0), CartPendulum(), params={"k": 210.0})
    assert wrong.delta_E > 10 * d[0.01]
