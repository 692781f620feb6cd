"""Pinocchio's articulated-body algorithm (``pin.aba``) as an independent O(n) reference of the
harness's equations on MJCF models (Pinocchio parses the file itself), and of the ``paper``
mass-flow law on a draining link: ``aba`` with the external wrench ``-(dI/dt) v`` on that link
(spatial inertia rate times the link's spatial velocity, in its joint frame) gives
``d(I v)/dt = f`` (measured to 1e-14 against the harness).  Without the wrench ``aba`` solves the
``comoving`` law: the seeded twin.

Needs the engines extra (``pip install -e .[engines]``: ``pin``); skipped with that reason without
it.
"""
from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
import pytest

pin = pytest.importorskip("pinocchio", reason="Pinocchio is in the engines extra: pip install -e .[engines]")
pytestmark = pytest.mark.engines

from harness.case import get_case  # noqa: E402

EXAMPLES = Path(__file__).resolve().parent.parent / "examples"
CHAIN = str(EXAMPLES / "chain.xml")


sys.path.insert(0, str(EXAMPLES))
from pinocchio_paper_law import joint_torques as _joint_torques  # noqa: E402


def _harness_accel(setup, t, q, v):
    pr = setup.problem
    a, _, _ = pr.accel(t, np.concatenate([q, v, [0.0, 0.0]]), pr.law_values(t), [])
    return np.asarray(a, float)


GENERATORS = pytest.mark.parametrize("generator", ["nielsen", "recursive"])


@GENERATORS
def test_aba_equals_the_harness_on_the_chain(generator):
    """examples/chain.xml (oblique axes, full tensors, armature, damping, stiffness): q'' of the
    harness, from either generator, equals Pinocchio's aba at random states to 1e-10 relative
    (measured 1e-14)."""
    model = pin.buildModelFromMJCF(CHAIN)
    data = model.createData()
    case = get_case(CHAIN)
    setup = case.setup({}, generator=generator)
    rng = np.random.default_rng(30)
    for _ in range(10):
        q, v = setup.q0 + rng.normal(0, 0.5, 3), rng.normal(0, 1.5, 3)
        a_p = pin.aba(model, data, q, v, _joint_torques(case.mj, q, v))
        a_h = _harness_accel(setup, 0.0, q, v)
        assert np.max(np.abs(a_h - a_p)) <= 1e-10 * np.max(np.abs(a_p))


@GENERATORS
@pytest.mark.parametrize("law", ["paper", "comoving"])
def test_aba_with_the_inertia_rate_wrench_is_the_paper_law(law, generator):
    """The draining chain (examples/mujoco_variable_mass.py, link3 losing 20 %/s of mass and
    inertia): aba with -(dI/dt) v equals the harness's paper law, aba without it the comoving
    law, to 1e-10 relative (measured 2.8e-15); each differs from the other law by > 1e-4 (2.8e-3)."""
    sys.path.insert(0, str(EXAMPLES))
    import mujoco_variable_mass as vm
    from pinocchio_paper_law import aba_draining

    model = pin.buildModelFromMJCF(CHAIN)
    data = model.createData()
    setup = vm.DrainingChain().setup({"mass_flow": law}, generator=generator)
    rng = np.random.default_rng(31)
    for _ in range(8):
        t = rng.uniform(0, 2)
        q, v = setup.q0 + rng.normal(0, 0.5, 3), rng.normal(0, 1.5, 3)
        a_h = _harness_accel(setup, t, q, v)
        same = aba_draining(model, data, q, v, t, paper=(law == "paper"))
        other = aba_draining(model, data, q, v, t, paper=(law != "paper"))
        scale = np.max(np.abs(same))
        assert np.max(np.abs(a_h - same)) <= 1e-10 * scale
        assert np.max(np.abs(a_h - other)) > 1e-4 * scale


@GENERATORS
def test_aba_from_the_urdf_equals_the_harness(generator):
    """examples/two_link.urdf read by Pinocchio's URDF parser and by MuJoCo's (the harness's case):
    q'' equal at random states to 1e-10 relative."""
    urdf = str(EXAMPLES / "two_link.urdf")
    model = pin.buildModelFromUrdf(urdf)
    data = model.createData()
    case = get_case(urdf)
    setup = case.setup({}, generator=generator)
    rng = np.random.default_rng(32)
    for _ in range(10):
        q, v = rng.normal(0, 1.0, 2), rng.normal(0, 1.5, 2)
        q_pin = np.ravel([[np.cos(x), np.sin(x)] for x in q])   # continuous joints: (cos, sin)
        a_p = pin.aba(model, data, q_pin, v, _joint_torques(case.mj, q, v))
        a_h = _harness_accel(setup, 0.0, q, v)
        assert np.max(np.abs(a_h - a_p)) <= 1e-10 * np.max(np.abs(a_p))
