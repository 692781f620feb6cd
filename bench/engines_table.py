"""The tables of docs/engines.md: MuJoCo's integrators on examples/chain.xml judged by the
oracle (delta_E against h, its order), and MuJoCo's variable-mass workaround judged under both
mass-flow laws (examples/mujoco_variable_mass.py).

    python bench/engines_table.py
"""
from __future__ import annotations

import sys
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT / "examples"))

from harness.engines.mujoco_run import INTEGRATORS, mujoco_trajectory  # noqa: E402
from harness.trajectory_check import check  # noqa: E402

CHAIN = str(ROOT / "examples" / "chain.xml")
HS = (4e-3, 2e-3, 1e-3, 5e-4)


def _orders(values):
    v = np.asarray(values)
    return [f"{o:.2f}" for o in np.log2(v[:-1] / v[1:])]


def integrators():
    print("| integrator | " + " | ".join(f"h = {h * 1e3:g} ms" for h in HS) + " | orders |")
    print("|---" * (len(HS) + 2) + "|")
    for name in INTEGRATORS:
        dE = [check(mujoco_trajectory(CHAIN, name, h, 2.0), CHAIN).delta_E for h in HS]
        print(f"| {name} | " + " | ".join(f"{d:.2e}" for d in dE) + f" | {', '.join(_orders(dE))} |")


def variable_mass():
    import mujoco_variable_mass as vm

    case = vm.DrainingChain()
    print("| mass set at | judged as | " + " | ".join(f"h = {h * 1e3:g} ms" for h in HS)
          + " | orders |")
    print("|---" * (len(HS) + 3) + "|")
    for where in ("start", "mid"):
        runs = [vm.run_mujoco(h, where) for h in HS]
        for law in ("comoving", "paper"):
            dE = [check(c, case, params={"mass_flow": law}).delta_E for c in runs]
            print(f"| step {where} | {law} | " + " | ".join(f"{d:.2e}" for d in dE)
                  + f" | {', '.join(_orders(dE))} |")


if __name__ == "__main__":
    integrators()
    print()
    variable_mass()
