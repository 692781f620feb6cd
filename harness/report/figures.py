"""Figures of the report, drawn with matplotlib (Agg) and embedded as base64 PNG.

Each function takes plain arrays (or runs) and returns a matplotlib figure; :func:`png_b64` turns it
into the embedded image.  Units: s, m, rad, J, N, as in the harness.
"""
from __future__ import annotations

import base64
import io
import math

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from matplotlib.text import Text  # noqa: E402

#: figure width [in] at DPI: 1000 px, the page's content width
WIDTH_IN, DPI = 10.0, 100
COLORS = {"ref": "0.35", "good": "tab:blue", "bad": "tab:red", "aware": "tab:green"}
plt.rcParams.update({"font.size": 9, "axes.grid": True, "grid.alpha": 0.3, "legend.fontsize": 8,
                     "axes.titlesize": 9, "figure.dpi": DPI, "savefig.dpi": DPI})


def png_b64(fig) -> tuple[str, int]:
    """``(base64 PNG, width in px)`` of ``fig``; the figure is closed."""
    buf = io.BytesIO()
    fig.savefig(buf, format="png")
    w = int(round(fig.get_figwidth() * DPI))
    plt.close(fig)
    return base64.b64encode(buf.getvalue()).decode("ascii"), w


def axes_grid(nrows=1, ncols=1, height=3.2, **kw):
    return plt.subplots(nrows, ncols, figsize=(WIDTH_IN, height), constrained_layout=True,
                        squeeze=False, **kw)


#: where a label may sit beside its point: ``(dx, dy)`` offsets [points] and the text's alignment,
#: tried in this order (the four diagonals, above, below, right, left; then twice and four times
#: as far out)
LABEL_SPOTS = tuple((k * dx, k * dy, ha, va) for k in (1.0, 2.0, 4.0) for dx, dy, ha, va in (
    (5, 4, "left", "bottom"), (-5, 4, "right", "bottom"), (5, -4, "left", "top"),
    (-5, -4, "right", "top"), (0, 7, "center", "bottom"), (0, -7, "center", "top"),
    (7, 0, "left", "center"), (-7, 0, "right", "center")))


#: the leader line of a label placed away from its point
LEADER = dict(arrowstyle="-", color="0.55", lw=0.6, shrinkA=0, shrinkB=4)


def _drawn(fig):
    """The renderer of ``fig`` after a draw that fixes its layout.  The layout engine runs once, at
    the first call, and is switched off after it: a later draw (a second label pass, the PNG) keeps
    that layout instead of computing it again, the costliest part of a draw (about 0.4 s of 0.6 s
    for a four-panel figure).  Nothing is rasterized here."""
    fig.draw_without_rendering()
    if fig.get_layout_engine() is not None:
        fig.set_layout_engine("none")
    return fig.canvas.get_renderer()


def _text_boxes(fig, renderer) -> list:
    """Display boxes [px] of every visible non-empty text of ``fig`` (an annotation's text, not
    its leader line) and of its legends."""
    from matplotlib.legend import Legend

    boxes = [a.get_window_extent(renderer) for a in fig.findobj(Legend) if a.get_visible()]
    boxes += [Text.get_window_extent(a, renderer) for a in fig.findobj(Text)
              if a.get_visible() and a.get_text().strip()]
    return boxes


def _marks(ax):
    """``(segments (n, 2, 2), points (m, 2))`` [px]: the line pieces and the markers drawn in
    ``ax`` (lines, including ``axhline``; scatter points)."""
    segs, pts = [np.empty((0, 2, 2))], [np.empty((0, 2))]
    for ln in ax.lines:
        xy = ln.get_transform().transform(np.asarray(ln.get_xydata(), float))
        xy = xy[np.all(np.isfinite(xy), axis=1)]
        if len(xy) > 1 and ln.get_linestyle() not in ("None", "", " "):
            segs.append(np.stack([xy[:-1], xy[1:]], axis=1))
        if ln.get_marker() not in (None, "None", "", " "):
            pts.append(xy)
    for c in ax.collections:
        off = c.get_offsets()
        if len(off):
            pts.append(c.get_offset_transform().transform(np.asarray(off, float)))
    return np.concatenate(segs), np.concatenate(pts)


def _crossings(segs, box) -> int:
    """How many of the segments (n, 2, 2) [px] pass through ``box`` (Liang-Barsky clipping)."""
    if not len(segs):
        return 0
    p0, d = segs[:, 0], segs[:, 1] - segs[:, 0]
    lo, hi = np.zeros(len(segs)), np.ones(len(segs))
    ok = np.ones(len(segs), bool)
    for k, (a, b) in enumerate(((box.x0, box.x1), (box.y0, box.y1))):
        with np.errstate(divide="ignore", invalid="ignore"):
            t0, t1 = (a - p0[:, k]) / d[:, k], (b - p0[:, k]) / d[:, k]
        flat = d[:, k] == 0
        ok &= ~flat | ((p0[:, k] >= a) & (p0[:, k] <= b))
        lo = np.where(flat, lo, np.maximum(lo, np.minimum(t0, t1)))
        hi = np.where(flat, hi, np.minimum(hi, np.maximum(t0, t1)))
    return int(np.sum(ok & (lo <= hi)))


def _overlap(a, b) -> float:
    """Common area [px^2] of two boxes."""
    w = min(a.x1, b.x1) - max(a.x0, b.x0)
    h = min(a.y1, b.y1) - max(a.y0, b.y0)
    return max(w, 0.0) * max(h, 0.0)


def _move(ann, dx, dy, ha, va):
    """Put the annotation ``ann`` at the offset ``(dx, dy)`` [points] with that alignment."""
    ann.xyann = (dx, dy)
    ann.set_horizontalalignment(ha)
    ann.set_verticalalignment(va)


def place_labels(ax, labels, **style) -> list:
    """Annotate each ``(x, y, text)`` of ``labels`` (data coordinates) at the first spot of
    :data:`LABEL_SPOTS` where it touches nothing drawn: no other text of the figure (an earlier
    label, the title, a tick label) or legend, no line or marker of ``ax``, and stays inside the
    axes; where no spot is free, at the spot that overlaps least (areas in px^2, a line or marker
    through the label counts as 100); a label put beyond the nearest spots gets a leader line.
    ``style``: the annotations' keywords (``fontsize``, ``color``).  Call it last on a figure: it
    draws the figure once to fix the layout, and leaves the labels out of the layout so that it
    stays; returns the annotations."""
    fig = ax.figure
    renderer = _drawn(fig)
    frame = ax.get_window_extent(renderer)
    segs, pts = _marks(ax)
    taken = _text_boxes(fig, renderer)
    out = []
    for x, y, text in labels:
        ann = ax.annotate(text, (x, y), xytext=LABEL_SPOTS[0][:2], textcoords="offset points",
                          annotation_clip=False, arrowprops=LEADER, **style)
        ann.set_in_layout(False)
        best = None
        for dx, dy, ha, va in LABEL_SPOTS:
            _move(ann, dx, dy, ha, va)
            ann.update_positions(renderer)
            box = Text.get_window_extent(ann, renderer).padded(1.0)  # the text, not its leader
            outside = box.width * box.height - _overlap(box, frame)
            covered = np.sum((pts[:, 0] > box.x0) & (pts[:, 0] < box.x1)
                             & (pts[:, 1] > box.y0) & (pts[:, 1] < box.y1))
            cost = (outside + sum(_overlap(box, b) for b in taken)
                    + 100.0 * (_crossings(segs, box) + covered))
            if best is None or cost < best[0]:
                best = (cost, dx, dy, ha, va, box)
            if cost == 0:
                break
        _, dx, dy, ha, va, box = best
        _move(ann, dx, dy, ha, va)
        # a label pushed out beyond the first ring of spots gets a leader line to its point
        ann.arrow_patch.set_visible(math.hypot(dx, dy) > 1.5 * math.hypot(*LABEL_SPOTS[0][:2]))
        taken.append(box)
        out.append(ann)
    return out


def schematic(bodies, points, chains, title=""):
    """The model at ``t = 0``: body mass centres (filled, size ~ mass), the lines between them,
    named points (hollow) and pads (triangles), the ground ``z = 0``; the labels placed where they
    cover no other label, line or dot, nor the title (:func:`place_labels`).

    ``bodies``: list of ``(name, y, z, mass)``; ``points``: dict name -> (y, z); ``chains``: lists
    of point names (bodies or points), each joined in its order by a line.
    """
    fig, ax = axes_grid(height=3.6)
    ax = ax[0, 0]
    allpts = {b[0]: (b[1], b[2]) for b in bodies} | dict(points)
    for chain in chains:
        xy = np.array([allpts[c] for c in chain if c in allpts]).reshape(-1, 2)
        if len(xy) > 1:
            ax.plot(xy[:, 0], xy[:, 1], "-", color="0.5", lw=1.2, zorder=1)
    ms = np.array([max(b[3], 1e-12) for b in bodies])
    size = 30 + 170 * (ms / ms.max())
    for (name, y, z, m), s in zip(bodies, size):
        ax.scatter([y], [z], s=s, color="tab:blue", zorder=3)
    for name, (y, z) in points.items():
        pad = name.startswith("P")
        ax.scatter([y], [z], marker="^" if pad else "o", s=60 if pad else 25,
                   facecolor="tab:orange" if pad else "white", edgecolor="tab:orange", zorder=2)
    zs = [p[1] for p in allpts.values()]
    ax.axhline(0.0, color="k", lw=1.5)
    ax.plot([], [])
    ax.update_datalim([(next(iter(allpts.values()))[0], min(min(zs), 0.0))])
    ax.margins(0.12)
    ax.set_aspect("equal", adjustable="datalim")
    ax.set_xlabel("y [m] (horizontal)")
    ax.set_ylabel("z [m] (up; ground z = 0)")
    ax.set_title(title)
    place_labels(ax, [(y, z, f"{name}\n{m:.4g} kg") for name, y, z, m in bodies], fontsize=8)
    place_labels(ax, [(y, z, name) for name, (y, z) in points.items()], fontsize=8,
                 color="tab:orange")
    return fig


#: the three orthogonal views of a spatial schematic: (title, horizontal axis, vertical axis), axes
#: indexed 0, 1, 2 = x, y, z.  Each view is right-handed with its third axis towards the viewer
#: (front: +x, the planar models' plane and view; side: -y; plan: +z, from above).
SPATIAL_VIEWS = (("front view y-z (from +x)", 1, 2), ("side view x-z (from -y)", 0, 2),
                 ("plan view x-y (from above)", 0, 1))


def schematic_spatial(bodies, points, chains, pads=(), title=""):
    """A spatial model at ``t = 0`` in three orthogonal views (:data:`SPATIAL_VIEWS`, one scale):
    body mass centres (filled, size ~ mass), the chains joining them (the first bold), named points
    (hollow) and pads (triangles), the ground ``z = 0`` in the two elevations.

    ``bodies``: list of ``(name, x, y, z, mass)``; ``points``: dict name -> (x, y, z) [m];
    ``chains``: lists of body and point names joined in that order by lines; ``pads``: names of
    points drawn as contact pads.
    """
    fig, axs = axes_grid(1, 3, height=3.8)
    allpts = {b[0]: tuple(b[1:4]) for b in bodies} | {k: tuple(v) for k, v in points.items()}
    xyz = np.array(list(allpts.values()), float).reshape(-1, 3)
    # one scale for the three views: each spans the largest extent of the model (and the ground)
    lo = np.minimum(xyz.min(axis=0), [np.inf, np.inf, 0.0])
    hi = np.maximum(xyz.max(axis=0), [-np.inf, -np.inf, 0.0])
    half = 0.5 * max(float(np.max(hi - lo)), 1e-9) * 1.15
    mid = 0.5 * (lo + hi)
    ms = np.array([max(b[4], 1e-12) for b in bodies])
    size = 30 + 170 * (ms / ms.max())
    for ax, (vtitle, a, b) in zip(axs[0], SPATIAL_VIEWS):
        for k, ch in enumerate(chains):
            pts = np.array([allpts[c] for c in ch if c in allpts]).reshape(-1, 3)
            if len(pts) > 1:
                ax.plot(pts[:, a], pts[:, b], "-", color="0.4" if k == 0 else "0.55",
                        lw=2.0 if k == 0 else 1.2, zorder=1)
        for body, s in zip(bodies, size):
            ax.scatter([body[1 + a]], [body[1 + b]], s=s, color="tab:blue", zorder=3)
        for name, c in points.items():
            pad = name in pads
            ax.scatter([c[a]], [c[b]], marker="^" if pad else "o", s=60 if pad else 25,
                       facecolor="tab:orange" if pad else "white", edgecolor="tab:orange", zorder=2)
        if b == 2:
            ax.axhline(0.0, color="k", lw=1.5)
        ax.set_xlim(mid[a] - half, mid[a] + half)
        ax.set_ylim(mid[b] - half, mid[b] + half)
        ax.set_aspect("equal", adjustable="box")
        ax.set_xlabel(f"{'xyz'[a]} [m]")
        ax.set_ylabel(f"{'xyz'[b]} [m]" + (" (up; ground z = 0)" if b == 2 else ""))
        ax.set_title(vtitle)
    if title:
        fig.suptitle(title, fontsize=9)
    for ax, (_, a, b) in zip(axs[0], SPATIAL_VIEWS):
        body_labels = _labels([(bd[1:4], f"{bd[0]} {bd[4]:.4g} kg") for bd in bodies], a, b, half)
        place_labels(ax, [(c[a], c[b], label) for c, label in body_labels], fontsize=7)
        point_labels = _labels([(c, n) for n, c in points.items()], a, b, half)
        place_labels(ax, [(c[a], c[b], label) for c, label in point_labels], fontsize=7,
                     color="tab:orange")
    return fig


def _labels(items, a, b, half):
    """``[(position, text)]`` with the items whose labels would overlap in the view ``(a, b)``
    (within about a label's width, ``0.35 half``, across and a line's height, ``0.08 half``, up of
    each other; ``half`` the half-span of the view) merged into one label, one line each, at the
    first one's position."""
    groups = []
    for c, text in items:
        for g in groups:
            if abs(g[0][a] - c[a]) <= 0.35 * half and abs(g[0][b] - c[b]) <= 0.08 * half:
                g[1].append(text)
                break
        else:
            groups.append((c, [text]))
    return [(c, "\n".join(texts)) for c, texts in groups]


def checking_panels(runs):
    """The paper's Fig. 3: ``E, Z_T, Z`` (top) and ``C`` (bottom) [J] for each ``(label, run)``."""
    fig, axs = axes_grid(2, len(runs), height=4.6, sharex="col")
    for j, (label, r) in enumerate(runs):
        top, bot = axs[0, j], axs[1, j]
        for nm, c in (("E", "tab:blue"), ("Z_T", "tab:green"), ("Z", "tab:purple")):
            top.plot(r.t, r.columns[nm], color=c, lw=1.0, label=nm)
        top.set_title(f"{label}: delta_E = {r.delta_E:.2e}")
        top.set_ylabel("E, Z_T, Z [J]")
        top.legend(loc="best")
        bot.plot(r.step_t, r.step_C, color="tab:red", lw=1.0)
        bot.set_ylabel("C [J]")
        bot.set_xlabel("t [s]")
        bot.ticklabel_format(axis="y", style="sci", scilimits=(-3, 3))
    return fig


def zoom_C(runs, window, marks, marks_label="discontinuity instants"):
    """The paper's Fig. 5b: ``C`` [J] on the solver's steps in ``window`` with ``marks`` (times [s])
    as dashed vertical lines; ``runs`` a list of ``(label, run, colour)``."""
    fig, axs = axes_grid(1, 1, height=3.2)
    ax = axs[0, 0]
    t0, t1 = window
    for label, r, color in runs:
        sel = (r.step_t >= t0) & (r.step_t <= t1)
        ax.plot(r.step_t[sel], r.step_C[sel], ".-", ms=2.5, lw=0.8, color=color, label=label)
    for k, tm in enumerate(marks):
        ax.axvline(tm, color="k", ls="--", lw=0.8, alpha=0.7,
                   label=marks_label if k == 0 else None)
    ax.set_xlim(t0, t1)
    ax.set_xlabel("t [s]")
    ax.set_ylabel("C [J]")
    ax.ticklabel_format(axis="y", style="sci", scilimits=(-3, 3))
    ax.legend(loc="best")
    return fig


def response(names, units, curves, ncols=2):
    """The paper's Fig. 4: each coordinate over time; ``curves`` a list of ``(label, t, Q, style)``,
    ``Q`` of shape (n_t, len(names))."""
    n = len(names)
    ncols = min(ncols, n)
    nrows = -(-n // ncols)
    fig, axs = axes_grid(nrows, ncols, height=2.6 * nrows, sharex=True)
    for i, (nm, un) in enumerate(zip(names, units)):
        ax = axs[i // ncols, i % ncols]
        for label, t, Q, style in curves:
            ax.plot(t, Q[:, i], label=label, **style)
        ax.set_ylabel(f"{nm} [{un}]")
        ax.ticklabel_format(axis="y", style="sci", scilimits=(-3, 4), useOffset=False)
        if i >= n - ncols:                         # the lowest panel of its column
            ax.set_xlabel("t [s]")
            ax.tick_params(labelbottom=True)
    for k in range(n, nrows * ncols):
        axs[k // ncols, k % ncols].axis("off")
    axs[0, 0].legend(loc="best")
    return fig


def series(panels, shade=None, height_per=2.4):
    """Stacked time series; ``panels``: list of ``(ylabel, [(label, t, x, style), ...])``;
    ``shade``: list of ``(t_a, t_b)`` intervals [s] shaded in every panel (e.g. pad lift-off)."""
    fig, axs = axes_grid(len(panels), 1, height=height_per * len(panels), sharex=True)
    for k, (ylabel, lines) in enumerate(panels):
        ax = axs[k, 0]
        for label, t, x, style in lines:
            ax.plot(t, x, label=label, **style)
        for j, (a, b) in enumerate(shade or []):
            ax.axvspan(a, b, color="tab:orange", alpha=0.25, lw=0,
                       label="pad L lifted off" if j == 0 else None)
        ax.set_ylabel(ylabel)
        ax.legend(loc="best")
    axs[-1, 0].set_xlabel("t [s]")
    return fig


def trajectories(panels, axes=("y", "z"), equal=False, height=3.4):
    """Paths in a plane (default the vertical plane ``y-z``; ``axes`` names the two ground axes
    plotted, ``equal`` keeps their scales equal, as a plan view needs); ``panels``: list of
    ``(title, [(label, a, b, style), ...])``."""
    fig, axs = axes_grid(1, len(panels), height=height)
    for k, (title, lines) in enumerate(panels):
        ax = axs[0, k]
        for label, y, z, style in lines:
            ax.plot(y, z, label=label, **style)
            ax.plot(y[:1], z[:1], "o", color=style.get("color", "k"), ms=4)
        ax.set_title(title)
        ax.set_xlabel(f"{axes[0]} [m]")
        ax.set_ylabel(f"{axes[1]} [m]")
        if equal:
            ax.set_aspect("equal", adjustable="datalim")
        ax.ticklabel_format(style="sci", scilimits=(-3, 4), useOffset=False)
        ax.legend(loc="best")
    return fig


def thin_tick_labels(ax, which="x", gap=4.0):
    """Keep the tick labels of the ``which`` axis of ``ax`` that do not touch each other (within
    ``gap`` px): the major ones first, then the labelled minor ones (a log axis that spans less
    than a decade or two labels its 2, 3, 4, ... x 10^k, and those collide), each fixed where it
    is drawn now.  Call it last on a figure (it draws the figure once to fix its layout)."""
    from matplotlib.ticker import FixedFormatter, FixedLocator, NullFormatter

    axis = ax.xaxis if which == "x" else ax.yaxis
    renderer = _drawn(ax.figure)
    lo, hi = sorted(axis.get_view_interval())
    ticks = [(t.get_loc(), t.label1) for t in axis.get_major_ticks() + axis.get_minor_ticks()]
    kept = []
    for loc, label in ticks:  # majors come first
        if not (lo <= loc <= hi and label.get_visible() and label.get_text().strip()):
            continue
        box = label.get_window_extent(renderer).padded(gap / 2)
        if all(_overlap(box, other) == 0 for _, _, other in kept):
            kept.append((loc, label.get_text(), box))
    kept.sort(key=lambda k: k[0])
    axis.set_major_locator(FixedLocator([k[0] for k in kept]))
    axis.set_major_formatter(FixedFormatter([k[1] for k in kept]))
    axis.set_minor_formatter(NullFormatter())


def work_precision(table, x="n_rhs", y="err_ref"):
    """Error against work, one line per solver, log-log (from a sweep table); the work axis's
    labels thinned so that they do not collide (:func:`thin_tick_labels`)."""
    fig, axs = axes_grid(1, 2, height=3.4)
    for k, yy in enumerate((y, "delta_E")):
        ax = axs[0, k]
        for solver, g in table.groupby("solver", sort=False):
            g = g[(g[yy] > 0) & np.isfinite(g[yy]) & (g[x] > 0)].sort_values(x)
            if len(g):
                ax.loglog(g[x], g[yy], "o-", ms=3, lw=1, label=solver)
        ax.set_xlabel("RHS evaluations" if x == "n_rhs" else x)
        ax.set_ylabel({"err_ref": "max error vs reference [m, rad]",
                       "delta_E": "delta_E [-]"}.get(yy, yy))
        if ax.lines:
            ax.legend(loc="best", fontsize=7)
    for ax in axs[0]:
        thin_tick_labels(ax, "x")
    return fig
