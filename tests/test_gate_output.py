"""The gate's CI outputs (harness/gate_output.py): JUnit XML read back by junitparser (counts, names,
failure messages, errors apart from failures), the Markdown table against the text table, JSON,
and the refusals of unusable output paths."""
from __future__ import annotations

import json
import math
import os
import re

import pytest
from junitparser import Error, Failure, JUnitXml, Properties

from harness.cli import main
from harness.simulate import run

# the stiff check diverges on purpose: RK4's overflow warnings are expected
pytestmark = pytest.mark.filterwarnings("ignore::RuntimeWarning")

#: rk4 runs: the oscillator's delta_E is 1.2e-3 at h = 0.02 (> 1e-4: fails), 4.1e-5 at h = 0.01
#: (passes); the pendulum's at h = 0.01 delta_E = 4.8e-10, delta_K = 4.5e-9 (> 1e-9: fails); the
#: oscillator with k = 1e6 at h = 0.1 diverges
CONFIG = """
[[check]]
name = "osc two steps"
case = "oscillator"
solver = "rk4"
h = [0.02, 0.01]
delta_E_max = 1e-4

[[check]]
case = "pendulum"
solver = "rk4"
h = 0.01
delta_E_max = 1e-9
delta_K_max = 1e-9

[[check]]
name = "stiff blows up"
case = "oscillator"
solver = "rk4"
h = 0.1
params = {k = 1e6}
delta_E_max = 1e-4
"""
#: (classname, name) -> (case, params, h, quantity, bound): the runs made again here, independently
EXPECTED = {
    ("osc two steps", "delta_E_max h=0.02"): ("oscillator", {}, 0.02, "delta_E", 1e-4),
    ("osc two steps", "delta_E_max h=0.01"): ("oscillator", {}, 0.01, "delta_E", 1e-4),
    ("pendulum rk4", "delta_E_max h=0.01"): ("pendulum", {}, 0.01, "delta_E", 1e-9),
    ("pendulum rk4", "delta_K_max h=0.01"): ("pendulum", {}, 0.01, "delta_K", 1e-9),
    ("stiff blows up", "delta_E_max h=0.1"): ("oscillator", {"k": 1e6}, 0.1, "delta_E", 1e-4),
}


def _verdicts():
    """The verdict of every threshold from runs made here (not by the gate)."""
    out = {}
    for key, (case, params, h, qty, bound) in EXPECTED.items():
        r = run(case, "rk4", h=h, params=params or None)
        v = getattr(r, qty)
        verdict = "error" if r.status not in ("ok", "tipped", "stopped") else \
            "passed" if v <= bound else "failed"
        out[key] = (verdict, v, bound, r)
    return out


@pytest.fixture(scope="module")
def gate_run(tmp_path_factory):
    """``python -m harness gate`` with every output on CONFIG: (exit code, stdout, folder)."""
    import contextlib
    import io

    d = tmp_path_factory.mktemp("gate")
    (d / "gate.toml").write_text(CONFIG)
    buf = io.StringIO()
    with contextlib.redirect_stdout(buf):
        code = main(["gate", "--config", str(d / "gate.toml"), "--junit-xml", str(d / "out/gate.xml"),
                     "--summary-md", str(d / "out/gate.md"), "--json", str(d / "out/gate.json")])
    return code, buf.getvalue(), d


@pytest.fixture(scope="module")
def expected():
    return _verdicts()


# ---------------------------------------------------------------------------------------------
def check_junit(path, expected):
    """Assert that the JUnit file at ``path`` has exactly the testcases, verdicts and numbers of
    ``expected`` (read by junitparser, as CI systems read it)."""
    xml = JUnitXml.fromfile(str(path))
    suites = list(xml)
    assert len(suites) == 1 and suites[0].name == "harness gate"
    suite = suites[0]
    cases = {(c.classname, c.name): c for c in suite}
    assert set(cases) == set(expected), sorted(cases)
    n_fail = sum(v[0] == "failed" for v in expected.values())
    n_err = sum(v[0] == "error" for v in expected.values())
    assert (suite.tests, suite.failures, suite.errors) == (len(expected), n_fail, n_err)
    for key, (verdict, measured, bound, r) in expected.items():
        c = cases[key]
        props = {p.name: p.value for p in c.child(Properties)}
        res = c.result
        if verdict == "passed":
            assert c.is_passed and res == [], key
        elif verdict == "failed":
            assert len(res) == 1 and isinstance(res[0], Failure), key
            # measured, bound, ratio and the setting, in the message and in the properties
            assert f"{measured:.3e}" in res[0].message and f"{bound:.3e}" in res[0].message, res[0].message
            assert f"x{measured / bound:.3g} of bound" in res[0].message
            assert key[1].split()[-1] in res[0].message                   # "h=0.02"
            assert float(props["ratio"]) == pytest.approx(measured / bound, rel=1e-12)
            if key[1].startswith("delta_E"):                              # assert_delta_E's text
                assert f"|C| peaked at t = {r.t_peak_C:.6g} s" in res[0].text
        else:
            assert len(res) == 1 and isinstance(res[0], Error), key
            assert r.status in res[0].message and r.message in res[0].text, res[0].message
        assert props["setting"] == key[1].split()[-1] and props["verdict"] == verdict
        if verdict != "error":
            assert float(props["measured"]) == pytest.approx(measured, rel=1e-12)
            assert float(props["bound"]) == bound


def test_junit_counts_names_messages(gate_run, expected):
    code, out, d = gate_run
    assert code == 1 and "gate FAILED: 2 failed, 1 errors of 5 thresholds" in out   # as in the XML
    assert [v[0] for v in expected.values()] == ["failed", "passed", "passed", "failed", "error"]
    check_junit(d / "out/gate.xml", expected)


def test_twin_a_wrong_verdict_in_the_xml_is_caught(gate_run, expected, tmp_path):
    """The reader above fails on an XML whose failure is turned into an error, and on one that
    lost a testcase."""
    text = (gate_run[2] / "out/gate.xml").read_text()
    bad = tmp_path / "bad.xml"
    bad.write_text(text.replace("<failure ", "<error ", 1).replace("</failure>", "</error>", 1))
    with pytest.raises(AssertionError):
        check_junit(bad, expected)
    bad.write_text(re.sub(r'<testcase classname="pendulum rk4" name="delta_K_max.*?</testcase>', "",
                          text, count=1, flags=re.S))
    with pytest.raises(AssertionError):
        check_junit(bad, expected)


def test_passing_gate_has_no_failures(tmp_path):
    cfg = tmp_path / "ok.toml"
    cfg.write_text('[[check]]\ncase = "oscillator"\nsolver = "rk4"\nh = 0.01\ndelta_E_max = 1e-4\n')
    assert main(["gate", "--config", str(cfg), "--junit-xml", str(tmp_path / "g.xml")]) == 0
    suite = next(iter(JUnitXml.fromfile(str(tmp_path / "g.xml"))))
    assert (suite.tests, suite.failures, suite.errors) == (1, 0, 0)
    assert [c.name for c in suite] == ["delta_E_max h=0.01"]


# ---------------------------------------------------------------------------------------------
def _text_rows(out: str) -> list[tuple]:
    """The rows of the gate's first text table, cut at the columns of its dashed line."""
    lines = out.splitlines()
    k = next(i for i, ln in enumerate(lines) if ln.startswith("---"))
    spans = [(m.start(), m.end()) for m in re.finditer(r"-+", lines[k])]
    rows = []
    for ln in lines[k + 1:]:
        if not ln.strip():
            break
        cells = [ln[a:(spans[j + 1][0] if j + 1 < len(spans) else None)].strip()
                 for j, (a, _) in enumerate(spans)]
        rows.append(tuple(cells))
    return rows


def _md_rows(md: str) -> list[tuple]:
    rows = [ln for ln in md.splitlines() if ln.startswith("| ")][1:]   # without the header
    return [tuple(c.strip().replace("\\|", "|") for c in re.split(r"(?<!\\)\|", ln)[1:-1])
            for ln in rows]


def test_markdown_table_has_the_text_tables_numbers(gate_run):
    code, out, d = gate_run
    text, md = _text_rows(out), _md_rows((d / "out/gate.md").read_text())
    assert len(text) == len(md) == 6           # 5 thresholds and the diverged run's status row
    assert [r[:6] for r in md] == text
    for t, m in zip(text, md):                 # the numbers themselves, parsed
        for a, b in zip(t[3:5], m[3:5]):
            num = r"[-+]?\d\.\d+e[-+]\d+|nan|inf"
            parsed = [[repr(float(x)) for x in re.findall(num, cell)] for cell in (a, b)]
            assert parsed[0] == parsed[1]
    assert [r[6] for r in md] == ["**FAIL**", "pass", "pass", "**FAIL**", "**ERROR**", "**ERROR**"]
    assert "### harness gate: FAILED" in (d / "out/gate.md").read_text()
    assert "5 thresholds in 3 checks: 2 passed, 2 failed, 1 errors" in (d / "out/gate.md").read_text()


def test_twin_a_changed_number_breaks_the_comparison(gate_run):
    code, out, d = gate_run
    md = (d / "out/gate.md").read_text().replace("4.069e-05", "4.070e-05", 1)
    assert [r[:6] for r in _md_rows(md)] != _text_rows(out)


def test_json_verdicts(gate_run, expected):
    data = json.loads((gate_run[2] / "out/gate.json").read_text())
    assert (data["n_thresholds"], data["n_failed"], data["n_errors"], data["passed"]) == (5, 2, 1, False)
    got = {(t["classname"], t["name"]): t for t in data["thresholds"]}
    assert set(got) == set(expected)
    for key, (verdict, measured, bound, _) in expected.items():
        assert got[key]["verdict"] == verdict
        m = got[key]["measured"]
        assert (m == "inf" or m == "nan") if verdict == "error" else math.isclose(m, measured, rel_tol=1e-12)


# ---------------------------------------------------------------------------------------------
def test_a_check_that_raises_is_an_error_and_the_gate_goes_on(tmp_path, monkeypatch):
    """An exception inside one check: its threshold is an <error> with the exception (control
    characters made XML-safe), and the next check is still evaluated."""
    from harness import gate_output

    real = gate_output.evaluate

    def flaky(checks, **kw):
        if checks[0].case == "pendulum":
            raise RuntimeError("worker lost \x01 mid-run")
        return real(checks, **kw)

    monkeypatch.setattr(gate_output, "evaluate", flaky)
    cfg = tmp_path / "c.toml"
    cfg.write_text('[[check]]\ncase = "pendulum"\nsolver = "rk4"\nh = 0.01\ndelta_E_max = 1e-9\n'
                   '[[check]]\ncase = "oscillator"\nsolver = "rk4"\nh = 0.01\ndelta_E_max = 1e-4\n')
    assert main(["gate", "--config", str(cfg), "--junit-xml", str(tmp_path / "g.xml")]) == 1
    suite = next(iter(JUnitXml.fromfile(str(tmp_path / "g.xml"))))
    cases = {c.classname: c for c in suite}
    assert (suite.tests, suite.failures, suite.errors) == (2, 0, 1)
    err = cases["pendulum rk4"].result[0]
    assert isinstance(err, Error) and err.type == "RuntimeError" and "worker lost" in err.message
    assert "Traceback" in err.text
    assert cases["oscillator rk4"].is_passed


def test_expected_status_that_does_not_happen(tmp_path):
    """``status = "ok"`` on a run that diverges: the status threshold fails, its bound is an error."""
    cfg = tmp_path / "c.toml"
    cfg.write_text('[[check]]\ncase = "oscillator"\nsolver = "rk4"\nh = 0.1\nparams = {k = 1e6}\n'
                   'status = "ok"\ndelta_E_max = 1e-4\n')
    assert main(["gate", "--config", str(cfg), "--junit-xml", str(tmp_path / "g.xml")]) == 1
    suite = next(iter(JUnitXml.fromfile(str(tmp_path / "g.xml"))))
    res = {c.name: c.result for c in suite}
    assert isinstance(res["status h=0.1"][0], Failure) and "expected 'ok'" in res["status h=0.1"][0].message
    assert isinstance(res["delta_E_max h=0.1"][0], Error)


# ---------------------------------------------------------------------------------------------
OK = '[[check]]\ncase = "oscillator"\nsolver = "rk4"\nh = 0.01\ndelta_E_max = 1e-4\n'


@pytest.mark.parametrize("opt", ["--junit-xml", "--summary-md", "--json"])
def test_a_directory_is_refused_before_any_run(tmp_path, capsys, monkeypatch, opt):
    from harness import gate_output

    monkeypatch.setattr(gate_output, "evaluate", lambda *a, **k: pytest.fail("ran a check"))
    cfg = tmp_path / "c.toml"
    cfg.write_text(OK)
    (tmp_path / "out").mkdir()
    assert main(["gate", "--config", str(cfg), opt, str(tmp_path / "out")]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "is a directory" in err and opt in err
    assert list((tmp_path / "out").iterdir()) == []


def test_a_special_file_or_a_file_as_folder_is_refused(tmp_path, capsys):
    cfg = tmp_path / "c.toml"
    cfg.write_text(OK)
    fifo = tmp_path / "pipe"
    os.mkfifo(fifo)
    assert main(["gate", "--config", str(cfg), "--json", str(fifo)]) == 2
    assert "not a regular file" in capsys.readouterr().err
    assert main(["gate", "--config", str(cfg), "--json", str(cfg / "x.json")]) == 2
    assert "is not a directory" in capsys.readouterr().err


def test_files_are_replaced_whole_and_step_summary_appended(tmp_path, monkeypatch):
    cfg = tmp_path / "c.toml"
    cfg.write_text(OK)
    xml = tmp_path / "g.xml"
    xml.write_text("old content " * 1000)
    step = tmp_path / "step.md"
    step.write_text("earlier step\n")
    monkeypatch.setenv("GITHUB_STEP_SUMMARY", str(step))
    assert main(["gate", "--config", str(cfg), "--junit-xml", str(xml)]) == 0
    assert "old content" not in xml.read_text() and next(iter(JUnitXml.fromfile(str(xml)))).tests == 1
    assert sorted(p.name for p in tmp_path.iterdir()) == ["c.toml", "g.xml", "step.md"]  # no temp files
    s = step.read_text()
    assert s.startswith("earlier step\n") and "### harness gate: passed" in s
    # with --summary-md FILE the step summary is left alone
    assert main(["gate", "--config", str(cfg), "--summary-md", str(tmp_path / "s.md")]) == 0
    assert step.read_text() == s and "| oscillator rk4 | h=0.01 |" in (tmp_path / "s.md").read_text()


def test_readme_ci_snippets():
    """The README's GitHub Actions and GitLab CI snippets are valid YAML that install the project,
    run the gate with --junit-xml and keep the report folder as an artifact."""
    from pathlib import Path

    yaml = pytest.importorskip("yaml")
    text = (Path(__file__).resolve().parent.parent / "README.md").read_text()
    gh, gl = [yaml.safe_load(b) for b in re.findall(r"```yaml\n(.*?)```", text, re.S)]
    steps = gh["jobs"]["gate"]["steps"]
    runs = [s.get("run", "") for s in steps]
    assert any(r.startswith("pip install -e .[test]") for r in runs)
    gate = next(r for r in runs if r.startswith("harness gate"))
    xml = gate.split("--junit-xml ")[1].split()[0]
    up = next(s for s in steps if s.get("uses", "").startswith("actions/upload-artifact"))
    assert "reports/" in up["with"]["path"] and up.get("if") == "always()"
    assert any(s.get("with", {}).get("report_paths") == xml for s in steps)
    job = gl["harness"]
    assert job["script"][0].startswith("pip install -e .[test]")
    assert any(s.startswith("harness gate --junit-xml " + xml) for s in job["script"])
    assert job["artifacts"]["reports"]["junit"] == xml and "reports/" in job["artifacts"]["paths"]
    assert job["artifacts"]["when"] == "always"
    # the report folder (replaced whole by `harness report`) does not hold the gate's files
    assert not xml.startswith("reports/")
