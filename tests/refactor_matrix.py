"""The run matrix that guards refactors of the time-stepping code (issue 15), and its fingerprints.

Each entry is one ``run(...)`` on one backend: the fixed-step solvers (RK4 compensated and plain, the
generalized-alpha family) on the pendulum, the kinked oscillator with its breakpoint on and off the
step grid (plain and breakpoint-aware), the crane, the bouncing ball (contacts, a stop), the bouncer
of ``tests/test_fast.py`` (breakpoints, contacts, gated elements, a stop), a diverging run, a Newton
failure, a singular mass matrix, excavator example B and its lift-off variants; ``land_on_events`` and
the adaptive solvers (DOP853, Radau, rk4-energy) as well.

A fingerprint is the sha256 of the bytes of ``t, q, qd, C, step_t, step_y`` plus the status, message,
counts, events and a few values: two runs with equal fingerprints are bit-identical.

    python tests/refactor_matrix.py record tests/data/refactor_matrix.json   # (the code under test)
    python tests/refactor_matrix.py compare tests/data/refactor_matrix.json [--slow]
"""
from __future__ import annotations

import hashlib
import json
import os
import platform
import sys

import numpy as np

HERE = os.path.dirname(os.path.abspath(__file__))
for _p in (HERE, os.path.dirname(HERE)):
    if _p not in sys.path:
        sys.path.insert(0, _p)

FIXED = ["rk4", "rk4:summation=plain", "newmark-avg", "hht:alpha=-0.1", "genalpha:rho_inf=0.6"]
KINK_ON = {"law": "kinked", "mu2": 0.2, "t_kink": 5.0}
KINK_OFF = {"law": "kinked", "mu2": 0.2, "t_kink": 5.0037}
EXC_B = {"example": "B"}
LIFT8 = {"example": "B", "boom_scale": 8, "shear": "f"}
LIFT4 = {"example": "B", "boom_scale": 4.0, "shear": "f"}


def _case(name):
    if name == "ball":
        from testmodels import BouncingBall

        return BouncingBall()
    if name == "bouncer":
        from test_fast import Bouncer

        return Bouncer()
    if name == "singular":
        from testmodels import SingularMass

        return SingularMass()
    return name


def runs() -> list[dict]:
    """The matrix: dicts of ``id, case, solver, kw (run's keywords), backends, slow``.

    ``slow`` marks the entries whose numba module takes long to compile cold (crane, excavator,
    the generalized-alpha modules of the larger models)."""
    out = []

    def add(case, solver, backends=("python", "numba"), slow_numba=False, **kw):
        for be in backends:
            key = f"{case}|{solver}|{json.dumps(kw, sort_keys=True)}|{be}"
            out.append(dict(id=key, case=case, solver=solver, kw=kw, backend=be,
                            slow=bool(slow_numba and be == "numba")))

    for s in FIXED:
        add("pendulum", s, h=0.01, t_end=2.0)
    for par in (KINK_ON, KINK_OFF):
        for s in ("rk4", "hht:alpha=-0.1"):
            for aware in (False, True):
                add("oscillator", s, h=0.01, t_end=6.0, params=par, breakpoint_aware=aware)
    add("crane", "rk4", h=0.005, t_end=2.0, slow_numba=True)
    add("crane", "rk4", h=0.005, t_end=2.0, breakpoint_aware=True, slow_numba=True)
    add("crane", "hht:alpha=-0.1", h=0.005, t_end=1.0, slow_numba=True)
    for s in FIXED:
        add("ball", s, h=1e-3, t_end=1.0)
    for s in ("rk4", "hht:alpha=-0.1"):
        add("ball", s, h=1e-3, t_end=1.0, params={"v0": 3.0})  # escapes: a stop
    for s, aware in (("rk4", False), ("rk4", True), ("hht:alpha=-0.1", False),
                     ("hht:alpha=-0.1", True), ("genalpha:rho_inf=0.6", False)):
        add("bouncer", s, breakpoint_aware=aware)
    # diverging (RK4 unstable for w h > 2.83; linear-acceleration Newmark for w h > 3.46)
    add("oscillator", "rk4", h=0.5, t_end=400.0, params={"mu": 0.0})
    add("oscillator", "newmark-linear", h=0.5, t_end=400.0, params={"mu": 0.0})
    # Newton failure
    add("pendulum", "genalpha:tol=1e-300:max_iter=2", h=0.01, t_end=1.0)
    add("ball", "newmark-avg:max_iter=1", h=1e-3, t_end=1.0)
    # singular mass matrix at t = 0
    add("singular", "rk4")
    add("singular", "newmark-avg")
    # excavator B and its lift-off variants (RK4 only: their generalized-alpha module is large)
    add("excavator", "rk4", h=0.005, t_end=2.0, params=EXC_B, slow_numba=True)
    add("excavator", "rk4", h=0.005, t_end=2.0, params=EXC_B, breakpoint_aware=True, slow_numba=True)
    add("excavator", "rk4", h=0.005, t_end=1.5, params=LIFT8, slow_numba=True)
    add("excavator", "rk4", h=0.005, t_end=1.5, params=LIFT4, breakpoint_aware=True, slow_numba=True)
    # land_on_events (interpreted driver only)
    for c, s in (("ball", "rk4"), ("ball", "hht:alpha=-0.1"), ("bouncer", "rk4"),
                 ("bouncer", "hht:alpha=-0.1")):
        add(c, s, backends=("python",), land_on_events=True)
    add("crane", "rk4", backends=("python",), h=0.005, t_end=2.0, land_on_events=True)
    # adaptive solvers (numba: the compiled right-hand side inside solve_ivp)
    add("bouncer", "DOP853:rtol=1e-8:atol=1e-10", t_end=0.5)
    add("ball", "DOP853:rtol=1e-8:atol=1e-10")
    add("pendulum", "Radau:rtol=1e-8:atol=1e-10", t_end=2.0)
    add("pendulum", "rk4-energy:eps=1e-8", t_end=2.0)
    add("ball", "rk4-energy:eps=1e-6")
    add("oscillator", "rk4-energy:eps=1e-7", t_end=6.0, params=KINK_OFF)
    add("crane", "RK45:rtol=1e-6:atol=1e-8", t_end=1.0, slow_numba=True)
    return out


def _hash(arrays) -> str:
    h = hashlib.sha256()
    for a in arrays:
        a = np.ascontiguousarray(np.asarray(a, dtype=float))
        h.update(str(a.shape).encode())
        h.update(a.tobytes())
    return h.hexdigest()


def fingerprint(r) -> dict:
    """What must not change: hashes of the arrays' bytes, status, message, counts, events, values."""
    st = r.stats
    counts = {k: st[k] for k in ("n_steps", "n_rejected", "n_rhs", "n_jac", "newton_iterations",
                                 "newton_steps", "n_halvings") if k in st}
    ev = [(repr(float(e["t"])), e["contact"], e["kind"], bool(e["located"])) for e in r.events]
    return {"arrays": _hash([r.t, r.q, r.qd, r.C]), "steps": _hash([r.step_t, r.step_y]),
            "status": r.status, "message": r.message, "counts": counts,
            "events": hashlib.sha256(repr(ev).encode()).hexdigest(), "n_events": len(ev),
            "n_out": int(len(r.t)), "t_stop": float(r.t_stop),
            "q_end": [float(x) for x in np.asarray(r.step_y)[-1]],
            "delta_E": float(r.delta_E), "backend": st["backend"]}


def execute(entry):
    from harness.simulate import run

    return run(_case(entry["case"]), entry["solver"], backend=entry["backend"], **entry["kw"])


def environment() -> dict:
    import numba
    import scipy

    return {"python": platform.python_version(), "machine": platform.machine(),
            "numpy": np.__version__, "scipy": scipy.__version__, "numba": numba.__version__}


def record(path):
    data = {"environment": environment(), "runs": {}}
    for e in runs():
        data["runs"][e["id"]] = fingerprint(execute(e))
        print(e["id"], data["runs"][e["id"]]["status"], flush=True)
    with open(path, "w", encoding="utf-8") as fh:
        json.dump(data, fh, indent=1, sort_keys=True)


def differences(expected: dict, got: dict, exact: bool) -> list[str]:
    """What differs between two fingerprints; ``exact=False`` (another platform) compares the
    status, counts, events and values to 1e-9 relative instead of the hashes."""
    bad = []
    keys = (["arrays", "steps", "events"] if exact else []) + ["status", "message", "counts",
                                                               "n_events", "n_out", "backend"]
    for k in keys:
        if expected[k] != got[k]:
            bad.append(f"{k}: {expected[k]!r} != {got[k]!r}")
    for k in ("t_stop", "delta_E"):
        a, b = expected[k], got[k]
        if not (a == b or (not exact and abs(a - b) <= 1e-9 * max(1.0, abs(a)))):
            bad.append(f"{k}: {a!r} != {b!r}")
    a, b = np.array(expected["q_end"]), np.array(got["q_end"])
    if a.shape != b.shape or not (np.array_equal(a, b) if exact else
                                  np.allclose(a, b, rtol=1e-9, atol=1e-12)):
        bad.append(f"q_end: {expected['q_end']} != {got['q_end']}")
    return bad


def main(argv):
    if len(argv) >= 2 and argv[0] == "record":
        record(argv[1])
        return 0
    if len(argv) >= 2 and argv[0] == "compare":
        with open(argv[1], encoding="utf-8") as fh:
            data = json.load(fh)
        exact = data["environment"] == environment()
        n_bad = 0
        for e in runs():
            if e["slow"] and "--slow" not in argv:
                continue
            bad = differences(data["runs"][e["id"]], fingerprint(execute(e)), exact)
            n_bad += bool(bad)
            print(("DIFF " if bad else "same ") + e["id"], *bad, sep="\n    " if bad else "", flush=True)
        print(f"{n_bad} runs differ")
        return 1 if n_bad else 0
    print(__doc__)
    return 2


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
