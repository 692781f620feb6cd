"""Drake on an imported model, judged by the oracle: examples/two_link.urdf in Drake's
MultibodyPlant (its own URDF parser), stepped by Drake's RungeKutta3 integrator at a fixed step,
exported in the ``check`` columns; and Drake's usual variable-mass workaround (the lower link's
spatial inertia set in the Context between steps, RobotLocomotion/drake#13289) judged under both
mass-flow laws against a small Case over the same file (``DrainingArm``).

    python examples/drake_variable_mass.py --h 1e-3 --where start --out run.csv
    python -m harness check run.csv --case examples/drake_variable_mass.py:DrainingArm --set mass_flow=comoving

Needs the engines extra (``pip install -e .[engines]``: ``drake``).
"""
from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np

from harness.engines.mjcf import ModelFileCase
from harness.engines.mujoco_run import write_csv
from harness.laws import Linear
from harness.trajectory_io import state_columns

ARM = str(Path(__file__).resolve().parent / "two_link.urdf")
BODY = "lower"
RATE = 0.2      # 1/s: the lower link loses 20 % of its mass (and inertia) per second
START = {"shoulder": 0.5, "elbow": 0.0}


class DrainingArm(ModelFileCase):
    """two_link.urdf with the lower link draining at ``RATE``, starting at shoulder = 0.5 rad."""

    def __init__(self, path: str = ARM):
        super().__init__(path)
        self.name = "draining-arm"
        self.k = self.body_names.index(BODY)
        self.params.update(START)
        self.params["rate"] = 1.0
        self.param_info["rate"] = ("", "1: the lower link drains at RATE; 0: it keeps its mass")

    def body_mass(self, k, p):
        m0 = float(self.mj.body_mass[k])
        return Linear(m0, -RATE * m0) if k == self.k and p["rate"] else m0

    def body_inertia(self, k, p):
        I0 = super().body_inertia(k, p)
        if k != self.k or not p["rate"]:
            return I0
        return [[Linear(I0[i][j], -RATE * I0[i][j]) for j in range(3)] for i in range(3)]


def run_drake(h: float, where: str | None = "start", t_end: float = 2.0, path: str = ARM) -> dict:
    """Drake's RungeKutta3 at the fixed step ``h`` from ``START``; ``where`` = ``start`` / ``mid``:
    the lower link's spatial inertia set before each step to its value at the step's start /
    midpoint (None: constant mass)."""
    from pydrake.multibody.parsing import Parser
    from pydrake.multibody.plant import MultibodyPlant
    from pydrake.multibody.tree import SpatialInertia
    from pydrake.systems.analysis import ResetIntegratorFromFlags, Simulator

    plant = MultibodyPlant(0.0)
    Parser(plant).AddModels(path)
    plant.WeldFrames(plant.world_frame(), plant.GetFrameByName("base"))
    plant.Finalize()
    sim = Simulator(plant)
    ctx = sim.get_mutable_context()
    integ = ResetIntegratorFromFlags(sim, "runge_kutta3", h)
    integ.set_fixed_step_mode(True)
    plant.SetPositions(ctx, [START["shoulder"], START["elbow"]])
    body = plant.GetBodyByName(BODY)
    M0 = body.CalcSpatialInertiaInBodyFrame(ctx)
    m0, p0, G0 = M0.get_mass(), M0.get_com(), M0.get_unit_inertia()
    shift = 0.5 * h if where == "mid" else 0.0
    n = int(round(t_end / h))
    rows = [np.concatenate([[0.0], plant.GetPositions(ctx), plant.GetVelocities(ctx)])]
    sim.Initialize()
    for k in range(1, n + 1):
        if where is not None:
            s = 1.0 - RATE * ((k - 1) * h + shift)
            body.SetSpatialInertiaInBodyFrame(ctx, SpatialInertia(m0 * s, p0, G0))
        sim.AdvanceTo(k * h)
        rows.append(np.concatenate([[k * h], plant.GetPositions(ctx), plant.GetVelocities(ctx)]))
    rows = np.array(rows)
    return state_columns(rows[:, 0], ["shoulder", "elbow"], rows[:, 1:3], rows[:, 3:5])


if __name__ == "__main__":
    ap = argparse.ArgumentParser()
    ap.add_argument("--h", type=float, default=1e-3)
    ap.add_argument("--where", choices=("start", "mid", "none"), default="start")
    ap.add_argument("--out", required=True)
    a = ap.parse_args()
    write_csv(run_drake(a.h, None if a.where == "none" else a.where), a.out)
    print(f"wrote {a.out}")
