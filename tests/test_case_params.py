"""Every case parameter has a declared unit and meaning (``Case.param_info``), shown by the CLI.

The declarations are checked for completeness (no parameter without an entry, no stale entry, a
meaning, a unit from the plain-text set of the class docstring, every choice named) and against an
independent source in the code: the unit each case's own range check writes in its error message
(``"k=0 N/m must be > 0"``).  Each check has a twin on a deliberately wrong Case.
"""
import re

import pytest

from harness import case as case_mod
from harness.case import Case, InputError, case_names, get_case, param_info_problems
from harness.cli import main

#: the units of the Case docstring ("" for dimensionless numbers, choices and seeds)
UNITS = {"", "kg", "kg m^2", "kg/s", "N/m", "N s/m", "m", "m/s", "s", "deg", "rad", "rad/s", "1/s"}


def message_unit_mismatches(case) -> list:
    """Parameters whose unit in the case's own range-check message differs from ``param_info``.

    Each numeric parameter is set to 0 and to -1; a message ``"<key>=<value> <unit> must ..."`` names
    the unit the check assumes.  Returns ``(key, message unit, declared unit)`` and the number of
    messages that named a unit (so that a vacuous pass shows).
    """
    bad, seen = [], 0
    for key, default in case.params.items():
        if isinstance(default, str):
            continue
        for val in (0, -1):
            try:
                case.resolve({key: val})
            except InputError as exc:
                m = re.search(rf"\b{re.escape(key)}=\S+ ((?:[A-Za-z/^0-9]+ ?)+?) must\b", str(exc))
                if m:
                    seen += 1
                    if m.group(1).strip() != case.param_unit(key):
                        bad.append((key, m.group(1).strip(), case.param_unit(key)))
    return bad, seen


@pytest.mark.parametrize("name", case_names())
def test_every_parameter_has_a_unit_and_a_meaning(name):
    c = get_case(name)
    assert c.param_info, f"{name} declares no param_info"
    assert param_info_problems(c, UNITS) == []


def test_declared_units_agree_with_the_cases_own_range_messages():
    total = 0
    for name in case_names():
        bad, seen = message_unit_mismatches(get_case(name))
        assert bad == [], name
        total += seen
    assert total >= 5          # oscillator m0, k; excavator c_z, c_y, d_z, mL: the check is not vacuous


class _Wrong(Case):
    name = "wrong"
    params = {"m0": 1.0, "k": 2.0, "law": "a"}
    choices = {"law": ("a", "b")}
    param_info = {"m0": ("kg", "mass"), "k": ("N/m", "stiffness"), "law": ("", "a | b: the law")}

    def check_params(self, p):
        if p["m0"] <= 0:
            raise InputError(f"wrong: m0={p['m0']:g} kg must be > 0")


def test_twin_the_check_fails_on_missing_stale_and_malformed_entries():
    assert param_info_problems(_Wrong(), UNITS) == []
    cases = {
        "no param_info entry": {k: v for k, v in _Wrong.param_info.items() if k != "k"},
        "not a parameter": {**_Wrong.param_info, "k_old": ("N/m", "renamed")},
        "empty meaning": {**_Wrong.param_info, "m0": ("kg", " ")},
        "is not one of": {**_Wrong.param_info, "k": ("N/mm", "stiffness")},
        "does not name the choice 'b'": {**_Wrong.param_info, "law": ("", "a: the law")},
        "not (unit, meaning)": {**_Wrong.param_info, "m0": "kg"},
    }
    for needle, info in cases.items():
        bad = type("Bad", (_Wrong,), {"param_info": info})()
        problems = param_info_problems(bad, UNITS)
        assert len(problems) == 1 and needle in problems[0], (needle, problems)


def test_twin_the_message_check_fails_on_a_wrong_unit():
    assert message_unit_mismatches(_Wrong()) == ([], 2)          # m0 = 0 and m0 = -1
    grams = type("Grams", (_Wrong,), {"param_info": {**_Wrong.param_info, "m0": ("g", "mass")}})()
    assert message_unit_mismatches(grams) == ([("m0", "kg", "g")] * 2, 2)


class _Plain(Case):
    """A user's case from before param_info: it must keep working, units and meanings blank."""

    name = "plain-user-case"
    description = "no param_info"
    params = {"a": 1.5, "mode": "x"}


def test_a_case_without_param_info_lists_blank(monkeypatch, capsys):
    monkeypatch.setitem(case_mod._registry, _Plain.name, _Plain())
    assert main(["cases"]) == 0
    out = capsys.readouterr().out
    assert "parameters: a=1.5, mode=x\n" in out
    assert main(["cases", _Plain.name]) == 0
    lines = capsys.readouterr().out.splitlines()
    assert [ln.split() for ln in lines[2:]] == [["a", "1.5"], ["mode", "x"]]
    assert len(param_info_problems(_Plain())) == 2


def test_cases_listing_shows_units_compactly(capsys):
    assert main(["cases"]) == 0
    out = capsys.readouterr().out
    assert "parameters: m0=1.0 kg, mu=0.05 kg/s, k=100.0 N/m," in out
    assert "c_v=20000000.0 N/m, d_v=20000.0 N s/m" in out
    assert "load=variable, mass_flow=paper, beta_deg=40.0 deg" in out


def test_cases_name_one_line_per_parameter(capsys):
    c = get_case("crane")
    assert main(["cases", "crane"]) == 0
    lines = capsys.readouterr().out.splitlines()
    assert lines[0].startswith("crane: ")
    assert lines[1].split() == ["parameter", "default", "unit", "meaning"]
    body = lines[2:2 + len(c.params)]
    assert lines[2 + len(c.params)].startswith("model at the defaults (planar")
    assert [ln.split()[0] for ln in body] == list(c.params)
    for ln, (k, v) in zip(body, c.params.items()):
        unit, meaning = c.param_info[k]
        shown = str(v) if v != "" else "''"
        assert re.fullmatch(rf"  {re.escape(k)} +{re.escape(shown)} +{re.escape(unit)} +"
                            rf"{re.escape(meaning)}", ln), ln
    # the columns line up: every meaning starts in the same column
    col = {ln.index(c.param_info[k][1]) for ln, k in zip(body, c.params)}
    assert len(col) == 1


def test_cases_name_bad_input_is_one_line_exit_2(capsys):
    assert main(["cases", "cranes"]) == 2
    cap = capsys.readouterr()
    assert cap.out == ""
    err = cap.err.strip().splitlines()
    assert len(err) == 1 and "'cranes'" in err[0]
    assert all(n in err[0] for n in case_names()) and "valid: " in err[0]
