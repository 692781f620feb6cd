"""Independent trajectories of the four spatial user models (``tests/user_models``): each machine
written again with ``sympy.physics.mechanics`` (frames by ``orientnew``, points, ``RigidBody`` /
``Particle``, ``KanesMethod``) from the case's parameter numbers alone, and integrated by scipy's
``solve_ivp`` (DOP853, ``rtol = atol = 1e-12`` by default), for ``tests/test_spatial_user_models.py``.

Nothing of the harness's model, kinematics (``harness.spatial``), laws or generator is used: the
time laws are written out again here (explicit functions of ``t``; the trolley's trapezoidal
profile as a specified function whose value and rates are computed piece by piece below).

Mass-flow laws.  sympy's ``KanesMethod`` (sympy >= 1.13, ``kane.py``) forms a body's inertia force
as ``-(m' v + m a) = -d(m v)/dt`` and its inertia torque as ``-(I'|_B w + I alpha + w x I w)``, the
inertia rate taken in body axes: the paper's law.  The comoving law (``m a = F``,
``I w' + w x I w = M``) is the paper's plus the applied force ``m' v`` at the mass centre and the
applied torque ``I'|_B . w``: :func:`_mass_flow_loads`.

Contacts (the telescoping arm's end stop): the contact state ``J`` is a parameter of the right-hand
side; ``solve_ivp`` locates each zero of the deformation (a terminal event), the state flips there
and the integration restarts.  Law breakpoints (the trolley's profile) end integration segments too.

    python tests/spatial_user_kane.py MODEL [--mass-flow paper|comoving] [--set KEY=VALUE] --out FILE.csv

writes ``t``, the coordinates and their rates on a 2 ms grid (``%.17g``), the format of
``docs/check.md``.
"""
from __future__ import annotations

import argparse
import math
from dataclasses import dataclass, field
from functools import lru_cache

import numpy as np
import sympy as sp
import sympy.physics.mechanics as me
from scipy.integrate import solve_ivp

G = 9.81
TT = me.dynamicsymbols._t


@dataclass
class KaneModel:
    """``M(t, x, J, law) x' = F(t, x, J, law)`` for ``x = [q, u]`` (``u = q'``), with the gaps of the
    unilateral contacts, the times at which a law's rates jump and the initial state."""

    names: list
    M: object
    F: object
    x0: list
    t_end: float
    gaps: list = field(default_factory=list)
    breakpoints: list = field(default_factory=list)
    law: object = None            # (t, t_mid of the segment) -> values of the specified functions


def _mass_flow_loads(point, frame, mass, inertia, flow, N):
    """The extra loads that turn KanesMethod's paper law into the comoving one."""
    if flow == "paper":
        return []
    if flow != "comoving":
        raise ValueError(f"mass flow {flow!r}")
    loads = []
    if mass is not None and sp.diff(mass, TT) != 0:
        loads.append((point, sp.diff(mass, TT) * point.vel(N)))
    if inertia is not None:
        loads.append((frame, inertia.dt(frame) & frame.ang_vel_in(N)))
    return loads


def _vel(P, O, N, qd_u):
    P.set_vel(N, P.pos_from(O).dt(N).subs(qd_u))
    return P


def _lambdify(km, q, u, specified=()):
    """``(M, F)`` as numpy functions of ``(t, x, J, law)``: q, u by plain symbols; a specified
    function ``r(t)`` with its rates by ``law = [r, r', r'']`` (given in that order per function)."""
    n = len(q)
    xs = sp.symbols(f"x0:{2 * n}")
    ts = sp.Symbol("t")
    J = sp.Symbol("J_stop")
    sub_f = {}
    lsyms = []
    for k, r in enumerate(specified):
        a, b, c = sp.symbols(f"law{k}_0:3")
        lsyms += [a, b, c]
        sub_f[r] = a
        sub_f[r.diff(TT)] = b
        sub_f[r.diff(TT, 2)] = c

    # one structural replacement (xreplace matches a whole node before its parts: r'' before r)
    to_plain = dict(sub_f) | dict(zip(list(q) + list(u), xs))

    def plain(expr):
        return expr.xreplace(to_plain).xreplace({TT: ts})

    M, F = plain(km.mass_matrix_full), plain(km.forcing_full)
    args = (ts, xs, J, lsyms)
    fM = sp.lambdify(args, M, "numpy", cse=True)
    fF = sp.lambdify(args, F, "numpy", cse=True)
    return fM, fF


def _speeds(q):
    u = me.dynamicsymbols(" ".join(f"u_{s.name}" for s in q))
    u = [u] if not isinstance(u, (list, tuple)) else list(u)
    return u, {qi.diff(TT): ui for qi, ui in zip(q, u)}, [qi.diff(TT) - ui for qi, ui in zip(q, u)]


# -- 1: the bucket on a hanger -------------------------------------------------------------------
#: the bucket's inertia tensor at t = 0 about its mass centre in bucket axes [kg m^2] (the numbers
#: of tests/user_models/bucket_hanger.py, written again)
BUCKET_I0 = ((4.0, 0.3, -0.2), (0.3, 3.5, 0.15), (-0.2, 0.15, 2.5))


def bucket_hanger(p, mass_flow="paper") -> KaneModel:
    q = list(me.dynamicsymbols("alpha beta gamma"))
    u, qd_u, kd = _speeds(q)
    N = me.ReferenceFrame("N")
    O = me.Point("hook")
    O.set_vel(N, 0)
    Hx = N.orientnew("Hx", "Axis", (q[0], N.x))            # universal joint, first axis ground x
    Hg = Hx.orientnew("Hg", "Axis", (q[1], Hx.y))          # second axis the hanger's own y
    Bk = Hg.orientnew("Bk", "Axis", (q[2], Hg.x))          # trunnions along the hanger's x
    L, mh = p["L_h"], p["m_h"]
    Ph = _vel(O.locatenew("Ph", -L / 2 * Hg.z), O, N, qd_u)
    d = p["d0"] + p["d_rate"] * TT
    Pb = _vel(O.locatenew("Pb", -L * Hg.z + p["e_x"] * Bk.x + p["e_y"] * Bk.y - d * Bk.z), O, N, qd_u)
    mb = p["m0"] - p["mu"] * TT
    I = BUCKET_I0
    Ib = (mb / p["m0"]) * me.inertia(Bk, I[0][0], I[1][1], I[2][2], I[0][1], I[1][2], I[2][0])
    hanger = me.RigidBody("hanger", Ph, Hg, mh,
                          (me.inertia(Hg, mh * L**2 / 12, mh * L**2 / 12, 0.02), Ph))
    bucket = me.RigidBody("bucket", Pb, Bk, mb, (Ib, Pb))
    loads = [(Ph, -mh * G * N.z), (Pb, -mb * G * N.z)]
    loads += _mass_flow_loads(Pb, Bk, mb, Ib, mass_flow, N)
    km = me.KanesMethod(N, q_ind=q, u_ind=u, kd_eqs=kd)
    km.kanes_equations([hanger, bucket], loads)
    fM, fF = _lambdify(km, q, u)
    x0 = [p["alpha0"], p["beta0"], p["gamma0"], p["alpha_dot0"], p["beta_dot0"], p["gamma_dot0"]]
    return KaneModel(["alpha", "beta", "gamma"], fM, fF, x0, p["t_end"])


# -- 2: the tower crane ----------------------------------------------------------------------------
def _trapezoid(p):
    """The trolley's distance ``r`` and its rates at ``t``, the acceleration piece chosen by
    ``t_mid`` (the segment's midpoint): piecewise constant ``r''`` = 0, a_r, 0, -a_r, 0 between the
    times t1..t4, integrated here in closed form."""
    times = [0.0, p["t1"], p["t2"], p["t3"], p["t4"]]
    accels = [0.0, p["a_r"], 0.0, -p["a_r"], 0.0]
    starts = []                                   # (t_k, r_k, v_k) at the start of each piece
    r, v = p["r0"], 0.0
    for k, tk in enumerate(times):
        if k:
            dt = tk - times[k - 1]
            r, v = r + v * dt + 0.5 * accels[k - 1] * dt**2, v + accels[k - 1] * dt
        starts.append((tk, r, v))

    def law(t, t_mid):
        k = max(i for i, tk in enumerate(times) if tk <= t_mid)
        tk, rk, vk = starts[k]
        a = accels[k]
        dt = t - tk
        return [rk + vk * dt + 0.5 * a * dt**2, vk + a * dt, a]
    return law, [tk for tk in times[1:] if 0 < tk]


def tower_crane(p, mass_flow="comoving") -> KaneModel:
    """The load alone: the jib and the trolley move as prescribed, so they add nothing to the
    equations of the rope angles (their partial velocities vanish)."""
    q = list(me.dynamicsymbols("alpha beta"))
    u, qd_u, kd = _speeds(q)
    r = me.dynamicsymbols("r")                             # the trolley's distance, specified
    N = me.ReferenceFrame("N")
    O = me.Point("O")
    O.set_vel(N, 0)
    psi = p["psi_max"] * (1 - sp.cos(p["Omega_s"] * TT)) / 2
    Jb = N.orientnew("Jb", "Axis", (psi, N.z))             # the jib, slewing
    Ra = Jb.orientnew("Ra", "Axis", (q[0], Jb.x))          # rope across the jib
    Rb = Ra.orientnew("Rb", "Axis", (q[1], Ra.y))          # rope along the jib
    PL = _vel(O.locatenew("PL", p["H"] * N.z + r * Jb.x - p["l"] * Rb.z), O, N, qd_u)
    mL = p["m0"] - p["mu"] * TT
    k = p["k_L"]
    IL = me.inertia(Rb, k * mL, k * mL, 0.5 * k * mL)
    load = me.RigidBody("load", PL, Rb, mL, (IL, PL))
    loads = [(PL, -mL * G * N.z)] + _mass_flow_loads(PL, Rb, mL, IL, mass_flow, N)
    km = me.KanesMethod(N, q_ind=q, u_ind=u, kd_eqs=kd)
    km.kanes_equations([load], loads)
    fM, fF = _lambdify(km, q, u, specified=[r])
    law, breaks = _trapezoid(p)
    x0 = [p["alpha0"], p["beta0"], p["alpha_dot0"], p["beta_dot0"]]
    return KaneModel(["alpha", "beta"], fM, fF, x0, p["t_end"], breakpoints=breaks, law=law)


# -- 3: the telescoping arm ------------------------------------------------------------------------
def telescoping_arm(p, mass_flow="paper") -> KaneModel:
    q = list(me.dynamicsymbols("phi theta s"))
    u, qd_u, kd = _speeds(q)
    phi, th, s = q
    N = me.ReferenceFrame("N")
    O = me.Point("O")
    O.set_vel(N, 0)
    B = N.orientnew("B", "Axis", (phi, N.z))               # the base, yawing
    A = B.orientnew("A", "Axis", (-th, B.y))               # the boom, raised by theta
    h, mb, rb = p["h"], p["m_base"], p["r_base"]
    L1, m1, L2, m2 = p["L1"], p["m1"], p["L2"], p["m2"]
    Pbase = _vel(O.locatenew("Pbase", h / 2 * N.z), O, N, qd_u)
    S = _vel(O.locatenew("S", h * N.z), O, N, qd_u)
    P1 = _vel(S.locatenew("P1", L1 / 2 * A.x), O, N, qd_u)
    P2 = _vel(S.locatenew("P2", (s + p["b"]) * A.x), O, N, qd_u)
    Pt = _vel(S.locatenew("Pt", (s + L2) * A.x), O, N, qd_u)
    Pc = _vel(S.locatenew("Pc", p["s_min"] * A.x), O, N, qd_u)   # the stop, fixed in the boom
    mt = p["m_t0"] - p["mu"] * TT
    bodies = [me.RigidBody("base", Pbase, B, mb,
                           (me.inertia(B, mb * rb**2 / 4, mb * rb**2 / 4, mb * rb**2 / 2), Pbase)),
              me.RigidBody("boom", P1, A, m1, (me.inertia(A, 0.5, m1 * L1**2 / 12, m1 * L1**2 / 12), P1)),
              me.RigidBody("slider", P2, A, m2,
                           (me.inertia(A, 0.2, m2 * L2**2 / 12, m2 * L2**2 / 12), P2)),
              me.Particle("tank", Pt, mt)]
    J = sp.Symbol("J_stop")
    ud = -u[2]                                              # rate of the stop's deformation
    F_stop = J * (p["c_stop"] * (p["s_min"] - s) + p["d_stop"] * ud)
    spring = p["k_theta"] * (th - p["theta_n"])
    loads = [(Pbase, -mb * G * N.z), (P1, -m1 * G * N.z), (P2, -m2 * G * N.z), (Pt, -mt * G * N.z),
             (A, spring * B.y), (B, -spring * B.y),        # the shoulder spring's torque pair
             (P2, F_stop * A.x), (Pc, -F_stop * A.x)]       # the stop's force pair
    loads += _mass_flow_loads(Pt, None, mt, None, mass_flow, N)
    km = me.KanesMethod(N, q_ind=q, u_ind=u, kd_eqs=kd)
    km.kanes_equations(bodies, loads)
    fM, fF = _lambdify(km, q, u)
    x0 = [p["phi0"], p["theta0"], p["s0"], p["phi_dot0"], p["theta_dot0"], p["s_dot0"]]
    gap = lambda t, x: p["s_min"] - x[2]                    # noqa: E731 (compressed while > 0)
    return KaneModel(["phi", "theta", "s"], fM, fF, x0, p["t_end"], gaps=[gap])


# -- 4: the free rotor -----------------------------------------------------------------------------
def free_rotor(p, mass_flow="comoving") -> KaneModel:
    q = list(me.dynamicsymbols("psi theta phi"))
    u, qd_u, kd = _speeds(q)
    N = me.ReferenceFrame("N")
    O = me.Point("centre")
    O.set_vel(N, 0)
    A = N.orientnew("A", "Axis", (q[0], N.z))              # precession about ground z
    Bn = A.orientnew("Bn", "Axis", (q[1], A.x))            # nutation about the line of nodes
    B = Bn.orientnew("B", "Axis", (q[2], Bn.z))            # spin about body axis 3
    I1 = p["I1_0"] - p["i_rate"] * TT
    I3 = p["I3_0"] * (1 + p["eps"] * sp.sin(p["nu"] * TT))
    IB = me.inertia(B, I1, p["I2_0"], I3)
    rotor = me.RigidBody("rotor", O, B, p["m"], (IB, O))
    torque = p["T0"] * sp.sin(p["nu_T"] * TT) * N.y + p["T0"] * N.z
    loads = [(B, torque)] + _mass_flow_loads(O, B, None, IB, mass_flow, N)
    km = me.KanesMethod(N, q_ind=q, u_ind=u, kd_eqs=kd)
    km.kanes_equations([rotor], loads)
    fM, fF = _lambdify(km, q, u)
    x0 = [p["psi0"], p["theta0"], p["phi0"], p["psi_dot0"], p["theta_dot0"], p["phi_dot0"]]
    return KaneModel(["psi", "theta", "phi"], fM, fF, x0, p["t_end"])


MODELS = {"bucket-hanger": bucket_hanger, "tower-crane": tower_crane,
          "telescoping-arm": telescoping_arm, "free-rotor": free_rotor}
#: each case's own mass-flow law (the one its model file declares for its varying masses)
OWN_FLOW = {"bucket-hanger": "paper", "tower-crane": "comoving", "telescoping-arm": "paper",
            "free-rotor": "comoving"}


@lru_cache(maxsize=None)
def _model(name, params: tuple, mass_flow: str) -> KaneModel:
    return MODELS[name](dict(params), mass_flow)


def model(name, p: dict, mass_flow: str | None = None) -> KaneModel:
    return _model(name, tuple(sorted(p.items())), mass_flow or OWN_FLOW[name])


def integrate(km: KaneModel, t_eval, rtol=1e-12, atol=1e-12, x0=None):
    """``(t, x, switches)``: the solution on ``t_eval`` (within ``[0, t_end]``) and the contact
    switch times.  DOP853 segment by segment: law breakpoints and contact switches end a segment;
    a contact's event looks for the crossing that flips its current state only (closing while it
    is open, opening while it is closed)."""
    t_eval = np.asarray(t_eval, float)
    t_eval = t_eval[t_eval <= km.t_end]
    x = np.array(km.x0 if x0 is None else x0, float)
    J = [1.0 if g(0.0, x) > 0 else 0.0 for g in km.gaps]
    t0, last, out_t, out_x, switches = 0.0, -math.inf, [], [], []
    bps = sorted(b for b in km.breakpoints if 0 < b < km.t_end)
    while t0 < km.t_end:
        t1 = next((b for b in bps if b > t0 + 1e-12), km.t_end)
        mid = 0.5 * (t0 + t1)
        Jc = J[0] if J else 0.0

        def rhs(t, y, Jc=Jc, mid=mid):
            law = km.law(t, mid) if km.law is not None else []
            Mv = np.asarray(km.M(t, y, Jc, law), float)
            Fv = np.asarray(km.F(t, y, Jc, law), float).ravel()
            return np.linalg.solve(Mv, Fv)

        events = []
        for g, Jk in zip(km.gaps, J):
            ev = (lambda t, y, g=g: g(t, y))
            ev.terminal, ev.direction = True, (-1.0 if Jk else 1.0)
            events.append(ev)
        sol = solve_ivp(rhs, (t0, t1), x, method="DOP853", rtol=rtol, atol=atol,
                        events=events or None, dense_output=True)
        if not sol.success:
            raise RuntimeError(sol.message)
        t_stop = sol.t[-1]
        sel = t_eval[(t_eval > last) & (t_eval <= t_stop)]
        if len(sel):
            out_t.append(sel)
            out_x.append(sol.sol(sel).T)
            last = sel[-1]
        if sol.status == 1:
            k = next(i for i, te in enumerate(sol.t_events) if len(te))
            t0 = float(sol.t_events[k][0])
            x = np.array(sol.y_events[k][0], float)
            J[k] = 1.0 - J[k]
            switches.append(t0)
            continue
        t0, x = t1, sol.y[:, -1]
    return np.concatenate(out_t), np.concatenate(out_x), switches


def columns(t, names, q, qd) -> dict:
    """``{t, <name>, <name>_dot}``: the check.md columns of arrays ``q``, ``qd`` (len(t), n)."""
    out = {"t": np.asarray(t)}
    out.update({nm: q[:, i] for i, nm in enumerate(names)})
    out.update({nm + "_dot": qd[:, i] for i, nm in enumerate(names)})
    return out


def trajectory(name, p, t_eval, mass_flow=None, rtol=1e-12, atol=1e-12) -> dict:
    """``{t, <coordinate>, <coordinate>_dot}`` arrays on ``t_eval``: the check.md columns."""
    km = model(name, p, mass_flow)
    ts, xs, _ = integrate(km, t_eval, rtol, atol)
    n = len(km.names)
    return columns(ts, km.names, xs[:, :n], xs[:, n:2 * n])


def case_params(name, overrides=None) -> dict:
    """The case's resolved parameters (the numbers the Kane model is written from)."""
    from harness.case import get_case
    from pathlib import Path

    files = {"bucket-hanger": "bucket_hanger.py:BucketHanger", "tower-crane": "tower_crane.py:TowerCrane",
             "telescoping-arm": "telescoping_arm.py:TelescopingArm",
             "free-rotor": "free_rotor.py:FreeRotor"}
    here = Path(__file__).resolve().parent / "user_models"
    case = get_case(f"{here}/{files[name]}")
    return case.resolve(overrides or {})


if __name__ == "__main__":
    import pandas as pd

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("model", choices=sorted(MODELS))
    ap.add_argument("--mass-flow", choices=("paper", "comoving"))
    ap.add_argument("--set", action="append", default=[], metavar="KEY=VALUE")
    ap.add_argument("--dt", type=float, default=2e-3)
    ap.add_argument("--out", required=True)
    a = ap.parse_args()
    p = case_params(a.model, {k: float(v) for k, v in (s.split("=", 1) for s in a.set)})
    grid = np.arange(0.0, p["t_end"] + 0.5 * a.dt, a.dt)
    pd.DataFrame(trajectory(a.model, p, grid, a.mass_flow)).to_csv(a.out, index=False,
                                                                    float_format="%.17g")
    print(f"wrote {a.out}")
