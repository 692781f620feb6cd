"""What the report shows for each case: variants, the correct and the too-large step, zoom windows.

A plan is data; :mod:`harness.report.sections` turns it into figures and tables.  Step sizes [s].
The "too large" step is one at which RK4 is still stable but visibly wrong (algorithmic damping of
the fastest mode, ``C`` drifting), as the paper's Fig. 3-4 (``h = 0.03`` s against ``0.005`` s).
"""
from __future__ import annotations

#: tight reference solver (adaptive, events located, restarted at breakpoints)
REFERENCE = "DOP853:rtol=1e-10:atol=1e-12"

PLANS = {
    "oscillator": dict(
        title="Oscillator with decreasing mass (exact Bessel solution)",
        params={}, h_good=0.01, h_bad=0.06, units={"x": "m"},
        exact=True,
        sweeps=[dict(params={}),
                dict(params={"mu": 0.0}, show=("damping",))],
        zoom=dict(params={"law": "kinked", "t_kink": 5.0, "mu2": 0.1}, h=0.05, window=(4.0, 6.0),
                  what="the jump of m' at t = 5 s (law=kinked: the mass rate changes from -0.05 to "
                       "-0.1 kg/s)"),
    ),
    "pendulum": dict(
        title="Pendulum of decreasing mass on a moving pivot",
        params={}, h_good=0.01, h_bad=0.3, units={"theta": "rad"},
        zoom=dict(params={}, h=0.3, window=(0.0, 3.0),
                  what="the solver's steps (the laws are smooth: no discontinuity instant)"),
    ),
    "crane": dict(
        title="Mobile crane on unilateral outrigger pads, load of decreasing mass",
        params={"load": "variable"}, h_good=0.005, h_bad=0.03,
        units={"y": "m", "z": "m", "phi": "rad", "gamma": "rad"},
        response_window=(1.6, 3.0),
        response_what="the base vibration excited by the lift-off cluster of pad L (base modes "
                      "3.6-8.0 Hz)",
        chains=[["P_L", "chassis", "P_R"], ["chassis", "superstructure", "jib", "rB", "load"]],
        zoom=dict(params={"load": "variable"}, h=0.005, window=(1.6, 2.2), events=True,
                  what="the contact switches of pad L (lift-off cluster, spec: 1.70-2.09 s)"),
        crane=True,
    ),
    "excavator": dict(
        title="Hydraulic excavator on elastic track pads",
        params={"example": "A"}, h_good=0.005, h_bad=0.03,
        units={"y": "m", "z": "m", "phi": "rad"},
        response_window=(0.5, 1.5),
        response_what="the base ripple excited by the moving front (spec: its 8.9 Hz horizontal "
                      "component decays by RK4's |R| = 0.89 per step at h = 0.03 s)",
        chains=[["undercarriage", "A", "boom", "B", "arm", "C", "bucket"],
                ["undercarriage", "superstructure"]],
        zoom=dict(params={"example": "B"}, h=0.005, window=(1.5, 5.5), aware=True,
                  what="excavator B: breakpoints 2, 3, 3.5, 4.5, 5 s (jumps of beta'' and m5')"),
    ),
}

#: step sizes of the quick report's convergence tables: the sweep's default list thinned to this many
QUICK_HS = 3
#: random trees of the mutation detection matrix (full, quick) and its seed
MUTATION_TREES = (8, 2)
MUTATION_SEED = 1
