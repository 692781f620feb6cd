"""Users' spatial model files end to end: the four machines of ``tests/user_models`` (a draining
bucket tumbling on a hanger, a slewing tower crane with a leaking spherical-pendulum load, a
telescoping arm against an end stop, a free rotor with time-varying inertia) against the same
machines written independently with ``sympy.physics.mechanics`` and integrated by scipy
(``tests/spatial_user_kane.py``), and through every command as a user calls it on the files, in
subprocesses: ``run``, ``sweep``, ``check`` (of the Kane trajectory), ``report`` and ``gate``;
``--backend python`` and ``--backend numba`` bit for bit; the report's spatial model section.

Default run: the Kane agreement of all four models (and its twin), the report's model section of
all four (in-process), the CLI and the backends on the free rotor.  ``-m slow``: the CLI and the
full report page on the other three.
"""
from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
from functools import lru_cache
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

import spatial_user_kane as K
from harness.case import InputError
from harness.cli import main as cli_main
from harness.io import write_run
from harness.report import figures as F
from harness.report.sections import CaseContext, model_blocks
from harness.simulate import run

ROOT = Path(__file__).resolve().parents[1]
MODELS = Path(__file__).resolve().parent / "user_models"
FILES = {"bucket-hanger": ("bucket_hanger.py", "BucketHanger"),
         "tower-crane": ("tower_crane.py", "TowerCrane"),
         "telescoping-arm": ("telescoping_arm.py", "TelescopingArm"),
         "free-rotor": ("free_rotor.py", "FreeRotor")}
NAMES = list(FILES)
#: the tight run of the harness (and of the Kane reference: scipy DOP853 at the same tolerances)
TIGHT = "DOP853:rtol=1e-12:atol=1e-12"
OUTPUT_DT = 0.01
#: the agreement asked of the tight run against Kane + scipy (coordinates [m, rad] and rates)
AGREE = 1e-8
#: what the Kane reference with the other mass-flow law must differ by (the twin; measured 0.12
#: to 0.6 on the four models)
DISAGREE = 1e-3
#: one parameter per model that the check's seeded twin gets 3 % wrong
TWIN_PARAM = {"bucket-hanger": "m_h", "tower-crane": "l", "telescoping-arm": "m2",
              "free-rotor": "I2_0"}
#: the Kane export's sample spacing [s] (fine enough that the check's quadrature does not limit)
EXPORT_DT = 1e-3
#: check bound: the Kane export passes far below it (measured 1e-12 .. 5e-10), a twin fails far
#: above it (measured 5.9e-4 .. 0.39)
CHECK_MAX = 1e-8
#: per model: the RK4 options of the gate and the sweep (the crane's breakpoints and the arm's
#: contact switches need breakpoint-aware / landed steps to keep RK4's order), the gate's bound
#: and the twin entry that must fail (plain steps over the discontinuities, or a bound below the
#: measured delta_E)
CLI = {
    "bucket-hanger": dict(h=0.005, hs="0.01,0.005", flags=[], gate="", bound=1e-6,
                          twin=dict(gate="", bound=1e-9)),
    "tower-crane": dict(h=0.01, hs="0.02,0.01", flags=["--breakpoint-aware"],
                        gate="breakpoint_aware = true", bound=1e-8, twin=dict(gate="", bound=1e-8)),
    "telescoping-arm": dict(h=0.001, hs="0.001,0.0005", flags=["--land-on-events"],
                            gate="land_on_events = true", bound=1e-7, twin=dict(gate="", bound=1e-7)),
    "free-rotor": dict(h=0.002, hs="0.004,0.002", flags=[], gate="", bound=1e-10,
                       twin=dict(gate="", bound=1e-14)),
}
#: the model the default run takes through the CLI (the cheapest); the others are -m slow
DEFAULT_CLI = "free-rotor"


def spec(name) -> str:
    f, cls = FILES[name]
    return f"{MODELS / f}:{cls}"


def user_spec(name) -> str:
    """The case as the user names it in a working directory holding the file."""
    f, cls = FILES[name]
    return f"{f}:{cls}"


def cli_params(default=DEFAULT_CLI):
    return [pytest.param(n, marks=() if n == default else pytest.mark.slow) for n in NAMES]


@lru_cache(maxsize=None)
def tight_run(name):
    return run(spec(name), TIGHT, output_dt=OUTPUT_DT)


def params(name) -> dict:
    return K.case_params(name)


def kane_errors(name, r, mass_flow=None):
    """``(max |q - q_K|, max |q' - q'_K|, Kane's switch times)`` of run ``r`` on its grid."""
    km = K.model(name, params(name), mass_flow)
    ts, xs, switches = K.integrate(km, r.t)
    assert np.array_equal(ts, r.t), "the Kane solution is not on the run's grid"
    n = r.q.shape[1]
    return (float(np.max(np.abs(xs[:, :n] - r.q))), float(np.max(np.abs(xs[:, n:] - r.qd))),
            switches)


def other_flow(name) -> str:
    return {"paper": "comoving", "comoving": "paper"}[K.OWN_FLOW[name]]


# -- the tight run against sympy.physics.mechanics + scipy -----------------------------------------
@pytest.mark.parametrize("name", NAMES)
def test_tight_run_agrees_with_kane(name):
    r = tight_run(name)
    assert r.status == "ok" and r.delta_E <= 1e-10, r.summary_line()
    dq, dv, switches = kane_errors(name, r)
    assert dq <= AGREE and dv <= AGREE, (name, dq, dv)
    # the telescoping arm's six stop switches, located by both to the same instants
    assert len(switches) == len(r.events)
    assert np.allclose(switches, [e["t"] for e in r.events], rtol=0, atol=1e-9)
    if name == "telescoping-arm":
        assert len(switches) >= 4


@pytest.mark.parametrize("name", NAMES)
def test_kane_with_the_other_mass_flow_law_disagrees(name):
    """The twin: the comparison sees a wrong mass-flow law (the models' variable masses matter)."""
    dq, dv, _ = kane_errors(name, tight_run(name), other_flow(name))
    assert max(dq, dv) > DISAGREE, (name, dq, dv)


# -- the report's model section --------------------------------------------------------------------
def _blocks(spec_):
    return {b.key.rsplit("-", 1)[-1]: b for b in model_blocks(CaseContext(None, spec_))}


@pytest.mark.parametrize("name", NAMES)
def test_spatial_model_section(name):
    """Bodies at x, y, z with masses and principal moments; the schematic's points from the
    outputs NAME_x, NAME_y, NAME_z at t = 0."""
    blocks = _blocks(spec(name))
    bodies = blocks["bodies"].data
    assert list(bodies.columns) == ["body", "x(0) [m]", "y(0) [m]", "z(0) [m]", "m(0) [kg]",
                                    "I_1(0) [kg m^2]", "I_2(0) [kg m^2]", "I_3(0) [kg m^2]",
                                    "diagonal in body axes", "mass flow"]
    p = params(name)
    row = bodies.set_index("body")
    if name == "free-rotor":
        assert row.loc["rotor", ["x(0) [m]", "y(0) [m]", "z(0) [m]"]].tolist() == [0, 0, p["h"]]
        np.testing.assert_allclose(row.loc["rotor", ["I_1(0) [kg m^2]", "I_2(0) [kg m^2]",
                                                     "I_3(0) [kg m^2]"]].astype(float),
                                   sorted([p["I1_0"], p["I2_0"], p["I3_0"]]), rtol=1e-14)
    if name == "bucket-hanger":
        np.testing.assert_allclose(row.loc["bucket", ["I_1(0) [kg m^2]", "I_2(0) [kg m^2]",
                                                      "I_3(0) [kg m^2]"]].astype(float),
                                   np.linalg.eigvalsh(np.array(K.BUCKET_I0)), rtol=1e-13)
        assert not row.loc["bucket", "diagonal in body axes"]
        assert row.loc["bucket", "m(0) [kg]"] == p["m0"]
    if name == "tower-crane":
        assert row.loc["load", "mass flow"] == "comoving" and row.loc["jib", "mass flow"] == "paper"
        assert (row.loc["trolley", ["I_1(0) [kg m^2]", "I_3(0) [kg m^2]"]] == 0).all()
    # the schematic's data: the bodies' mass centres and the plan's points at t = 0, the points
    # equal to the run's own outputs
    sch = blocks["schematic"]
    assert sch.title == "Schematic at t = 0 (three views)" and sch.png_b64
    data = sch.data.set_index("name")
    r = tight_run(name)
    case_points = CaseContext(None, spec(name)).plan["points"]
    assert set(data.index[data["kind"] == "point"]) == set(case_points)
    for pt in case_points:
        np.testing.assert_allclose(data.loc[pt, ["x", "y", "z"]].astype(float),
                                   [r.columns[f"{pt}_{a}"][0] for a in "xyz"], rtol=0, atol=1e-12)
    np.testing.assert_allclose(data.loc[bodies["body"], ["x", "y", "z"]].astype(float),
                               bodies[["x(0) [m]", "y(0) [m]", "z(0) [m]"]].astype(float))


def test_spatial_point_without_its_z_output_is_refused(monkeypatch):
    """The twin of the points: a spatial plan's point needs NAME_x, NAME_y and NAME_z."""
    from harness.case import get_case

    case = get_case(spec("free-rotor"))
    monkeypatch.setattr(case, "report", dict(case.report, points=("tip", "w")))
    with pytest.raises(InputError, match=r"point 'w' of a spatial model needs the outputs w_x, "
                                         r"w_y, w_z \(missing: w_x, w_y, w_z\)"):
        model_blocks(CaseContext(None, spec("free-rotor")))


def test_planar_model_section_is_as_before():
    """A planar model keeps its (y, z) table with a scalar inertia and its one-view schematic."""
    blocks = _blocks(f"{MODELS / 'swing.py'}:Swing")
    assert list(blocks["bodies"].data.columns) == ["body", "y(0) [m]", "z(0) [m]", "m(0) [kg]",
                                                   "j(0) [kg m^2]", "mass flow"]
    assert blocks["schematic"].title == "Schematic at t = 0"
    assert list(blocks["schematic"].data.columns) == ["name", "kind", "y", "z"]


def test_three_views_show_each_pair_of_axes():
    bodies = [("a", 1.0, 2.0, 3.0, 5.0), ("b", -1.0, 0.5, 1.0, 1.0)]
    fig = F.schematic_spatial(bodies, {"p": (0.0, 4.0, 2.0)}, [["a", "p", "b"]], title="t")
    assert [ax.get_title() for ax in fig.axes] == [v[0] for v in F.SPATIAL_VIEWS]
    for ax, (_, i, j) in zip(fig.axes, F.SPATIAL_VIEWS):
        line = ax.lines[0]                                     # the chain a - p - b
        np.testing.assert_array_equal(line.get_xdata(), [1.0 if i == 0 else (2.0 if i == 1 else 3.0),
                                                         (0.0, 4.0, 2.0)[i], (-1.0, 0.5, 1.0)[i]])
        np.testing.assert_array_equal(line.get_ydata(), [(1.0, 2.0, 3.0)[j], (0.0, 4.0, 2.0)[j],
                                                         (-1.0, 0.5, 1.0)[j]])
        assert ax.get_xlabel().startswith("xyz"[i]) and ax.get_ylabel().startswith("xyz"[j])
        # one scale: every view spans the same length on both axes
        lo, hi = ax.get_xlim()
        assert ax.get_ylim()[1] - ax.get_ylim()[0] == pytest.approx(hi - lo)
    F.plt.close(fig)


# -- the CLI on the files, as a user calls it ----------------------------------------------------
@pytest.fixture
def work(tmp_path):
    """A working directory holding copies of the four model files."""
    for f, _ in FILES.values():
        shutil.copy(MODELS / f, tmp_path / f)
    return tmp_path


def harness_cli(cwd, *args, timeout=900):
    env = dict(os.environ, PYTHONPATH=f"{ROOT}{os.pathsep}{os.environ.get('PYTHONPATH', '')}")
    return subprocess.run([sys.executable, "-m", "harness", *map(str, args)], cwd=cwd, env=env,
                          capture_output=True, text=True, timeout=timeout)


def summary(folder) -> dict:
    return json.loads((Path(folder) / "summary.json").read_text())


def export_kane(path, name, p=None, mass_flow=None):
    """The Kane + scipy trajectory as another engine would export it (docs/check.md): ``t``, the
    coordinates and their rates by the model's names, ``%.17g``."""
    p = params(name) if p is None else p
    grid = np.arange(0.0, p["t_end"] + 0.5 * EXPORT_DT, EXPORT_DT)
    pd.DataFrame(K.trajectory(name, p, grid, mass_flow)).to_csv(path, index=False,
                                                                 float_format="%.17g")
    return path


@pytest.mark.parametrize("name", cli_params())
def test_cli_run(work, name):
    """The tight run from the command line: its trajectory.csv is the Kane solution to 1e-8 (the
    file holds 12 significant digits) and has the points' x, y, z columns."""
    r = harness_cli(work, "run", user_spec(name), "--solver", TIGHT, "--output-dt", OUTPUT_DT,
                    "--out", "tight", "--quiet")
    assert r.returncode == 0, r.stderr
    assert summary(work / "tight")["delta_E"] <= 1e-10
    traj = pd.read_csv(work / "tight" / "trajectory.csv")
    km = K.model(name, params(name))
    ts, xs, _ = K.integrate(km, traj["t"].to_numpy())
    cols = km.names + [f"{nm}_dot" for nm in km.names]
    err = float(np.max(np.abs(xs - traj[cols].to_numpy())))
    assert err <= AGREE, err
    points = CaseContext(None, spec(name)).plan["points"]
    assert all(f"{pt}_{a}" in traj.columns for pt in points for a in "xyz")


@pytest.mark.parametrize("name", cli_params())
def test_cli_sweep(work, name):
    c = CLI[name]
    r = harness_cli(work, "sweep", user_spec(name), "--solvers", "rk4", "--h", c["hs"], *c["flags"],
                    "--no-cache", "--no-check", "--jobs", 1, "--quiet", "--out", "sw")
    assert r.returncode == 0, r.stdout + r.stderr
    tab = pd.read_csv(work / "sw" / "convergence.csv")
    assert list(tab["status"]) == ["ok", "ok"]
    # RK4's order (at least 4 up to the pre-asymptotic scatter; measured 3.75 to 5.1) between the
    # two step sizes: the arm landed on its switches (at h = 0.004, 0.002 s its stiff stop and
    # gated damper are not yet asymptotic: 0.85), the crane split at its breakpoints (plain steps
    # over either lose the order, see the gate's twin)
    assert 3.5 <= tab["order"].iloc[1] <= 6.0, tab[["h", "err_ref", "order"]]


def in_process(argv, capsys):
    """``python -m harness ARGV`` in this process (the same entry point, no interpreter start-up;
    the twins use it on the original files, whose cases this process has already built)."""
    code = cli_main([str(a) for a in argv])
    out = capsys.readouterr()
    return code, out.out + out.err


@pytest.mark.parametrize("name", cli_params())
def test_cli_check_of_the_kane_trajectory(work, name, capsys):
    """The Kane + scipy export passes; the Kane model with one parameter 3 % off, and with the
    other mass-flow law, are flagged (exit 1)."""
    p = params(name)
    export_kane(work / "kane.csv", name)
    r = harness_cli(work, "check", "kane.csv", "--case", user_spec(name), "--max-delta-E",
                    CHECK_MAX, "--out", "chk")
    assert r.returncode == 0, r.stdout + r.stderr
    s = summary(work / "chk")
    assert s["delta_E"] <= CHECK_MAX / 10, s
    assert s["n_switches"] == len(tight_run(name).events)
    key = TWIN_PARAM[name]
    twins = {"param": (dict(p, **{key: 1.03 * p[key]}), None), "flow": (p, other_flow(name))}
    for label, (tp, flow) in twins.items():
        export_kane(work / f"{label}.csv", name, tp, flow)
        code, text = in_process(["check", work / f"{label}.csv", "--case", spec(name),
                                 "--max-delta-E", CHECK_MAX, "--out", work / f"chk-{label}"], capsys)
        assert code == 1, (label, text)
        assert summary(work / f"chk-{label}")["delta_E"] > 100 * CHECK_MAX, label


@pytest.mark.parametrize("name", cli_params())
def test_cli_gate(work, name, capsys):
    """A gate configuration naming the file passes; its twin (plain steps over the crane's
    breakpoints and the arm's switches, or a bound below the measured delta_E) fails."""
    c = CLI[name]

    def config(path, case, gate, bound):
        path.write_text(f'[[check]]\ncase = "{case}"\nsolver = "rk4"\nh = {c["h"]}\n{gate}\n'
                        f'delta_E_max = {bound:g}\n')
        return path

    r = harness_cli(work, "gate", "--config", config(work / "gate.toml", user_spec(name), c["gate"],
                                                     c["bound"]).name)
    assert r.returncode == 0, r.stdout + r.stderr
    twin = c["twin"]
    code, text = in_process(["gate", "--config", config(work / "twin.toml", spec(name), twin["gate"],
                                                        twin["bound"])], capsys)
    assert code == 1, text


@pytest.mark.slow
@pytest.mark.parametrize("name", NAMES)
def test_cli_report(work, name):
    r = harness_cli(work, "report", "--quick", "--cases", user_spec(name), "--no-gate", "--jobs", 1,
                    "--out", "rep", "--quiet")
    assert r.returncode == 0, r.stdout + r.stderr
    html = (work / "rep" / "index.html").read_text()
    for part in ("Schematic at t = 0 (three views)", "plan view x-y", "I_1(0) [kg m^2]",
                 "Checking function", "Convergence table"):
        assert part in html, part
    sch = next((work / "rep" / "data").glob("*-schematic.csv"))
    assert list(pd.read_csv(sch).columns) == ["name", "kind", "x", "y", "z"]


# -- the two backends, bit for bit -----------------------------------------------------------------
def test_backends_write_identical_files(tmp_path, capsys):
    """``run --backend python`` and ``--backend numba`` on the free rotor: the same trajectory.csv
    byte for byte and the same delta_E to the last bit, for fixed-step RK4 and for DOP853 (the
    command's entry point in this process; numba's compiled loop is cached on disk)."""
    name = "free-rotor"
    for solver in ("rk4", "DOP853:rtol=1e-10:atol=1e-12"):
        tag = solver.split(":")[0]
        for backend in ("python", "numba"):
            code, text = in_process(["run", spec(name), "--solver", solver, "--backend", backend,
                                     "--out", tmp_path / f"{tag}-{backend}", "--quiet"], capsys)
            assert code == 0, text
            assert summary(tmp_path / f"{tag}-{backend}")["backend"] == backend
        a, b = (tmp_path / f"{tag}-{be}" for be in ("python", "numba"))
        assert (a / "trajectory.csv").read_bytes() == (b / "trajectory.csv").read_bytes(), solver
        assert summary(a)["delta_E"] == summary(b)["delta_E"], solver
    # the twin: RK4 with plain instead of compensated summation, the same writer: round-off shows
    twin = run(spec(name), "rk4:summation=plain", backend="python")
    write_run(twin, tmp_path / "plain")
    assert (tmp_path / "plain" / "trajectory.csv").read_bytes() != \
        (tmp_path / "rk4-numba" / "trajectory.csv").read_bytes()
    assert summary(tmp_path / "plain")["delta_E"] != summary(tmp_path / "rk4-numba")["delta_E"]
