"""SUNDIALS' CVODE (BDF, Adams) and IDA behind the driver (solvers/sundials.py).

Independent references: the oscillator's Bessel solution, a tight DOP853 run (pendulum, crane), the
crane specification's tip-over time, and scipy's BDF (a second BDF implementation) for the level of
``delta_E`` a BDF method reaches.  Seeded-failure twins: a solver that ignores its tolerance, root
finding off (with and without the driver's check for switches inside a step), bad settings, the
package missing.
"""
from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from harness.case import get_case
from harness.cli import main as cli_main
from harness.simulate import run

pytest.importorskip("sksundae", reason="scikit-sundae not installed (pip install -e .[sundials])")

import harness.simulate as simulate  # noqa: E402
import solvers.sundials as sundials  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
SUNDIALS = ("cvode-bdf", "cvode-adams", "ida")
TOLS = (1e-6, 1e-7, 1e-8, 1e-9, 1e-10)
#: reference switch instants and delta_E of crane run V come from the tight run of tests/test_crane.py
TIGHT = "DOP853:rtol=1e-12:atol=1e-14"


def spec(name, tol):
    """The sweep's setting for an adaptive solver: ``atol = 1e-3 rtol``."""
    return f"{name}:rtol={tol:g}:atol={tol * 1e-3:g}"


def slope(tols, errs):
    """Least-squares slope of log(err) on log(tol): 1 is tolerance proportionality."""
    return float(np.polyfit(np.log(tols), np.log(errs), 1)[0])


def oscillator_errors(name):
    osc = get_case("oscillator")
    errs, dEs = [], []
    for tol in TOLS:
        r = run("oscillator", spec(name, tol), t_end=2.0)
        x, _ = osc.exact(r.params)(r.t)
        errs.append(np.max(np.abs(r.q[:, 0] - x)))
        dEs.append(r.delta_E)
    return errs, dEs


# -- exact and reference solutions -------------------------------------------------------------
@pytest.mark.parametrize("name", SUNDIALS)
def test_oscillator_error_falls_with_tolerance(name):
    """Against the Bessel solution (2 s, the sweep's interval): observed slope near 1."""
    errs, dEs = oscillator_errors(name)
    assert 0.6 <= slope(TOLS, errs) <= 1.4, errs
    assert errs[4] < errs[2] < errs[0]
    assert 0.6 <= slope(TOLS, dEs) <= 1.4, dEs


def test_oscillator_slope_twin(monkeypatch):
    """Seeded failure: a CVODE that keeps SUNDIALS' own tolerances whatever it is given."""
    real = sundials.SundialsSolver._options
    monkeypatch.setattr(sundials.SundialsSolver, "_options",
                        lambda self: {**real(self), "rtol": 1e-8, "atol": 1e-11})
    errs, _ = oscillator_errors("cvode-bdf")
    assert not 0.6 <= slope(TOLS, errs) <= 1.4


def test_oscillator_delta_E_at_rtol_1e10():
    """Adams reaches delta_E < 1e-9 at rtol 1e-10; the BDF codes do not, and neither does scipy's BDF
    (~1 000 steps of a damped 5th-order method over 3 periods: 1e-8..7e-8, within a decade of
    scipy's); they reach it at rtol 1e-13."""
    def dE(name, tol):
        return run("oscillator", spec(name, tol), t_end=2.0).delta_E

    assert dE("cvode-adams", 1e-10) < 1e-9
    scipy_bdf = dE("BDF", 1e-10)
    assert scipy_bdf > 1e-9
    for name in ("cvode-bdf", "ida"):
        assert max(1e-9, scipy_bdf / 10) < dE(name, 1e-10) < 10 * scipy_bdf
        assert dE(name, 1e-13) < 1e-9


@pytest.fixture(scope="module")
def pendulum_ref():
    return run("pendulum", TIGHT, output_dt=0.05)


@pytest.mark.parametrize("name", SUNDIALS)
def test_pendulum_against_tight_reference(name, pendulum_ref):
    """The dense output (SUNDIALS' sampled interpolant) on a 0.05 s grid against tight DOP853."""
    errs, dEs = [], []
    for tol in TOLS:
        r = run("pendulum", spec(name, tol), output_dt=0.05)
        errs.append(np.max(np.abs(r.q[:, 0] - pendulum_ref.q[:, 0])))
        dEs.append(r.delta_E)
    assert 0.6 <= slope(TOLS, errs) <= 1.4, errs
    assert errs[4] < errs[2] < errs[0]
    assert dEs[-1] < 1e-9
    assert r.stats["n_steps"] == len(r.step_t) - 1          # no events, no breakpoints
    assert r.stats["n_rhs"] >= r.stats["n_steps"] > 0 and r.stats["n_jac"] > 0


# -- contacts, stops, breakpoints --------------------------------------------------------------
#: every switch of run V is in [1.70, 2.09] s
T_SWITCHES = 2.5


@pytest.fixture(scope="module")
def crane_ref():
    return run("crane", TIGHT, t_end=T_SWITCHES)


def switch_times(r):
    return np.array([e["t"] for e in r.events])


def check_crane_V(name, crane_ref):
    r = run("crane", spec(name, 1e-10))
    ref = switch_times(crane_ref)
    assert r.status == "ok" and len(ref) == 14
    assert [(e["contact"], e["kind"]) for e in r.events] == \
        [(e["contact"], e["kind"]) for e in crane_ref.events]
    assert np.max(np.abs(switch_times(r) - ref)) < 1e-6
    assert r.delta_E < 1e-8


def check_crane_C(name):
    """Spec: run C (constant load) tips at 4.0122 s; the located stop state has |phi| = 0.3 rad."""
    r = run("crane", spec(name, 1e-10), params={"load": "constant"})
    assert r.status == "tipped" and abs(r.t_stop - 4.0122) < 5e-5
    assert [(e["contact"], e["kind"]) for e in r.events] == [("L", "opening")]
    assert abs(r.step_y[-1, 2]) == pytest.approx(0.3, abs=1e-9)


def check_excavator_B(name):
    r = run("excavator", spec(name, 1e-10), params={"example": "B"})
    assert r.status == "ok" and r.delta_E < 1e-9


def test_crane_V_switches_cvode_adams(crane_ref):
    check_crane_V("cvode-adams", crane_ref)


def test_crane_C_tips_cvode_bdf():
    check_crane_C("cvode-bdf")


def test_excavator_B_cvode_adams():
    check_excavator_B("cvode-adams")


@pytest.mark.slow
@pytest.mark.parametrize("name", ["cvode-bdf", "ida"])
def test_crane_and_excavator_slow(name, crane_ref):
    check_crane_V(name, crane_ref)
    check_crane_C(name)
    check_excavator_B(name)


def test_root_finding_off_twin(monkeypatch, crane_ref):
    """Without SUNDIALS' root finding the driver's check on the dense output still finds every switch
    (at the reference instants); without that check too, the switches are missed and delta_E shows
    it (the spring of the lifted pad pulls)."""
    ref = switch_times(crane_ref)
    monkeypatch.setattr(sundials, "ROOT_FINDING", False)
    found = run("crane", spec("cvode-adams", 1e-10), t_end=T_SWITCHES)
    assert np.max(np.abs(switch_times(found) - ref)) < 1e-6
    monkeypatch.setattr(simulate, "MISS_SAMPLES", 0)
    missed = run("crane", spec("cvode-adams", 1e-10), t_end=T_SWITCHES)
    assert missed.events == []
    assert missed.delta_E > 1e-9 and missed.delta_E > 100 * found.delta_E


def test_dense_sampling_leaves_root_finding_alone(monkeypatch):
    """Sampling SUNDIALS' interpolant between steps (for the dense output) hands its root finding the
    step-end values: the run with the dense output takes the very steps, and locates the very
    switches, of the run without it (MISS_SAMPLES = 0 and no output grid: no dense output)."""
    spec_ = spec("cvode-adams", 1e-10)
    with_dense = run("crane", spec_, t_end=T_SWITCHES)
    monkeypatch.setattr(simulate, "MISS_SAMPLES", 0)
    without = run("crane", spec_, t_end=T_SWITCHES)
    assert len(with_dense.events) == 14
    assert np.array_equal(switch_times(with_dense), switch_times(without))
    assert np.array_equal(with_dense.step_t, without.step_t)


# -- settings and the optional package ---------------------------------------------------------
def test_bad_setting_is_one_line(capsys, tmp_path):
    assert cli_main(["run", "oscillator", "--solver", "cvode-bdf:rtol=-1"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert err == ["error: cvode-bdf: setting rtol=-1 must be in (0, 1)"]
    assert cli_main(["run", "oscillator", "--solver", "ida:max_order=6"]) == 2
    assert "max_order=6 must be in [1, 5]" in capsys.readouterr().err
    assert cli_main(["run", "oscillator", "--solver", "cvode-adams:max_order=12:rtol=1e-6", "--t-end", "0.5",
                     "--out", str(tmp_path / "ok")]) == 0


def test_available_here():
    from solvers import unavailable

    assert [unavailable(s) for s in SUNDIALS] == [None] * 3


def test_without_the_package(tmp_path):
    """``sksundae`` made unimportable: listed as unavailable with the install command; naming one is
    bad input (exit 2, one line)."""
    code = ("import sys; sys.modules['sksundae'] = None\n"
            "from harness.cli import main\n"
            "rc = main(['solvers']); print('rc', rc)\n"
            "from solvers import unavailable\n"
            "print('unavailable', bool(unavailable('ida:rtol=1e-9')), unavailable('DOP853'))\n"
            "print('rc', main(['run', 'oscillator', '--solver', 'cvode-bdf', '--out', sys.argv[1]]))\n")
    p = subprocess.run([sys.executable, "-c", code, str(tmp_path / "out")], cwd=ROOT,
                       capture_output=True, text=True, timeout=120)
    lines = p.stdout.splitlines()
    for name in SUNDIALS:
        row = next(ln for ln in lines if ln.startswith(name + " "))
        assert f"[unavailable: {sundials.INSTALL}]" in row
    assert lines[-1] == "rc 2" and "rc 0" in lines
    assert "unavailable True None" in lines          # the default sweeps and the report leave them out
    assert p.stderr.strip().splitlines() == [
        "error: solver 'cvode-bdf' needs the optional package scikit-sundae, which is not installed: "
        f"{sundials.INSTALL}"]
    assert not (tmp_path / "out").exists()
