"""Benchmark of the equation pipeline on excavator example A, ours next to PyDy's (issue 9).

Everything is measured in one process: equation generation (derivation + code generation, no JIT),
microseconds per right-hand side (``q''`` for PyDy, ``q''``, ``Z_T'``, ``Z'`` for ours), a 6 s RK4
run with ``h = 0.005`` (4800 RHS calls) and a ``solve_ivp`` DOP853 run (``rtol = 1e-10``,
``atol = 1e-12``), medians of repeats; ratios are taken against PyDy's cython pipeline measured in
the same process.  Each pipeline's trajectory is checked against ours (``max |dq|`` at the end).

The model is the excavator of ``cases/excavator.py`` with example A's constant load, both pads
closed the whole run (they are: no contact event), written once more for PyDy with
``KanesMethod`` from the same positions, angles, masses and pad forces.

    pip install -e .[bench]          # pydy 0.9.4, cython
    python bench/bench_pipeline.py [--quick] [--no-pydy]

Notes: PyDy 0.9.4's generated ``rhs`` returns the same preallocated array on every call, so the
RK4 loop here copies its output (a textbook RK4 keeping ``k1..k4`` otherwise gets |dq| ~ 5e-6).
The "scipy floor" is the DOP853 wall time minus ``n_fev`` times the RHS cost: scipy's own overhead.
"""
from __future__ import annotations

import argparse
import os
import statistics
import sys
import tempfile
import time

import numpy as np

sys.path.insert(0, os.path.dirname(os.path.dirname(os.path.abspath(__file__))))

H, T_END = 0.005, 6.0
RTOL, ATOL = 1e-10, 1e-12


def median_time(fn, reps=5):
    out = []
    for _ in range(reps):
        t0 = time.perf_counter()
        fn()
        out.append(time.perf_counter() - t0)
    return statistics.median(out)


def us_per_call(fn, number=2000, reps=5):
    return median_time(lambda: [fn() for _ in range(number)], reps) / number * 1e6


def rk4_numpy(F, y0, h=H, t_end=T_END, copy=False):
    """Textbook RK4 on ndarrays (the baselines' loop)."""
    y, t = np.array(y0, float), 0.0
    N = int(round(t_end / h))
    for k in range(N):
        t = k * h
        k1 = F(t, y)
        if copy:
            k1 = k1.copy()
        k2 = F(t + 0.5 * h, y + 0.5 * h * k1)
        if copy:
            k2 = k2.copy()
        k3 = F(t + 0.5 * h, y + 0.5 * h * k2)
        if copy:
            k3 = k3.copy()
        k4 = F(t + h, y + h * k3)
        y = y + (h / 6.0) * (k1 + 2.0 * k2 + 2.0 * k3 + k4)
    return y


def dop853(F, y0):
    from scipy.integrate import solve_ivp

    return solve_ivp(F, (0.0, T_END), y0, method="DOP853", rtol=RTOL, atol=ATOL)


# -- the model, once more for PyDy --------------------------------------------------------------
def excavator_problem(params=None):
    from harness.case import get_case

    case = get_case("excavator")
    return case, case.setup(params or {"example": "A"})


def straightforward(problem):
    """sympy + lambdify (numpy) + numpy.linalg.solve, from our own derived equations."""
    import sympy as sp

    eq = problem.eq
    S = eq.S
    args = [S.t] + S.state + S.laws_all + S.J
    fM = sp.lambdify(args, eq.M, "numpy")
    fr = sp.lambdify(args, sp.Matrix(eq.r), "numpy")
    fz = sp.lambdify(args + S.qdd, [eq.ZT_rate, eq.Z_rate], "numpy")
    n = problem.n

    def F(t, y):
        lv = problem.law_values(t)
        J = [1.0 if u > 0 else 0.0 for u in problem.gaps(t, y, lv)]
        a_ = [t, *y[:2 * n], *lv, *J]
        a = np.linalg.solve(np.array(fM(*a_), float), np.array(fr(*a_), float).ravel())
        zt, z = fz(*a_, *a)
        return np.concatenate([y[n:2 * n], a, [zt, z]])
    return F


def pydy_excavator(problem, generator="lambdify", linear_sys_solver="numpy"):
    """KanesMethod + generate_ode_function on the excavator's bodies and pad forces."""
    import sympy as sp
    import sympy.physics.mechanics as me
    from pydy.codegen.ode_function_generators import generate_ode_function

    model = problem.model
    tt = me.dynamicsymbols._t
    qs = me.dynamicsymbols("y z phi")
    us = me.dynamicsymbols("u_y u_z u_phi")
    beta = me.dynamicsymbols("beta")
    bd, bdd = sp.symbols("beta_d beta_dd")
    lv0 = problem.law_values(0.0)
    nl = len(model.laws)
    sub = {s: q for s, q in zip(model.q, qs)}
    for i, ls in enumerate(model.laws):
        if ls.name != "beta":
            sub[ls.symbol] = lv0[i]  # gamma, eta, mL are constant in example A
        else:
            sub[ls.symbol] = beta
    from harness.model import t as tsym
    sub[tsym] = tt
    N = me.ReferenceFrame("N")
    O = me.Point("O")
    O.set_vel(N, 0)
    bodies = []
    loads = []
    g = sp.Symbol("g")  # one constant (PyDy 0.9.4's cython path fails without any)
    for b in model.bodies:
        pos = [sp.sympify(c).xreplace(sub) for c in b.position]
        ang = sp.sympify(b.angle).xreplace(sub)
        mass = float(sp.sympify(b.mass).xreplace(sub))
        inertia = float(sp.sympify(b.inertia).xreplace(sub))
        F = N.orientnew(f"F_{b.name}", "Axis", [ang, N.z])
        P = O.locatenew(f"P_{b.name}", pos[0] * N.x + pos[1] * N.y)
        P.set_vel(N, P.pos_from(O).dt(N))
        F.set_ang_vel(N, ang.diff(tt) * N.z)
        I = me.inertia(F, 0, 0, inertia)
        bodies.append(me.RigidBody(b.name, P, F, mass, (I, P)))
        loads.append((P, -mass * g * N.y))
    # pads: vertical spring + damper (closed), shear spring, as point forces on the pad points
    for s in model.springs:
        if not s.unilateral:
            continue
        uz = sp.sympify(s.deformation).xreplace(sub)   # u_z = -z_P
        shear = next(x for x in model.springs if x.gate == s.name)
        damp = next(x for x in model.force_elements if x.gate == s.name)
        uy = sp.sympify(shear.deformation).xreplace(sub)
        zP, yP = -uz, uy  # up to constants: forces need only the gradients
        P = O.locatenew(f"pad_{s.name}", yP * N.x + zP * N.y)
        P.set_vel(N, P.pos_from(O).dt(N))
        fz = s.stiffness * uz - damp.damping * zP.diff(tt)
        fy = -shear.stiffness * uy
        loads.append((P, fy * N.x + fz * N.y))
    kd = [q.diff(tt) - u for q, u in zip(qs, us)]
    km = me.KanesMethod(N, q_ind=qs, u_ind=us, kd_eqs=kd)
    fr, frstar = km.kanes_equations(bodies, loads)
    MM = km.mass_matrix_full
    FF = km.forcing_full
    rep = {beta.diff(tt, 2): bdd}
    rep2 = {beta.diff(tt): bd}
    MM = MM.xreplace(rep).xreplace(rep2)
    FF = FF.xreplace(rep).xreplace(rep2)
    bds, bdds = me.dynamicsymbols("beta_dsp beta_ddsp")
    MM = MM.xreplace({bd: bds, bdd: bdds})
    FF = FF.xreplace({bd: bds, bdd: bdds})
    rhs = generate_ode_function(FF, qs, us, [g], mass_matrix=MM, specifieds=[beta, bds, bdds],
                                generator=generator, linear_sys_solver=linear_sys_solver)
    ib = [ls.name for ls in model.laws].index("beta")
    law = model.laws[ib].law

    def spec(x, t):
        v = law.evaluate(t)
        return np.array([v[0], v[1], v[2]])
    p0 = np.array([model.g])
    return lambda t, x: rhs(x, t, spec, p0)


# -- ours -------------------------------------------------------------------------------------
def generation_ours(case, p):
    """compile_model with the code cache off (a cold generation) and on (a hit), seconds."""
    from harness.problem import compile_model

    old = os.environ.get("HARNESS_CODE_CACHE")
    os.environ["HARNESS_CODE_CACHE"] = "off"
    try:
        t0 = time.perf_counter()
        compile_model(case.build_model(p))
        cold = time.perf_counter() - t0
    finally:
        if old is None:
            os.environ.pop("HARNESS_CODE_CACHE")
        else:
            os.environ["HARNESS_CODE_CACHE"] = old
    compile_model(case.build_model(p))
    t0 = time.perf_counter()
    pr = compile_model(case.build_model(p))
    hit = time.perf_counter() - t0
    return cold, hit, pr.cache_hit


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="fewer repeats")
    ap.add_argument("--no-pydy", action="store_true", help="skip the PyDy rows")
    args = ap.parse_args(argv)
    reps = 3 if args.quick else 5
    from harness.simulate import run

    case, setup = excavator_problem()
    problem = setup.problem
    p = setup.params
    n = problem.n
    y0 = np.concatenate([setup.q0, setup.qd0, [0.0, 0.0]])
    x0 = y0[:2 * n]
    ys = y0 + 1e-4
    rows = []
    ref_q = None

    # ours, interpreted and compiled, through the driver (the real runs)
    cold, hit, was_hit = generation_ours(case, p)
    r_py = run(case, "rk4", h=H, t_end=T_END, setup=setup, backend="python")
    ref_q = r_py.step_y[-1, :n]
    us_ours = us_per_call(lambda: problem.rhs(0.37, ys), reps=reps)
    rk4_py = median_time(lambda: run(case, "rk4", h=H, t_end=T_END, setup=setup, backend="python"),
                         reps).__float__()
    wall_py = run(case, "rk4", h=H, t_end=T_END, setup=setup, backend="python").stats["wall_s"]
    d_py = dop853(lambda t, y: problem.rhs(t, y), y0)
    t_dop_py = median_time(lambda: dop853(lambda t, y: problem.rhs(t, y), y0), max(1, reps - 2))
    rows.append(("ours, interpreted (fused generated code, driver)", cold, us_ours, wall_py, t_dop_py,
                 float(np.max(np.abs(r_py.step_y[-1, :n] - ref_q))), d_py.nfev))
    nb = None
    try:
        import numba  # noqa: F401

        from harness.fast import compiled
        t0 = time.perf_counter()
        r_nb = run(case, "rk4", h=H, t_end=T_END, setup=setup, backend="numba")
        first = time.perf_counter() - t0
        jit = r_nb.stats["jit_s"]
        walls = [run(case, "rk4", h=H, t_end=T_END, setup=setup, backend="numba").stats["wall_s"]
                 for _ in range(reps)]
        runs = median_time(lambda: run(case, "rk4", h=H, t_end=T_END, setup=setup, backend="numba"), reps)
        mod = compiled.load(problem)
        out = np.empty(2 * n + 2)
        Jz = np.zeros(2)
        mod.rhs_nb(0.37, ys, 0.37, Jz, True, out)

        def F_nb(t, y):
            o = np.empty(2 * n + 2)
            mod.rhs_nb(t, y, t, Jz, True, o)
            return o
        us_nb = us_per_call(lambda: F_nb(0.37, ys), reps=reps)
        ker = median_time(lambda: [mod.rhs_nb(0.37, ys, 0.37, Jz, True, out) for _ in range(2000)], reps) / 2000 * 1e6
        d_nb = dop853(F_nb, y0)
        t_dop_nb = median_time(lambda: dop853(F_nb, y0), max(1, reps - 2))
        dq = float(np.max(np.abs(r_nb.step_y[-1, :n] - ref_q)))
        rows.append(("ours, numba (RK4 loop compiled)", cold, us_nb, statistics.median(walls), t_dop_nb, dq,
                     d_nb.nfev))
        nb = dict(jit=jit, first=first, run_total=runs, kernel_us=ker, fev=d_nb.nfev, t_dop=t_dop_nb,
                  us_nb=us_nb, max_dy=float(np.max(np.abs(r_nb.step_y - r_py.step_y))))
    except ImportError:
        pass

    # straightforward
    t0 = time.perf_counter()
    F_sf = straightforward(compile_model_fresh(case, p))
    gen_sf = time.perf_counter() - t0
    us_sf = us_per_call(lambda: F_sf(0.37, ys), number=500, reps=reps)
    t_rk_sf = median_time(lambda: rk4_numpy(F_sf, y0), max(1, reps - 2))
    y_sf = rk4_numpy(F_sf, y0)
    t_dop_sf = median_time(lambda: dop853(F_sf, y0), 1)
    rows.append(("sympy + lambdify + numpy.linalg.solve", gen_sf, us_sf, t_rk_sf, t_dop_sf,
                 float(np.max(np.abs(y_sf[:n] - ref_q))), None))

    pydy_rows = {}
    if not args.no_pydy:
        try:
            import pydy  # noqa: F401
        except ImportError:
            print("(pydy not installed: pip install -e .[bench])")
        else:
            for label, gen, solver in (("PyDy 0.9.4 KanesMethod, lambdify", "lambdify", "numpy"),
                                       ("PyDy 0.9.4, cython, linear_sys_solver='sympy'", "cython", "sympy")):
                cwd = os.getcwd()
                tmp = tempfile.mkdtemp(prefix="pydy-bench-")
                os.chdir(tmp)
                try:
                    t0 = time.perf_counter()
                    Fp = pydy_excavator(problem, gen, solver)
                    g = time.perf_counter() - t0
                    us_p = us_per_call(lambda: Fp(0.37, x0 + 1e-4), number=1000, reps=reps)
                    xr = rk4_numpy(Fp, x0, copy=True)
                    t_rk = median_time(lambda: rk4_numpy(Fp, x0, copy=True), max(1, reps - 2))
                    Fc = (lambda t, x: Fp(t, x).copy())
                    t_d = median_time(lambda: dop853(Fc, x0), max(1, reps - 2))
                    rows.append((label, g, us_p, t_rk, t_d, float(np.max(np.abs(xr[:n] - ref_q))), None))
                    pydy_rows[gen] = rows[-1]
                finally:
                    os.chdir(cwd)

    print(f"excavator example A: RK4 h = {H} s, {T_END} s ({int(round(T_END / H)) * 4} RHS calls); "
          f"DOP853 rtol {RTOL:g} atol {ATOL:g}; medians of {reps}")
    print(f"{'pipeline':52s} {'gen [s]':>8s} {'us/RHS':>8s} {'RK4 6 s':>10s} {'DOP853':>9s} {'|dq| vs ours':>13s}")
    for label, g, us, rk, dop, dq, _ in rows:
        print(f"{label:52s} {g:8.2f} {us:8.2f} {rk * 1e3:8.2f}ms {dop:8.3f}s {dq:13.1e}")
    print(f"ours: generation with a cache hit {hit:.3f} s (hit={was_hit}); RK4 run() with the interpreted "
          f"driver incl. post-processing {rk4_py:.3f} s")
    if nb:
        floor = nb["t_dop"] - nb["fev"] * nb["us_nb"] * 1e-6
        print(f"numba: JIT (first compile or load from numba's cache) {nb['jit']:.2f} s, first run() "
              f"{nb['first']:.2f} s, later run() incl. post-processing {nb['run_total'] * 1e3:.2f} ms; "
              f"kernel {nb['kernel_us']:.2f} us/RHS in the loop (no dispatch), "
              f"max |dy| numba vs interpreted over all steps {nb['max_dy']:.1e}")
        print(f"DOP853 with the numba RHS: {nb['fev']} evaluations, {nb['t_dop']:.3f} s; scipy floor "
              f"(wall - n_fev x RHS) {floor:.3f} s; ratio to floor {nb['t_dop'] / floor:.2f}")
        if "cython" in pydy_rows:
            cy = pydy_rows["cython"]
            ours_nb = next(r for r in rows if r[0].startswith("ours, numba"))
            print(f"ratios vs PyDy cython: RK4 run {cy[3] / ours_nb[3]:.0f}x faster, "
                  f"us/RHS {cy[2] / ours_nb[2]:.1f}x, generation {cy[1] / ours_nb[1]:.1f}x")


def compile_model_fresh(case, p):
    from harness.problem import compile_model

    return compile_model(case.build_model(p))


if __name__ == "__main__":
    main()
