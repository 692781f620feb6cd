"""pytest plugin of the harness, loaded through the ``pytest11`` entry point wherever the harness
is installed (or with ``pytest -p harness.pytest_plugin``).

- The fixture ``harness_run``: :func:`harness.simulate.run`, for tests that simulate a case.
- ``pytest --harness-gate`` (or ``harness_gate = true`` in the ini options, e.g.
  ``[tool.pytest.ini_options]``) collects every threshold of the gate's configuration as a pytest
  item: ``harness-gate::<check label>::<bound key> <setting>``, e.g.
  ``harness-gate::crane rk4::delta_E_max h=0.005``.  The configuration is read and evaluated by
  :mod:`harness.gate` itself (``[tool.harness.gate]`` of the project's pyproject.toml, or
  ``--harness-gate-config FILE`` / the ini option ``harness_gate_config``), so every case name the
  gate accepts works here.  A check's runs are made once, by its first item; an item fails with
  :func:`harness.testing.assert_delta_E`'s message (measured, bound, ratio, where ``|C|`` peaked,
  the run's setting), and a run that did not finish fails its items with the run's status.  An
  observed order at a pair flagged as round-off has no value: that item is skipped, saying so.

Nothing is imported from the harness until a gate item or the fixture is used, so the plugin costs
nothing in test runs that use neither.
"""
from __future__ import annotations

from pathlib import Path

import pytest

GATE_NODE = "harness-gate"


def pytest_addoption(parser):
    group = parser.getgroup("harness", "harness (machines with time-varying mass)")
    group.addoption("--harness-gate", action="store_true", default=False,
                    help="collect every threshold of the harness gate ([tool.harness.gate]) as a test")
    group.addoption("--harness-gate-config", metavar="FILE", default=None,
                    help="the gate's configuration file (default: [tool.harness.gate] of pyproject.toml)")
    parser.addini("harness_gate", type="bool", default=False,
                  help="collect the harness gate's thresholds as tests (as --harness-gate)")
    parser.addini("harness_gate_config", default="",
                  help="the gate's configuration file, relative to the ini file's folder")


@pytest.fixture
def harness_run():
    """:func:`harness.simulate.run`, for tests that simulate a case."""
    from .simulate import run

    return run


def _config_path(config):
    """The configuration file named by the option or the ini value (None: the gate's default)."""
    opt = config.getoption("harness_gate_config")
    if opt:
        return Path(opt)
    ini = config.getini("harness_gate_config")
    if ini:
        base = config.inipath.parent if config.inipath else config.rootpath
        return base / ini
    return None


@pytest.hookimpl(tryfirst=True)        # before -k/-m deselect, so that they apply to gate items
def pytest_collection_modifyitems(session, config, items):
    if not (config.getoption("harness_gate") or config.getini("harness_gate")):
        return
    from .errors import InputError
    from .gate import load_config

    path = _config_path(config)
    try:
        checks = load_config(path)
    except InputError as exc:
        raise pytest.UsageError(f"--harness-gate: {exc}") from None
    gate = GateCollector.from_parent(session, name=GATE_NODE, nodeid=GATE_NODE, checks=checks,
                                     config_path=path)
    items.extend(_collect(gate))


def _collect(node):
    """The items under ``node``, collected as pytest collects a file (collection reports, so that
    ``collected N items`` and collection errors come out as usual)."""
    ihook = node.ihook
    ihook.pytest_collectstart(collector=node)
    rep = ihook.pytest_make_collect_report(collector=node)
    ihook.pytest_collectreport(report=rep)
    for x in rep.result if rep.passed else ():
        if isinstance(x, pytest.Item):
            ihook.pytest_itemcollected(item=x)
            yield x
        else:
            yield from _collect(x)


class GateCollector(pytest.Collector):
    """The gate's configuration: one :class:`GateCheck` per check."""

    def __init__(self, *, checks, config_path, **kw):
        super().__init__(**kw)
        self.checks, self.config_path = checks, config_path

    def collect(self):
        from .gate_output import unique_names

        names = unique_names([(c.label, "") for c in self.checks])
        return [GateCheck.from_parent(self, name=label + (f" {n.strip()}" if n else ""), check=c,
                                      index=i)
                for i, (c, (label, n)) in enumerate(zip(self.checks, names))]


class GateCheck(pytest.Collector):
    """One check of the gate: one :class:`GateItem` per threshold; evaluates the check once."""

    def __init__(self, *, check, index, **kw):
        super().__init__(**kw)
        self.check, self.index = check, index
        self._outcome = None

    def collect(self):
        from .gate_output import KEY_OF, planned, unique_names

        plan = planned(self.check)
        names = unique_names([("", f"{KEY_OF.get((q, k), q)} {s}") for s, q, k, _ in plan])
        return [GateItem.from_parent(self, name=n, setting=s, quantity=q, kind=k, bound=b)
                for (s, q, k, b), (_, n) in zip(plan, names)]

    def outcome(self):
        """The :class:`harness.gate_output.CheckOutcome` (computed by the first item that asks)."""
        from .gate_output import evaluate_check

        if self._outcome is None:
            self._outcome = evaluate_check(self.check, self.index)
        return self._outcome


class GateFailure(AssertionError):
    """A gate threshold that failed or whose run did not finish (the text is the whole report)."""


class GateItem(pytest.Item):
    """One threshold: a bound of the check on one run setting."""

    def __init__(self, *, setting, quantity, kind, bound, **kw):
        super().__init__(**kw)
        self.setting, self.quantity, self.kind, self.bound = setting, quantity, kind, bound

    def runtest(self):
        from .gate_output import thresholds

        out = self.parent.outcome()
        th = next((t for t in thresholds(out)
                   if t.result.setting == self.setting and t.result.quantity == self.quantity), None)
        if th is None:
            if self.quantity == "order":
                pytest.skip(f"no observed order at {self.setting} (a pair at the round-off floor)")
            raise GateFailure(f"the gate measured no {self.quantity} at {self.setting} "
                              f"({self.parent.check.key})")
        for k, v in th.properties().items():
            self.user_properties.append((k, v))
        if th.verdict != "passed":
            raise GateFailure(th.text)

    def repr_failure(self, excinfo, style=None):
        if isinstance(excinfo.value, GateFailure):
            return str(excinfo.value)
        return super().repr_failure(excinfo, style=style)

    def reportinfo(self):
        c = self.parent.check
        return (self.parent.parent.config_path or Path("pyproject.toml")), None, \
            f"harness gate: {c.label}: {self.name}"
