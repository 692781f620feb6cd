"""Pinocchio as an O(n) reference of the harness's ``paper`` mass-flow law on an imported model:
the chain of ``examples/chain.xml`` with its last link draining (``mujoco_variable_mass.py``),
Pinocchio's ``aba`` with the external wrench ``-(dI/dt) v`` on that link (its 6x6 spatial
inertia's rate times its spatial velocity, joint frame) against the harness's accelerations.

    python examples/pinocchio_paper_law.py

Needs the engines extra (``pip install -e .[engines]``: ``pin``).
"""
from __future__ import annotations

import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
import mujoco_variable_mass as vm  # noqa: E402


def joint_torques(mj, q, v):
    """Joint damping and stiffness of the file as generalized forces (aba takes them as tau)."""
    return -mj.dof_damping * v - mj.jnt_stiffness * (q - mj.qpos_spring)


def aba_draining(model, data, q, v, t, paper: bool, mj=None):
    """``q''`` from Pinocchio's aba with the link ``tilt`` moves at its mass of time ``t``; with
    ``paper``, the wrench ``-(dI/dt) v`` on it (without: the comoving law)."""
    import pinocchio as pin

    j = model.getJointId("tilt")
    I0 = model.inertias[j].copy()
    s = 1.0 - vm.RATE * t
    model.inertias[j] = pin.Inertia(I0.mass * s, I0.lever, I0.inertia * s)
    fext = pin.StdVec_Force()
    for _ in range(model.njoints):
        fext.append(pin.Force.Zero())
    if paper:
        pin.forwardKinematics(model, data, q, v)
        Idot = -vm.RATE * I0.matrix()               # the 6x6 spatial inertia's rate
        fext[j] = pin.Force(-(Idot @ data.v[j].vector))
    try:
        mj = vm.DrainingChain().mj if mj is None else mj
        return pin.aba(model, data, q, v, joint_torques(mj, q, v), fext)
    finally:
        model.inertias[j] = I0


if __name__ == "__main__":
    import pinocchio as pin

    model = pin.buildModelFromMJCF(vm.CHAIN)
    data = model.createData()
    case = vm.DrainingChain()
    rng = np.random.default_rng(0)
    for law in ("paper", "comoving"):
        setup = case.setup({"mass_flow": law})
        pr = setup.problem
        worst = 0.0
        for _ in range(10):
            t = rng.uniform(0, 2)
            q, v = setup.q0 + rng.normal(0, 0.5, 3), rng.normal(0, 1.5, 3)
            a_h, _, _ = pr.accel(t, np.concatenate([q, v, [0.0, 0.0]]), pr.law_values(t), [])
            a_p = aba_draining(model, data, q, v, t, paper=(law == "paper"), mj=case.mj)
            worst = max(worst, np.max(np.abs(np.asarray(a_h) - a_p)) / np.max(np.abs(a_p)))
        print(f"{law}: harness against aba{' + the -(dI/dt) v wrench' if law == 'paper' else ''}: "
              f"max relative difference {worst:.1e}")
