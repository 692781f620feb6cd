"""Benchmark of the core pipeline against hand-written numpy right-hand sides (same process).

Prints, per case: equation generation time (derivation + code generation), microseconds per
``F(t, y)`` call (including ``Z_T'`` and ``Z'``), RK4 steps per second, each beside a hand-written
numpy version of the same right-hand side, with the ratio ours / hand-written.  Medians of repeats.

    python bench/bench_core.py
"""
from __future__ import annotations

import math
import os
import statistics
import sys
import time

import numpy as np

sys.path.insert(0, os.path.dirname(os.path.dirname(os.path.abspath(__file__))))

from harness.case import get_case  # noqa: E402
from harness.problem import compile_model  # noqa: E402

G = 9.81


def hand_oscillator(p):
    m0, mu, k = p["m0"], p["mu"], p["k"]

    def F(t, y):
        x, v = y[0], y[1]
        m, md = m0 - mu * t, -mu
        a = (-md * v - k * x) / m
        return np.array([v, a, 0.5 * md * v * v, 0.0])
    return F


def hand_pendulum(p):
    m0, mu, l, A, W = p["m0"], p["mu"], p["l"], p["a"], p["Omega"]

    def F(t, y):
        th, w = y[0], y[1]
        m, md = m0 - mu * t, -mu
        yd, ydd = A * W * math.cos(W * t), -A * W * W * math.sin(W * t)
        s, c = math.sin(th), math.cos(th)
        a = (-md * (l * yd * c + l * l * w) - m * l * ydd * c - m * G * l * s) / (m * l * l)
        Tdot = (0.5 * md * (yd * yd + 2 * yd * l * c * w + l * l * w * w)
                + m * (yd * ydd + ydd * l * c * w - yd * l * s * w * w + yd * l * c * a + l * l * w * a))
        dTdot_dw = md * (yd * l * c + l * l * w) + m * (ydd * l * c - 2 * yd * l * s * w + l * l * a)
        zt = w * dTdot_dw - Tdot
        z = -md * G * (-l * c) + 2 * w * w * m * yd * l * s
        return np.array([w, a, zt, z])
    return F


HAND = {"oscillator": hand_oscillator, "pendulum": hand_pendulum}


def timeit(fn, reps=5, number=2000):
    out = []
    for _ in range(reps):
        t0 = time.perf_counter()
        for _ in range(number):
            fn()
        out.append((time.perf_counter() - t0) / number)
    return statistics.median(out)


def rk4_steps_per_s(F, y0, h=0.001, steps=2000):
    def go():
        y, t = np.array(y0, float), 0.0
        for _ in range(steps):
            k1 = F(t, y)
            k2 = F(t + h / 2, y + h / 2 * k1)
            k3 = F(t + h / 2, y + h / 2 * k2)
            k4 = F(t + h, y + h * k3)
            y = y + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
            t += h
        return y
    times = []
    for _ in range(3):
        t0 = time.perf_counter()
        go()
        times.append(time.perf_counter() - t0)
    return steps / statistics.median(times)


def main():
    print(f"{'case':12s} {'gen [s]':>8s} {'us/F ours':>10s} {'us/F hand':>10s} {'ratio':>6s} "
          f"{'RK4 st/s ours':>14s} {'hand':>10s} {'ratio':>6s}")
    for name in ("oscillator", "pendulum"):
        case = get_case(name)
        p = case.resolve({})
        gens = []
        for _ in range(3):
            t0 = time.perf_counter()
            prob = compile_model(case.build_model(p))
            gens.append(time.perf_counter() - t0)
        q0, qd0 = case.initial_state(prob, p)
        y0 = np.concatenate([q0, qd0, [0.0, 0.0]])
        ours = prob.rhs
        hand = HAND[name](p)
        y1 = y0 + 0.01
        assert np.allclose(ours(0.37, y1), hand(0.37, y1), rtol=1e-12, atol=1e-12), "hand RHS disagrees"
        us_o = timeit(lambda: ours(0.37, y1)) * 1e6
        us_h = timeit(lambda: hand(0.37, y1)) * 1e6
        sp_o = rk4_steps_per_s(ours, y0)
        sp_h = rk4_steps_per_s(hand, y0)
        print(f"{name:12s} {statistics.median(gens):8.3f} {us_o:10.2f} {us_h:10.2f} {us_o / us_h:6.2f} "
              f"{sp_o:14.0f} {sp_h:10.0f} {sp_o / sp_h:6.2f}")


if __name__ == "__main__":
    main()
