"""The compiled recursion over a joint tree's arrays: kinematics, Newton-Euler, the articulated-body
algorithm, the mass matrix and the checking function's rates.

One set of functions serves every tree: a model is data (:func:`harness.recursive.data.pack`), so
numba compiles these once per machine (``cache=True``, beside this module or in
``NUMBA_CACHE_DIR``) and a new tree costs no compilation.  The kinematic passes are written for any
number type: the same Newton-Euler code runs on complex numbers for the complex-step Jacobians of
the implicit solvers (``Im f(x + i h dx) / h`` is the derivative along ``dx`` to round-off, with
no difference quotient).  The oracle's rates come from one real pass (:func:`rates`).

Conventions: body ``i``'s spatial vectors are ``(w, v)`` in its body axes, ``w`` its angular
velocity and ``v`` the velocity of its frame's origin [rad/s, m/s]; its accelerations ``(al, av)``
are the time derivatives of those components; wrenches ``(N, F)`` are a moment about the body
frame's origin and a force, body axes [N m, N].  Joint ``i`` maps parent axes to body axes by
``Rrel^T`` and puts the body origin at ``rrel`` (parent axes).  Law values ``lv = [L, L', L'']``,
``nl`` laws each.
"""
from __future__ import annotations

import numpy as np
from numba import njit

#: the complex step [1] of the Jacobians: far below round-off of any value, so ``Re`` is the value
H = 1e-30

# the data tuple (harness.recursive.data.pack): per-body floats ``fb`` and integers ``ib``, per
# coordinate floats ``fc``, per contact floats ``cf`` and coordinates ``ci``, sizes ``sz = (n,
# nl)``, scalars ``sc = (g, datum)``; the column offsets of ``fb``, ``ib``, ``fc``, ``cf``:
AX, AN, R0, RR0, REF, MASS, COM, INER, EJ, FB_WIDTH = 0, 3, 6, 15, 18, 19, 20, 23, 32, 38
PAR, JT, JQ, JL, ML, CL, IL, FL, IB_WIDTH = 0, 1, 2, 3, 4, 5, 8, 17, 18
KS, KREF, CD, ARM = 0, 1, 2, 3
CK, CAT, CSIDE = 0, 1, 2


@njit(cache=True, inline='always')
def _cross(a0, a1, a2, b0, b1, b2):
    return a1 * b2 - a2 * b1, a2 * b0 - a0 * b2, a0 * b1 - a1 * b0


@njit(cache=True, inline='always')
def _entry(lv, nl, idx, const, order, zero):
    """A number-or-law entry: its value (order 0), rate (1) or second rate (2)."""
    if idx < 0:
        return zero + const if order == 0 else zero
    return lv[order * nl + idx] + zero


@njit(cache=True, inline='always')
def body_params(fb, ib, sz, i, lv, zero, out_c, out_I):
    """Mass and rates of body ``i``: returns ``(m, m')``; writes ``c, c', c''`` into ``out_c``
    (3x3, rows) and ``I, I'`` into ``out_I`` (2x3x3)."""
    nl = sz[1]
    m = _entry(lv, nl, ib[i, ML], fb[i, MASS], 0, zero)
    md = _entry(lv, nl, ib[i, ML], fb[i, MASS], 1, zero)
    for k in range(3):
        for o in range(3):
            out_c[o, k] = _entry(lv, nl, ib[i, CL + k], fb[i, COM + k], o, zero)
        for l in range(3):
            for o in range(2):
                out_I[o, k, l] = _entry(lv, nl, ib[i, IL + 3 * k + l], fb[i, INER + 3 * k + l], o, zero)
    return m, md


@njit(cache=True, inline='always')
def joint(fb, ib, sz, i, q, qd, lv, zero, Rrel, rrel, S, cJ, Rj):
    """Joint ``i`` at ``q, q'``: writes ``Rrel[i]`` (body -> parent axes), ``rrel[i]``, the motion
    subspace ``S`` (6 x dof, body axes) and ``cJ = S' s'`` (plus ``S s''`` of a prescribed joint);
    returns ``(dof, s'_0, s'_1, s'_2)`` (the joint rates; a prescribed joint has dof -1, a fixed
    one 0).  ``Rj``: 3x3 work space (the joint's own rotation)."""
    nl = sz[1]
    typ = ib[i, JT]
    jq, jl = ib[i, JQ], ib[i, JL]
    r0 = (fb[i, RR0], fb[i, RR0 + 1], fb[i, RR0 + 2])
    ax = (fb[i, AX], fb[i, AX + 1], fb[i, AX + 2])
    an = (fb[i, AN], fb[i, AN + 1], fb[i, AN + 2])
    for k in range(6):
        cJ[k] = zero
        for l in range(3):
            S[i, k, l] = zero
    s0 = zero
    s1 = zero
    s2 = zero
    dof = 0
    if typ == 0:
        for k in range(3):
            for l in range(3):
                Rj[k, l] = 1.0 if k == l else 0.0
    elif typ == 1 or typ == 2:
        if jq >= 0:
            s, sd, sdd = q[jq], qd[jq], zero
            dof = 1
        else:
            s, sd, sdd = lv[jl] + zero, lv[nl + jl] + zero, lv[2 * nl + jl] + zero
        s = s - fb[i, REF]
        s0 = sd
        if typ == 1:
            # Rodrigues: R = cos 1 + sin [n]x + (1 - cos) n n^T
            c, sn = np.cos(s), np.sin(s)
            for k in range(3):
                for l in range(3):
                    Rj[k, l] = (c if k == l else zero) + (1.0 - c) * ax[k] * ax[l]
            Rj[0, 1] -= sn * ax[2]
            Rj[0, 2] += sn * ax[1]
            Rj[1, 2] -= sn * ax[0]
            Rj[1, 0] += sn * ax[2]
            Rj[2, 0] -= sn * ax[1]
            Rj[2, 1] += sn * ax[0]
            lin = _cross(an[0], an[1], an[2], ax[0], ax[1], ax[2])
            for k in range(3):
                S[i, k, 0] = zero + ax[k]
                S[i, 3 + k, 0] = zero + lin[k]
        else:
            for k in range(3):
                for l in range(3):
                    Rj[k, l] = 1.0 if k == l else 0.0
                S[i, 3 + k, 0] = zero + ax[k]
        if jq < 0:  # a prescribed joint: its velocity and acceleration are known
            for k in range(6):
                cJ[k] = S[i, k, 0] * sdd
            dof = -1
    else:  # spherical: R = rot_z(a) rot_y(b) rot_x(c)
        a, b, cc = q[jq], q[jq + 1], q[jq + 2]
        ad, bd, cd = qd[jq], qd[jq + 1], qd[jq + 2]
        dof = 3
        s0, s1, s2 = ad, bd, cd
        ca, sa, cb, sb, cx, sx = np.cos(a), np.sin(a), np.cos(b), np.sin(b), np.cos(cc), np.sin(cc)
        Rj[0, 0], Rj[0, 1], Rj[0, 2] = ca * cb, ca * sb * sx - sa * cx, ca * sb * cx + sa * sx
        Rj[1, 0], Rj[1, 1], Rj[1, 2] = sa * cb, sa * sb * sx + ca * cx, sa * sb * cx - ca * sx
        Rj[2, 0], Rj[2, 1], Rj[2, 2] = -sb, cb * sx, cb * cx
        # body angular velocity w = E (a', b', c'), and E' (a', b', c')
        S[i, 0, 0], S[i, 1, 0], S[i, 2, 0] = -sb, sx * cb, cx * cb
        S[i, 0, 1], S[i, 1, 1], S[i, 2, 1] = zero, cx, -sx
        S[i, 0, 2], S[i, 1, 2], S[i, 2, 2] = zero + 1.0, zero, zero
        cJ[0] = -cb * bd * ad
        cJ[1] = -sx * cd * bd + (cx * cd * cb - sx * sb * bd) * ad
        cJ[2] = -cx * cd * bd + (-sx * cd * cb - cx * sb * bd) * ad
        for l in range(3):
            lin = _cross(an[0], an[1], an[2], S[i, 0, l], S[i, 1, l], S[i, 2, l])
            S[i, 3, l] = lin[0]
            S[i, 4, l] = lin[1]
            S[i, 5, l] = lin[2]
        lin = _cross(an[0], an[1], an[2], cJ[0], cJ[1], cJ[2])
        cJ[3], cJ[4], cJ[5] = lin
    for k in range(3):
        for l in range(3):
            Rrel[i, k, l] = fb[i, R0 + 3 * k + 0] * Rj[0, l] + fb[i, R0 + 3 * k + 1] * Rj[1, l] + fb[i, R0 + 3 * k + 2] * Rj[2, l]
    if typ == 2:
        for k in range(3):
            d = fb[i, R0 + 3 * k + 0] * ax[0] + fb[i, R0 + 3 * k + 1] * ax[1] + fb[i, R0 + 3 * k + 2] * ax[2]
            rrel[i, k] = r0[k] + d * s
    else:
        # origin = r0 + R0 (a - Rj a)
        ra = (an[0] - (Rj[0, 0] * an[0] + Rj[0, 1] * an[1] + Rj[0, 2] * an[2]),
              an[1] - (Rj[1, 0] * an[0] + Rj[1, 1] * an[1] + Rj[1, 2] * an[2]),
              an[2] - (Rj[2, 0] * an[0] + Rj[2, 1] * an[1] + Rj[2, 2] * an[2]))
        for k in range(3):
            rrel[i, k] = r0[k] + fb[i, R0 + 3 * k + 0] * ra[0] + fb[i, R0 + 3 * k + 1] * ra[1] + fb[i, R0 + 3 * k + 2] * ra[2]
    return dof, s0, s1, s2


@njit(cache=True, inline='always')
def _joint_velocity(S, i, dof, s0, s1, s2, vJ):
    """``vJ = S s'`` (a prescribed joint: its law's rate along ``S``'s single column)."""
    for k in range(6):
        if dof == 3:
            vJ[k] = S[i, k, 0] * s0 + S[i, k, 1] * s1 + S[i, k, 2] * s2
        else:
            vJ[k] = S[i, k, 0] * s0


@njit(cache=True, inline='always')
def _pose(i, p, Rrel, rrel, Rabs, pabs):
    """Body ``i``'s rotation ``Rabs[i]`` (body -> ground) and origin ``pabs[i]`` from its parent
    ``p``'s (``p < 0``: the ground) through its joint."""
    for k in range(3):
        if p < 0:
            pabs[i, k] = rrel[i, k]
            for l in range(3):
                Rabs[i, k, l] = Rrel[i, k, l]
        else:
            pabs[i, k] = pabs[p, k] + Rabs[p, k, 0] * rrel[i, 0] + Rabs[p, k, 1] * rrel[i, 1] \
                + Rabs[p, k, 2] * rrel[i, 2]
            for l in range(3):
                Rabs[i, k, l] = Rabs[p, k, 0] * Rrel[i, 0, l] + Rabs[p, k, 1] * Rrel[i, 1, l] \
                    + Rabs[p, k, 2] * Rrel[i, 2, l]


@njit(cache=True)
def kinematics(fb, ib, sz, q, qd, qdd, lv, zero, Rabs, pabs, Rrel, rrel, S, dof, vel, acc, cb):
    """Every body's pose (``Rabs`` body -> ground, origin ``pabs``), velocity ``vel`` and
    acceleration ``acc`` (6 per body, body axes) at ``q, q', q''``; the joints' ``Rrel, rrel, S``
    and ``dof`` kept for the passes that follow, and in ``cb`` the velocity-product (bias)
    accelerations ``S' s' + v x (S s')`` (plus a prescribed joint's ``S s''``) of each joint."""
    nb = ib.shape[0]
    cJ = np.zeros(6, vel.dtype)
    vJ = np.zeros(6, vel.dtype)
    Rj = np.zeros((3, 3), vel.dtype)
    for i in range(nb):
        d, s0, s1, s2 = joint(fb, ib, sz, i, q, qd, lv, zero, Rrel, rrel, S, cJ, Rj)
        dof[i] = d
        _joint_velocity(S, i, d, s0, s1, s2, vJ)
        p = ib[i, PAR]
        _pose(i, p, Rrel, rrel, Rabs, pabs)
        if p < 0:
            wp = (zero, zero, zero)
            vp = (zero, zero, zero)
            alp = (zero, zero, zero)
            avp = (zero, zero, zero)
        else:
            wp = (vel[p, 0], vel[p, 1], vel[p, 2])
            vp = (vel[p, 3], vel[p, 4], vel[p, 5])
            alp = (acc[p, 0], acc[p, 1], acc[p, 2])
            avp = (acc[p, 3], acc[p, 4], acc[p, 5])
        # X v_p, X a_p (Rrel^T, the origin moved by rrel)
        wr = _cross(wp[0], wp[1], wp[2], rrel[i, 0], rrel[i, 1], rrel[i, 2])
        ar = _cross(alp[0], alp[1], alp[2], rrel[i, 0], rrel[i, 1], rrel[i, 2])
        for k in range(3):
            vel[i, k] = Rrel[i, 0, k] * wp[0] + Rrel[i, 1, k] * wp[1] + Rrel[i, 2, k] * wp[2]
            vel[i, 3 + k] = Rrel[i, 0, k] * (vp[0] + wr[0]) + Rrel[i, 1, k] * (vp[1] + wr[1]) + Rrel[i, 2, k] * (vp[2] + wr[2])
            acc[i, k] = Rrel[i, 0, k] * alp[0] + Rrel[i, 1, k] * alp[1] + Rrel[i, 2, k] * alp[2]
            acc[i, 3 + k] = Rrel[i, 0, k] * (avp[0] + ar[0]) + Rrel[i, 1, k] * (avp[1] + ar[1]) + Rrel[i, 2, k] * (avp[2] + ar[2])
        for k in range(6):
            vel[i, k] += vJ[k]
            acc[i, k] += cJ[k]
        # v x vJ (the spatial cross product) and S q''
        w0, w1, w2, v0, v1, v2 = vel[i, 0], vel[i, 1], vel[i, 2], vel[i, 3], vel[i, 4], vel[i, 5]
        c1 = _cross(w0, w1, w2, vJ[0], vJ[1], vJ[2])
        c2 = _cross(w0, w1, w2, vJ[3], vJ[4], vJ[5])
        c3 = _cross(v0, v1, v2, vJ[0], vJ[1], vJ[2])
        for k in range(3):
            cb[i, k] = cJ[k] + c1[k]
            cb[i, 3 + k] = cJ[3 + k] + c2[k] + c3[k]
            acc[i, k] += c1[k]
            acc[i, 3 + k] += c2[k] + c3[k]
        if d > 0:
            jq = ib[i, JQ]
            for l in range(d):
                for k in range(6):
                    acc[i, k] += S[i, k, l] * qdd[jq + l]


@njit(cache=True, inline='always')
def body_wrench(fb, ib, sz, sc, i, lv, zero, Rabs, vel, acc, inertial, cbuf, Ibuf, W, Wflow, gravity=True):
    """The wrench ``W`` (about the body origin, body axes) that body ``i`` needs from its joint
    beyond gravity: ``d(m v_c)/dt`` at the mass centre and ``d(I w)/dt + w x I w`` about it under
    the body's mass-flow law, minus its weight; ``inertial=False`` leaves the accelerations out
    (the bias of the articulated-body algorithm).  ``Wflow``: the flow wrench the law adds to the
    ``paper`` equations (comoving, Ejection), the ``f_flow`` of docs/method.md."""
    m, md = body_params(fb, ib, sz, i, lv, zero, cbuf, Ibuf)
    g = sc[0] if gravity else 0.0
    w = (vel[i, 0], vel[i, 1], vel[i, 2])
    v = (vel[i, 3], vel[i, 4], vel[i, 5])
    if inertial:
        al = (acc[i, 0], acc[i, 1], acc[i, 2])
        av = (acc[i, 3], acc[i, 4], acc[i, 5])
    else:
        al = (zero, zero, zero)
        av = al
    c = (cbuf[0, 0], cbuf[0, 1], cbuf[0, 2])
    cd = (cbuf[1, 0], cbuf[1, 1], cbuf[1, 2])
    cdd = (cbuf[2, 0], cbuf[2, 1], cbuf[2, 2])
    wc = _cross(w[0], w[1], w[2], c[0], c[1], c[2])
    vc = (v[0] + wc[0] + cd[0], v[1] + wc[1] + cd[1], v[2] + wc[2] + cd[2])
    alc = _cross(al[0], al[1], al[2], c[0], c[1], c[2])
    wcd = _cross(w[0], w[1], w[2], cd[0], cd[1], cd[2])
    wvc = _cross(w[0], w[1], w[2], vc[0], vc[1], vc[2])
    ac = (av[0] + alc[0] + wcd[0] + cdd[0] + wvc[0], av[1] + alc[1] + wcd[1] + cdd[1] + wvc[1],
          av[2] + alc[2] + wcd[2] + cdd[2] + wvc[2])
    Iw = (Ibuf[0, 0, 0] * w[0] + Ibuf[0, 0, 1] * w[1] + Ibuf[0, 0, 2] * w[2],
          Ibuf[0, 1, 0] * w[0] + Ibuf[0, 1, 1] * w[1] + Ibuf[0, 1, 2] * w[2],
          Ibuf[0, 2, 0] * w[0] + Ibuf[0, 2, 1] * w[1] + Ibuf[0, 2, 2] * w[2])
    Ia = (Ibuf[0, 0, 0] * al[0] + Ibuf[0, 0, 1] * al[1] + Ibuf[0, 0, 2] * al[2],
          Ibuf[0, 1, 0] * al[0] + Ibuf[0, 1, 1] * al[1] + Ibuf[0, 1, 2] * al[2],
          Ibuf[0, 2, 0] * al[0] + Ibuf[0, 2, 1] * al[1] + Ibuf[0, 2, 2] * al[2])
    Idw = (Ibuf[1, 0, 0] * w[0] + Ibuf[1, 0, 1] * w[1] + Ibuf[1, 0, 2] * w[2],
           Ibuf[1, 1, 0] * w[0] + Ibuf[1, 1, 1] * w[1] + Ibuf[1, 1, 2] * w[2],
           Ibuf[1, 2, 0] * w[0] + Ibuf[1, 2, 1] * w[1] + Ibuf[1, 2, 2] * w[2])
    wIw = _cross(w[0], w[1], w[2], Iw[0], Iw[1], Iw[2])
    # the paper equations: d(m v_c)/dt and d(I w)/dt + w x I w, body axes
    F0 = m * ac[0] + md * vc[0]
    F1 = m * ac[1] + md * vc[1]
    F2 = m * ac[2] + md * vc[2]
    N0 = Ia[0] + Idw[0] + wIw[0]
    N1 = Ia[1] + Idw[1] + wIw[1]
    N2 = Ia[2] + Idw[2] + wIw[2]
    fl = ib[i, FL]
    fF0, fF1, fF2, fN0, fN1, fN2 = zero, zero, zero, zero, zero, zero
    if fl == 1:   # comoving: the shed mass takes m' v_c and (dI/dt) w with it
        fF0, fF1, fF2 = md * vc[0], md * vc[1], md * vc[2]
        fN0, fN1, fN2 = Idw[0], Idw[1], Idw[2]
    elif fl == 2:  # Ejection: it leaves at p with u relative to the body there
        ej = fb[i, EJ:EJ + 6]
        wp = _cross(w[0], w[1], w[2], ej[3], ej[4], ej[5])
        rel = (ej[0] + wp[0], ej[1] + wp[1], ej[2] + wp[2])
        fF0, fF1, fF2 = md * (vc[0] + rel[0]), md * (vc[1] + rel[1]), md * (vc[2] + rel[2])
        pr = _cross(ej[3], ej[4], ej[5], rel[0], rel[1], rel[2])
        fN0, fN1, fN2 = md * pr[0], md * pr[1], md * pr[2]
    # weight m g along -z, in body axes
    F0 = F0 - fF0 + m * g * Rabs[i, 2, 0]
    F1 = F1 - fF1 + m * g * Rabs[i, 2, 1]
    F2 = F2 - fF2 + m * g * Rabs[i, 2, 2]
    N0, N1, N2 = N0 - fN0, N1 - fN1, N2 - fN2
    cF = _cross(c[0], c[1], c[2], F0, F1, F2)
    W[0], W[1], W[2], W[3], W[4], W[5] = N0 + cF[0], N1 + cF[1], N2 + cF[2], F0, F1, F2
    cf = _cross(c[0], c[1], c[2], fF0, fF1, fF2)
    Wflow[0], Wflow[1], Wflow[2] = fN0 + cf[0], fN1 + cf[1], fN2 + cf[2]
    Wflow[3], Wflow[4], Wflow[5] = fF0, fF1, fF2


@njit(cache=True, inline='always')
def to_parent(Rrel, rrel, f, out):
    """Add the wrench ``f`` (child origin, child axes) to ``out`` (parent origin, parent axes)."""
    F = (Rrel[0, 0] * f[3] + Rrel[0, 1] * f[4] + Rrel[0, 2] * f[5],
         Rrel[1, 0] * f[3] + Rrel[1, 1] * f[4] + Rrel[1, 2] * f[5],
         Rrel[2, 0] * f[3] + Rrel[2, 1] * f[4] + Rrel[2, 2] * f[5])
    rF = _cross(rrel[0], rrel[1], rrel[2], F[0], F[1], F[2])
    for k in range(3):
        out[k] += Rrel[k, 0] * f[0] + Rrel[k, 1] * f[1] + Rrel[k, 2] * f[2] + rF[k]
        out[3 + k] += F[k]


@njit(cache=True, inline='always')
def applied(fc, cf, ci, sz, q, qd, J, tau):
    """The joint forces of the springs, dampers and contacts [N or N m], per coordinate."""
    n = sz[0]
    for j in range(n):
        tau[j] = -fc[j, KS] * (q[j] - fc[j, KREF]) - fc[j, CD] * qd[j]
    for k in range(ci.shape[0]):
        j = ci[k]
        u = cf[k, CSIDE] * (q[j] - cf[k, CAT])
        tau[j] -= J[k] * cf[k, CK] * u * cf[k, CSIDE]


@njit(cache=True)
def gaps(data, q, out):
    """The contacts' deformations ``u = side (q - at)`` (compression positive)."""
    fb, ib, fc, cf, ci, sz, sc = data
    for k in range(ci.shape[0]):
        out[k] = cf[k, CSIDE] * (q[ci[k]] - cf[k, CAT])


@njit(cache=True)
def _alloc(nb, like):
    """The work arrays of :func:`kinematics`, of ``like``'s number type."""
    t = like.dtype
    return (np.zeros((nb, 3, 3), t), np.zeros((nb, 3), t), np.zeros((nb, 3, 3), t),
            np.zeros((nb, 3), t), np.zeros((nb, 6, 3), t), np.zeros(nb, np.int64),
            np.zeros((nb, 6), t), np.zeros((nb, 6), t), np.zeros((nb, 6), t))


@njit(cache=True)
def rnea(data, q, qd, qdd, lv, J, zero, inertia_only, out):
    """``out = M q'' + bias - tau`` (Newton-Euler): the residual of the equations at ``q''``.
    ``inertia_only``: velocities, law rates, gravity and loads left out, so ``out = M q''``."""
    fb, ib, fc, cf, ci, sz, sc = data
    nb = ib.shape[0]
    n = sz[0]
    Rabs, pabs, Rrel, rrel, S, dof, vel, acc, cb = _alloc(nb, q)
    lvw = lv.copy()
    qdw = qd.copy()
    nl = sz[1]
    if inertia_only:
        for k in range(nl, lvw.shape[0]):
            lvw[k] = zero
        for k in range(n):
            qdw[k] = zero
    kinematics(fb, ib, sz, q, qdw, qdd, lvw, zero, Rabs, pabs, Rrel, rrel, S, dof, vel, acc, cb)
    f = np.zeros((nb, 6), vel.dtype)
    cbuf = np.zeros((3, 3), vel.dtype)
    Ibuf = np.zeros((2, 3, 3), vel.dtype)
    Wf = np.zeros(6, vel.dtype)
    for i in range(nb):
        body_wrench(fb, ib, sz, sc, i, lvw, zero, Rabs, vel, acc, True, cbuf, Ibuf, f[i], Wf, not inertia_only)
    for k in range(n):
        out[k] = zero
    for i in range(nb - 1, -1, -1):
        d = dof[i]
        if d > 0:
            jq = ib[i, JQ]
            for l in range(d):
                s = zero
                for k in range(6):
                    s += S[i, k, l] * f[i, k]
                out[jq + l] = s + fc[jq + l, ARM] * qdd[jq + l]
        p = ib[i, PAR]
        if p >= 0:
            to_parent(Rrel[i], rrel[i], f[i], f[p])
    if not inertia_only:
        tau = np.zeros(n, out.dtype)
        applied(fc, cf, ci, sz, q, qd, J, tau)
        for k in range(n):
            out[k] -= tau[k]


@njit(cache=True)
def mass_matrix(data, q, lv, J, M):
    """``M`` (n x n) by the composite-rigid-body algorithm: each body's composite inertia (its own
    and its subtree's, moved in by :func:`_inertia_to_parent`) times a joint's motion subspace,
    carried down to the root, projected on every joint on the way; plus the armatures."""
    fb, ib, fc, cf, ci, sz, sc = data
    n = sz[0]
    nb = ib.shape[0]
    Rabs, pabs, Rrel, rrel, S, dof, vel, acc, cb = _alloc(nb, q)
    z = np.zeros(n)
    kinematics(fb, ib, sz, q, z, z, lv, 0.0, Rabs, pabs, Rrel, rrel, S, dof, vel, acc, cb)
    IC = np.zeros((nb, 6, 6))
    cbuf = np.zeros((3, 3))
    Ibuf = np.zeros((2, 3, 3))
    Mw = np.zeros((3, 3, 3))
    Ww = np.zeros((3, 3))
    for i in range(nb):
        m, md = body_params(fb, ib, sz, i, lv, 0.0, cbuf, Ibuf)
        _spatial_inertia(m, cbuf[0], Ibuf[0], IC[i])
    for i in range(nb - 1, -1, -1):
        p = ib[i, PAR]
        if p >= 0:
            _inertia_to_parent(Rrel[i], rrel[i], IC[i], IC, p, Mw, Ww)
    for a in range(n):
        for b in range(n):
            M[a, b] = 0.0
    F = np.zeros(6)
    Fp = np.zeros(6)
    for i in range(nb):
        d = dof[i]
        if d <= 0:
            continue
        jq = ib[i, JQ]
        for a in range(d):
            for k in range(6):
                x = 0.0
                for l in range(6):
                    x += IC[i, k, l] * S[i, l, a]
                F[k] = x
            for b in range(d):
                x = 0.0
                for k in range(6):
                    x += S[i, k, b] * F[k]
                M[jq + b, jq + a] = x
            j = i
            while ib[j, PAR] >= 0:
                for k in range(6):
                    Fp[k] = 0.0
                to_parent(Rrel[j], rrel[j], F, Fp)
                for k in range(6):
                    F[k] = Fp[k]
                j = ib[j, PAR]
                if dof[j] > 0:
                    jq2 = ib[j, JQ]
                    for b in range(dof[j]):
                        x = 0.0
                        for k in range(6):
                            x += S[j, k, b] * F[k]
                        M[jq2 + b, jq + a] = x
                        M[jq + a, jq2 + b] = x
    for j in range(n):
        M[j, j] += fc[j, ARM]


@njit(cache=True, inline='always')
def _spatial_inertia(m, c, I, out):
    """The 6x6 spatial inertia about the body origin, body axes, ``(w, v)`` order."""
    cc = c[0] * c[0] + c[1] * c[1] + c[2] * c[2]
    for k in range(3):
        for l in range(3):
            out[k, l] = I[k, l] + m * ((cc if k == l else 0.0) - c[k] * c[l])
            out[3 + k, 3 + l] = m if k == l else 0.0
    # m [c]x (upper right) and its transpose
    out[0, 3], out[0, 4], out[0, 5] = 0.0, -m * c[2], m * c[1]
    out[1, 3], out[1, 4], out[1, 5] = m * c[2], 0.0, -m * c[0]
    out[2, 3], out[2, 4], out[2, 5] = -m * c[1], m * c[0], 0.0
    for k in range(3):
        for l in range(3):
            out[3 + l, k] = out[k, 3 + l]


@njit(cache=True, inline='always')
def _to_child(Rrel, rrel, i, src, p, dst, r_):
    """``dst[r_] = X src[p]``: the motion vector ``(w, v)`` of body ``p`` (its axes, about its
    origin) in the axes of child ``i``, about the child's origin: ``(E w, E (v + w x r))`` with
    ``E = Rrel^T``, ``r = rrel``."""
    w0, w1, w2 = src[p, 0], src[p, 1], src[p, 2]
    wr = _cross(w0, w1, w2, rrel[i, 0], rrel[i, 1], rrel[i, 2])
    u0, u1, u2 = src[p, 3] + wr[0], src[p, 4] + wr[1], src[p, 5] + wr[2]
    for k in range(3):
        dst[r_, k] = Rrel[i, 0, k] * w0 + Rrel[i, 1, k] * w1 + Rrel[i, 2, k] * w2
        dst[r_, 3 + k] = Rrel[i, 0, k] * u0 + Rrel[i, 1, k] * u1 + Rrel[i, 2, k] * u2


@njit(cache=True, inline='always')
def _inertia_to_parent(R, r, Ia, IA, p, M, W):
    """``IA[p] += X^T Ia X`` for the joint of rotation ``R`` (child -> parent axes) and origin ``r``
    (parent axes), by 3x3 blocks: with ``Ia = [[A, B], [B^T, C]]``, ``A' = R A R^T`` (so ``B'``,
    ``C'``) and ``S = [r]x``, it is ``[[A' - B'S - (B'S)^T - S C' S, B' + S C'], [., C']]``.
    ``M`` (3x3x3), ``W`` (3x3): work space."""
    for b in range(3):
        ro, co = (0, 0) if b == 0 else (0, 3) if b == 1 else (3, 3)
        for k in range(3):
            for l in range(3):
                W[k, l] = R[k, 0] * Ia[ro, co + l] + R[k, 1] * Ia[ro + 1, co + l] + R[k, 2] * Ia[ro + 2, co + l]
        for k in range(3):
            for l in range(3):
                M[b, k, l] = W[k, 0] * R[l, 0] + W[k, 1] * R[l, 1] + W[k, 2] * R[l, 2]
    # S C' (columns r x C'_l) into W
    for l in range(3):
        c = _cross(r[0], r[1], r[2], M[2, 0, l], M[2, 1, l], M[2, 2, l])
        W[0, l], W[1, l], W[2, l] = c[0], c[1], c[2]
    for k in range(3):
        for l in range(3):
            IA[p, k, 3 + l] += M[1, k, l] + W[k, l]
            IA[p, 3 + l, k] += M[1, k, l] + W[k, l]
            IA[p, 3 + k, 3 + l] += M[2, k, l]
    # A' - B'S - (B'S)^T - S C' S; rows of B'S and of (S C') S are rows crossed with r
    for k in range(3):
        bs = _cross(M[1, k, 0], M[1, k, 1], M[1, k, 2], r[0], r[1], r[2])
        scs = _cross(W[k, 0], W[k, 1], W[k, 2], r[0], r[1], r[2])
        for l in range(3):
            IA[p, k, l] += M[0, k, l] - bs[l] - scs[l]
            IA[p, l, k] -= bs[l]


@njit(cache=True)
def aba(data, q, qd, lv, J, qdd):
    """``q''`` by the articulated-body algorithm (Featherstone), extended to time-varying mass: a
    body's bias wrench is its :func:`body_wrench` at zero acceleration.  Returns False where an
    articulated inertia ``S^T I^A S`` is not positive definite (a singular mass matrix)."""
    fb, ib, fc, cf, ci, sz, sc = data
    nb = ib.shape[0]
    n = sz[0]
    Rabs, pabs, Rrel, rrel, S, dof, vel, acc, cb = _alloc(nb, q)
    zq = np.zeros(n)
    kinematics(fb, ib, sz, q, qd, zq, lv, 0.0, Rabs, pabs, Rrel, rrel, S, dof, vel, acc, cb)
    cbias = cb
    D = np.zeros((3, 3))
    IA = np.zeros((nb, 6, 6))
    pA = np.zeros((nb, 6))
    cbuf = np.zeros((3, 3))
    Ibuf = np.zeros((2, 3, 3))
    Wf = np.zeros(6)
    for i in range(nb):
        m, md = body_params(fb, ib, sz, i, lv, 0.0, cbuf, Ibuf)
        _spatial_inertia(m, cbuf[0], Ibuf[0], IA[i])
        body_wrench(fb, ib, sz, sc, i, lv, 0.0, Rabs, vel, acc, False, cbuf, Ibuf, pA[i], Wf)
    tau = np.zeros(n)
    applied(fc, cf, ci, sz, q, qd, J, tau)
    U = np.zeros((nb, 6, 3))
    Dinv = np.zeros((nb, 3, 3))
    u = np.zeros((nb, 3))
    Ia = np.zeros((6, 6))
    pa = np.zeros(6)
    Mw = np.zeros((3, 3, 3))
    Ww = np.zeros((3, 3))
    for i in range(nb - 1, -1, -1):
        d = dof[i]
        for k in range(6):
            for l in range(6):
                Ia[k, l] = IA[i, k, l]
        if d > 0:
            jq = ib[i, JQ]
            for l in range(d):
                for k in range(6):
                    s = 0.0
                    for r in range(6):
                        s += IA[i, k, r] * S[i, r, l]
                    U[i, k, l] = s
            for a in range(d):
                s2 = tau[jq + a]
                for k in range(6):
                    s2 -= S[i, k, a] * pA[i, k]
                u[i, a] = s2
                for b in range(d):
                    s = 0.0
                    for k in range(6):
                        s += S[i, k, a] * U[i, k, b]
                    D[a, b] = s
                D[a, a] += fc[jq + a, ARM]
            if not _inverse(D, d, Dinv[i]):
                return False
            for k in range(6):
                for l in range(6):
                    s = 0.0
                    for a in range(d):
                        for b in range(d):
                            s += U[i, k, a] * Dinv[i, a, b] * U[i, l, b]
                    Ia[k, l] -= s
        p = ib[i, PAR]
        if p < 0:
            continue
        for k in range(6):
            s = pA[i, k]
            for l in range(6):
                s += Ia[k, l] * cbias[i, l]
            if d > 0:
                for a in range(d):
                    for b in range(d):
                        s += U[i, k, a] * Dinv[i, a, b] * u[i, b]
            pa[k] = s
        _inertia_to_parent(Rrel[i], rrel[i], Ia, IA, p, Mw, Ww)
        to_parent(Rrel[i], rrel[i], pa, pA[p])
    a = np.zeros((nb, 6))
    ap = np.zeros((1, 6))
    for i in range(nb):
        p = ib[i, PAR]
        if p >= 0:
            _to_child(Rrel, rrel, i, a, p, ap, 0)
        else:
            for k in range(6):
                ap[0, k] = 0.0
        for k in range(6):
            ap[0, k] += cbias[i, k]
        d = dof[i]
        if d > 0:
            jq = ib[i, JQ]
            for a_ in range(d):
                s = u[i, a_]
                for k in range(6):
                    s -= U[i, k, a_] * ap[0, k]
                pa[a_] = s
            for a_ in range(d):
                s = 0.0
                for b in range(d):
                    s += Dinv[i, a_, b] * pa[b]
                qdd[jq + a_] = s
            for k in range(6):
                for a_ in range(d):
                    ap[0, k] += S[i, k, a_] * qdd[jq + a_]
        for k in range(6):
            a[i, k] = ap[0, k]
    return True


@njit(cache=True, inline='always')
def _inverse(D, d, out):
    """``out = D^-1`` of a 1x1 or 3x3 symmetric matrix; False unless it is positive definite."""
    if d == 1:
        if not D[0, 0] > 0.0:
            return False
        out[0, 0] = 1.0 / D[0, 0]
        return True
    a, b, c = D[0, 0], D[0, 1], D[0, 2]
    e, f, i = D[1, 1], D[1, 2], D[2, 2]
    m2 = a * e - b * b
    det = a * (e * i - f * f) - b * (b * i - f * c) + c * (b * f - e * c)
    if not (a > 0.0 and m2 > 0.0 and det > 0.0):
        return False
    out[0, 0] = (e * i - f * f) / det
    out[0, 1] = out[1, 0] = (c * f - b * i) / det
    out[0, 2] = out[2, 0] = (b * f - c * e) / det
    out[1, 1] = (a * i - c * c) / det
    out[1, 2] = out[2, 1] = (b * c - a * f) / det
    out[2, 2] = m2 / det
    return True


@njit(cache=True)
def momentum_b(data, q, lv, b):
    """``b = dT/dq'`` at ``q' = 0`` (the coefficients of ``T1``): the bodies' momentum wrenches of
    the prescribed motion alone, projected on the joints."""
    fb, ib, fc, cf, ci, sz, sc = data
    nb = ib.shape[0]
    n = sz[0]
    Rabs, pabs, Rrel, rrel, S, dof, vel, acc, cb = _alloc(nb, q)
    z = np.zeros(n)
    kinematics(fb, ib, sz, q, z, z, lv, 0.0, Rabs, pabs, Rrel, rrel, S, dof, vel, acc, cb)
    f = np.zeros((nb, 6))
    cbuf = np.zeros((3, 3))
    Ibuf = np.zeros((2, 3, 3))
    for i in range(nb):
        m, md = body_params(fb, ib, sz, i, lv, 0.0, cbuf, Ibuf)
        w = (vel[i, 0], vel[i, 1], vel[i, 2])
        c = (cbuf[0, 0], cbuf[0, 1], cbuf[0, 2])
        wc = _cross(w[0], w[1], w[2], c[0], c[1], c[2])
        F = (m * (vel[i, 3] + wc[0] + cbuf[1, 0]), m * (vel[i, 4] + wc[1] + cbuf[1, 1]),
             m * (vel[i, 5] + wc[2] + cbuf[1, 2]))
        cF = _cross(c[0], c[1], c[2], F[0], F[1], F[2])
        for k in range(3):
            f[i, k] = Ibuf[0, k, 0] * w[0] + Ibuf[0, k, 1] * w[1] + Ibuf[0, k, 2] * w[2] + cF[k]
            f[i, 3 + k] = F[k]
    for k in range(n):
        b[k] = 0.0
    for i in range(nb - 1, -1, -1):
        d = dof[i]
        if d > 0:
            jq = ib[i, JQ]
            for l in range(d):
                s = 0.0
                for k in range(6):
                    s += S[i, k, l] * f[i, k]
                b[jq + l] = s
        p = ib[i, PAR]
        if p >= 0:
            to_parent(Rrel[i], rrel[i], f[i], f[p])


@njit(cache=True, inline='always')
def _crm(a, b, out, sign):
    """``out += sign * (a x b)``, the spatial cross product of motions ``a`` and ``b``."""
    c1 = _cross(a[0], a[1], a[2], b[0], b[1], b[2])
    c2 = _cross(a[0], a[1], a[2], b[3], b[4], b[5])
    c3 = _cross(a[3], a[4], a[5], b[0], b[1], b[2])
    for k in range(3):
        out[k] += sign * c1[k]
        out[3 + k] += sign * (c2[k] + c3[k])


@njit(cache=True, inline='always')
def _dot3(a0, a1, a2, b0, b1, b2):
    return a0 * b0 + a1 * b1 + a2 * b2


@njit(cache=True, inline='always')
def _mv(M, w):
    """``M w`` of a 3x3 matrix and a 3-tuple, as a tuple."""
    return (M[0, 0] * w[0] + M[0, 1] * w[1] + M[0, 2] * w[2], M[1, 0] * w[0] + M[1, 1] * w[1] + M[1, 2] * w[2],
            M[2, 0] * w[0] + M[2, 1] * w[1] + M[2, 2] * w[2])


@njit(cache=True)
def rates(data, q, qd, qdd, lv, J, out):
    """``out = (Z_T', Z', T, V_g, V_s, T_rel)`` at ``q, q', q''`` (docs/method.md, section 4) from
    one pass of the kinematics that keeps apart what the oracle's definitions take apart.

    With ``q'`` scaled by ``s``, a body's velocity is ``v0 + s v1`` (``v0``: the prescribed motion
    alone) and its acceleration ``a0 + s a1 + s^2 a2``, so ``Tdot(s) = F0 + F1 s + F2 s^2 + F3 s^3``
    with ``F_k = T_k'`` and ``Z_T' = q'^T dTdot/dq' - Tdot = -F0 + F2 + 2 F3``; the derivative of
    the velocities along ``q'`` at fixed ``q'`` (``dv``: the transform of each joint turned by its
    own rate, ``X dv_p + (X v_p) x S s'``) gives ``q'^T dT/dq``; ``dV/dt|q = sum m' g (z_c -
    datum) + m g z_c'`` with ``z_c'`` from ``v0``; the flow forces' power is their wrench on ``v1``.
    ``T_rel = 1/2 q'^T M q'`` is the kinetic energy of ``v1``."""
    fb, ib, fc, cf, ci, sz, sc = data
    n = sz[0]
    g, datum = sc[0], sc[1]
    nb = ib.shape[0]
    Rabs, pabs, Rrel, rrel, S, dof, vel, acc, cb = _alloc(nb, q)
    v0, v1, a0, a1, a2, dv = (np.zeros((nb, 6)), np.zeros((nb, 6)), np.zeros((nb, 6)),
                              np.zeros((nb, 6)), np.zeros((nb, 6)), np.zeros((nb, 6)))
    cJ = np.zeros(6)
    vJ = np.zeros(6)
    Rj = np.zeros((3, 3))
    tmp = np.zeros((6, 6))
    cbuf = np.zeros((3, 3))
    Ibuf = np.zeros((2, 3, 3))
    W = np.zeros(6)
    Wf = np.zeros(6)
    F0 = F2 = F3 = 0.0
    T = Trel = Vg = qdTdq = dVdt = Pflow = 0.0
    for i in range(nb):
        d, s0, s1, s2 = joint(fb, ib, sz, i, q, qd, lv, 0.0, Rrel, rrel, S, cJ, Rj)
        dof[i] = d
        _joint_velocity(S, i, d, s0, s1, s2, vJ)
        p = ib[i, PAR]
        _pose(i, p, Rrel, rrel, Rabs, pabs)
        # the parent's quantities moved into this body: tmp rows 0..5 = X v0, X v1, X a0, X a1, X a2, X dv
        if p >= 0:
            _to_child(Rrel, rrel, i, v0, p, tmp, 0)
            _to_child(Rrel, rrel, i, v1, p, tmp, 1)
            _to_child(Rrel, rrel, i, a0, p, tmp, 2)
            _to_child(Rrel, rrel, i, a1, p, tmp, 3)
            _to_child(Rrel, rrel, i, a2, p, tmp, 4)
            _to_child(Rrel, rrel, i, dv, p, tmp, 5)
        else:
            for r in range(6):
                for k in range(6):
                    tmp[r, k] = 0.0
        free = d > 0
        for k in range(6):
            v0[i, k] = tmp[0, k] + (0.0 if free else vJ[k])
            v1[i, k] = tmp[1, k] + (vJ[k] if free else 0.0)
            a0[i, k] = tmp[2, k] + (0.0 if free else cJ[k])
            a1[i, k] = tmp[3, k]
            a2[i, k] = tmp[4, k] + (cJ[k] if free else 0.0)
            dv[i, k] = tmp[5, k] + (cJ[k] if free else 0.0)
        # (X v_p) x vJ split by powers of the scale of q'; dv takes the free part
        if free:
            _crm(tmp[0], vJ, a1[i], 1.0)
            _crm(tmp[1], vJ, a2[i], 1.0)
            _crm(tmp[0], vJ, dv[i], 1.0)
            _crm(tmp[1], vJ, dv[i], 1.0)
            jq = ib[i, JQ]
            for l in range(d):
                for k in range(6):
                    a0[i, k] += S[i, k, l] * qdd[jq + l]
        else:
            _crm(tmp[0], vJ, a0[i], 1.0)
            _crm(tmp[1], vJ, a1[i], 1.0)
        for k in range(6):
            vel[i, k] = v0[i, k] + v1[i, k]
        # the body's share
        m, md = body_params(fb, ib, sz, i, lv, 0.0, cbuf, Ibuf)
        c = (cbuf[0, 0], cbuf[0, 1], cbuf[0, 2])
        cd = (cbuf[1, 0], cbuf[1, 1], cbuf[1, 2])
        cdd = (cbuf[2, 0], cbuf[2, 1], cbuf[2, 2])
        w0 = (v0[i, 0], v0[i, 1], v0[i, 2])
        w1 = (v1[i, 0], v1[i, 1], v1[i, 2])
        x0 = _cross(w0[0], w0[1], w0[2], c[0], c[1], c[2])
        x1 = _cross(w1[0], w1[1], w1[2], c[0], c[1], c[2])
        vc0 = (v0[i, 3] + x0[0] + cd[0], v0[i, 4] + x0[1] + cd[1], v0[i, 5] + x0[2] + cd[2])
        vc1 = (v1[i, 3] + x1[0], v1[i, 4] + x1[1], v1[i, 5] + x1[2])
        al0 = (a0[i, 0], a0[i, 1], a0[i, 2])
        al1 = (a1[i, 0], a1[i, 1], a1[i, 2])
        al2 = (a2[i, 0], a2[i, 1], a2[i, 2])
        t0 = _cross(al0[0], al0[1], al0[2], c[0], c[1], c[2])
        t1 = _cross(w0[0], w0[1], w0[2], cd[0], cd[1], cd[2])
        t2 = _cross(w0[0], w0[1], w0[2], vc0[0], vc0[1], vc0[2])
        ac0 = (a0[i, 3] + t0[0] + t1[0] + cdd[0] + t2[0], a0[i, 4] + t0[1] + t1[1] + cdd[1] + t2[1],
               a0[i, 5] + t0[2] + t1[2] + cdd[2] + t2[2])
        t0 = _cross(al1[0], al1[1], al1[2], c[0], c[1], c[2])
        t1 = _cross(w1[0], w1[1], w1[2], cd[0], cd[1], cd[2])
        t2 = _cross(w0[0], w0[1], w0[2], vc1[0], vc1[1], vc1[2])
        t3 = _cross(w1[0], w1[1], w1[2], vc0[0], vc0[1], vc0[2])
        ac1 = (a1[i, 3] + t0[0] + t1[0] + t2[0] + t3[0], a1[i, 4] + t0[1] + t1[1] + t2[1] + t3[1],
               a1[i, 5] + t0[2] + t1[2] + t2[2] + t3[2])
        t0 = _cross(al2[0], al2[1], al2[2], c[0], c[1], c[2])
        t2 = _cross(w1[0], w1[1], w1[2], vc1[0], vc1[1], vc1[2])
        ac2 = (a2[i, 3] + t0[0] + t2[0], a2[i, 4] + t0[1] + t2[1], a2[i, 5] + t0[2] + t2[2])
        I = Ibuf[0]
        Id = Ibuf[1]
        Iw0, Iw1, Idw0, Idw1 = _mv(I, w0), _mv(I, w1), _mv(Id, w0), _mv(Id, w1)
        # Tdot's coefficients (I symmetric: w.I a = a.I w)
        P0 = _dot3(vc0[0], vc0[1], vc0[2], ac0[0], ac0[1], ac0[2])
        P2 = _dot3(vc0[0], vc0[1], vc0[2], ac2[0], ac2[1], ac2[2]) + _dot3(vc1[0], vc1[1], vc1[2], ac1[0], ac1[1], ac1[2])
        P3 = _dot3(vc1[0], vc1[1], vc1[2], ac2[0], ac2[1], ac2[2])
        Q0 = _dot3(vc0[0], vc0[1], vc0[2], vc0[0], vc0[1], vc0[2])
        Q2 = _dot3(vc1[0], vc1[1], vc1[2], vc1[0], vc1[1], vc1[2])
        R0_ = _dot3(Iw0[0], Iw0[1], Iw0[2], al0[0], al0[1], al0[2])
        R2 = _dot3(Iw0[0], Iw0[1], Iw0[2], al2[0], al2[1], al2[2]) + _dot3(Iw1[0], Iw1[1], Iw1[2], al1[0], al1[1], al1[2])
        R3 = _dot3(Iw1[0], Iw1[1], Iw1[2], al2[0], al2[1], al2[2])
        S0 = _dot3(w0[0], w0[1], w0[2], Idw0[0], Idw0[1], Idw0[2])
        S2 = _dot3(w1[0], w1[1], w1[2], Idw1[0], Idw1[1], Idw1[2])
        F0 += m * P0 + 0.5 * md * Q0 + R0_ + 0.5 * S0
        F2 += m * P2 + 0.5 * md * Q2 + R2 + 0.5 * S2
        F3 += m * P3 + R3
        vc = (vc0[0] + vc1[0], vc0[1] + vc1[1], vc0[2] + vc1[2])
        w = (w0[0] + w1[0], w0[1] + w1[1], w0[2] + w1[2])
        Iw = (Iw0[0] + Iw1[0], Iw0[1] + Iw1[1], Iw0[2] + Iw1[2])
        T += 0.5 * m * _dot3(vc[0], vc[1], vc[2], vc[0], vc[1], vc[2]) + 0.5 * _dot3(w[0], w[1], w[2], Iw[0], Iw[1], Iw[2])
        Trel += 0.5 * m * Q2 + 0.5 * _dot3(w1[0], w1[1], w1[2], Iw1[0], Iw1[1], Iw1[2])
        # q'^T dT/dq: dv_c = dv + dw x c
        dwc = _cross(dv[i, 0], dv[i, 1], dv[i, 2], c[0], c[1], c[2])
        qdTdq += m * _dot3(vc[0], vc[1], vc[2], dv[i, 3] + dwc[0], dv[i, 4] + dwc[1], dv[i, 5] + dwc[2]) \
            + _dot3(Iw[0], Iw[1], Iw[2], dv[i, 0], dv[i, 1], dv[i, 2])
        zc = pabs[i, 2] + Rabs[i, 2, 0] * c[0] + Rabs[i, 2, 1] * c[1] + Rabs[i, 2, 2] * c[2]
        Vg += m * g * (zc - datum)
        dVdt += md * g * (zc - datum) + m * g * _dot3(Rabs[i, 2, 0], Rabs[i, 2, 1], Rabs[i, 2, 2],
                                                         vc0[0], vc0[1], vc0[2])
        if ib[i, FL] != 0:
            body_wrench(fb, ib, sz, sc, i, lv, 0.0, Rabs, vel, acc, False, cbuf, Ibuf, W, Wf)
            for k in range(6):
                Pflow += Wf[k] * v1[i, k]
    Vs = 0.0
    damp = 0.0
    for j in range(n):
        Vs += 0.5 * fc[j, KS] * (q[j] - fc[j, KREF]) ** 2
        damp -= fc[j, CD] * qd[j] * qd[j]
        T += 0.5 * fc[j, ARM] * qd[j] * qd[j]
        Trel += 0.5 * fc[j, ARM] * qd[j] * qd[j]
    for k in range(ci.shape[0]):
        u = cf[k, CSIDE] * (q[ci[k]] - cf[k, CAT])
        Vs += 0.5 * J[k] * cf[k, CK] * u * u
    out[0] = -F0 + F2 + 2.0 * F3
    out[1] = -(Pflow + damp) - dVdt - 2.0 * qdTdq
    out[2] = T
    out[3] = Vg
    out[4] = Vs
    out[5] = Trel


@njit(cache=True)
def rhs(data, y, lv, J, jfree, out):
    """``out = y' = [q', q'', Z_T', Z']`` at ``y = [q, q', Z_T, Z]``; contacts ``J``, or from the
    state if ``jfree``; returns 1 where the mass matrix is not positive definite (``out`` nan)."""
    fb, ib, fc, cf, ci, sz, sc = data
    n = sz[0]
    q = y[:n].copy()
    v = y[n:2 * n].copy()
    Jw = J
    if jfree:
        Jw = np.empty(ci.shape[0])
        for k in range(ci.shape[0]):
            Jw[k] = 1.0 if cf[k, CSIDE] * (q[ci[k]] - cf[k, CAT]) > 0.0 else 0.0
    qdd = np.empty(n)
    if not aba(data, q, v, lv, Jw, qdd):
        for k in range(out.shape[0]):
            out[k] = np.nan
        return 1
    r = np.empty(6)
    rates(data, q, v, qdd, lv, Jw, r)
    for k in range(n):
        out[k] = v[k]
        out[n + k] = qdd[k]
    out[2 * n] = r[0]
    out[2 * n + 1] = r[1]
    return 0


@njit(cache=True)
def poses(data, q, lv, Rabs, pabs):
    """Every body's rotation ``Rabs`` (body -> ground) and origin ``pabs`` [m] at ``q``."""
    fb, ib, fc, cf, ci, sz, sc = data
    nb = ib.shape[0]
    _, _, Rrel, rrel, S, dof, vel, acc, cb = _alloc(nb, q)
    z = np.zeros(q.shape[0])
    kinematics(fb, ib, sz, q, z, z, lv, 0.0, Rabs, pabs, Rrel, rrel, S, dof, vel, acc, cb)
