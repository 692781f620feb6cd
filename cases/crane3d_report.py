"""The spatial crane's own report section: the load's path in plan view and its out-of-plane
swing, the forces of all four pads with their lift-offs, and the slewing crane under a decreasing
against a constant load (which pad line it tips over).

Declared in the crane3d report plan (``cases/crane3d.py``: ``sections``, ``variants``); built with
the report's kit (:mod:`harness.report.kit`), as the planar crane's section is.
"""
from __future__ import annotations

import numpy as np
import pandas as pd

from harness.report import figures as F
from harness.report.kit import figure, intervals, run_frame, shown_frame, table

from .crane3d import PADS
from .crane_report import _q, reference, variant_runs

#: line colours of the four pads
PAD_COLOURS = {"L1": "tab:blue", "L2": "tab:cyan", "R1": "tab:red", "R2": "tab:orange"}


def _st(col, **k):
    return dict(color=col, lw=1.0, **k)


def crane3d_blocks(cc) -> list:
    """Plan view and swing, pad forces and lift-offs, decreasing against constant load."""
    ref, cmd, dt = reference(cc)
    c = ref.columns
    blocks = []
    plan = [("plan view [m]: jib tip B and load", [("rB (jib tip)", c["rB_x"], c["rB_y"], _st("tab:green")),
                                                  ("r4 (load)", c["r4_x"], c["r4_y"], _st("tab:red"))])]
    fig = F.trajectories(plan, axes=("x", "y"), equal=True, height=5.0)
    blocks.append(figure(cc, "plan", "The load's path in plan view", fig,
                         "Ground x-y paths [m] of the jib tip B and of the load during the slew "
                         "(dot: t = 0). What to see: the jib tip turns on its circle, the load lags "
                         "behind it, swings out and across the jib's plane.",
                         run_frame(ref, ["rB_x", "rB_y", "r4_x", "r4_y"]), [cmd]))
    fig = F.series([("cord angles [rad]", [("gamma (in the jib's plane)", ref.t, _q(ref, "gamma"), _st("tab:blue")),
                                          ("delta (out of it)", ref.t, _q(ref, "delta"), _st("tab:red"))]),
                    ("slewing angle psi [rad]", [("psi", ref.t, c["psi"], _st("0.3"))])], height_per=2.2)
    blocks.append(figure(cc, "swing", "In-plane and out-of-plane swing of the load", fig,
                         "Cord angles gamma and delta [rad] of the tight run and the prescribed "
                         "slewing angle psi. What to see: delta is zero until the slew starts "
                         "(0.5 s), the slew's acceleration and braking drive it.",
                         run_frame(ref, ["gamma", "delta", "psi"]), [cmd]))
    names = [pad for pad, _, _ in PADS]
    lift = {pad: intervals(ref.t, c["u_" + pad]) for pad in names}
    fig = F.series([("vertical pad forces [N]", [(f"R_{pad}", ref.t, c["R_" + pad], _st(PAD_COLOURS[pad]))
                                                for pad in names])],
                   shade=lift["L1"] + lift["L2"], height_per=3.0)
    rows = [(pad, a, b) for pad in names for a, b in lift[pad]]
    lt = pd.DataFrame(rows, columns=["pad", "t_start [s]", "t_end [s]"])
    blocks.append(figure(cc, "pads", "Forces of the four pads with their lift-offs", fig,
                         f"Vertical reactions [N] of the pads L1, L2 (away from the unslewed load) "
                         f"and R1, R2 of the tight run; shaded: L1 or L2 lifted off. "
                         f"{len(rows)} lift-off intervals in all. What to see: as the load swings "
                         f"out over the corner R1 the pads L lift and land; R1 carries the most.",
                         run_frame(ref, [f"R_{pad}" for pad in names] + [f"u_{pad}" for pad in names]),
                         [cmd]))
    blocks.append(table(cc, "liftoff", "Lift-off intervals of the four pads", lt,
                        caption="Maximal intervals with u <= 0 on the tight run's output grid "
                                f"(dt = {dt:g} s, crossings interpolated linearly).",
                        shown=shown_frame(lt), commands=[cmd]))
    runs, data, cmds = variant_runs(cc, dt, ["phi", "theta", "delta"])
    panels = [("phi [rad]", [(f"{lab} ({r.status})", r.t, _q(r, "phi"), _st(col)) for lab, r, col in runs]),
              ("theta [rad]", [(lab, r.t, _q(r, "theta"), _st(col)) for lab, r, col in runs]),
              ("delta [rad]", [(lab, r.t, _q(r, "delta"), _st(col)) for lab, r, col in runs])]
    fig = F.series(panels, height_per=2.2)
    ends = "; ".join(f"{lab}: " + (r.message.split(";")[0] if r.status != "ok" else "stays up")
                     for lab, r, _ in runs)
    phi_max = np.max(np.abs(_q(runs[0][1], "phi")))
    blocks.append(figure(cc, "contrast", "Slewing with a decreasing against a constant load", fig,
                         "Chassis pitch phi, roll theta and the out-of-plane cord angle delta [rad] "
                         f"of the tight runs. Ends: {ends}. What to see: with the decreasing load "
                         f"the crane stays on its pads (max |phi| = {phi_max:.2e} rad); a stop "
                         "names the pad line the chassis tips over (tip_over_R: pads R1, R2).",
                         data, cmds))
    return blocks
