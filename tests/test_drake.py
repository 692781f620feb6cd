"""Drake's MultibodyPlant on an imported model (its own URDF parser), judged by the oracle; its
variable-mass workaround (a link's spatial inertia set in the Context between steps) judged under
both mass-flow laws (examples/drake_variable_mass.py).

Needs the engines extra (``pip install -e .[engines]``: ``drake``); skipped with that reason
without it.
"""
from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("pydrake", reason="Drake is in the engines extra: pip install -e .[engines]")
pytestmark = pytest.mark.engines

from harness.trajectory_check import check  # noqa: E402

sys.path.insert(0, str(Path(__file__).resolve().parent.parent / "examples"))
import drake_variable_mass as dv  # noqa: E402

HS = (4e-3, 2e-3, 1e-3)


def _orders(dE):
    return np.log2(np.array(dE[:-1]) / np.array(dE[1:]))


def test_plant_accelerations_equal_the_harness():
    """Drake's time derivatives (joint damping included) equal the harness's q'' on
    two_link.urdf at random states to 1e-10 relative (measured 4e-15)."""
    from pydrake.multibody.parsing import Parser
    from pydrake.multibody.plant import MultibodyPlant

    plant = MultibodyPlant(0.0)
    Parser(plant).AddModels(dv.ARM)
    plant.WeldFrames(plant.world_frame(), plant.GetFrameByName("base"))
    plant.Finalize()
    ctx = plant.CreateDefaultContext()
    setup = dv.DrainingArm().setup({"rate": 0.0})
    pr = setup.problem
    rng = np.random.default_rng(33)
    for _ in range(10):
        q, v = rng.normal(0, 1, 2), rng.normal(0, 1.5, 2)
        plant.SetPositions(ctx, q)
        plant.SetVelocities(ctx, v)
        a_d = plant.EvalTimeDerivatives(ctx).CopyToVector()[2:]
        a_h, _, _ = pr.accel(0.0, np.concatenate([q, v, [0.0, 0.0]]), pr.law_values(0.0), [])
        assert np.max(np.abs(np.asarray(a_h) - a_d)) <= 1e-10 * np.max(np.abs(a_d))


def test_drake_rk3_exports_fall_at_order_3():
    """Drake's RungeKutta3 at fixed steps of 4, 2, 1 ms, constant mass: delta_E falls at order 3
    (measured 2.0e-7, 2.5e-8, 3.2e-9)."""
    case = dv.DrainingArm()
    dE = [check(dv.run_drake(h, None), case, params={"rate": 0.0}).delta_E for h in HS]
    assert np.all(np.abs(_orders(dE) - 3) < 0.2), dE


def test_drake_mass_workaround_solves_the_comoving_law():
    """The spatial inertia set before each step: comoving at order 1 with the step start's value
    (1.07e-5, 5.3e-6, 2.7e-6), order 2-3 with the midpoint's (2.1e-7, 2.9e-8, 4.3e-9); paper at
    4.8e-2 whatever the step."""
    case = dv.DrainingArm()
    for where, lo, hi in (("start", 0.9, 1.1), ("mid", 1.8, 3.1)):
        runs = [dv.run_drake(h, where) for h in HS]
        como = [check(c, case, params={"mass_flow": "comoving"}).delta_E for c in runs]
        paper = [check(c, case, params={"mass_flow": "paper"}).delta_E for c in runs]
        assert np.all((_orders(como) > lo) & (_orders(como) < hi)), (where, como)
        assert min(paper) > 1e-2 and min(paper) > 100 * max(como)
