"""A MuJoCo run of an MJCF/URDF file, exported in the ``check`` column contract (docs/check.md).

The states are those after each ``mj_step`` (``qpos``, ``qvel`` per joint, named as the harness's
case of the same file names the coordinates: :mod:`harness.engines.mjcf`), so that
``python -m harness check run.csv --case model.xml`` judges the run.  MuJoCo's ``data.energy``
is not exported: after an RK4 step it is the energy of the step's last stage, not of the state the
step returns; ``check`` computes the energies at the exported states itself.

    python -m harness.engines.mujoco_run model.xml --integrator RK4 --h 1e-3 --t-end 2 --out run.csv
"""
from __future__ import annotations

import argparse
import sys

import numpy as np

from ..errors import InputError
from ..trajectory_io import state_columns
from .mjcf import compile_file, model_file_case

#: MuJoCo's integrators by the names this module takes
INTEGRATORS = ("RK4", "Euler", "implicit", "implicitfast")


def mujoco_trajectory(path: str, integrator: str = "RK4", h: float | None = None,
                      t_end: float = 2.0, key: int = 0, step_hook=None, qpos=None,
                      qvel=None) -> dict:
    """``{t, <joint>, <joint>_dot}`` arrays of a MuJoCo run of ``path`` from keyframe ``key`` (or
    ``qpos0`` at rest), ``round(t_end / h)`` steps of ``integrator`` with step ``h`` [s] (default
    the file's ``timestep``); ``qpos``, ``qvel`` (MuJoCo's vectors) replace the start's.
    ``step_hook(model, data)``, if given, is called before each step (e.g. to rewrite
    ``body_mass``: docs/engines.md)."""
    if integrator not in INTEGRATORS:
        raise InputError(f"integrator {integrator!r}: valid are {', '.join(INTEGRATORS)}")
    mujoco, m = compile_file(path)
    case = model_file_case(path)
    names = case.names
    m.opt.integrator = getattr(mujoco.mjtIntegrator, f"mjINT_{integrator.upper()}")
    if h is not None:
        if not h > 0:
            raise InputError(f"--h {h}: the step must be > 0")
        m.opt.timestep = h
    h = float(m.opt.timestep)
    d = mujoco.MjData(m)
    if m.nkey:
        if not 0 <= key < m.nkey:
            raise InputError(f"keyframe {key}: the file has {m.nkey}")
        mujoco.mj_resetDataKeyframe(m, d, key)
    for vec, given in ((d.qpos, qpos), (d.qvel, qvel)):
        if given is not None:
            if len(given) != len(vec):
                raise InputError(f"a start vector has {len(given)} entries; the model needs "
                                 f"{len(vec)}")
            vec[:] = given
    mujoco.mj_forward(m, d)
    n = int(round(t_end / h))
    Q = np.empty((n + 1, len(names)))
    V = np.empty((n + 1, len(names)))
    Q[0], V[0] = case.state(d.qpos, d.qvel)
    for k in range(1, n + 1):
        if step_hook is not None:
            step_hook(m, d)
        mujoco.mj_step(m, d)
        Q[k], V[k] = case.state(d.qpos, d.qvel, f"t = {d.time:g} s")
    # the angles of ball and free joints continue across +-pi (atan2 wraps them)
    for j, nm in enumerate(names):
        if nm in case.wrapped:
            Q[:, j] = np.unwrap(Q[:, j])
    return state_columns(np.arange(n + 1) * h, names, Q, V)


def write_csv(columns: dict, path: str) -> None:
    """The columns as a CSV at full precision (``%.17g``)."""
    import pandas as pd

    pd.DataFrame(columns).to_csv(path, index=False, float_format="%.17g")


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="python -m harness.engines.mujoco_run",
                                 description="a MuJoCo run of an MJCF/URDF file as a check CSV")
    ap.add_argument("model")
    ap.add_argument("--integrator", default="RK4", help=f"one of {', '.join(INTEGRATORS)}")
    ap.add_argument("--h", type=float, default=None, help="step [s] (default: the file's timestep)")
    ap.add_argument("--t-end", type=float, default=2.0, help="end time [s]")
    ap.add_argument("--key", type=int, default=0, help="keyframe to start from")
    ap.add_argument("--out", required=True, help="CSV file to write")
    a = ap.parse_args(argv)
    try:
        cols = mujoco_trajectory(a.model, a.integrator, a.h, a.t_end, a.key)
    except InputError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    write_csv(cols, a.out)
    print(f"wrote {a.out} ({len(cols['t'])} states, {a.integrator})")
    return 0


if __name__ == "__main__":
    sys.exit(main())
