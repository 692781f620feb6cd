"""Variable mass on an imported model: the chain of ``examples/chain.xml`` whose last link
(``link3``) drains, ``m(t) = m0 (1 - rate t)``, its inertia tensor scaled with it (its mass centre
stays put).  A small Case over the file (:class:`harness.engines.mjcf.ModelFileCase`): only the
body's mass and inertia become time laws; the rest is what MuJoCo compiled.

Judge a MuJoCo run in which the mass was rewritten between steps (``run_mujoco`` below, the
workaround of google-deepmind/mujoco#609), under both mass-flow laws:

    python examples/mujoco_variable_mass.py --h 1e-3 --where start --out run.csv
    python -m harness check run.csv --case examples/mujoco_variable_mass.py:DrainingChain --set mass_flow=comoving
    python -m harness check run.csv --case examples/mujoco_variable_mass.py:DrainingChain --set mass_flow=paper
"""
from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np

from harness.engines.mjcf import ModelFileCase
from harness.engines.mujoco_run import mujoco_trajectory, write_csv
from harness.laws import Linear

CHAIN = str(Path(__file__).resolve().parent / "chain.xml")
BODY = "link3"
RATE = 0.2      # 1/s: link3 loses 20 % of its mass per second


class DrainingChain(ModelFileCase):
    """chain.xml with ``link3`` draining at ``RATE`` (mass and inertia tensor together)."""

    def __init__(self, path: str = CHAIN):
        super().__init__(path)
        self.name = "draining-chain"
        self.k = self.body_names.index(BODY)

    def body_mass(self, k, p):
        m0 = float(self.mj.body_mass[k])
        return Linear(m0, -RATE * m0) if k == self.k else m0

    def body_inertia(self, k, p):
        I0 = super().body_inertia(k, p)
        if k != self.k:
            return I0
        return [[Linear(I0[i][j], -RATE * I0[i][j]) for j in range(3)] for i in range(3)]


def run_mujoco(h: float, where: str = "start", t_end: float = 2.0, path: str = CHAIN) -> dict:
    """MuJoCo's RK4 with ``link3``'s mass and inertia rewritten before every step to their values
    at the step's start (``where='start'``) or midpoint (``'mid'``)."""
    case = DrainingChain(path)
    b = case.k
    m0, I0 = float(case.mj.body_mass[b]), np.array(case.mj.body_inertia[b])
    shift = 0.5 * h if where == "mid" else 0.0

    def hook(m, d):
        s = 1.0 - RATE * (d.time + shift)
        m.body_mass[b] = m0 * s
        m.body_inertia[b] = I0 * s
    return mujoco_trajectory(path, "RK4", h, t_end, step_hook=hook)


if __name__ == "__main__":
    ap = argparse.ArgumentParser()
    ap.add_argument("--h", type=float, default=1e-3)
    ap.add_argument("--where", choices=("start", "mid"), default="start")
    ap.add_argument("--out", required=True)
    a = ap.parse_args()
    write_csv(run_mujoco(a.h, a.where), a.out)
    print(f"wrote {a.out}")
