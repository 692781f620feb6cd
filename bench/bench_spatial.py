"""Benchmark: a 12-body spatial tree, ours next to PyDy (generation, one right-hand side, agreement).

The model (:data:`TREE`, defined here once and given to both pipelines by :func:`harness_model` and
:func:`pydy_model`): 12 rigid bodies in a branched tree, ground frame ``x, y`` horizontal, ``z``
up, gravity ``-z`` (g = 9.81 m/s^2).  Each body hangs on its parent by a revolute joint (one
coordinate, about an axis fixed in the parent: ``x``, ``y``, ``z`` or a skew axis such as
``(1, 2, 3)``) or a universal joint (two coordinates: about ``axes[0]`` of the parent, then about
``axes[1]`` of the intermediate cross); 9 revolute and 3 universal joints, 15 coordinates.  Every
body has its mass centre off the joint and a full central inertia tensor (products of inertia
non-zero) in body axes.  Every joint coordinate has a torsional spring ``1/2 k (q - q_rest)^2``.
Three bodies (``b3``, ``b8``, ``b11``) lose mass linearly, ``m(t) = m0 - mu t``, their inertia
tensors in proportion, ``I(t) = I0 m(t) / m0``, under the ``paper`` law (``d(m v)/dt = F``,
``d(I w)/dt + w x (I w) = M`` in body axes): sympy's ``KanesMethod`` writes the same law
(``m' v + m a`` and ``I'(body frame) w + I w' + w x (I w)``), so the time-varying masses are compared
as they are, nothing made constant.  In PyDy a spring is a ``TorqueActuator`` pair on the joint's
two frames, a mass ``m(t)`` and its rate are specified functions.

Measured in one process, all times CPU seconds of this process *and its finished children* (PyDy's
Cython build runs the C compiler in a subprocess):

* generation, cold, one pass: sympy's cache and our differentiator's memo emptied, our code cache
  an empty folder (``$HARNESS_CODE_CACHE``), so numba's cache is cold too.  Ours: ``derive`` alone, then
  ``compile_model`` (derive again + common sub-expressions + printing + exec of the Python module);
  the numba backend adds the JIT of the RK4 loop (``harness.fast.dispatch.CompiledRunner``: module
  import + compile, the RHS inlined in the loop) or, for a single call, of ``rhs_nb`` alone.  Then
  ``compile_model`` of a new model object in this process and, in a second process, ``compile_model``
  and the RK4 loop: both hit the caches the cold pass filled (what a second run pays).  PyDy:
  ``KanesMethod.kanes_equations``, then ``generate_ode_function`` with ``lambdify`` and with
  ``cython`` (``linear_sys_solver='numpy'``; ``--pydy-form minimal``, the default: the n x n mass
  matrix with ``q' = u``; ``full``: the 2n x 2n one);
* one right-hand side at a random state, the fastest of 7 rounds that take every pipeline in turn
  (a change of the machine's load falls on all alike; the median is printed too): ours interpreted
  (``Problem.rhs``: ``q'``, ``q''`` and the checking-function rates ``Z_T'``, ``Z'``, law values
  computed inside), ours compiled per RHS
  inside the compiled RK4 loop (loop CPU time over its RHS count, 2 s with h = 1 ms: the baseline,
  1.0) and called once from Python (``rhs_nb``, through numba's dispatch); PyDy's ``rhs(x, t, r,
  p)`` (``q'``, ``u'``) with the specified masses given as a function of ``(x, t)``, as in an
  integration;
* agreement: ``q''`` of ours and PyDy's at random states (angles, rates uniform in [-1, 1]) at
  t = 0.3 s (relative 2-norm difference), ours interpreted against compiled (bit for bit expected),
  PyDy lambdify against cython, and a control: ours under the ``comoving`` law against PyDy (the
  rates ``m' v`` and ``I' w`` then enter differently: the check must see a difference).

    pip install -e .[bench]                   # pydy 0.9.4, cython (and a C compiler)
    python bench/bench_spatial.py             # the 12-body tree (about 10 min on 2 cores)
    python bench/bench_spatial.py --quick     # its first 4 bodies, 3 rounds: about 2 min
    python bench/bench_spatial.py --bodies 8 --no-cython --no-numba
"""
from __future__ import annotations

import argparse
import atexit
import os
import platform
import shutil
import statistics
import sys
import tempfile
import time
from dataclasses import dataclass

#: an empty code cache (cold generation, numba's cache cold too); the warm pass (a second process,
#: :func:`warm_pass`) is handed the same folder
_CACHE = os.environ.get("HARNESS_SPATIAL_BENCH_CACHE")
_TEMP = []  # folders this process made, removed at its exit (a 12-body tree leaves ~10 MB)
if not _CACHE:
    _CACHE = tempfile.mkdtemp(prefix="harness-spatial-bench-")
    _TEMP.append(_CACHE)
os.environ["HARNESS_CODE_CACHE"] = _CACHE
atexit.register(lambda: [shutil.rmtree(d, ignore_errors=True) for d in _TEMP])
sys.path.insert(0, os.path.dirname(os.path.dirname(os.path.abspath(__file__))))

import numpy as np  # noqa: E402
import sympy as sp  # noqa: E402

G = 9.81  # [m/s^2], the Model's default (harness.model.G_ACC)
T_EVAL = 0.3  # [s], time of the RHS evaluations (masses part-way down their laws)


def clock() -> float:
    """CPU seconds of this process and of its waited-for children (the C compiler of Cython)."""
    tm = os.times()
    return time.process_time() + tm.children_user + tm.children_system


# -- the model, once ---------------------------------------------------------------------------
@dataclass(frozen=True)
class Link:
    """One body and the joint to its parent.

    ``offset`` [m]: the joint's position in the parent's axes from the parent's joint (from the
    ground origin for a root); ``axes``: one axis (revolute) or two (universal: about ``axes[0]``
    fixed in the parent, then ``axes[1]`` fixed in the cross), any length; ``com`` [m]: the mass
    centre in the body's axes from its joint; ``mass`` [kg] at t = 0; ``inertia`` [kg m^2]: central,
    body axes, ``(Ixx, Iyy, Izz, Ixy, Iyz, Izx)``; ``k`` [N m/rad] and ``rest`` [rad]: the torsional
    spring of each joint coordinate; ``mu`` [kg/s]: mass loss rate (0: constant mass).
    """

    name: str
    parent: str | None
    offset: tuple
    axes: tuple
    com: tuple
    mass: float
    k: float
    mu: float = 0.0

    @property
    def coordinates(self) -> list[str]:
        return [f"q_{self.name}"] if len(self.axes) == 1 else [f"q_{self.name}{c}" for c in "ab"]

    @property
    def index(self) -> int:
        return int(self.name[1:])

    @property
    def inertia(self) -> tuple:
        """``m0 (0.03 + 0.001 i, 0.035 - 0.001 i, 0.03, 0.004 (-1)^i, 0.002, -0.003)`` for body
        ``b<i>``: diagonally dominant (positive definite), principal moments meeting the triangle
        inequality, every product of inertia non-zero."""
        i, m = self.index, self.mass
        return tuple(m * c for c in (0.03 + 0.001 * i, 0.035 - 0.001 * i, 0.03,
                                     0.004 * (-1) ** i, 0.002, -0.003))

    @property
    def rest(self) -> tuple:
        return tuple(0.05 * ((self.index + j) % 3 - 1) for j in range(len(self.axes)))


X, Y, Z = (1, 0, 0), (0, 1, 0), (0, 0, 1)

#: the 12-body tree, parents first (``--bodies N`` takes the first N, each a valid tree)
TREE = (
    Link("b1", None, (0.0, 0.0, 0.5), (Z,), (0.1, 0.0, 0.2), 8.0, 60.0),
    Link("b2", "b1", (0.2, 0.0, 0.4), (Y,), (0.3, 0.02, 0.0), 5.0, 50.0),
    Link("b3", "b2", (0.6, 0.0, 0.0), (X, Y), (0.25, 0.0, -0.03), 4.0, 40.0, mu=0.5),
    Link("b4", "b3", (0.5, 0.0, 0.0), ((1, 1, 0),), (0.2, 0.05, 0.0), 3.0, 30.0),
    Link("b5", "b4", (0.4, 0.0, 0.0), ((0, 1, 1),), (0.15, 0.0, 0.02), 2.0, 20.0),
    Link("b6", "b3", (0.3, 0.1, 0.0), (X,), (0.0, 0.2, 0.0), 1.5, 15.0),
    Link("b7", "b2", (0.3, -0.1, 0.05), ((1, 0, 1),), (0.0, -0.25, 0.0), 3.5, 35.0),
    Link("b8", "b7", (0.0, -0.5, 0.0), (Z, X), (0.02, -0.2, 0.0), 2.5, 25.0, mu=0.3),
    Link("b9", "b8", (0.0, -0.4, 0.0), (Y,), (0.0, -0.15, -0.05), 1.2, 12.0),
    Link("b10", "b1", (-0.2, 0.0, 0.3), ((1, 2, 3),), (-0.2, 0.0, 0.1), 4.5, 45.0),
    Link("b11", "b10", (-0.4, 0.0, 0.1), (Y, Z), (-0.2, 0.03, 0.0), 2.2, 22.0, mu=0.4),
    Link("b12", "b11", (-0.4, 0.0, 0.0), (X,), (-0.1, 0.0, -0.1), 1.0, 10.0),
)


def tree(n_bodies: int) -> tuple:
    if not 1 <= n_bodies <= len(TREE):
        raise SystemExit(f"--bodies must be 1..{len(TREE)}, got {n_bodies}")
    return TREE[:n_bodies]


def coordinate_names(links) -> list[str]:
    return [c for L in links for c in L.coordinates]


def inertia_matrix(L: Link) -> list:
    ixx, iyy, izz, ixy, iyz, izx = L.inertia
    return [[ixx, ixy, izx], [ixy, iyy, iyz], [izx, iyz, izz]]


# -- ours ---------------------------------------------------------------------------------------
def harness_model(links, mass_flow="paper"):
    """The tree as a :class:`harness.model.Model` (``mass_flow`` ``paper``; ``comoving`` is the
    control of the agreement check: a different law, which must disagree with PyDy's)."""
    from harness.laws import Linear
    from harness.model import Model
    from harness.spatial import GROUND, rot_axis

    m = Model("spatial-tree", g=G, mass_flow=mass_flow)
    frames = {}
    for L in links:
        qs = m.coordinates(L.coordinates)
        R = sp.eye(3)
        for axis, q in zip(L.axes, qs):
            R = R * rot_axis(axis, q)
        F = (GROUND if L.parent is None else frames[L.parent]).frame(R, L.offset)
        frames[L.name] = F
        I0 = sp.Matrix(inertia_matrix(L))
        if L.mu:
            mass = m.law(f"m_{L.name}", Linear(L.mass, -L.mu))
            inertia = I0 * (mass / L.mass)
        else:
            mass, inertia = L.mass, I0
        m.add_body(L.name, mass, F.point(L.com), inertia=inertia, rotation=F.R)
        for q, rest in zip(qs, L.rest):
            m.add_spring(f"k_{q.name}", q - rest, L.k)
    return m


def cold():
    """Empty sympy's cache and our differentiator's memo: the next derivation starts from nothing."""
    from harness import nielsen

    sp.core.cache.clear_cache()
    nielsen._D = nielsen.Differentiator()


def generate_ours(links):
    """``(problem, derive s, compile_model s, cache-hit s)``: a cold ``derive`` alone, a cold
    ``compile_model`` (which derives again), then ``compile_model`` of a new model object (a hit of
    the code cache the cold one filled)."""
    from harness import nielsen
    from harness.problem import compile_model

    cold()
    model = harness_model(links)
    t0 = clock()
    nielsen.derive(model)
    derive_s = clock() - t0
    cold()
    model = harness_model(links)
    t0 = clock()
    pr = compile_model(model)
    gen_s = clock() - t0
    assert not pr.cache_hit, "the code cache was not empty"
    t0 = clock()
    hit = compile_model(harness_model(links))
    hit_s = clock() - t0
    assert hit.cache_hit
    return pr, derive_s, gen_s, hit_s


def compiled_ours(pr, y0, t_span=2.0, h=1e-3):
    """``(loop jit s, loop, rhs_nb jit s, single call, rhs_nb)``: ``loop()`` runs the compiled RK4
    loop ``t_span`` [s] from ``y0`` with step ``h`` (the masses stay positive: the first reaches zero
    at 8 s) and returns its count of RHS evaluations; ``single()`` is one ``rhs_nb`` call from
    Python into a preallocated array (returns 1); ``rhs_nb(y)`` the RHS at ``y``, a new array."""
    from harness.fast import compiled, dispatch, skeleton
    from solvers import make_solver

    solver = make_solver("rk4")
    t0 = clock()
    runner = dispatch.CompiledRunner(pr, solver)  # module import + compile of its RK4 loop
    jit = clock() - t0

    def loop():
        res = skeleton.run_loop(pr, runner.loop, runner.kernel, runner.par, y0, h, t_span, False,
                                False, solver.kernel_failure)
        n_rhs = res.stats["n_rhs"]
        if n_rhs != 4 * round(t_span / h):
            raise RuntimeError(f"the RK4 loop stopped early ({res.stats})")
        return n_rhs

    loop()
    mod = compiled.load(pr)  # the model's kernels alone (rhs_nb compiled on its first call)
    out = np.empty(2 * pr.n + 2)
    J = np.zeros(max(len(pr.contact_names), 1))
    t0 = clock()
    mod.rhs_nb(T_EVAL, y0, T_EVAL, J, True, out)
    jit_rhs = clock() - t0

    def single():
        mod.rhs_nb(T_EVAL, y0, T_EVAL, J, True, out)
        return 1

    def rhs_nb(y):
        o = np.empty(2 * pr.n + 2)
        mod.rhs_nb(T_EVAL, y, T_EVAL, J, True, o)
        return o
    return jit, loop, jit_rhs, single, rhs_nb


def warm_pass(n_bodies):
    """In a second process on the filled code cache: ``(compile_model s, numba load s)`` (a code-cache
    hit, numba's machine code of the RK4 loop loaded from its cache), printed as one line."""
    import json
    import subprocess

    env = dict(os.environ, HARNESS_SPATIAL_BENCH_CACHE=_CACHE)
    t0 = time.perf_counter()
    out = subprocess.run([sys.executable, os.path.abspath(__file__), "--bodies", str(n_bodies),
                          "--warm-child"], env=env, capture_output=True, text=True, check=True).stdout
    wall = time.perf_counter() - t0
    return {**json.loads(out.strip().splitlines()[-1]), "process_wall": wall}


def _warm_child(links):
    import json

    from harness.fast import dispatch
    from harness.problem import compile_model
    from solvers import make_solver

    t0 = clock()
    pr = compile_model(harness_model(links))
    gen = clock() - t0
    if not pr.cache_hit:  # not the parent's cache entry: a JIT here would measure nothing useful
        print(json.dumps({"hit": False, "gen": gen}))
        return
    t0 = clock()
    runner = dispatch.CompiledRunner(pr, make_solver("rk4"))
    load = clock() - t0
    print(json.dumps({"hit": pr.cache_hit, "gen": gen, "numba": load, "jit_s": runner.jit_s}))


# -- PyDy ---------------------------------------------------------------------------------------
def pydy_model(links):
    """The same tree with ``sympy.physics.mechanics.KanesMethod``; returns ``(KanesMethod, kanes s,
    q, u, specifieds, (mass rate symbols))``: ``kanes_equations`` is timed here."""
    import sympy.physics.mechanics as me

    t = me.dynamicsymbols._t
    N = me.ReferenceFrame("N")
    O = me.Point("O")
    O.set_vel(N, 0)
    g = sp.Symbol("g")
    frames = {None: (N, O)}
    q_all, u_all, bodies, loads, masses = [], [], [], [], []
    for L in links:
        Fp, Pp = frames[L.parent]
        qs = me.dynamicsymbols(" ".join(L.coordinates))
        qs = qs if isinstance(qs, (list, tuple)) else [qs]
        us = me.dynamicsymbols(" ".join(f"u_{c[2:]}" for c in L.coordinates))
        us = us if isinstance(us, (list, tuple)) else [us]
        J = Pp.locatenew(f"J_{L.name}", sum((c * v for c, v in zip(L.offset, (Fp.x, Fp.y, Fp.z))),
                                            sp.S.Zero * Fp.x))
        J.v2pt_theory(Pp, N, Fp)
        F = Fp
        for i, (axis, q) in enumerate(zip(L.axes, qs)):
            n = [sp.nsimplify(c) for c in axis]
            norm = sp.sqrt(sum(c ** 2 for c in n))
            a = (n[0] * F.x + n[1] * F.y + n[2] * F.z) / norm
            Fi = F.orientnew(f"F_{L.name}{'ab'[i] if len(L.axes) > 1 else ''}", "Axis", [q, a])
            rest = L.rest[i]
            loads += me.TorqueActuator(-L.k * (q - rest), a, Fi, F).to_loads()
            F = Fi
        C = J.locatenew(f"C_{L.name}", sum((c * v for c, v in zip(L.com, (F.x, F.y, F.z))),
                                           sp.S.Zero * F.x))
        C.v2pt_theory(J, N, F)
        if L.mu:
            m = me.dynamicsymbols(f"m_{L.name}")
            masses.append((L, m))
            scale = m / L.mass
        else:
            m, scale = L.mass, 1
        ixx, iyy, izz, ixy, iyz, izx = L.inertia
        I = me.inertia(F, ixx, iyy, izz, ixy, iyz, izx) * scale
        bodies.append(me.RigidBody(L.name, C, F, m, (I, C)))
        loads.append((C, -m * g * N.z))
        frames[L.name] = (F, J)
        q_all += qs
        u_all += us
    kd = [q.diff(t) - u for q, u in zip(q_all, u_all)]
    t0 = clock()
    km = me.KanesMethod(N, q_ind=q_all, u_ind=u_all, kd_eqs=kd)
    km.kanes_equations(bodies, loads)
    kane_s = clock() - t0
    rates = [(L, me.dynamicsymbols(f"mdot_{L.name}")) for L, _ in masses]
    return km, kane_s, q_all, u_all, masses, rates, g


def pydy_rhs(km, q, u, masses, rates, g, generator, form="minimal"):
    """``(F(x, t) -> [q', u'], generation s)`` from ``generate_ode_function`` (the mass rates
    ``dm/dt`` written as specified symbols of their own; argument types declared, which PyDy's
    documentation recommends for speed).  ``form``: ``minimal`` (PyDy's form [3]: the n x n mass
    matrix ``km.mass_matrix``, ``km.forcing`` and ``q' = u``) or ``full`` (form [2]: the 2n x 2n
    ``mass_matrix_full`` and ``forcing_full``, as ``pydy.system.System`` passes them)."""
    import sympy.physics.mechanics as me
    from pydy.codegen.ode_function_generators import generate_ode_function

    t = me.dynamicsymbols._t
    rep = {m.diff(t): md for (_, m), (_, md) in zip(masses, rates)}
    if form == "full":
        MM, FF, extra = km.mass_matrix_full, km.forcing_full, {}
    else:
        MM, FF = km.mass_matrix, km.forcing
        extra = {"coordinate_derivatives": sp.Matrix(u)}  # the kinematic equations q' = u
    MM, FF = MM.xreplace(rep), FF.xreplace(rep)
    specs = [m for _, m in masses] + [md for _, md in rates]
    kw = dict(constants_arg_type="array")
    if specs:
        kw.update(specifieds=specs, specifieds_arg_type="function")
    cwd = os.getcwd()
    tmp = tempfile.mkdtemp(prefix="pydy-spatial-")
    _TEMP.append(tmp)
    os.chdir(tmp)  # the cython generator writes its files into the working directory
    try:
        t0 = clock()
        rhs = generate_ode_function(FF, q, u, [g], mass_matrix=MM, generator=generator, **kw, **extra)
        gen_s = clock() - t0
    finally:
        os.chdir(cwd)
    p = np.array([G])
    laws = [(L.mass, L.mu) for L, _ in masses]

    def spec(x, tt):
        return np.array([m0 - mu * tt for m0, mu in laws] + [-mu for _, mu in laws])

    if specs:
        return (lambda x, tt: rhs(x, tt, spec, p)), gen_s
    return (lambda x, tt: rhs(x, tt, p)), gen_s


# -- timing -------------------------------------------------------------------------------------
ROUNDS = 7


def interleaved(timers: dict, rounds: int, budget_s: float = 0.15) -> dict:
    """``label -> (min, median)`` microseconds per RHS of each timer, measured in ``rounds`` rounds
    that take every timer in turn (each about ``budget_s`` a round), so that a change of the
    machine's load falls on all of them alike.  A timer is a function that evaluates the RHS and
    returns how many times it did (1 for a single call, 4N for an RK4 loop of N steps)."""
    number = {}
    for label, fn in timers.items():
        t0 = clock()
        fn()
        one = max(clock() - t0, 1e-7)
        number[label] = max(1, min(200000, int(budget_s / one)))
    samples = {label: [] for label in timers}
    for _ in range(rounds):
        for label, fn in timers.items():
            t0 = clock()
            k = 0
            for _ in range(number[label]):
                k += fn()
            samples[label].append((clock() - t0) / k * 1e6)
    return {label: (min(v), statistics.median(v)) for label, v in samples.items()}


def random_states(n, count, seed=1):
    """``count`` states ``(q, q')`` with angles and rates uniform in [-1, 1] (rad, rad/s)."""
    rng = np.random.default_rng(seed)
    return [(rng.uniform(-1, 1, n), rng.uniform(-1, 1, n)) for _ in range(count)]


def rel(a, b) -> float:
    return float(np.linalg.norm(np.asarray(a) - np.asarray(b)) / np.linalg.norm(b))


def machine() -> str:
    cpu = platform.processor() or ""
    try:
        with open("/proc/cpuinfo") as fh:
            cpu = next((ln.split(":", 1)[1].strip() for ln in fh if ln.startswith("model name")), cpu)
    except OSError:
        pass
    import numba

    versions = [f"Python {platform.python_version()}", f"sympy {sp.__version__}",
                f"numpy {np.__version__}", f"numba {numba.__version__}"]
    for mod in ("pydy", "Cython"):
        try:
            versions.append(f"{mod.lower()} {__import__(mod).__version__}")
        except ImportError:
            pass
    load = f", load average {os.getloadavg()[0]:.1f}" if hasattr(os, "getloadavg") else ""
    return f"{cpu}, {os.cpu_count()} cores{load}; " + ", ".join(versions)


def main(argv=None):
    global ROUNDS
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--bodies", type=int, default=len(TREE),
                    help="the first N bodies of the tree (1..12)")
    ap.add_argument("--quick", action="store_true", help="the first 4 bodies (5 coordinates), 3 rounds")
    ap.add_argument("--no-numba", action="store_true", help="skip our compiled backend")
    ap.add_argument("--no-pydy", action="store_true", help="skip PyDy")
    ap.add_argument("--no-cython", action="store_true", help="skip PyDy's Cython generator")
    ap.add_argument("--pydy-form", choices=("minimal", "full"), default="minimal",
                    help="PyDy's equations: n x n mass matrix and q' = u (minimal) or 2n x 2n (full)")
    ap.add_argument("--states", type=int, default=5, help="random states of the agreement check")
    ap.add_argument("--warm-child", action="store_true", help=argparse.SUPPRESS)
    args = ap.parse_args(argv)
    if args.warm_child:
        return _warm_child(tree(args.bodies))
    if args.quick:
        args.bodies, ROUNDS = min(args.bodies, 4), 3
    links = tree(args.bodies)
    n = len(coordinate_names(links))
    print(f"spatial tree: {len(links)} bodies, {n} coordinates "
          f"({sum(len(L.axes) == 2 for L in links)} universal joints), "
          f"{sum(bool(L.mu) for L in links)} bodies of varying mass (paper law)")
    print(f"machine: {machine()}")
    print(f"code cache: {_CACHE} (empty at start: cold generation, numba compiles)", flush=True)

    rows = {}  # label -> dict(gen=generation s, ...); the RHS times are added after all are built
    timers = {}
    pr, derive_s, gen_s, hit_s = generate_ours(links)
    print(f"  ours: derive {derive_s:.2f} s, compile_model {gen_s:.2f} s, cache hit {hit_s:.3f} s",
          file=sys.stderr, flush=True)
    states = random_states(n, max(1, args.states))
    ys = [np.concatenate([q, v, [0.0, 0.0]]) for q, v in states]
    yl = ys[0].tolist()
    rows["ours, python"] = dict(gen=gen_s)
    timers["ours, python"] = lambda: (pr.rhs(T_EVAL, yl), 1)[1]
    acc_ours = [pr.rhs(T_EVAL, y.tolist())[n:2 * n] for y in ys]

    base = "ours, python"
    if not args.no_numba:
        jit, loop, jit_rhs, single, rhs_nb = compiled_ours(pr, ys[0])
        rows["ours, numba (in RK4 loop)"] = dict(gen=gen_s + jit, jit=jit)
        rows["ours, numba (rhs_nb from Python)"] = dict(gen=gen_s + jit_rhs, jit=jit_rhs)
        timers["ours, numba (in RK4 loop)"] = loop
        timers["ours, numba (rhs_nb from Python)"] = single
        acc_nb = [rhs_nb(y)[n:2 * n] for y in ys]
        d_nb = max(float(np.max(np.abs(a - b))) for a, b in zip(acc_nb, acc_ours))
        base = "ours, numba (in RK4 loop)"
        print(f"  ours numba: JIT loop {jit:.1f} s, rhs_nb {jit_rhs:.1f} s", file=sys.stderr, flush=True)
        warm = warm_pass(len(links))  # at once: an edit of the generator's source would miss the cache
        print(f"  ours, second process: {warm}", file=sys.stderr, flush=True)

    agree = {}
    pydy_info = None
    acc_p = {}
    if not args.no_pydy:
        try:
            import pydy  # noqa: F401
        except ImportError:
            print("(pydy not installed: pip install -e .[bench]; PyDy rows left out)")
            args.no_pydy = True
    if not args.no_pydy:
        cold()
        km, kane_s, q, u, masses, rates, g = pydy_model(links)
        print(f"  PyDy: kanes_equations {kane_s:.2f} s", file=sys.stderr, flush=True)
        gens = ["lambdify"] + ([] if args.no_cython else ["cython"])
        pydy_info = dict(kane=kane_s)
        for gen in gens:
            F, cg = pydy_rhs(km, q, u, masses, rates, g, gen, args.pydy_form)
            print(f"  PyDy {gen}: generate_ode_function {cg:.2f} s", file=sys.stderr, flush=True)
            xs = [np.concatenate([qq, vv]) for qq, vv in states]
            rows[f"PyDy, {gen}"] = dict(gen=kane_s + cg, codegen=cg)
            timers[f"PyDy, {gen}"] = (lambda F, x0: lambda: (F(x0, T_EVAL), 1)[1])(F, xs[0])
            acc_p[gen] = [np.array(F(x, T_EVAL), float)[n:2 * n].copy() for x in xs]
        for gen, accs in acc_p.items():
            agree[f"ours vs PyDy {gen}"] = max(rel(a, b) for a, b in zip(acc_ours, accs))
        if "cython" in acc_p:
            agree["PyDy lambdify vs cython"] = max(rel(a, b)
                                                   for a, b in zip(acc_p["lambdify"], acc_p["cython"]))

    control = None
    if not args.no_pydy and any(L.mu for L in links):
        # the check's control: our equations under the other mass-flow law must disagree with PyDy's
        from harness.problem import compile_model

        pr_c = compile_model(harness_model(links, mass_flow="comoving"))
        acc_c = [pr_c.rhs(T_EVAL, y.tolist())[n:2 * n] for y in ys]
        control = max(rel(a, b) for a, b in zip(acc_c, acc_p["lambdify"]))

    print(f"  timing one RHS: {ROUNDS} interleaved rounds", file=sys.stderr, flush=True)
    for label, (lo, med) in interleaved(timers, ROUNDS).items():
        rows[label].update(us=lo, med=med)
    b = rows[base]["us"]
    bg = rows["ours, python"]["gen"]
    print()
    print(f"one RHS at t = {T_EVAL} s: the fastest of {ROUNDS} interleaved rounds (median in brackets); "
          f"generation cold (sympy cache cleared, empty code cache, numba cache cold), one pass; CPU s "
          f"of the process and its children; x = ratio to '{base}' (RHS) and to 'ours, python' "
          f"(generation)")
    print()
    print("| pipeline | generation s | gen x | us / RHS | RHS x |")
    print("|---|---|---|---|---|")
    for label, r in rows.items():
        print(f"| {label} | {r['gen']:.2f} | {r['gen'] / bg:.2f} | {r['us']:.2f} ({r['med']:.2f}) "
              f"| {r['us'] / b:.1f} |")
    print()
    print(f"ours: derive {derive_s:.2f} s (alone, cold) of compile_model {gen_s:.2f} s; compile_model "
          f"of the same model again (a code-cache hit) {hit_s:.3f} s")
    if not args.no_numba:
        print(f"ours numba: JIT of the RK4 loop {rows[base]['jit']:.1f} s, of rhs_nb alone "
              f"{jit_rhs:.1f} s "
              f"(numba cache cold); max |q''_numba - q''_python| = {d_nb:.1e} over the states")
        if warm["hit"]:
            print(f"second process on the filled caches: compile_model {warm['gen']:.3f} s (a hit), "
                  f"RK4 loop "
                  f"loaded from numba's cache {warm['numba']:.2f} s; the whole process "
                  f"{warm['process_wall']:.1f} s wall (imports included)")
        else:
            print("second process: the code cache missed (the generator's source files changed in "
                  "between)")
    if pydy_info:
        parts = [f"kanes_equations {pydy_info['kane']:.2f} s"]
        parts += [f"generate_ode_function({k.split(', ')[1]}) {r['codegen']:.2f} s"
                  for k, r in rows.items() if k.startswith("PyDy")]
        print("PyDy: " + ", ".join(parts))
    for k, v in agree.items():
        print(f"agreement, q'' at {len(states)} random states (max relative 2-norm difference): "
              f"{k}: {v:.1e}")
    if control is not None:
        print(f"control: ours with mass_flow='comoving' vs PyDy lambdify: {control:.1e} (a different "
              f"law; "
              f"the check must see it)")
    if hasattr(os, "getloadavg"):
        la = os.getloadavg()
        print(f"load average at the end: {la[0]:.1f} (1 min), {la[1]:.1f} (5 min)")


if __name__ == "__main__":
    main()
