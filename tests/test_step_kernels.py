"""A fixed-step method added as one kernel in this file gets both backends (issue 15).

Heun's method (the explicit trapezoidal rule, order 2) is written once as a
:class:`solvers.base.StepKernel`; nothing else is written for it: the interpreted and the compiled
backend run it through the loop skeleton and agree bit for bit, its order 2 is observed against the
oscillator's exact solution (twin: the same kernel with a wrong weight is first order), and its
``start``/``step`` (rule 3) follow from the kernel.
"""
from __future__ import annotations

import numpy as np
import pytest

from harness.case import get_case
from harness.simulate import Evaluator, run
from solvers.base import KernelSolver, StepKernel

from test_fast import Bouncer


def heun_kernel(fns, jit, w2=0.5):
    """``y_{n+1} = y_n + h (w1 k1 + w2 k2)``, ``k2 = F(t + h, y_n + h k1)``; Heun: ``w1 = w2 = 1/2``."""
    rhs, m = fns.rhs, fns.m
    w1 = 1.0 - w2

    def alloc(y0, par):
        return (np.zeros((2, m)), np.zeros(m))

    def start(ws, t0, y0, par, stats):
        return 0

    def step(ws, par, stats, t, y, h, sel, split, J, jfree, ynew):
        K, tmp = ws
        for st in range(2):
            ts = t if st == 0 else t + h
            for i in range(m):
                tmp[i] = y[i] if st == 0 else y[i] + h * K[0, i]
            stats[0] += 1.0
            if rhs(ts, tmp, sel if split else ts, J, jfree, K[st]) != 0:
                return 2
        for i in range(m):
            ynew[i] = y[i] + h * (w1 * K[0, i] + w2 * K[1, i])
        return 0

    def commit(ws, par, y, h):
        pass

    return alloc, start, step, commit


class Heun(KernelSolver):
    name = "heun"
    order = 2
    description = "Heun's method (explicit trapezoidal rule), fixed step h"
    step_kernel = StepKernel("heun", heun_kernel, work_per_step=4.0)


class Lopsided(Heun):
    """Seeded error: weights 0.4 / 0.6 (consistent, but first order)."""

    name = "lopsided"
    order = 1
    step_kernel = StepKernel("lopsided", lambda fns, jit: heun_kernel(fns, jit, w2=0.6))


@pytest.fixture(autouse=True)
def _own_code_cache(tmp_path_factory, monkeypatch):
    monkeypatch.setenv("HARNESS_CODE_CACHE", str(tmp_path_factory.getbasetemp() / "heun-code"))


@pytest.mark.parametrize("aware", [False, True])
def test_heun_on_both_backends_bit_for_bit(aware):
    pytest.importorskip("numba")
    a = run(Bouncer(), Heun(), breakpoint_aware=aware, backend="python")
    b = run(Bouncer(), Heun(), breakpoint_aware=aware, backend="numba")
    assert (a.stats["backend"], b.stats["backend"]) == ("python", "numba")
    assert a.status == "stopped" and len(a.events) >= 2  # contacts, breakpoints and a stop on the way
    for x, y in ((a.t, b.t), (a.q, b.q), (a.qd, b.qd), (a.C, b.C), (a.step_y, b.step_y)):
        assert np.array_equal(x, y)
    assert a.events == b.events and a.message == b.message
    assert a.stats["n_rhs"] == b.stats["n_rhs"] == 2 * a.stats["n_steps"]


def _end_error(solver, h):
    case = get_case("oscillator")
    p = case.resolve({})
    r = run(case, solver, h=h, t_end=2.0, backend="python")
    x, v = case.exact(p)(r.t[-1])
    return max(abs(r.q[-1, 0] - x), abs(r.qd[-1, 0] - v))


@pytest.mark.parametrize("solver,order", [(Heun(), 2.0), (Lopsided(), 1.0)])
def test_heun_order_is_observed(solver, order):
    """Order of the end error on the exact oscillator (Bessel solution); the lopsided twin is the
    seeded failure the order-2 check must reject."""
    hs = [0.004, 0.002, 0.001]
    errs = [_end_error(solver, h) for h in hs]
    fitted = np.polyfit(np.log(hs), np.log(errs), 1)[0]
    assert abs(fitted - order) < 0.1, (fitted, errs)


def test_heun_start_and_step_follow_from_the_kernel():
    """Rule 3: ``start``/``step`` on an evaluator give the driver's steps."""
    case = get_case("oscillator")
    setup = case.setup({})
    ev = Evaluator(setup.problem)
    s = Heun()
    st = s.start(ev, 0.0, np.array([setup.q0[0], setup.qd0[0], 0.0, 0.0]))
    for k in range(10):  # the driver's grid t_k = k h
        st = s.step(ev, k * 0.01, st, (k + 1) * 0.01 - k * 0.01)
    r = run(case, s, h=0.01, t_end=0.1, backend="python")
    assert np.array_equal(st.y, r.step_y[-1]) and ev.n_rhs == 20


def test_a_subclass_that_changes_step_is_run_by_its_step():
    """Rule 7: overriding ``step`` (a seeded error, a plugin's variant) drops the inherited kernel,
    so the driver cannot silently run the parent's arithmetic instead; a preset keeps it."""
    from solvers.newmark import GenAlpha, HHT
    from solvers.rk4 import RK4

    class Shifted(RK4):
        def step(self, ev, t, state, h):
            return super().step(ev, t, state, 1.5 * h)

    assert Shifted.kernel is None and RK4.kernel is not None and HHT.kernel is GenAlpha.kernel
    a = run("pendulum", Shifted(), h=0.01, t_end=0.2, backend="python")
    b = run("pendulum", RK4(), h=0.01, t_end=0.2, backend="python")
    assert a.stats["n_rhs"] == b.stats["n_rhs"] and not np.array_equal(a.step_y, b.step_y)


def test_the_loop_fingerprint_sees_a_module_level_helper_of_the_kernel(tmp_path, monkeypatch):
    """The compiled loop's key covers the whole module of ``kernel.make``: editing a helper the
    kernel calls at module level gives another fingerprint, so numba's cached loop is not reused."""
    import importlib
    import sys

    from harness.fast import compiled

    src = ("from solvers.base import StepKernel\n"
           "def weight():\n    return {w}\n"
           "def make(fns, jit):\n    return weight()\n"
           "KERNEL = StepKernel('plugin-k', make)\n")
    monkeypatch.syspath_prepend(str(tmp_path))
    prints = []
    for w in ("0.5", "0.6"):
        (tmp_path / "plugin_kernel_mod.py").write_text(src.format(w=w))
        sys.modules.pop("plugin_kernel_mod", None)
        importlib.invalidate_caches()
        mod = importlib.import_module("plugin_kernel_mod")
        prints.append(compiled._fingerprint(mod.KERNEL))
    sys.modules.pop("plugin_kernel_mod", None)
    assert prints[0] != prints[1]
