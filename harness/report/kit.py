"""What a report section is built with: figure and table blocks that carry their data and the
commands that regenerate them, number formatting, and a run's columns as a frame.

The built-in sections use these, and so can a case's own section builders (a report plan's
``sections``, ``docs/extending.md``): ``figure(cc, key, title, fig, caption, data, commands)``
with ``cc`` the section's case context (``cc.run(...)``, ``cc.cmd(...)``, ``cc.plan``).
"""
from __future__ import annotations

import math

import numpy as np
import pandas as pd

from . import figures as F
from .blocks import Figure, Table


def figure(ctx, key, title, fig, caption, data=None, commands=()):
    """A :class:`Figure` block of the matplotlib figure ``fig`` (closed), keyed ``<case>-<key>``;
    ``data``: the DataFrame behind it (written as CSV), ``commands``: what regenerates it."""
    b64, w = F.png_b64(fig)
    cmds = [f"python -m harness report --cases {ctx.case}"] + list(commands)
    return Figure(key=f"{ctx.case}-{key}", title=title, png_b64=b64, caption=caption, data=data,
                  commands=cmds, width_px=w)


def table(ctx, key, title, df, caption="", commands=(), shown=None, classes=None):
    """A :class:`Table` block of ``df`` (``shown``: its formatted strings, default ``df``)."""
    cmds = [f"python -m harness report --cases {ctx.case}"] + list(commands)
    return Table(key=f"{ctx.case}-{key}", title=title, data=df, caption=caption, commands=cmds,
                 shown=shown, classes=classes)


def fmt(v, digits=4):
    """A number for a table cell: 4 significant digits, scientific outside [1e-3, 1e5)."""
    if isinstance(v, (bool, np.bool_)):
        return "yes" if v else "no"
    if isinstance(v, (int, np.integer)):
        return str(int(v))
    if isinstance(v, (float, np.floating)):
        if not math.isfinite(v):
            return "" if math.isnan(v) else str(v)
        if v == 0:
            return "0"
        if 1e-3 <= abs(v) < 1e5:
            # fixed notation (``.4g`` would print 10000 as 1e+04); trailing zeros dropped
            dec = max(digits - 1 - math.floor(math.log10(abs(v))), 0)
            txt = f"{v:.{dec}f}"
            return txt.rstrip("0").rstrip(".") if "." in txt else txt
        return f"{v:.{digits - 1}e}"
    return str(v)


def shown_frame(df: pd.DataFrame) -> pd.DataFrame:
    return df.apply(lambda col: col.map(fmt)) if len(df) else df.astype(str)


def params_text(p):
    """Case parameters as ``--set`` would take them: ``key=value ...``."""
    return " ".join(f"{k}={v}" for k, v in (p or {}).items())


def run_frame(r, cols):
    """The columns ``t`` and ``cols`` of a run's trajectory (those it has)."""
    df = r.to_dataframe()
    return df[[c for c in ["t"] + cols if c in df.columns]]


def intervals(t, u):
    """Maximal intervals [s] where ``u <= 0`` (linear interpolation of the crossings)."""
    t, u = np.asarray(t), np.asarray(u)
    off = u <= 0
    out, start = [], None
    for k in range(len(t)):
        if off[k] and start is None:
            start = t[k] if k == 0 else t[k - 1] + (t[k] - t[k - 1]) * u[k - 1] / (u[k - 1] - u[k])
        if not off[k] and start is not None:
            end = t[k - 1] + (t[k] - t[k - 1]) * u[k - 1] / (u[k - 1] - u[k])
            out.append((float(start), float(end)))
            start = None
    if start is not None:
        out.append((float(start), float(t[-1])))
    return out
