"""The report as a reader sees it: one self-contained page, every figure loads, nothing overflows.

The default tests build a small internal configuration (the oscillator section with a thinned
sweep, a one-run gate, and the mutation detection matrix as the quick report builds it: every seeded
error of the catalogue on 2 random trees, in a background worker) and render it in headless
Chromium (skipped with a message where Chromium is not installed: ``apt-get install -y chromium``).
The full report is ``-m slow``.
"""
from __future__ import annotations

import base64
import io
import json
import re
import shutil
import subprocess
import sys
import time
from pathlib import Path

import pytest

from harness.cli import main as cli_main
from harness.report import build_report
from harness.case import InputError, get_case
from harness.report import sections
from testmodels import GATE_CHECK

GATE = GATE_CHECK
CHROMIUM_FLAGS = ["--headless", "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
                  "--disable-background-networking", "--disable-component-update", "--disable-sync",
                  "--hide-scrollbars"]
WIDTH = 1280

#: run in the rendered page (a test copy): layout problems a reader would see
LAYOUT_JS = """
<script>
window.addEventListener('load', function () {
  var main = document.querySelector('main'), right = main.getBoundingClientRect().right + 1;
  var out = {bad: [], imgs: [], docWidth: document.documentElement.scrollWidth,
             winWidth: window.innerWidth};
  document.querySelectorAll('img').forEach(function (im) {
    out.imgs.push({ok: im.complete && im.naturalWidth > 0, w: im.naturalWidth,
                   right: im.getBoundingClientRect().right});
    if (im.getBoundingClientRect().right > right) out.bad.push('img ' + im.alt);
  });
  document.querySelectorAll('table, figcaption, .cmd, p, h1, h2, h3, h4').forEach(function (el) {
    var box = el.tagName === 'TABLE' ? el.parentElement : el;
    if (el.scrollWidth > box.clientWidth + 1 || el.getBoundingClientRect().right > right)
      out.bad.push(el.tagName + ' ' + ((el.closest('section') || {}).id || '') + ' ' +
                   el.scrollWidth + '>' + box.clientWidth);
  });
  var pre = document.createElement('pre');
  pre.id = 'layout-check';
  pre.textContent = JSON.stringify(out);
  document.body.appendChild(pre);
});
</script>
"""


def own_section(cc) -> list:
    """A case's own section, as a user would write it (the plan's ``sections``): the variant's tight
    run against the section's, built with the report's kit."""
    from harness.report import figures as F
    from harness.report.kit import figure, run_frame

    (label, vp, colour), = cc.plan["variants"]
    base = cc.run(sections.REFERENCE, None, cc.plan["params"], output_dt=cc.plan["h_good"])
    var = cc.run(sections.REFERENCE, None, vp, output_dt=cc.plan["h_good"])
    fig = F.series([("x [m]", [("the section's run", base.t, base.q[:, 0], dict(color="tab:blue")),
                               (label, var.t, var.q[:, 0], dict(color=colour))])])
    return [figure(cc, "own-variant", "The variant against the section's run", fig,
                   "OWN-CAPTION: x of the two tight runs. What to see: without mass loss the "
                   "amplitude stays.", run_frame(var, ["x"]),
                   [cc.cmd(sections.REFERENCE, None, vp, output_dt=cc.plan["h_good"])])]


@pytest.fixture(scope="module")
def small_report(tmp_path_factory):
    """The oscillator section (one sweep of 2 step sizes, 2 tolerances), the quick report's mutation
    matrix (``MUTATION_TREES[1]`` trees; about 6 s of CPU in the worker) and a one-run gate."""
    mp = pytest.MonkeyPatch()
    osc = get_case("oscillator")
    mp.setattr(osc, "report", dict(osc.report, sweeps=[dict(params={"mu": 0.0})],
                                   sections=[("Own figures of the case", own_section)],
                                   variants=[("no mass loss", {"mu": 0.0}, "tab:red")]))
    mp.setattr(sections, "QUICK_HS", 2)
    tmp = tmp_path_factory.mktemp("report")
    cfg = tmp / "gate.toml"
    cfg.write_text(GATE.format(bound=1.0))
    t0 = time.perf_counter()
    path = build_report(tmp / "out", quick=True, cases=["oscillator", "mutation"], jobs=2,
                        progress=False, gate_config=cfg)
    mp.undo()
    return path, time.perf_counter() - t0


def test_page_structure(small_report):
    path, wall = small_report
    text = path.read_text()
    assert "<script" not in text                                   # readable without JavaScript
    assert not re.search(r'(src|href)="(https?:)?//', text)        # no network
    for heading in ("Gate thresholds", "Model", "Parameters", "Mass and excitation laws",
                    "Schematic at t = 0", "Checking function (paper Fig. 3)",
                    "Response: correct against damped run (paper Fig. 4)",
                    "Zoom of C at the discontinuity instants (paper Fig. 5b)", "Runs behind the figures",
                    "Convergence table", "Algorithmic damping beside theory", "Work-precision",
                    "Mutation detection matrix"):
        assert heading in text, heading
    # the header: gate verdict, versions, machine, date
    assert "gate: all 1 thresholds pass" in text
    for k in ("versions", "harness 0.1", "numpy", "CPUs", "date", "UTC"):
        assert k in text, k
    assert "is not in this build" not in text                       # every section's module is here
    # every figure has a caption, a regenerating command and its CSV
    figs = re.findall(r"<figure.*?</figure>", text, flags=re.S)
    assert len(figs) >= 5
    for f in figs:
        assert "What to see" in f or "Schematic" in f
        assert "$ python -m harness" in f
        assert 'href="data/' in f
    for href in re.findall(r'href="(data/[^"]+)"', text):
        assert (path.parent / href).is_file(), href


def test_mutation_matrix(small_report):
    """The matrix of the quick report, read back from its CSV: every seeded error that does work
    along q' is caught by C on every tree where it changes the equations, with delta_E over 1e4
    times the clean run's; the power-free ones are left to the second formulation, which catches
    every error; the clean runs flag nothing."""
    import math

    import pandas as pd

    from harness import mutation
    from harness.report.plans import MUTATION_SEED, MUTATION_TREES

    path, _ = small_report
    n = MUTATION_TREES[1]
    d = pd.read_csv(path.parent / "data" / "mutation-matrix.csv").set_index("mutation")
    assert list(d.index) == ["clean", *mutation.CATALOGUE]
    assert (d["n_trees"] == n).all()
    clean = d.loc["clean"]
    assert clean["C_detect"] == 0 and clean["second_detect"] == 0 and clean["n_failed_runs"] == 0
    assert 0 < clean["max_clean_delta_E"] < 1e-8                    # the tight solver's runs
    assert clean["max_clean_second_diff"] < mutation.SECOND_FORM_TOL
    assert clean["threshold"] == pytest.approx(mutation.THRESHOLD_FACTOR * clean["max_clean_delta_E"])
    work, free = [], []
    for name, mut in mutation.CATALOGUE.items():
        row = d.loc[name]
        assert bool(row["power_free"]) == mut.power_free, name
        if row["n_applicable"] == 0:                                # e.g. no pad dampers on these trees
            continue
        assert row["second_detect"] == 1, name
        if mut.power_free:
            free.append(name)
            assert row["C_detect"] == 0, name                       # C' = q'^T e = 0: C cannot see it
            assert row["min_ratio"] < 1e2, name
        else:
            work.append(name)
            assert row["C_detect"] == 1, name
            # mutated / clean delta_E on each tree: 5e8 and more on these (1.7e5 on trees 5, 6)
            assert row["min_ratio"] > 1e4 or math.isinf(row["min_ratio"]), (name, row["min_ratio"])
    assert len(work) >= 7 and sorted(free) == ["skew", "transposed_jacobian"], (work, free)
    assert all(d.loc[w, "n_applicable"] == n for w in work)
    # the page shows the table with the row of every mutation
    text = path.read_text()
    sec = text[text.index("Mutation detection matrix"):]
    assert f"{n} random body trees (seed {MUTATION_SEED})" in sec
    for name in mutation.CATALOGUE:
        assert f">{name}<" in sec, name


def test_missing_mutation_module_is_named(tmp_path, monkeypatch):
    """A build without ``harness.mutation`` (an import of it fails) gets a note in its section."""
    monkeypatch.setitem(sys.modules, "harness.mutation", None)
    path = build_report(tmp_path / "out", quick=True, cases=["mutation"], jobs=2, gate=False, progress=False)
    text = path.read_text()
    assert "Mutation detection matrix" in text
    assert "<code>harness.mutation</code> is not in this build: the mutation detection matrix is missing" in text
    assert not (path.parent / "data" / "mutation-matrix.csv").exists()


def test_figures_decode(small_report):
    from PIL import Image

    path, _ = small_report
    srcs = re.findall(r'<img [^>]*src="([^"]+)"', path.read_text())
    assert srcs and all(s.startswith("data:image/png;base64,") for s in srcs)
    for s in srcs:
        im = Image.open(io.BytesIO(base64.b64decode(s.split(",", 1)[1])))
        im.load()
        assert im.size[0] >= 600 and im.size[1] >= 200


def test_csv_matches_figure_data(small_report):
    """The checking-function CSV holds the C of both runs (the data behind Fig. 3)."""
    import pandas as pd

    path, _ = small_report
    d = pd.read_csv(path.parent / "data" / "oscillator-checking.csv")
    assert set(d.columns) >= {"run", "t", "E", "Z_T", "Z", "C"}
    assert d["run"].nunique() == 2


def test_quick_report_is_fast(small_report):
    _, wall = small_report
    assert wall < 60, f"small quick report took {wall:.1f} s"


def test_interrupted_report_keeps_previous(tmp_path, monkeypatch):
    out = tmp_path / "reports"
    out.mkdir()
    (out / "index.html").write_text("previous")

    def boom(ctx, name):
        raise KeyboardInterrupt

    monkeypatch.setattr(sections, "case_section", boom)
    with pytest.raises(KeyboardInterrupt):
        build_report(out, quick=True, cases=["oscillator"], gate=False, progress=False)
    assert (out / "index.html").read_text() == "previous"
    assert [p.name for p in tmp_path.iterdir()] == ["reports"]     # no temporary folder left


def test_bad_section_exits_2(capsys):
    assert cli_main(["report", "--cases", "oscilator"]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "oscilator" in err


# ---------------------------------------------------------------------------------------------
def _chromium():
    for name in ("chromium", "chromium-browser", "google-chrome"):
        exe = shutil.which(name)
        if exe:
            return exe
    pytest.skip("headless Chromium not installed (Debian: apt-get install -y chromium); "
                "the page was not rendered")


def _render(page: Path, tmp: Path, height: int):
    exe = _chromium()
    check = tmp / "layout.html"
    check.write_text(page.read_text().replace("</body>", LAYOUT_JS + "</body>"))
    common = CHROMIUM_FLAGS + [f"--window-size={WIDTH},{height}"]
    dom = subprocess.run([exe, *common, f"--user-data-dir={tmp / 'profile-dom'}",
                          "--virtual-time-budget=10000", "--dump-dom", check.as_uri()],
                         capture_output=True, text=True, timeout=120)
    shot = tmp / "screenshot.png"
    subprocess.run([exe, *common, f"--user-data-dir={tmp / 'profile-shot'}",
                    f"--screenshot={shot}", page.as_uri()],
                   capture_output=True, text=True, timeout=120, cwd=tmp)
    return dom.stdout, shot


def test_rendered_in_chromium(small_report, tmp_path):
    from PIL import Image

    path, _ = small_report
    dom, shot = _render(path, tmp_path, height=3000)
    m = re.search(r'<pre id="layout-check">(.*?)</pre>', dom, flags=re.S)
    assert m, "the layout check did not run in Chromium:\n" + dom[-2000:]
    res = json.loads(m.group(1).replace("&quot;", '"').replace("&gt;", ">").replace("&amp;", "&"))
    n_img = len(re.findall(r"<img ", path.read_text()))
    assert len(res["imgs"]) == n_img and all(i["ok"] for i in res["imgs"]), res["imgs"]
    assert res["docWidth"] <= res["winWidth"], "the page scrolls horizontally"
    assert res["bad"] == [], f"elements wider than the page: {res['bad']}"
    im = Image.open(shot)
    assert im.size == (WIDTH, 3000)
    # not blank: the screenshot has dark (text) and coloured (figure) pixels
    import numpy as np

    a = np.asarray(im.convert("RGB")).astype(int)
    assert (a.sum(axis=2) < 200).sum() > 5000                       # text
    assert (np.abs(a[..., 0] - a[..., 2]) > 60).sum() > 2000        # coloured curves


# ---------------------------------------------------------------------------------------------
@pytest.mark.slow
def test_full_report(tmp_path):
    """``python -m harness report`` end to end: every section, under 5 minutes, rendered cleanly."""
    t0 = time.perf_counter()
    root = Path(__file__).resolve().parent.parent
    r = subprocess.run([sys.executable, "-m", "harness", "report", "--progress", "--out",
                        str(tmp_path / "rep")], capture_output=True, text=True, timeout=600, cwd=root)
    wall = time.perf_counter() - t0
    assert r.returncode == 0, r.stderr[-3000:]
    assert "[report" in r.stderr                                    # progress on stderr
    page = tmp_path / "rep" / "index.html"
    text = page.read_text()
    for sec in ("oscillator:", "pendulum:", "crane:", "excavator:", "Mutation detection matrix",
                "Pad reactions R_L, R_R, Q", "Rope force S", "Trajectories of base",
                "Stable (decreasing load) against constant load"):
        assert sec in text, sec
    assert "is not in this build" not in text
    assert wall < 300, f"full report took {wall:.0f} s"
    dom, _ = _render(page, tmp_path, height=3000)
    m = re.search(r'<pre id="layout-check">(.*?)</pre>', dom, flags=re.S)
    res = json.loads(m.group(1).replace("&quot;", '"').replace("&gt;", ">").replace("&amp;", "&"))
    assert all(i["ok"] for i in res["imgs"]) and res["bad"] == [], res["bad"]


def test_unknown_section_is_refused_before_the_work(tmp_path):
    with pytest.raises(InputError, match="unknown case 'nosuch'.*or 'mutation'"):
        build_report(tmp_path / "out", quick=True, cases=["nosuch"], gate=False, progress=False)
    assert not (tmp_path / "out").exists()


@pytest.mark.parametrize("v, text", [(10000.0, "10000"), (55000.0, "55000"), (1.5, "1.5"), (0.001234, "0.001234"),
                                     (99999.0, "99999"), (2e7, "2.000e+07"), (1e-4, "1.000e-04"), (-3.25, "-3.25"),
                                     (0.1, "0.1"), (123.456, "123.5"), (0.0, "0"), (7, "7")])
def test_table_numbers(v, text):
    """Four significant digits, fixed notation in [1e-3, 1e5) (10000 is not 1e+04), else scientific."""
    assert sections.fmt(v) == text


def test_a_case_declares_its_own_section(small_report):
    """The plan's ``sections`` and ``variants`` (the crane's figures are declared the same way, in
    cases/crane.py): the builder's figure, caption and data file are in the page, and the variant's
    run is among the report's runs."""
    path, _ = small_report
    text = path.read_text()
    assert "Own figures of the case" in text and "OWN-CAPTION" in text
    assert (path.parent / "data" / "oscillator-own-variant.csv").exists()
    assert "mu=0.0" in text or "mu=0" in text


def test_a_section_builder_that_cannot_be_loaded_is_one_line():
    with pytest.raises(InputError, match="section builder 'no_such_module:f' cannot be loaded"):
        sections.section_builder("no_such_module:f")
    assert sections.section_builder("cases.crane_report:crane_blocks").__name__ == "crane_blocks"


def test_the_report_names_no_case():
    """The report's modules do not know a case: no crane column, coordinate or variant in them."""
    import harness.report as R

    for f in Path(R.__file__).parent.glob("*.py"):
        src = f.read_text()
        for word in ("crane", "R_L", "S_g", "m4", "r4_y", "q[:, 2]", "q[:, 3]"):
            assert word not in src, (f.name, word)


BALL_SECTION = '''
import sys
sys.path.insert(0, {tests!r})
from harness.case import SweepDefaults
from testmodels import BouncingBall


class ReportBall(BouncingBall):
    name = "report-ball"
    sweep = SweepDefaults(solvers=("rk4",), hs=(0.004, 0.002, 0.001), tols=())
    report = dict(title="ball", sweeps=[dict(params={{}}, show=("convergence",)),
                                        dict(params={{}}, land_on_events=True, show=("convergence",))])
'''


def test_the_report_warns_on_unlanded_sweeps_and_runs_a_landed_one(tmp_path):
    """Issue 32 item 1: a sweep whose fixed steps cross contact switches gets a warning note beside
    its convergence table; a plan's ``land_on_events`` sweep lands (no note, the command says so)."""
    from pathlib import Path

    f = tmp_path / "report_ball.py"
    f.write_text(BALL_SECTION.format(tests=str(Path(__file__).parent)))
    path = build_report(tmp_path / "out", cases=[f"{f}:ReportBall"], jobs=1, gate=False,
                        progress=False)
    html = Path(path).read_text()
    assert html.count('class="note warning"') == 1
    assert "contact switch(es) fall inside fixed steps" in html and "rk4 h=0.004" in html
    assert "--land-on-events" in html


def test_an_exact_solution_of_several_coordinates_is_plotted(tmp_path):
    """The rocket (Case.exact of shape (len(t), 2)) in the report: its exact curve is in the response
    data for both coordinates and agrees with the good run; its landed sweep is shown beside the
    plain one, which carries the on-grid breakpoint warning."""
    from pathlib import Path

    import numpy as np
    import pandas as pd

    path = build_report(tmp_path / "out", quick=True, cases=["rocket"], jobs=1, gate=False,
                        progress=False)
    d = pd.read_csv(Path(path).parent / "data" / "rocket-response.csv")
    ex = d[d["run"] == "exact"]
    assert len(ex) > 1000 and ex[["y", "z"]].notna().all().all()
    good = d[d["run"].str.startswith("RK4 h = 0.01")]
    assert abs(float(np.interp(5.0, ex["t"], ex["z"])) - float(np.interp(5.0, good["t"], good["z"]))) < 1.0
    html = Path(path).read_text()
    assert html.count('class="note warning"') == 1 and "--breakpoint-aware" in html
