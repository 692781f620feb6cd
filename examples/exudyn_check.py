"""Exudyn's generalized-alpha on a pendulum on a cart, judged by ``harness check``.

The model is built from Exudyn's own items (a ``MassPoint2D`` cart held on the rail by a
``CoordinateConstraint`` and pulled back by a ``CoordinateSpringDamper``, an ``ObjectRigidBody2D`` bar
pinned to it with a ``RevoluteJoint2D``, ``Gravity`` loads), simulated with Exudyn's index-3
generalized-alpha (``exu.SolveDynamic``) at several step sizes ``h`` and spectral radii ``rho_inf``,
exported (``t``, ``x``, ``theta``, ``x_dot``, ``theta_dot`` from Exudyn's node sensors) and judged
with :func:`harness.check` against the same model written as a harness case
(``examples/cart_pendulum.py``), which knows nothing of Exudyn.

Columns of the table: ``h``, ``rho_inf``, ``delta_E`` and ``delta_K`` of the large swing (``theta0 =
0.5 rad``), the observed order of ``delta_E`` between neighbouring ``h``, and, from a small swing in the
lower linear mode, the energy left after the run, ``E_rel(t_end) / E_rel(0)`` (``E_rel = E - E_eq``,
by a least-squares fit of ``ln E_rel``) against the theory of :mod:`solvers.amplification` for the same
scheme and ``omega h``: ``|lambda|^(2 t_end / h)``, ``lambda`` the principal root of the
generalized-alpha amplification matrix.

    python examples/exudyn_check.py [--quick] [--out exudyn_check.csv]

Exudyn's explicit integrators (``RK44`` ...) refuse this model: they only eliminate coordinate
constraints, not the revolute joint (``SolverExplicit: ... contains constraints that cannot be solved``).
"""
from __future__ import annotations

import argparse
import math
import os
import sys

import numpy as np

sys.path.insert(0, os.path.dirname(os.path.dirname(os.path.abspath(__file__))))

from examples.cart_pendulum import CartPendulum  # noqa: E402
from harness import check  # noqa: E402
from solvers.amplification import principal_root, amplification_matrix  # noqa: E402

G = 9.81


def simulate(h, rho_inf, t_end=10.0, x0=0.0, theta0=0.5, p=None):
    """Exudyn's generalized-alpha run; returns the export ``{t, x, theta, x_dot, theta_dot}``."""
    import exudyn as exu
    from exudyn.itemInterface import (CoordinateConstraint, CoordinateSpringDamper, Gravity,
                                      MarkerBodyMass, MarkerBodyPosition, MarkerNodeCoordinate,
                                      MassPoint2D, NodePoint2D, NodePointGround, NodeRigidBody2D,
                                      ObjectRigidBody2D, RevoluteJoint2D, SensorNode)

    p = {**CartPendulum.params, **(p or {})}
    m1, k, m2, L = p["m1"], p["k"], p["m2"], p["L"]
    s = L / 2
    SC = exu.SystemContainer()
    mbs = SC.AddSystem()
    nG = mbs.AddNode(NodePointGround(referenceCoordinates=[0, 0, 0]))
    nC = mbs.AddNode(NodePoint2D(referenceCoordinates=[0, 0], initialCoordinates=[x0, 0]))
    cart = mbs.AddObject(MassPoint2D(mass=m1, nodeNumber=nC))
    # Exudyn's planar x, y are the harness's y, z; the bar's node carries (x, y, phi), phi = theta
    nB = mbs.AddNode(NodeRigidBody2D(referenceCoordinates=[0, -s, 0], initialCoordinates=[
        x0 + s * math.sin(theta0), s - s * math.cos(theta0), theta0]))
    bar = mbs.AddObject(ObjectRigidBody2D(mass=m2, inertia=m2 * L * L / 12,
                                          nodeNumber=nB))
    pin_cart = mbs.AddMarker(MarkerBodyPosition(bodyNumber=cart, localPosition=[0, 0, 0]))
    pin_bar = mbs.AddMarker(MarkerBodyPosition(bodyNumber=bar, localPosition=[0, s, 0]))
    mbs.AddObject(RevoluteJoint2D(markerNumbers=[pin_cart, pin_bar]))
    ground = mbs.AddMarker(MarkerNodeCoordinate(nodeNumber=nG, coordinate=0))
    cart_x = mbs.AddMarker(MarkerNodeCoordinate(nodeNumber=nC, coordinate=0))
    cart_y = mbs.AddMarker(MarkerNodeCoordinate(nodeNumber=nC, coordinate=1))
    mbs.AddObject(CoordinateConstraint(markerNumbers=[ground, cart_y]))
    mbs.AddObject(CoordinateSpringDamper(markerNumbers=[ground, cart_x], stiffness=k, damping=0))
    for body in (cart, bar):
        mbs.AddLoad(Gravity(markerNumber=mbs.AddMarker(MarkerBodyMass(bodyNumber=body)),
                            loadVector=[0, -G, 0]))
    OV = exu.OutputVariableType
    sensors = {name: mbs.AddSensor(SensorNode(nodeNumber=node, storeInternal=True, outputVariableType=ov))
               for name, node, ov in [("pos", nC, OV.Position), ("vel", nC, OV.Velocity),
                                      ("rot", nB, OV.Rotation), ("omega", nB, OV.AngularVelocity)]}
    mbs.Assemble()
    ss = exu.SimulationSettings()
    ss.timeIntegration.numberOfSteps = int(round(t_end / h))
    ss.timeIntegration.endTime = t_end
    ss.timeIntegration.verboseMode = 0
    ss.timeIntegration.newton.relativeTolerance = 1e-12
    ss.timeIntegration.newton.absoluteTolerance = 1e-14
    ss.timeIntegration.generalizedAlpha.spectralRadius = rho_inf
    ss.solution.file.write = False
    ss.solution.sensors.writePeriod = h
    exu.SolveDynamic(mbs, ss, solverType=exu.DynamicSolverType.GeneralizedAlpha)
    d = {name: mbs.GetSensorStoredData(sn) for name, sn in sensors.items()}
    # sensor rows: t, then the 3 components of the output (a rotation is (0, 0, phi))
    return {"t": d["pos"][:, 0], "x": d["pos"][:, 1], "theta": d["rot"][:, 3],
            "x_dot": d["vel"][:, 1], "theta_dot": d["omega"][:, 3]}


def linear_modes(p=None):
    """``(omegas [rad/s], mode shapes (columns))`` of the small swing about ``x = theta = 0``."""
    p = {**CartPendulum.params, **(p or {})}
    m1, k, m2, L = p["m1"], p["k"], p["m2"], p["L"]
    s = L / 2
    M = np.array([[m1 + m2, m2 * s], [m2 * s, m2 * s * s + m2 * L * L / 12]])
    K = np.diag([k, m2 * G * s])
    w2, V = np.linalg.eig(np.linalg.solve(M, K))
    order = np.argsort(w2)
    return np.sqrt(w2[order]), V[:, order]


def energy_decay(h, rho_inf, t_end, amplitude=0.02):
    """``(measured, theory)`` of ``E_rel(t_end) / E_rel(0)`` for a small swing in the lower mode."""
    w, V = linear_modes()
    shape = V[:, 0] / V[1, 0] * amplitude
    tr = simulate(h, rho_inf, t_end=t_end, x0=float(shape[0]), theta0=float(shape[1]))
    r = check(tr, CartPendulum())
    p = CartPendulum.params
    E_rel = r.E - (-p["m2"] * G * p["L"] / 2)
    slope = np.polyfit(r.t, np.log(E_rel), 1)[0]
    lam = principal_root(np.linalg.eigvals(amplification_matrix("genalpha", w[0] * h,
                                                                rho_inf=rho_inf)))
    return math.exp(slope * t_end), abs(lam) ** (2 * t_end / h)


def table(hs=(0.04, 0.02, 0.01, 0.005), rhos=(1.0, 0.8, 0.5), t_end=10.0):
    """Rows of the table in the module docstring (a list of dicts)."""
    rows = []
    for rho in rhos:
        prev = None
        for h in hs:
            r = check(simulate(h, rho, t_end=t_end), CartPendulum())
            meas, theory = energy_decay(h, rho, t_end)
            order = (math.log(prev[1] / r.delta_E) / math.log(prev[0] / h)
                     if prev and r.delta_E > 0 else math.nan)
            rows.append({"h": h, "rho_inf": rho, "delta_E": r.delta_E, "delta_K": r.delta_K,
                         "order": order, "quadrature_J": r.quadrature_error,
                         "decay_exudyn": meas, "decay_theory": theory})
            prev = (h, r.delta_E)
    return rows


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="two step sizes, two spectral radii, 5 s")
    ap.add_argument("--out", help="also write the table as CSV")
    a = ap.parse_args(argv)
    rows = (table((0.02, 0.01), (1.0, 0.5), t_end=5.0) if a.quick else table())
    print("| h [s] | rho_inf | delta_E | delta_K | order of delta_E | energy lost 1 - E_rel(t_end)/E_rel(0):"
          " Exudyn | theory (amplification.py) |")
    print("|---|---|---|---|---|---|---|")
    for r in rows:
        print(f"| {r['h']:g} | {r['rho_inf']:g} | {r['delta_E']:.3e} | {r['delta_K']:.3e} | "
              f"{r['order']:.2f} | {1 - r['decay_exudyn']:.3e} | {1 - r['decay_theory']:.3e} |")
    if a.out:
        import pandas as pd

        pd.DataFrame(rows).to_csv(a.out, index=False)
    return 0


if __name__ == "__main__":
    sys.exit(main())
