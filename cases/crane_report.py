"""The crane's own report section (paper Figs. 6-11): the rope force against its gravitational
part, the pad reactions with pad L's lift-off intervals, the paths of base, boom end and load, and
the stable (decreasing load) against the constant-load run with the mass-flow law as a third line
(the plan's ``variants``: label, parameters, colour).

Declared in the crane's report plan (``cases/crane.py``: ``sections``, ``variants``); built with
the report's kit (:mod:`harness.report.kit`), as a user's case would build its own.
"""
from __future__ import annotations

import numpy as np
import pandas as pd

from harness.report import figures as F
from harness.report.kit import figure, intervals, run_frame, shown_frame, table
from harness.report.plans import REFERENCE

def _q(r, name):
    """Coordinate ``name`` of run ``r`` on its output grid."""
    return r.q[:, list(r.names).index(name)]


def reference(cc):
    """``(run, command, dt)``: the section's tight run at its plan's parameters on the grid
    ``h_good`` [s], and the command that regenerates it."""
    p, dt = cc.plan["params"], cc.plan["h_good"]
    return cc.run(REFERENCE, None, p, output_dt=dt), cc.cmd(REFERENCE, None, p, output_dt=dt), dt


def variant_runs(cc, dt, cols):
    """The tight runs of the plan's ``variants`` (label, parameters, colour) on the grid ``dt``:
    ``([(label, run, colour)], frame of their columns ``cols`` with a ``variant`` column,
    commands)``."""
    runs, data, cmds = [], [], []
    for lab, vp, col in cc.plan["variants"]:
        r = cc.run(REFERENCE, None, vp, output_dt=dt)
        runs.append((lab, r, col))
        d = run_frame(r, cols)
        d.insert(0, "variant", lab)
        data.append(d)
        cmds.append(cc.cmd(REFERENCE, None, vp, output_dt=dt))
    return runs, pd.concat(data, ignore_index=True), cmds


def crane_blocks(cc) -> list:
    """Paper Figs. 6-11: rope force, pad reactions with lift-off, trajectories; mass contrast."""
    ref, cmd, dt = reference(cc)
    c = ref.columns
    blocks = []
    st = lambda col, **k: dict(color=col, lw=1.0, **k)  # noqa: E731
    fig = F.series([("cord force [N]", [("S (from the load's radial equation)", ref.t, c["S"], st("tab:blue")),
                                        ("S_g = m4 g cos(gamma)", ref.t, c["S_g"], st("tab:orange", ls="--"))]),
                    ("load mass m4 [kg]", [("m4", ref.t, c["m4"], st("0.3"))])], height_per=2.4)
    blocks.append(figure(cc, "rope", "Rope force S against its gravitational part S_g", fig,
                       "Cord force S [N] of the tight run against S_g = m4 g cos(gamma); below, the "
                       "load mass [kg]. What to see: S oscillates about S_g with the swing "
                       "(centripetal part m4 h gamma'^2 and the boom-tip acceleration) while both "
                       "fall with m4.", run_frame(ref, ["S", "S_g", "m4"]), [cmd]))
    lift = intervals(ref.t, c["u_L"])
    fig = F.series([("vertical pad forces [N]", [("R_L (pad L, away from the load)", ref.t, c["R_L"], st("tab:blue")),
                                                 ("R_R (pad R, load side)", ref.t, c["R_R"], st("tab:red"))]),
                    ("horizontal force Q [N]", [("Q = H_L + H_R", ref.t, c["Q"], st("tab:green"))])],
                   shade=lift, height_per=2.4)
    tot = sum(b - a for a, b in lift)
    lt = pd.DataFrame(lift, columns=["t_start [s]", "t_end [s]"])
    blocks.append(figure(cc, "pads", "Pad reactions R_L, R_R, Q with the lift-off intervals", fig,
                       f"Vertical pad reactions R_L, R_R and the total horizontal reaction Q [N] of "
                       f"the tight run; shaded: pad L lifted off (u_L <= 0), {len(lift)} intervals, "
                       f"{tot:.3f} s in total"
                       + (f", first at t = {lift[0][0]:.3f} s" if lift else "")
                       + ". What to see: R_L falls towards zero as the load swings out and the pad "
                         "lifts off in short intervals; R_R carries the rest.",
                       run_frame(ref, ["R_L", "R_R", "Q", "u_L", "u_R"]), [cmd]))
    blocks.append(table(cc, "liftoff", "Lift-off intervals of pad L", lt,
                         caption="Maximal intervals with u_L <= 0 on the tight run's output grid "
                                 f"(dt = {dt:g} s, crossings interpolated linearly).",
                         shown=shown_frame(lt), commands=[cmd]))
    traj = [("base C1 (r1)", [("r1", c["r1_y"], c["r1_z"], st("tab:blue"))]),
            ("boom end B (rB)", [("rB", c["rB_y"], c["rB_z"], st("tab:green"))]),
            ("load (r4)", [("r4", c["r4_y"], c["r4_z"], st("tab:red"))])]
    fig = F.trajectories(traj)
    blocks.append(figure(cc, "trajectories", "Trajectories of base, boom end and load", fig,
                       "Paths in the vertical plane [m] of the chassis mass centre, the jib tip and "
                       "the load (dot: t = 0). What to see: the base moves by millimetres, the boom "
                       "end follows it magnified by the jib, the load swings on a widening arc.",
                       run_frame(ref, ["r1_y", "r1_z", "rB_y", "rB_z", "r4_y", "r4_z"]), [cmd]))
    # stable (variable mass) against constant mass; the mass-flow law as a third line
    runs, data, cmds = variant_runs(cc, dt, ["phi", "gamma", "R_L"])
    panels = [("phi [rad]", [(f"{lab} ({r.status})", r.t, _q(r, "phi"), st(col)) for lab, r, col in runs]),
              ("gamma [rad]", [(lab, r.t, _q(r, "gamma"), st(col)) for lab, r, col in runs]),
              ("R_L [N]", [(lab, r.t, r.columns["R_L"], st(col)) for lab, r, col in runs])]
    fig = F.series(panels, height_per=2.2)
    const = runs[2][1]
    phi_max = np.max(np.abs(_q(runs[0][1], "phi")))
    tip = f"stops with status {const.status} at t = {const.t_stop:.3f} s" if const.status != "ok" \
        else "does not tip"
    blocks.append(figure(cc, "contrast", "Stable (decreasing load) against constant load", fig,
                       "Chassis rotation phi, cord angle gamma [rad] and the pad-L reaction R_L [N] "
                       "of the tight runs of the three variants. What to see: with the decreasing "
                       f"load the crane stays on its pads (max |phi| = "
                       f"{phi_max:.2e} rad); with the constant load pad L "
                       f"lifts off for good and the crane {tip}.",
                       data, cmds))
    return blocks
