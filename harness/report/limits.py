"""The report's view of a blind spot of ``C`` (docs/limits.md): ``delta_E`` against the true error
for plain and landed RK4 over ``h``, with the switch counts (for a case whose plan sets
``switch_timing=True``: a case with contact switches)."""
from __future__ import annotations

from ..settings import SWITCH_TIMING_REFERENCE
from ..switch_timing import switch_timing
from . import figures as F
from .kit import figure, shown_frame, table

#: step sizes [s] of the figure (full report, quick report)
SWITCH_TIMING_HS = ((0.01, 0.005, 0.0025, 0.00125), (0.005, 0.0025))


def _figure(df, n_ref):
    fig, axs = F.axes_grid(1, 1, height=3.6)
    ax = axs[0, 0]
    series = (("plain", F.COLORS["bad"], "o"), ("land-on-events", F.COLORS["good"], "s"))
    for landing, col, mk in series:
        g = df[df["landing"] == landing].sort_values("h")
        ax.loglog(g["err_max"], g["delta_E"], mk + "-", color=col, ms=5, lw=1,
                  label=f"RK4 {landing}")
    ax.margins(x=0.08, y=0.2)  # room for the labels at the plot's edges
    ax.set_xlabel("true error: max |q - q_ref| over t = n h [m, rad]")
    ax.set_ylabel("delta_E [-]")
    ax.set_title(f"delta_E against the true error (the reference has {n_ref} switches)")
    ax.legend(loc="lower right")
    # the labels last, beside their points clear of each other, the lines and the legend
    for landing, col, _ in series:
        g = df[df["landing"] == landing].sort_values("h")
        F.place_labels(ax, [(r["err_max"], r["delta_E"], f"h={r['h']:g}: {int(r['switches'])} sw")
                            for _, r in g.iterrows()], fontsize=7, color=col)
    return fig


def switch_timing_blocks(cc) -> list:
    """The figure and its table, for a case with contacts (``cc``: the section's case context)."""
    p = cc.plan["params"]
    hs = SWITCH_TIMING_HS[1 if cc.ctx.quick else 0]
    df = switch_timing(cc.case, hs, params=p, reference=SWITCH_TIMING_REFERENCE, runner=cc.run)
    n_ref = df.attrs["reference"]["switches"]
    by_unit = {}
    for name, unit in df.attrs["units"].items():
        by_unit.setdefault(unit, []).append(name)
    unit_text = "; ".join(f"{u} for {', '.join(names)}" for u, names in by_unit.items())
    plain = df[df["landing"] == "plain"]
    landed = df[df["landing"] != "plain"]
    stall = plain["err_max"].min() / landed["err_max"].min()
    caption = (f"Each point is one RK4 run at the step h shown, with its number of contact switches "
               f"(sw); x: the largest coordinate error against the tight reference "
               f"{SWITCH_TIMING_REFERENCE} on t = n h [{unit_text}]; y: its "
               f"delta_E. What to see: the landed runs (--land-on-events) move down and left "
               f"together, so delta_E tracks the error; the plain runs' delta_E falls with h too, "
               f"but their error stalls (smallest plain error {plain['err_max'].min():.2g}, "
               f"{stall:.2g} times the smallest landed one) and their switch count wanders "
               f"({', '.join(str(int(n)) for n in plain['switches'])} against {n_ref}): C does not "
               f"see a mistimed switch at a continuous-force contact (docs/limits.md). Every plain "
               f"run carries the stepping warning; --error-estimate flags it (events_agree false).")
    cmds = ["python bench/limits_switch_timing.py --h " + ",".join(f"{h:g}" for h in hs)]
    cmds += [cc.cmd("rk4", h, p, land_on_events=True) for h in hs[-1:]]
    cols = [c for c in df.columns if c != "warned"] + ["warned"]
    data = df[cols]
    return [figure(cc, "switch-timing", "delta_E against the true error (switch timing)",
                 _figure(df, n_ref), caption, data, cmds),
            table(cc, "switch-timing-table", "Switch timing: plain and landed RK4", data,
                   caption="The figure's numbers; err_* are max errors per coordinate against the "
                           "reference [m, rad], warned: the run's summary carries the stepping "
                           "warning.", commands=cmds, shown=shown_frame(data))]
