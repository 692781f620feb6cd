"""The recursive generator (harness/recursive) against Nielsen's equations of the same joint tree.

The tree (tests/joint_trees.py: random parents, revolute, prismatic, spherical and fixed joints,
prescribed joints, time-varying masses, mass centres and tensors, springs, dampers, unilateral
joint contacts) is expanded for Nielsen's generator by ``Tree.to_model`` (sympy frames) and read as
arrays by the recursion: two formulations with no code in common beyond the tree's numbers.

* (a) at random states ``(t, q, q', J)`` the right-hand side ``(q'', Z_T', Z')``, the balance terms
  ``(M, r, Z_T0, c, Z')``, the energies ``(T, V, V_g, V_s)`` and ``T_rel`` agree to ``TOL``
  relative (measured 2e-14), planar (``to_model(planar=True)``) and spatial, under ``paper``,
  ``comoving``, ``Ejection`` and mixed laws; the Jacobians of the implicit solvers to ``TOL``;
* (b) tight runs (DOP853, rtol 1e-11) of both agree to ``TRAJ_TOL`` (the issue's 1e-9) through
  contact switches, and the recursive run's ``C`` stays at round-off;
* (c) seeded twins the oracle must catch: the recursion's equations from a tree with one body 2 %
  heavier, or under the other mass-flow law, judged by the correct tree's rates: ``delta_E``
  grows by orders of magnitude;
* (d) the MJCF/URDF examples run on the recursive generator equal the Nielsen runs to 1e-12; the
  recursive generator is refused with one line on a case that is not a tree.
"""
from __future__ import annotations

import os
import subprocess
import sys

import numpy as np
import pytest

from harness.case import Case
from harness.problem import compile_model
from harness.recursive import RecursiveProblem
from harness.simulate import run

sys.path.insert(0, os.path.dirname(__file__))
from joint_trees import random_joint_tree  # noqa: E402

TOL = 1e-12
TRAJ_TOL = 1e-9
ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))


class TreeCase(Case):
    """A random joint tree as a case (tests only)."""

    name = "joint-tree"
    params = {"t_end": 2.0}
    param_info = {"t_end": ("s", "end time")}

    def __init__(self, seed, n_bodies=3, planar=False, flow="paper", tree=None):
        self.spec = (seed, n_bodies, planar, flow)
        self._tree = tree
        self.planar_tree = planar

    def build_tree(self, p):
        if self._tree is not None:
            return self._tree
        return random_joint_tree(*self.spec)[0]

    def initial_state(self, problem, p):
        _, q0, qd0 = random_joint_tree(*self.spec)
        return q0, qd0


def _pair(seed, n, planar, flow):
    tree, q0, qd0 = random_joint_tree(seed, n, planar, flow)
    return RecursiveProblem(tree), compile_model(tree.to_model(planar=planar)), q0


def _rel(a, b) -> float:
    a, b = np.asarray(a, float), np.asarray(b, float)
    return float(np.max(np.abs(a - b)) / max(1.0, np.max(np.abs(b))))


CASES = [(seed, planar, flow) for planar in (False, True)
         for flow, seeds in (("paper", (0, 1)), ("comoving", (2,)), ("ejection", (3,)), ("mixed", (4, 5)))
         for seed in seeds]


@pytest.mark.parametrize("seed,planar,flow", CASES)
def test_rhs_balance_and_energies_equal_nielsen(seed, planar, flow):
    rec, nie, q0 = _pair(seed, 4, planar, flow)
    assert rec.names == nie.names and rec.contact_names == nie.contact_names
    rng = np.random.default_rng([seed, 5])
    n = rec.n
    worst = 0.0
    for _ in range(4):
        t = float(rng.uniform(0.0, 2.0))
        y = np.concatenate([q0 + rng.uniform(-0.3, 0.3, n), rng.uniform(-1.5, 1.5, n), [0.0, 0.0]])
        J = [float(rng.random() < 0.5) for _ in rec.contact_names]
        a, b = rec.rhs(t, y, J), nie.rhs(t, y, J)
        lv = nie.law_values(t)
        assert np.allclose(rec.law_values(t), lv, rtol=1e-13, atol=1e-15)  # generated vs lambdified
        worst = max(worst, _rel(a, b),
                    _rel(rec.balance_terms(t, y, lv, J).flat(), nie.balance_terms(t, y, lv, J).flat()),
                    _rel(rec.post(t, y, a[n:2 * n], lv, J), nie.post(t, y, b[n:2 * n], lv, J)[:4]))
        Jf = nie.contact_state(t, y)
        row = rec._post_row(t, y)
        M, _ = nie.mass_matrix_and_rhs(t, y[:n], y[n:2 * n], lv, Jf)
        worst = max(worst, _rel(row[-1], 0.5 * y[n:2 * n] @ M @ y[n:2 * n]))
    assert worst <= TOL, worst


@pytest.mark.parametrize("seed,planar,n,flow", [(2, False, 1, "mixed"), (1, True, 2, "ejection"),
                                                 pytest.param(0, False, 2, "mixed", marks=pytest.mark.slow)])
def test_second_order_jacobians_equal_nielsen(seed, planar, n, flow):
    """M, dr/dq, dr/dq', d(M a)/dq: complex steps of the recursion against sympy's derivatives
    (sympy needs 170 s for the two-body spatial tree: slow profile)."""
    rec, nie, q0 = _pair(seed, n, planar, flow)
    rng = np.random.default_rng([seed, 6])
    n = rec.n
    q, v, a = q0 + rng.uniform(-0.3, 0.3, n), rng.uniform(-1, 1, n), rng.uniform(-1, 1, n)
    J = [1.0] * len(rec.contact_names)
    for A, B in zip(rec.second_order_jacobians(0.7, q, v, a, None, J),
                    nie.second_order_jacobians(0.7, q, v, a, None, J)):
        assert _rel(A, B) <= TOL


TIGHT = "DOP853:rtol=1e-11:atol=1e-13"


@pytest.mark.parametrize("seed,planar,flow,switches", [(8, False, "mixed", 6), (7, True, "paper", 0)])
def test_tight_trajectories_equal_nielsen_and_C_stays_at_round_off(seed, planar, flow, switches):
    """Tree 8 (spatial, mixed laws) closes and opens its joint stops 6 times in 2 s."""
    case = TreeCase(seed, 3, planar, flow)
    runs = {g: run(case, TIGHT, setup=case.setup({}, generator=g), t_end=2.0, output_dt=0.01)
            for g in ("nielsen", "recursive")}
    a, b = runs["recursive"], runs["nielsen"]
    assert a.status == b.status == "ok"
    assert np.array_equal(a.t, b.t)
    diff = max(float(np.max(np.abs(a.q - b.q))), float(np.max(np.abs(a.qd - b.qd))))
    assert diff <= TRAJ_TOL, diff
    assert [e["contact"] for e in a.events] == [e["contact"] for e in b.events]
    assert len(a.events) == switches
    assert max(abs(e["t"] - f["t"]) for e, f in zip(a.events, b.events)) <= TRAJ_TOL if switches else True
    assert a.delta_E <= 1e-9 and b.delta_E <= 1e-9


def _seeded(case, wrong_tree):
    """A setup of ``case`` whose equations come from ``wrong_tree`` and whose oracle from the case."""
    s = case.setup({}, generator="recursive")
    bad = RecursiveProblem(case.build_tree({}))
    bad.data_equations = RecursiveProblem(wrong_tree).data
    s.problem = bad
    return s


@pytest.mark.parametrize("what", ["heavier", "law"])
def test_the_oracle_catches_seeded_errors_of_the_recursion(what):
    """The equations of a 2 % heavier body, or of the other mass-flow law, judged by the correct
    rates: delta_E far above the clean run's."""
    case = TreeCase(1, 3, False, "paper")
    clean = run(case, TIGHT, setup=case.setup({}, generator="recursive"), t_end=2.0)
    wrong, _, _ = random_joint_tree(1, 3, False, "paper" if what == "heavier" else "comoving")
    if what == "heavier":
        body = next(b for b in wrong.bodies if not isinstance(b.mass, str) and b.mass)
        body.mass *= 1.02
    seeded = run(case, TIGHT, setup=_seeded(case, wrong), t_end=2.0)
    assert clean.delta_E <= 1e-10
    assert seeded.delta_E >= 1e3 * max(clean.delta_E, 1e-13), (clean.delta_E, seeded.delta_E)


@pytest.mark.parametrize("path", ["examples/chain.xml", "examples/tumbler.xml", "examples/two_link.urdf"])
def test_model_files_on_the_recursive_generator_equal_nielsen(path):
    pytest.importorskip("mujoco")
    from harness.case import get_case

    case = get_case(os.path.join(ROOT, path))
    runs = {g: run(case, "rk4", h=1e-3, t_end=1.0, setup=case.setup({}, generator=g))
            for g in ("nielsen", "recursive")}
    a, b = runs["recursive"], runs["nielsen"]
    # relative to the largest rate: the tumbling brick's angle rates reach 6 rad/s (measured 2.6e-13)
    scale = max(1.0, float(np.max(np.abs(b.qd))))
    assert max(float(np.max(np.abs(a.q - b.q))), float(np.max(np.abs(a.qd - b.qd)))) <= 1e-12 * scale
    assert abs(runs["recursive"].delta_E - runs["nielsen"].delta_E) <= 1e-9


def test_the_recursive_generator_is_refused_on_a_case_that_is_not_a_tree():
    """... and Nielsen's on a chain deeper than generators.NIELSEN_DEPTH (its expansion would take
    hours), and a bad $HARNESS_GENERATOR: one line each, exit 2."""
    out = subprocess.run([sys.executable, "-m", "harness", "run", "oscillator", "--generator",
                          "recursive"], capture_output=True, text=True, cwd=ROOT)
    assert out.returncode == 2
    assert out.stderr.count("\n") == 1 and "not a joint tree" in out.stderr, out.stderr
    chain = os.path.join(ROOT, "examples", "long_chain.py") + ":LongChain"
    out = subprocess.run([sys.executable, "-m", "harness", "run", chain, "--set", "links=40",
                          "--generator", "nielsen"], capture_output=True, text=True, cwd=ROOT)
    assert out.returncode == 2 and out.stderr.count("\n") == 1 and "beyond Nielsen" in out.stderr
    env = dict(os.environ, HARNESS_GENERATOR="fast")
    out = subprocess.run([sys.executable, "-m", "harness", "run", "oscillator"], capture_output=True,
                         text=True, cwd=ROOT, env=env)
    assert out.returncode == 2 and "HARNESS_GENERATOR='fast'" in out.stderr and out.stderr.count("\n") == 1


def test_a_gate_check_names_its_generator_and_a_non_tree_is_refused(tmp_path):
    """``generator = "recursive"`` in a gate check runs that check on the recursive generator (its
    label says so); on a case that is not a tree the configuration is refused with one line."""
    chain = os.path.join(ROOT, "examples", "long_chain.py") + ":LongChain"
    good = tmp_path / "g.toml"
    good.write_text(f'[[check]]\ncase = "{chain}"\nsolver = "rk4"\nh = 0.001\nt_end = 0.5\n'
                    f'params = {{links = 12}}\ngenerator = "recursive"\ndelta_E_max = 1e-6\n')
    out = subprocess.run([sys.executable, "-m", "harness", "gate", "--config", str(good)],
                         capture_output=True, text=True, cwd=tmp_path)
    assert out.returncode == 0, out.stderr
    assert "links=12 rk4 recursive" in out.stdout
    bad = tmp_path / "bad.toml"
    bad.write_text('[[check]]\ncase = "oscillator"\nsolver = "rk4"\ngenerator = "recursive"\n'
                   'delta_E_max = 1e-6\n')
    out = subprocess.run([sys.executable, "-m", "harness", "gate", "--config", str(bad)],
                         capture_output=True, text=True, cwd=tmp_path)
    assert out.returncode == 2 and out.stderr.count("\n") == 1
    assert "check[0].generator" in out.stderr and "not a joint tree" in out.stderr


def test_auto_takes_the_recursive_generator_above_its_size_and_listings_read_the_tree():
    from harness import generators
    from harness.case import get_case

    case = get_case(os.path.join(ROOT, "examples", "long_chain.py") + ":LongChain")
    small = case.setup({"links": generators.AUTO_BODIES}, generator="auto").problem
    large = case.setup({"links": generators.AUTO_BODIES + 1}, generator="auto").problem
    assert not isinstance(small, RecursiveProblem) and isinstance(large, RecursiveProblem)
    with generators.using("nielsen"):
        assert not isinstance(case.setup({"links": 12}).problem, RecursiveProblem)
    assert os.environ.get(generators.ENV) != "nielsen"
    out = subprocess.run([sys.executable, "-m", "harness", "cases",
                          os.path.join(ROOT, "examples", "long_chain.py") + ":LongChain"],
                         capture_output=True, text=True, cwd=ROOT)
    assert out.returncode == 0 and "q15 [rad]" in out.stdout and "rod15" in out.stdout


@pytest.mark.parametrize("solver,h,tol", [("newmark", 2e-3, TRAJ_TOL), ("hht:alpha=-0.1", 2e-3, TRAJ_TOL),
                                          ("Radau:rtol=1e-8", None, 1e-7)])
def test_implicit_solvers_run_on_the_recursive_generator_as_on_nielsen(solver, h, tol):
    """The Newmark family (M, r and the second-order Jacobians) and Radau (the first-order
    Jacobian) on both generators (a planar tree: sympy's Jacobians of a spatial one take minutes):
    the fixed-step trajectories equal to 1e-9, Radau's to 10 rtol (its Newton iterations stop at
    the tolerance), delta_E equal to 1e-3 relative."""
    case = TreeCase(7, 3, True, "paper")
    runs = {g: run(case, solver, h=h, t_end=0.5, setup=case.setup({}, generator=g))
            for g in ("nielsen", "recursive")}
    a, b = runs["recursive"], runs["nielsen"]
    assert a.status == b.status == "ok"
    assert max(float(np.max(np.abs(a.q - b.q))), float(np.max(np.abs(a.qd - b.qd)))) <= tol
    assert abs(a.delta_E - b.delta_E) <= 1e-3 * b.delta_E
