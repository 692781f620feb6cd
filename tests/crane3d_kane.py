"""Independent references of the two spatial machines ``crane3d`` (``docs/cases/crane3d.md``) and
``excavator3d`` (``docs/cases/excavator3d.md``), written with ``sympy.physics.mechanics`` from their
specification pages alone: frames by ``ReferenceFrame.orientnew``, points by ``Point.locatenew``,
``RigidBody`` / ``Particle`` and ``KanesMethod``; integrated by scipy's DOP853 through
``spatial_user_kane.integrate`` (for ``tests/test_crane3d_kane.py`` and the excavator's tests).

Nothing of the harness (``harness.spatial``, ``harness.laws``, the generator) and nothing of
``cases/`` is used: the parameter numbers are written again below (``CRANE3D_DEFAULTS``,
``EXCAVATOR3D_DEFAULTS``, from the spec pages and the planar pages ``crane.md`` section 2 and
``excavator.md`` sections 1-4), the time laws are explicit piecewise functions whose value and
first two rates are computed here (the trapezoidal slew / swing, the excavator's boom laws A and B
and its load law B), or a sympy expression in ``t`` differentiated here (``psi_law``,
``beta_law``, ``swing_law``, in degrees).  Law pieces are half-open, ``[t_a, t_b)``: at ``t`` the
piece containing ``t`` (the harness's ``law_values`` already takes the new piece within 1e-9 s
before a breakpoint; compare accelerations away from those instants).  A constant law (the jib
angle, the arm and bucket angles, a constant load) enters the equations as its number: smaller
equations, a faster derivation.

Reused from ``tests/spatial_user_kane.py``: the :class:`KaneModel` (subclassed to carry the four
contacts and the stops), ``_lambdify`` (the prescribed angles, the excavator's load ``mL(t)`` and
the four contact states are its *specified* functions: a contact state ``J_i`` is a parameter of
the right-hand side, its rates never occur), ``_mass_flow_loads`` (the crane's ``comoving``
load) and ``integrate`` (DOP853 segment by segment, a law breakpoint ends a segment).

Mass flow.  KanesMethod forms ``-d(m v)/dt`` and ``-(I'|_B w + I alpha + w x I w)``: the ``paper``
law (see ``spatial_user_kane``).  ``comoving`` (crane only) adds the force ``m4' v4`` at the load.

Contacts.  ``integrate`` hands the right-hand side one contact state (its first gap's); with four
pads, :func:`integrate_contacts` runs it once per contact configuration, on a sub-model whose only
gap is ``min_k s_k u_k`` (``s_k = +1`` for a closed pad, ``-1`` for an open one, together with the
tip-over margins): that gap's zero is the first pad that switches (or the tip-over).  After it the
sub-model's right-hand side is frozen (``x' = 0``, its gap held at 1), so the state there is the
located one; every pad whose zero lies within ``SIMULTANEOUS_S`` of it (linearly extrapolated)
flips with it (the symmetric pairs at ``psi = 0``), as the spec's harness does.

Initial states (section 5 of each page), computed here by Newton on the chassis / undercarriage
coordinates with sympy's partial velocities: the crane's bodies 1-3 on four closed pads under their
weights, the pad springs and the held cord's force ``S0 e_r`` at ``B``; the excavator's
``dV/dq = 0`` (weights, vertical and shear springs of four closed pads), laws frozen at ``t = 0``.

    python tests/crane3d_kane.py crane3d|excavator3d [--set KEY=VALUE] [--dt DT] --out FILE.csv

writes ``t``, the coordinates and their rates (``%.17g``), the format of ``docs/check.md``, for
``python -m harness check FILE.csv --case crane3d``; DOP853 at ``rtol = 1e-12``, ``atol = 1e-14``
(the harness's tight run; ``atol = 1e-12`` is loose for the excavator's millimetre coordinates).
"""
from __future__ import annotations

import argparse
import dataclasses
import math
import time
from dataclasses import dataclass, field
from functools import lru_cache

import numpy as np
import sympy as sp
import sympy.physics.mechanics as me

try:
    from spatial_user_kane import (G, TT, KaneModel, _lambdify, _mass_flow_loads, _speeds, _vel,
                                   columns, integrate)
except ImportError:                                                     # imported as tests.crane3d_kane
    from tests.spatial_user_kane import (G, TT, KaneModel, _lambdify, _mass_flow_loads, _speeds, _vel,
                                         columns, integrate)

DEG = math.pi / 180.0
#: pads whose zero lies within this time of the located one switch with it [s]
SIMULTANEOUS_S = 1e-10
#: tip-over: the chassis turned this far about a pad line [rad] (crane3d.md, section 6)
TIP = 0.3

# --- parameters (crane.md section 2 with crane3d.md section 2; excavator.md 1-4, excavator3d.md) ---
CRANE3D_DEFAULTS = dict(
    load="variable", mass_flow="paper", beta_deg=40.0, beta_law="", gamma0_deg=-20.0, t_end=8.0,
    m1=10000.0, j1=5.5e4, j1_y=8.0e3, j1_z=6.0e4,
    m2=6000.0, j2=1.0e4, j2_y=8.0e3, j2_z=1.2e4, c2_z=1.0,
    a_y=1.0, a_z=1.5,
    m3=2000.0, j3=3.3e4, j3_y=500.0, j3_z=3.3e4, s3=6.0, e=14.0,
    h_cord=7.0, m4_0=3500.0, m4_rate=350.0,
    d=1.2, b_L=-2.6, b_R=2.6, b_x=2.6,
    c_v=1.0e7, d_v=1.0e4, c_h=5.0e6, d_h=1.0e4,
    psi_law="", psi_deg=90.0, slew_start=0.5, slew_ramp=1.0, slew_time=6.0, delta0_deg=0.0,
)
CRANE3D_PADS = ("L1", "L2", "R1", "R2")            # s = -1, +1, -1, +1; b = b_L, b_L, b_R, b_R

EXCAVATOR3D_DEFAULTS = dict(
    example="A", t_end=6.0, mL=1400.0, boom_scale=1.0, shear="f", discharge="paper", datum=0.0,
    c_z=5.0e6, c_y=1.5e7, c_x=1.5e7, d_z=5.0e3, a=1.80, b_x=1.2, H1=0.50,
    swing_law="", swing_deg=90.0, swing_start=0.5, swing_ramp=1.0, swing_time=5.0,
    beta0=-0.10, gamma0=-1.40, eta0=-1.00,
    # masses [kg] and central moments about the body's (x, y, z) [kg m^2] (excavator3d.md, section 1)
    m1=8000.0, J1=(14000.0, 9000.0, 20000.0),
    m2=8000.0, J2=(16000.0, 12000.0, 20000.0), c2=(0.0, -0.70, 1.00),
    m3=1800.0, J3=(5000.0, 300.0, 5000.0), A=(0.0, 0.50, 1.45), s3=2.60, l3=5.70,
    m4=900.0, J4=(650.0, 60.0, 650.0), s4=1.10, l4=2.90,
    m5_0=600.0, J5_0=(150.0, 120.0, 150.0), s5=0.70, k5=0.35,
)
#: (s, c) = (-,-) (+,-) (-,+) (+,+): undercarriage x = s b_x, y = c a
EXCAVATOR3D_PADS = ("rear_left", "rear_right", "front_left", "front_right")


@dataclass
class ContactKaneModel(KaneModel):
    """:class:`KaneModel` of a machine on several unilateral pads: ``M(t, x, J, law)``,
    ``F(t, x, J, law)`` take the vector ``J`` of the pads' contact states; ``gaps[k](t, x)`` is pad
    k's compression (closed while > 0), ``gap_rates[k](t, x)`` its rate; ``stops``: ``(name,
    margin(t, x))``, the run ends where a margin reaches 0; ``law(t, t_mid)`` the specified values
    (``t_mid`` picks the law piece); ``derive_s``: the seconds of KanesMethod + lambdify."""

    contact_names: list = field(default_factory=list)
    gap_rates: list = field(default_factory=list)
    stops: list = field(default_factory=list)
    params: dict = field(default_factory=dict)
    derive_s: float = 0.0
    static_residual: float = 0.0


# --- time laws ------------------------------------------------------------------------------------
class PiecewiseQuadratic:
    """A law with piecewise constant second rate: ``x'' = acc[k]`` on ``[starts[k], starts[k+1])``
    (half-open: at a breakpoint the new piece applies), from ``x(starts[0]) = x0``,
    ``x'(starts[0]) = v0``; value and rates in closed form per piece."""

    def __init__(self, x0, v0, starts, accs):
        self.starts, self.accs = list(starts), list(accs)
        self.init = []
        x, v = x0, v0
        for k, tk in enumerate(self.starts):
            if k:
                dt = tk - self.starts[k - 1]
                a = self.accs[k - 1]
                x, v = x + v * dt + 0.5 * a * dt * dt, v + a * dt
            self.init.append((x, v))

    @classmethod
    def pieces(cls, starts, values):
        """A law given piece by piece: ``values[k] = (x, x', x'')`` at ``starts[k]``."""
        law = cls(values[0][0], values[0][1], starts, [v[2] for v in values])
        law.init = [(v[0], v[1]) for v in values]
        return law

    def breakpoints(self):
        """The piece starts after the first (the rates jump there)."""
        return [t for t in self.starts[1:]]

    def is_constant(self):
        return (all(a == 0 for a in self.accs) and all(v == 0 for _, v in self.init)
                and len({x for x, _ in self.init}) == 1)

    def __call__(self, t, t_mid=None):
        tm = t if t_mid is None else t_mid
        k = max([0] + [i for i, tk in enumerate(self.starts) if tk <= tm])
        (xk, vk), a, dt = self.init[k], self.accs[k], t - self.starts[k]
        return [xk + vk * dt + 0.5 * a * dt * dt, vk + a * dt, a]


class ExpressionLaw:
    """A smooth law given as a sympy expression in ``t`` (in degrees, converted to rad)."""

    def __init__(self, text, scale=DEG):
        ts = sp.Symbol("t")
        ex = sp.sympify(text, locals={"t": ts}) * scale
        self.constant = ex.diff(ts) == 0
        self.f = [sp.lambdify(ts, ex.diff(ts, k), "math") for k in range(3)]

    def is_constant(self):
        return self.constant

    def breakpoints(self):
        return []

    def __call__(self, t, t_mid=None):
        return [float(f(t)) for f in self.f]


def trapezoid(total, t_s, r, T):
    """The trapezoidal rate profile of crane3d.md section 2 / excavator3d.md section 3: ``x'' = a``
    on ``[t_s, t_s + r)``, 0 until ``t_s + T - r``, ``-a`` until ``t_s + T``, then 0;
    ``a = total / (r (T - r))``."""
    a = total / (r * (T - r))
    return PiecewiseQuadratic(0.0, 0.0, [0.0, t_s, t_s + r, t_s + T - r, t_s + T],
                              [0.0, a, 0.0, -a, 0.0])


def _constant(v):
    return PiecewiseQuadratic(v, 0.0, [0.0], [0.0])


def _prescribed(names, laws):
    """The laws as the model sees them: a constant law as its number (smaller equations), every
    other one as a specified function ``name(t)`` of ``_lambdify``.  ``(model symbols, specified
    functions, law(t, t_mid) -> their [x, x', x''] in order, breakpoints, their values at 0)``."""
    syms, spec, spec_laws = [], [], []
    for nm, L in zip(names, laws):
        if L.is_constant():
            syms.append(sp.Float(L(0.0)[0]))
        else:
            f = me.dynamicsymbols(nm)
            syms.append(f)
            spec.append(f)
            spec_laws.append(L)

    def law(t, t_mid):
        out = []
        for L in spec_laws:
            out += L(t, t_mid)
        return out
    breaks = sorted(set().union(*[L.breakpoints() for L in laws]))
    return syms, spec, law, breaks, {f: L(0.0)[0] for f, L in zip(spec, spec_laws)}


def _angle_law(text, default):
    return ExpressionLaw(text) if str(text).strip() else default


# --- shared pieces -----------------------------------------------------------------------------
def _plain(q, u):
    """Plain symbols for q, u (numeric functions of the state)."""
    n = len(q)
    xs = sp.symbols(f"s0:{2 * n}")
    return xs, dict(zip(list(q) + list(u), xs))


def _num(expr, xs, subs):
    """A numpy function ``f(t, x)`` of an expression in q, u (no specified functions left)."""
    f = sp.lambdify([xs], sp.sympify(expr).xreplace(subs), "math")
    return lambda t, x: float(f(x))


def _wrap(fM, fF):
    """``M, F`` with a vector of contact states: the states are the last specified functions."""
    def pack(law, J):
        out = list(law)
        for j in J:
            out += [float(j), 0.0, 0.0]
        return out
    return (lambda t, x, J, law: fM(t, x, 0.0, pack(law, J)),
            lambda t, x, J, law: fF(t, x, 0.0, pack(law, J)))


def _newton(Q, z0, tol=1e-6, it_max=50, h=1e-7):
    """Newton's method on ``Q(z) = 0`` to ``max|Q| < tol``, the Jacobian by central differences
    (step ``h`` [m, rad]; a symbolic one costs more to derive than the whole run of Newton)."""
    z = np.array(z0, float)
    for _ in range(it_max):
        r = np.asarray(Q(z), float).ravel()
        if np.max(np.abs(r)) < tol:
            return z, float(np.max(np.abs(r)))
        Jac = np.empty((len(r), len(z)))
        for k in range(len(z)):
            dz = np.zeros(len(z))
            dz[k] = h
            Jac[:, k] = (np.asarray(Q(z + dz), float).ravel()
                         - np.asarray(Q(z - dz), float).ravel()) / (2 * h)
        z = z - np.linalg.solve(Jac, r)
    raise RuntimeError(f"Newton did not converge: residual {np.max(np.abs(r))}")


def _static_newton(q_free, u_free, fixed, forces, law_subs, z0):
    """Newton on the generalized static forces ``Q_k = sum_j F_j . dr_j/dq_k = 0`` over ``q_free``
    (``dr/dq`` as the partial velocities ``dv/du``), the other coordinates at ``fixed``, the
    specified functions at ``law_subs``.  ``(q, max|Q|)``."""
    n = len(q_free)
    zs = sp.symbols(f"z0:{n}")
    Q = [0] * n
    for P, F, N in forces:
        v = P.vel(N)
        for k, uk in enumerate(u_free):
            Q[k] += F.dot(v.diff(uk, N))
    sub = dict(law_subs) | dict(fixed) | dict(zip(q_free, zs))
    Q = [sp.sympify(e).xreplace(sub) for e in Q]
    fQ = sp.lambdify([zs], Q, "numpy", cse=True)
    return _newton(fQ, z0)


# --- 1: the crane ----------------------------------------------------------------------------------
def crane3d_laws(p):
    """``(psi law, beta law, m4 law)``: each ``f(t, t_mid) -> [x, x', x'']`` (rad, kg)."""
    psi = _angle_law(p["psi_law"], trapezoid(p["psi_deg"] * DEG, p["slew_start"], p["slew_ramp"],
                                             p["slew_time"]))
    beta = _angle_law(p["beta_law"], _constant(p["beta_deg"] * DEG))
    if p["load"] == "variable":
        m4 = PiecewiseQuadratic(p["m4_0"], -p["m4_rate"], [0.0], [0.0])
    elif p["load"] == "constant":
        m4 = _constant(p["m4_0"])
    else:
        raise ValueError(f"load {p['load']!r}")
    return psi, beta, m4


def _zyx_frame(N, chi, theta, phi, name):
    """The frame ``R1 = rot_z(chi) rot_y(theta) rot_x(phi)`` of ``N``: about z, then the new y,
    then the new x."""
    Fz = N.orientnew(name + "_z", "Axis", (chi, N.z))
    Fy = Fz.orientnew(name + "_zy", "Axis", (theta, Fz.y))
    return Fy.orientnew(name, "Axis", (phi, Fy.x))


def _crane3d(p, mass_flow) -> ContactKaneModel:
    t_start = time.perf_counter()
    q = list(me.dynamicsymbols("x y z phi theta chi gamma delta"))
    u, qd_u, kd = _speeds(q)
    x, y, z, phi, theta, chi, gam, dlt = q
    (psi, beta), spec, law, breaks, law0 = _prescribed(("psi", "beta"), crane3d_laws(p)[:2])
    Js = list(me.dynamicsymbols(" ".join(f"J_{n}" for n in CRANE3D_PADS)))
    N = me.ReferenceFrame("N")
    O = me.Point("O")
    O.set_vel(N, 0)
    C = _zyx_frame(N, chi, theta, phi, "C")                        # chassis, R1
    S = C.orientnew("S", "Axis", (psi, C.z))                       # superstructure, R2 = R1 rot_z(psi)
    Jb = S.orientnew("Jb", "Axis", (beta, S.x))                    # jib, R3 = R2 rot_x(beta)
    Pf = N.orientnew("Pf", "Axis", (psi, N.z))                     # the ground turned by psi
    er = sp.sin(dlt) * Pf.x + sp.sin(gam) * sp.cos(dlt) * Pf.y - sp.cos(gam) * sp.cos(dlt) * Pf.z
    d = p["d"]
    P1 = _vel(O.locatenew("C1", x * N.x + y * N.y + (d + z) * N.z), O, N, qd_u)
    P2 = _vel(P1.locatenew("C2", p["c2_z"] * S.z), O, N, qd_u)
    PA = _vel(P1.locatenew("A", p["a_y"] * S.y + p["a_z"] * S.z), O, N, qd_u)
    P3 = _vel(PA.locatenew("C3", p["s3"] * Jb.y), O, N, qd_u)
    PB = _vel(PA.locatenew("B", p["e"] * Jb.y), O, N, qd_u)
    P4 = _vel(PB.locatenew("C4", p["h_cord"] * er), O, N, qd_u)
    pads = []
    for name, s, b in zip(CRANE3D_PADS, (-1, 1, -1, 1), ("b_L", "b_L", "b_R", "b_R")):
        Pi = _vel(P1.locatenew(f"P_{name}", s * p["b_x"] * C.x + p[b] * C.y - d * C.z), O, N, qd_u)
        pads.append((Pi, s * p["b_x"], p[b]))
    m4 = (p["m4_0"] - p["m4_rate"] * TT) if p["load"] == "variable" else sp.S(p["m4_0"])
    bodies = [me.RigidBody("chassis", P1, C, p["m1"],
                           (me.inertia(C, p["j1"], p["j1_y"], p["j1_z"]), P1)),
              me.RigidBody("superstructure", P2, S, p["m2"],
                           (me.inertia(S, p["j2"], p["j2_y"], p["j2_z"]), P2)),
              me.RigidBody("jib", P3, Jb, p["m3"], (me.inertia(Jb, p["j3"], p["j3_y"], p["j3_z"]), P3)),
              me.Particle("load", P4, m4)]
    loads = [(P1, -p["m1"] * G * N.z), (P2, -p["m2"] * G * N.z), (P3, -p["m3"] * G * N.z),
             (P4, -m4 * G * N.z)]
    gaps, pad_springs = [], []
    for (Pi, X0, Y0), Ji in zip(pads, Js):
        r, v = Pi.pos_from(O), Pi.vel(N)
        uz, uzd = -r.dot(N.z), -v.dot(N.z)
        wx, wxd = r.dot(N.x) - X0, v.dot(N.x)
        wy, wyd = r.dot(N.y) - Y0, v.dot(N.y)
        loads.append((Pi, Ji * ((p["c_v"] * uz + p["d_v"] * uzd) * N.z
                                - (p["c_h"] * wx + p["d_h"] * wxd) * N.x
                                - (p["c_h"] * wy + p["d_h"] * wyd) * N.y)))
        gaps.append((uz, uzd))
        pad_springs.append((Pi, p["c_v"] * uz * N.z - p["c_h"] * wx * N.x - p["c_h"] * wy * N.y, N))
    loads += _mass_flow_loads(P4, None, m4, None, mass_flow, N)
    km = me.KanesMethod(N, q_ind=q, u_ind=u, kd_eqs=kd)
    km.kanes_equations(bodies, loads)
    fM, fF = _lambdify(km, q, u, specified=spec + Js)
    derive_s = time.perf_counter() - t_start

    lm4 = crane3d_laws(p)[2]
    xs, sub = _plain(q, u)
    # initial state (section 5): Newton on the chassis coordinates, psi and beta at t = 0
    g0, d0 = p["gamma0_deg"] * DEG, p["delta0_deg"] * DEG
    if abs(d0) >= 80 * DEG:
        raise ValueError("|delta0| >= 80 deg is refused (crane3d.md, section 1)")
    S0 = float(lm4(0.0)[0]) * G * math.cos(g0) * math.cos(d0)
    er0 = er.subs({gam: g0, dlt: d0})
    forces = [(P1, -p["m1"] * G * N.z, N), (P2, -p["m2"] * G * N.z, N), (P3, -p["m3"] * G * N.z, N),
              (PB, S0 * er0, N)] + pad_springs
    z0, res = _static_newton(q[:6], u[:6], {gam: g0, dlt: d0}, forces, law0, np.zeros(6))
    x0 = list(z0) + [g0, d0] + [0.0] * 8

    M, F = _wrap(fM, fF)
    stops = [("tip_over_L", lambda t, x: TIP - x[3]), ("tip_over_R", lambda t, x: TIP + x[3]),
             ("tip_over_1", lambda t, x: TIP + x[4]), ("tip_over_2", lambda t, x: TIP - x[4])]
    return ContactKaneModel(
        ["x", "y", "z", "phi", "theta", "chi", "gamma", "delta"], M, F, x0, p["t_end"],
        gaps=[_num(g, xs, sub) for g, _ in gaps], breakpoints=breaks, law=law,
        contact_names=list(CRANE3D_PADS), gap_rates=[_num(gd, xs, sub) for _, gd in gaps],
        stops=stops, params=dict(p, mass_flow=mass_flow), derive_s=derive_s, static_residual=res)


#: parameters that do not enter the equations (the cache of derived models ignores them)
NOT_IN_EQUATIONS = ("t_end", "datum", "shear")


def _key(p):
    return tuple(sorted((k, tuple(v) if isinstance(v, list) else v) for k, v in p.items()
                        if k not in NOT_IN_EQUATIONS))


def _with_run_params(km, p):
    return dataclasses.replace(km, t_end=float(p["t_end"]), params=dict(p))


@lru_cache(maxsize=None)
def _crane3d_cached(items, mass_flow):
    return _crane3d(dict(items) | {"t_end": math.inf}, mass_flow)


def crane3d(p=None, mass_flow=None) -> ContactKaneModel:
    """The crane3d model: ``p`` overrides :data:`CRANE3D_DEFAULTS`; ``mass_flow`` (``paper`` |
    ``comoving``) overrides ``p['mass_flow']``.  Cached per parameter tuple."""
    q = dict(CRANE3D_DEFAULTS) | dict(p or {})
    flow = mass_flow or q["mass_flow"]
    q["mass_flow"] = flow
    if q["load"] == "variable" and q["m4_rate"] > 0 and q["m4_0"] - q["m4_rate"] * q["t_end"] <= 0:
        raise ValueError(f"m4 reaches zero at t = {q['m4_0'] / q['m4_rate']} s")
    return _with_run_params(_crane3d_cached(_key(q), flow), q)


# --- 2: the excavator --------------------------------------------------------------------------
def excavator3d_laws(p):
    """``(psi, beta, gamma, eta, mL)`` laws, each ``f(t, t_mid) -> [x, x', x'']``."""
    psi = _angle_law(p["swing_law"], trapezoid(p["swing_deg"] * DEG, p["swing_start"], p["swing_ramp"],
                                               p["swing_time"]))
    k = p["boom_scale"]
    if p["example"] == "A":
        beta = PiecewiseQuadratic(p["beta0"], k * 0.2, [0.0], [0.0])
        mL = _constant(p["mL"])
    elif p["example"] == "B":
        a = math.pi / 16
        beta = PiecewiseQuadratic(p["beta0"], 0.0, [0.0, 2.0, 3.0, 5.0], [k * a, 0.0, -k * a, 0.0])
        # the discharge: mL before 3.5 s, mL (4.5 - t) on [3.5, 4.5), 0 after (mL' jumps)
        mL = PiecewiseQuadratic.pieces([0.0, 3.5, 4.5],
                                       [(p["mL"], 0.0, 0.0), (p["mL"], -p["mL"], 0.0), (0.0, 0.0, 0.0)])
    else:
        raise ValueError(f"example {p['example']!r}")
    return psi, beta, _constant(p["gamma0"]), _constant(p["eta0"]), mL


def _excavator3d(p) -> ContactKaneModel:
    if p["discharge"] != "paper":
        raise ValueError("only discharge=paper is modelled here")
    t_start = time.perf_counter()
    q = list(me.dynamicsymbols("x y z phi theta chi"))
    u, qd_u, kd = _speeds(q)
    x, y, z, phi, theta, chi = q
    (psi, beta, gma, eta, mL), spec, law, breaks, law0 = _prescribed(
        ("psi", "beta", "gamma_b", "eta", "mL"), excavator3d_laws(p))
    Js = list(me.dynamicsymbols(" ".join(f"J_{n}" for n in EXCAVATOR3D_PADS)))
    N = me.ReferenceFrame("N")
    O = me.Point("O")
    O.set_vel(N, 0)
    R1 = _zyx_frame(N, chi, theta, phi, "R1")                      # undercarriage
    Ru = R1.orientnew("Ru", "Axis", (psi, R1.z))                   # upper carriage (superstructure)
    R3 = Ru.orientnew("R3", "Axis", (beta, Ru.x))                  # boom
    R4 = R3.orientnew("R4", "Axis", (gma, R3.x))                   # arm
    R5 = R4.orientnew("R5", "Axis", (eta, R4.x))                   # bucket
    H1 = p["H1"]

    def vec(F, c):
        return c[0] * F.x + c[1] * F.y + c[2] * F.z
    O1 = _vel(O.locatenew("O1", x * N.x + y * N.y + (H1 + z) * N.z), O, N, qd_u)
    r2 = _vel(O1.locatenew("r2", vec(Ru, p["c2"])), O, N, qd_u)
    PA = _vel(O1.locatenew("A", vec(Ru, p["A"])), O, N, qd_u)
    r3 = _vel(PA.locatenew("r3", p["s3"] * R3.y), O, N, qd_u)
    PB = _vel(PA.locatenew("B", p["l3"] * R3.y), O, N, qd_u)
    r4 = _vel(PB.locatenew("r4", p["s4"] * R4.y), O, N, qd_u)
    PC = _vel(PB.locatenew("C", p["l4"] * R4.y), O, N, qd_u)
    r5 = _vel(PC.locatenew("r5", p["s5"] * R5.y), O, N, qd_u)
    m5 = p["m5_0"] + mL
    kk = p["k5"] ** 2 * mL
    J1, J2, J3, J4, J5 = p["J1"], p["J2"], p["J3"], p["J4"], p["J5_0"]
    bodies = [me.RigidBody("undercarriage", O1, R1, p["m1"], (me.inertia(R1, *J1), O1)),
              me.RigidBody("superstructure", r2, Ru, p["m2"], (me.inertia(Ru, *J2), r2)),
              me.RigidBody("boom", r3, R3, p["m3"], (me.inertia(R3, *J3), r3)),
              me.RigidBody("arm", r4, R4, p["m4"], (me.inertia(R4, *J4), r4)),
              me.RigidBody("bucket", r5, R5, m5,
                           (me.inertia(R5, J5[0] + kk, J5[1] + kk, J5[2] + kk), r5))]
    loads = [(b.masscenter, -b.mass * G * N.z) for b in bodies]
    weights = [(b.masscenter, -b.mass * G * N.z, N) for b in bodies]
    gaps, springs = [], []
    for name, Ji in zip(EXCAVATOR3D_PADS, Js):
        s = -1 if name.endswith("left") else 1
        c = -1 if name.startswith("rear") else 1
        Pi = _vel(O1.locatenew(f"P_{name}", s * p["b_x"] * R1.x + c * p["a"] * R1.y - H1 * R1.z),
                  O, N, qd_u)
        r, v = Pi.pos_from(O), Pi.vel(N)
        uz, uzd = -r.dot(N.z), -v.dot(N.z)
        ux, uy = r.dot(N.x) - s * p["b_x"], r.dot(N.y) - c * p["a"]
        spring = p["c_z"] * uz * N.z - p["c_x"] * ux * N.x - p["c_y"] * uy * N.y
        # vertical spring (V), vertical damper, shear springs (f or V: the same force)
        loads.append((Pi, Ji * (spring + p["d_z"] * uzd * N.z)))
        gaps.append((uz, uzd))
        springs.append((Pi, spring, N))
    km = me.KanesMethod(N, q_ind=q, u_ind=u, kd_eqs=kd)
    km.kanes_equations(bodies, loads)
    fM, fF = _lambdify(km, q, u, specified=spec + Js)
    derive_s = time.perf_counter() - t_start

    xs, sub = _plain(q, u)
    z0, res = _static_newton(q, u, {}, weights + springs, law0, [0.0, 0.0, -0.01, 0.0, 0.0, 0.0])
    x0 = list(z0) + [0.0] * 6

    M, F = _wrap(fM, fF)
    return ContactKaneModel(
        ["x", "y", "z", "phi", "theta", "chi"], M, F, x0, p["t_end"],
        gaps=[_num(g, xs, sub) for g, _ in gaps], breakpoints=breaks, law=law,
        contact_names=[f"pad_{n}_z" for n in EXCAVATOR3D_PADS],
        gap_rates=[_num(gd, xs, sub) for _, gd in gaps], stops=[], params=dict(p),
        derive_s=derive_s, static_residual=res)


@lru_cache(maxsize=None)
def _excavator3d_cached(items):
    return _excavator3d(dict(items) | {"t_end": math.inf})


def excavator3d(p=None) -> ContactKaneModel:
    """The excavator3d model (``discharge=paper``): ``p`` overrides :data:`EXCAVATOR3D_DEFAULTS`.
    ``shear`` is accepted either way (springs in ``V`` or as gated forces: the same equations)."""
    q = dict(EXCAVATOR3D_DEFAULTS) | dict(p or {})
    return _with_run_params(_excavator3d_cached(_key(q)), q)


# --- evaluation and integration -------------------------------------------------------------------
def accelerations(km: ContactKaneModel, t, q, qd, J) -> np.ndarray:
    """``q''`` at ``(t, q, q')`` for the contact states ``J`` (the law piece that contains ``t``)."""
    xv = np.concatenate([np.asarray(q, float), np.asarray(qd, float)])
    law = km.law(t, t)
    Mv = np.asarray(km.M(t, xv, J, law), float)
    Fv = np.asarray(km.F(t, xv, J, law), float).ravel()
    return np.linalg.solve(Mv, Fv)[len(km.names):]


def initial_contacts(km, x):
    return [1.0 if g(0.0, x) > 0 else 0.0 for g in km.gaps]


def integrate_contacts(km: ContactKaneModel, t_eval, rtol=1e-12, atol=1e-14, t_end=None):
    """``(t, x, switches, status)``: the solution on ``t_eval`` (within ``[0, t_end]``, up to a
    stop), the switches ``(t, contact, 'open'|'close')`` (a stop ends them as ``(t, name,
    'stop')``) and ``'ok'`` or the name of the stop that ended the run.  One
    ``spatial_user_kane.integrate`` per contact configuration and law piece, on a sub-model in the
    segment's own time ``tau = t - t0`` (see the module docstring)."""
    t_end = km.t_end if t_end is None else t_end
    t_eval = np.asarray(t_eval, float)
    t_eval = t_eval[(t_eval >= 0) & (t_eval <= t_end)]
    out = np.full((len(t_eval), 2 * len(km.names)), np.nan)
    done = np.zeros(len(t_eval), bool)
    x = np.array(km.x0, float)
    J = initial_contacts(km, x)
    bps = sorted(b for b in km.breakpoints if 0 < b < t_end)
    t0, switches, status = 0.0, [], "ok"
    while t0 < t_end:
        t1 = next((b for b in bps if b > t0 + 1e-12), t_end)
        Jv = list(J)
        terms = [(lambda y, g=g, s=(1.0 if j else -1.0): s * g(0.0, y)) for g, j in zip(km.gaps, Jv)]
        terms += [(lambda y, f=f: f(0.0, y)) for _, f in km.stops]

        # the sub-model's one contact state Jc is 1 until its gap's zero, then 0: frozen, x' = 0,
        # and its gap held at 1 (a frozen gap that sits on its zero would fire again and again)
        frozen = [False]

        def M(tau, y, Jc, law, t0=t0, Jv=Jv, frozen=frozen):
            if Jc:
                return km.M(t0 + tau, y, Jv, law)
            frozen[0] = True
            return np.eye(len(y))

        def F(tau, y, Jc, law, t0=t0, Jv=Jv):
            return km.F(t0 + tau, y, Jv, law) if Jc else np.zeros(len(y))

        def gap(tau, y, terms=terms, frozen=frozen):   # > 0 until the first switch or stop
            return 1.0 if (tau == 0.0 or frozen[0]) else min(f(y) for f in terms)

        def law(tau, mid, t0=t0):
            return km.law(t0 + tau, t0 + mid)

        span = t1 - t0
        idx = np.flatnonzero(~done & (t_eval <= t1))
        loc = np.concatenate([t_eval[idx] - t0, [span]])
        order = np.argsort(loc, kind="stable")
        sub = KaneModel(km.names, M, F, list(x), span, gaps=[gap], breakpoints=[], law=law)
        ts, xs, sw = integrate(sub, loc[order], rtol=rtol, atol=atol)
        if len(ts) != len(loc):
            raise RuntimeError("integrate skipped output points")
        xl = np.empty_like(xs)
        xl[order] = xs
        t_stop = sw[0] if sw else span
        ok = loc[:-1] <= t_stop
        out[idx[ok]] = xl[:-1][ok]
        done[idx[ok]] = True
        x = np.array(xl[-1], float)            # the segment's end, or the located state (frozen)
        if not sw:
            t0 = t1
            continue
        t0 = t0 + t_stop
        vals = [f(x) for f in terms]
        k_min = int(np.argmin(vals))
        if k_min >= len(km.gaps):
            status = km.stops[k_min - len(km.gaps)][0]
            switches.append((t0, status, "stop"))
            break
        for k in range(len(km.gaps)):
            if k == k_min or vals[k] <= SIMULTANEOUS_S * abs(km.gap_rates[k](0.0, x)):
                J[k] = 1.0 - J[k]
                switches.append((t0, km.contact_names[k], "close" if J[k] else "open"))
    return t_eval[done], out[done], switches, status


def trajectory(km: ContactKaneModel, t_eval, rtol=1e-12, atol=1e-14, t_end=None) -> dict:
    """``{t, <coordinate>, <coordinate>_dot}`` arrays on ``t_eval`` (the check.md columns);
    :func:`run` gives the switches and the status too."""
    return run(km, t_eval, rtol, atol, t_end)[0]


def run(km: ContactKaneModel, t_eval, rtol=1e-12, atol=1e-14, t_end=None):
    """``(columns, switches, status)``."""
    ts, xs, switches, status = integrate_contacts(km, t_eval, rtol, atol, t_end)
    n = len(km.names)
    return columns(ts, km.names, xs[:, :n], xs[:, n:2 * n]), switches, status


MODELS = {"crane3d": crane3d, "excavator3d": excavator3d}
DEFAULTS = {"crane3d": CRANE3D_DEFAULTS, "excavator3d": EXCAVATOR3D_DEFAULTS}
#: the CLI's sample spacing [s]: fine enough for `harness check` to see every contact segment
DEFAULT_DT = {"crane3d": 2.5e-4, "excavator3d": 1e-3}


def _value(text):
    try:
        return float(text)
    except ValueError:
        return text


if __name__ == "__main__":
    import pandas as pd

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("model", choices=sorted(MODELS))
    ap.add_argument("--set", action="append", default=[], metavar="KEY=VALUE")
    ap.add_argument("--dt", type=float, default=None,
                    help="sample spacing [s]; default 2.5e-4 for crane3d (two pads open 0.55 ms "
                         "apart at 5.455 s), 1e-3 for excavator3d")
    ap.add_argument("--rtol", type=float, default=1e-12)
    ap.add_argument("--atol", type=float, default=1e-14)
    ap.add_argument("--out", required=True)
    a = ap.parse_args()
    over = {}
    for s in a.set:
        k, v = s.split("=", 1)
        if k not in DEFAULTS[a.model]:
            raise SystemExit(f"unknown parameter {k!r} of {a.model}")
        over[k] = v if isinstance(DEFAULTS[a.model][k], str) else _value(v)
    t0 = time.perf_counter()
    km = MODELS[a.model](over)
    t1 = time.perf_counter()
    dt = a.dt or DEFAULT_DT[a.model]
    grid = np.arange(0.0, km.t_end + 0.5 * dt, dt)
    grid = grid[grid <= km.t_end + 1e-12]
    cols, switches, status = run(km, grid, a.rtol, a.atol)
    t2 = time.perf_counter()
    pd.DataFrame(cols).to_csv(a.out, index=False, float_format="%.17g")
    print(f"wrote {a.out}: {len(cols['t'])} rows, status {status}, {len(switches)} switches; "
          f"derivation {km.derive_s:.1f} s (model {t1 - t0:.1f} s), integration {t2 - t1:.1f} s")
