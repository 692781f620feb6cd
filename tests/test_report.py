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


# -- issue 32 item 9: the schematic's structure, labels that clear each other, ticks, table wrap -----
def _captured_figures(monkeypatch):
    """The matplotlib figures the report's blocks are made of, kept open (``png_b64`` stubbed)."""
    from harness.report import figures

    figs = []

    def keep(fig):
        figs.append(fig)
        return "", 0

    monkeypatch.setattr(figures, "png_b64", keep)
    return figs


def _model_figure(monkeypatch, case):
    """``(figure, its data)`` of the schematic of ``case`` (the model section's last block)."""
    figs = _captured_figures(monkeypatch)
    blocks = sections.model_blocks(sections.CaseContext(None, case))
    return figs[-1], blocks[-1].data


def _text_boxes(fig):
    """Display boxes of the labels of every axes (their text, not a leader line) and of the
    titles: ``(labels, titles)``."""
    from matplotlib.text import Text

    fig.canvas.draw()
    r = fig.canvas.get_renderer()
    labels = [Text.get_window_extent(t, r) for ax in fig.axes for t in ax.texts
              if t.get_visible() and t.get_text().strip()]
    titles = [t.get_window_extent(r) for t in [ax.title for ax in fig.axes] + list(fig.texts)
              if t.get_text().strip()]
    return labels, titles


def _overlapping(boxes, others=None):
    """Pairs ``(i, j)`` of intersecting boxes (within ``boxes``, or of ``boxes`` with ``others``)."""
    pairs = []
    for i, a in enumerate(boxes):
        for j, b in enumerate(others if others is not None else boxes[i + 1:]):
            if min(a.x1, b.x1) > max(a.x0, b.x0) and min(a.y1, b.y1) > max(a.y0, b.y0):
                pairs.append((i, j))
    return pairs


def test_schematic_draws_a_branched_tree_from_the_model(monkeypatch):
    """Issue 32 item 9: the bodies of a tree without declared chains are joined parent to child
    as their positions say: ``right`` (declared after ``left``) hangs on ``arm``, and no line joins
    ``left`` to ``right`` (declaration order drew arm - left - right)."""
    import numpy as np

    case = f"{Path(__file__).parent / 'testmodels.py'}:BranchedTree"
    fig, data = _model_figure(monkeypatch, case)
    at = {r["name"]: np.array([r["y"], r["z"]]) for _, r in data.iterrows()}

    def name(p):
        return next((n for n, q in at.items() if np.allclose(p, q)), None)

    drawn = set()
    for line in fig.axes[0].lines:
        xy = np.asarray(line.get_xydata(), float)
        ends = [name(p) for p in xy]
        if len(xy) > 1 and None not in ends:
            drawn |= {frozenset(pair) for pair in zip(ends[:-1], ends[1:])}
    assert drawn == {frozenset(("arm", "left")), frozenset(("arm", "right"))}
    model = get_case(case).setup(None).problem.model
    assert sections.body_parents(model) == {"arm": None, "left": "arm", "right": "arm"}


EXAMPLES = Path(__file__).resolve().parent.parent / "examples"


@pytest.mark.parametrize("case", ["crane", "excavator", "random-tree",
                                  f"{EXAMPLES / 'cart_pendulum.py'}:CartPendulum"])
def test_schematic_labels_clear_each_other_and_the_title(monkeypatch, case):
    """Issue 32 item 9: no two labels of the schematic intersect and none reaches into the title
    (before: the crane's chassis and superstructure labels lay on each other, two pairs of the
    excavator's too; the top body's label of the random tree and of the cart pendulum ran into
    the title)."""
    fig, _ = _model_figure(monkeypatch, case)
    labels, titles = _text_boxes(fig)
    assert len(labels) >= 2
    assert _overlapping(labels) == []
    assert _overlapping(labels, titles) == []


@pytest.mark.parametrize("lo, hi", [(170, 4000), (350, 4000), (900, 2500), (100, 1e6)])
def test_work_precision_tick_labels_do_not_collide(lo, hi):
    """Issue 32 item 9: a work axis spanning little more than a decade labelled its 2, 3, 4, 6 x
    10^k, which ran into each other (the report's rocket work-precision figure); each axis keeps
    at least two labels."""
    import numpy as np
    import pandas as pd
    from matplotlib.text import Text

    from harness.report import figures as F

    n = np.geomspace(lo, hi, 4)
    tab = pd.DataFrame({"solver": ["rk4"] * 2 + ["DOP853"] * 2, "n_rhs": n,
                        "err_ref": [1e-2, 1e-4, 1e-6, 1e-9], "delta_E": [1e-3, 1e-5, 1e-9, 1e-12]})
    fig = F.work_precision(tab)
    fig.canvas.draw()
    r = fig.canvas.get_renderer()
    for ax in fig.axes:
        ticks = ax.xaxis.get_major_ticks() + ax.xaxis.get_minor_ticks()
        x0, x1 = ax.get_xlim()
        boxes = [Text.get_window_extent(t.label1, r) for t in ticks
                 if t.label1.get_visible() and t.label1.get_text().strip()
                 and x0 <= t.get_loc() <= x1]
        assert len(boxes) >= 2
        assert _overlapping(boxes) == []


#: the crane's switch-timing points at the full report's steps (h [s], landing, switches,
#: delta_E, err_max): the plain runs crowd in one corner
SWITCH_TIMING_ROWS = [
    (0.01, "plain", 10, 5.715e-08, 8.461e-05), (0.01, "land-on-events", 14, 2.043e-09, 3.290e-06),
    (0.005, "plain", 14, 5.408e-09, 2.695e-05), (0.005, "land-on-events", 14, 7.420e-11, 2.332e-07),
    (0.0025, "plain", 18, 4.717e-09, 4.731e-05), (0.0025, "land-on-events", 14, 3.459e-12, 1.325e-08),
    (0.00125, "plain", 14, 9.472e-10, 1.797e-05),
    (0.00125, "land-on-events", 14, 2.090e-13, 6.629e-10)]


def test_switch_timing_point_labels_clear_each_other_and_the_lines():
    """Issue 32 item 9: the labels of the switch-timing figure's points intersect neither each
    other, the title, the legend, nor the lines between the points (before: the plain runs'
    labels lay on each other and on the red line)."""
    import numpy as np
    import pandas as pd

    from harness.report.limits import _figure

    df = pd.DataFrame(SWITCH_TIMING_ROWS, columns=["h", "landing", "switches", "delta_E", "err_max"])
    fig = _figure(df, 14)
    labels, titles = _text_boxes(fig)
    ax = fig.axes[0]
    r = fig.canvas.get_renderer()
    assert len(labels) == len(df)
    assert _overlapping(labels) == []
    assert _overlapping(labels, titles + [ax.get_legend().get_window_extent(r)]) == []
    s = np.linspace(0.0, 1.0, 400)[:, None]
    for line in ax.lines:
        xy = line.get_transform().transform(np.asarray(line.get_xydata(), float))
        along = np.concatenate([a + s * (b - a) for a, b in zip(xy[:-1], xy[1:])])
        for box in labels:
            inside = ((along[:, 0] > box.x0) & (along[:, 0] < box.x1)
                      & (along[:, 1] > box.y0) & (along[:, 1] < box.y1))
            assert not inside.any(), line.get_label()


def test_table_headers_and_cells_wrap_at_spaces_and_underscores_only():
    """Issue 32 item 9: the mutation matrix's headers wrapped mid-word ('power_fre|e',
    'threshol|d': ``overflow-wrap: anywhere``); a header now breaks only at a space or after an
    underscore (a ``<wbr>``), a text cell only at a space, never inside a word."""
    import pandas as pd

    from harness.report.blocks import Table
    from harness.report.html import CSS, table_html

    rules = {sel.strip(): body for sel, body in re.findall(r"([^{}]+)\{([^}]*)\}", CSS)}
    assert "anywhere" not in rules["th"] + rules["td.text"] + rules.get("th, td.text", "")
    assert "overflow-wrap: normal" in rules["th, td.text"]
    df = pd.DataFrame({"mutation": ["drop_mass_rate"], "power_free": ["no"], "threshold": [1e-9]})
    page = table_html(Table(key="m", title="m", data=df), None)
    assert "<th>power_<wbr>free</th>" in page and "<th>threshold</th>" in page
    assert '<td class="text">drop_mass_rate</td>' in page


_COLD_GENERATION = """
import json
from harness.case import get_case
from harness.report.blocks import Context
tasks = [("run", "oscillator", None, "rk4"), ("run", "pendulum", None, "rk4"),
         ("run", "rocket", None, "rk4"), ("run", "pendulum", None, "DOP853")]
Context(jobs=2, progress=False)._generate(tasks)
print(json.dumps([get_case(c).setup(p).problem.cache_hit for _, c, p, _ in tasks]))
"""


def test_a_cold_report_generates_its_models_in_a_pool(tmp_path):
    """On a cold code cache the report generates its models from the first miss on in a pool of
    workers (one model each) into the disk cache, and the main process then loads them: the first
    model is generated here (no hit), the others are found in the cache.  A fresh process, so that
    no case object holds a problem from an earlier test."""
    import os

    env = {**os.environ, "HARNESS_CODE_CACHE": str(tmp_path / "code"),
           "NUMBA_CACHE_DIR": str(tmp_path / "numba")}
    p = subprocess.run([sys.executable, "-c", _COLD_GENERATION], env=env, capture_output=True,
                       text=True, timeout=600)
    assert p.returncode == 0, p.stderr
    assert json.loads(p.stdout.splitlines()[-1]) == [False, True, True, True]
