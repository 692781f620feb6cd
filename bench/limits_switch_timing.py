"""The switch-timing blind spot of C on the crane (docs/limits.md): plain and landed RK4 over h,
error against a tight DOP853 run, the reference-free estimate beside it.

    python bench/limits_switch_timing.py [--h 0.005,0.0025,0.00125] [--reference SPEC] [--t-end T]

Prints the Markdown table of docs/limits.md (``harness.switch_timing.switch_timing``) and the
reference's own numbers.  About 10 s on one core.
"""
from __future__ import annotations

import argparse
import os
import sys
import time

sys.path.insert(0, os.path.dirname(os.path.dirname(os.path.abspath(__file__))))

from harness.switch_timing import format_switch_timing, switch_timing  # noqa: E402


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--h", default="0.005,0.0025,0.00125", help="step sizes [s], comma-separated")
    ap.add_argument("--reference", default="DOP853:rtol=1e-12:atol=1e-14")
    ap.add_argument("--t-end", type=float, default=None, help="end time [s] (default the case's, 8 s)")
    a = ap.parse_args(argv)
    hs = [float(x) for x in a.h.split(",")]
    t0 = time.perf_counter()
    df = switch_timing("crane", hs, params={"load": "variable"}, reference=a.reference,
                       t_end=a.t_end, with_estimate=True)
    print(format_switch_timing(df, coords=["y", "z", "phi"]))
    ref = df.attrs["reference"]
    print(f"\nreference {ref['solver']}: {ref['switches']} switches, delta_E = {ref['delta_E']:.2g}, "
          f"compared on t = n h (grid {ref['grid_dt']:g} s); warned (plain runs): "
          f"{', '.join(f'{h:g}' for h in df[df['warned']]['h'])}; {time.perf_counter() - t0:.1f} s")


if __name__ == "__main__":
    main()
