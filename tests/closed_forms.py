"""Hand-written physics of two built-in cases and a textbook RK4: an independent source for tests.

Nothing here uses the harness (no sympy, no generated code, no solver of ``solvers/``): the
equations of motion, the energies and the checking-function rates ``Z_T'``, ``Z'`` are worked out
by hand from the definitions of docs/method.md (section 4) for

* ``pendulum`` (cases/pendulum.py): a particle ``m = m0 - mu t`` on a rod ``l``, pivot at
  ``(a sin(Omega t), 0)``, ``theta`` from the downward vertical; and
* ``oscillator`` (cases/oscillator.py): ``d/dt(m x') + k x = 0``, ``m = m0 - mu t``, or with
  ``law=kinked`` the rate ``-mu2`` from ``t_kink`` on,

both under the ``paper`` mass-flow law (no force added).  A test replays a run's own step times
with :func:`rk4_replay` on these equations and compares the harness's ``C``, ``delta_E``,
``T_rel``, ``delta_K`` with what it gets: the step times are the controller's choice, everything
else is recomputed.  Two RK4 implementations on the same steps agree to round-off, so a test can
demand agreement to 1e-6 relative and still be far from the round-off level (about 1e-12 here).

Derivations (``c = cos theta``, ``s = sin theta``, ``w = theta'``, ``y_p = a sin(Omega t)``):

pendulum
    ``T = m/2 (y_p'^2 + 2 y_p' l c w + l^2 w^2)``, ``T_rel = T2 = m l^2 w^2 / 2``,
    ``V = -m g l c`` (datum ``z = 0``, the pivot's height).
    Lagrange: ``m l^2 w' = -m g l s - m y_p'' l c - m' (y_p' l c + l^2 w)``.
    ``Z' = -dV/dt|q - 2 w dT/dtheta = m' g l c + 2 m y_p' l s w^2``.
    ``Z_T' = w dTdot/dw - Tdot = m'/2 (l^2 w^2 - y_p'^2) - m y_p' y_p'' - m y_p' l s w^2
    - m y_p' l c w'``.
oscillator
    ``T = T_rel = m v^2 / 2``, ``V = k x^2 / 2``, ``m x'' = -k x - m' x'``, ``Z_T' = m' v^2 / 2``,
    ``Z' = 0`` (no explicit time in ``V``, ``T`` independent of ``x``).
"""
from __future__ import annotations

import math

import numpy as np

G = 9.81
#: a stage this close to a breakpoint takes the new law piece (the harness's plain convention,
#: docs/method.md section 8) [s]
BREAKPOINT_TOL = 1e-9


class Pendulum:
    """The ``pendulum`` case written by hand; defaults are the case's parameters."""

    def __init__(self, m0=10.0, mu=0.5, l=2.0, a=0.1, Omega=3.0):
        self.m0, self.mu, self.l, self.a, self.Om = m0, mu, l, a, Omega

    def laws(self, t):
        """``(m, m', y_p', y_p'')`` at ``t``."""
        a, Om = self.a, self.Om
        return (self.m0 - self.mu * t, -self.mu, a * Om * math.cos(Om * t),
                -a * Om * Om * math.sin(Om * t))

    def F(self, t, y):
        """``y' `` for ``y = [theta, theta', Z_T, Z]``."""
        th, w = y[0], y[1]
        m, md, ypd, ypdd = self.laws(t)
        l, c, s = self.l, math.cos(th), math.sin(th)
        wd = -(G * s + ypdd * c) / l - md / m * (ypd * c / l + w)
        ZTd = (0.5 * md * (l * l * w * w - ypd * ypd) - m * ypd * ypdd - m * ypd * l * s * w * w
               - m * ypd * l * c * wd)
        Zd = md * G * l * c + 2.0 * m * ypd * l * s * w * w
        return np.array([w, wd, ZTd, Zd])

    def energies(self, t, y):
        """``(T, V, T_rel)`` [J] at one state."""
        th, w = y[0], y[1]
        m, _, ypd, _ = self.laws(t)
        l, c = self.l, math.cos(th)
        T = 0.5 * m * (ypd * ypd + 2.0 * ypd * l * c * w + l * l * w * w)
        return T, -m * G * l * c, 0.5 * m * l * l * w * w


class Oscillator:
    """The ``oscillator`` case written by hand (``kinked``: rate ``-mu2`` from ``t_kink`` on, a
    stage within ``BREAKPOINT_TOL`` of the kink taking the new rate)."""

    def __init__(self, m0=1.0, mu=0.05, k=100.0, kinked=False, t_kink=5.0, mu2=0.0):
        self.m0, self.mu, self.k = m0, mu, k
        self.kinked, self.t_kink, self.mu2 = kinked, t_kink, mu2

    def mass(self, t):
        """``(m, m')`` at ``t``."""
        if self.kinked and t >= self.t_kink - BREAKPOINT_TOL:
            return self.m0 - self.mu * self.t_kink - self.mu2 * (t - self.t_kink), -self.mu2
        return self.m0 - self.mu * t, -self.mu

    def F(self, t, y):
        """``y'`` for ``y = [x, x', Z_T, Z]``."""
        x, v = y[0], y[1]
        m, md = self.mass(t)
        return np.array([v, (-self.k * x - md * v) / m, 0.5 * md * v * v, 0.0])

    def energies(self, t, y):
        """``(T, V, T_rel)`` [J] at one state."""
        m, _ = self.mass(t)
        T = 0.5 * m * y[1] * y[1]
        return T, 0.5 * self.k * y[0] * y[0], T


def rk4_replay(F, ts, y0):
    """Textbook RK4 of ``y' = F(t, y)`` from ``y0`` at ``ts[0]`` over the given step times ``ts``
    (plain summation, each stage at its own time): the states at ``ts``, shape ``(len(ts), m)``."""
    ys = np.empty((len(ts), len(y0)))
    y = np.array(y0, float)
    ys[0] = y
    for i in range(len(ts) - 1):
        t, h = ts[i], ts[i + 1] - ts[i]
        k1 = F(t, y)
        k2 = F(t + 0.5 * h, y + 0.5 * h * k1)
        k3 = F(t + 0.5 * h, y + 0.5 * h * k2)
        k4 = F(t + h, y + h * k3)
        y = y + h / 6.0 * (k1 + 2.0 * k2 + 2.0 * k3 + k4)
        ys[i + 1] = y
    return ys


def oracle(model, ts, ys):
    """The checking function and its measures of a trajectory, from the model's hand-written
    energies: ``dict(C, E, T_rel, delta_E, delta_K, max_abs_C)`` (docs/method.md sections 4, 5)."""
    en = np.array([model.energies(t, y) for t, y in zip(ts, ys)])
    E = en[:, 0] + en[:, 1]
    ZT, Z = ys[:, 2], ys[:, 3]
    C = E - E[0] + ZT + Z
    scale = np.max(np.maximum(np.abs(E), np.maximum(np.abs(ZT), np.abs(Z))))
    maxC = float(np.max(np.abs(C)))
    return dict(C=C, E=E, T_rel=en[:, 2], max_abs_C=maxC, delta_E=maxC / scale,
                delta_K=maxC / float(np.max(en[:, 2])))
