"""The run matrix that guards refactors of the time-stepping code (issue 15), and its fingerprints.

Each entry is one ``run(...)`` on one backend: the fixed-step solvers (RK4 compensated and plain, the
generalized-alpha family) on the pendulum, the kinked oscillator with its breakpoint on and off the
step grid (plain and breakpoint-aware), the crane, the bouncing ball (contacts, a stop), the bouncer
of ``tests/test_fast.py`` (breakpoints, contacts, gated elements, a stop), a diverging run, a Newton
failure, a singular mass matrix, excavator example B and its lift-off variants; ``land_on_events`` and
the adaptive solvers (DOP853, Radau, rk4-energy) as well.

A fingerprint is the sha256 of the bytes of ``t, q, qd, C, step_t, step_y`` plus the status, message,
counts, events and a few values: two runs with equal fingerprints are bit-identical.

Bit identity is a property of one machine: OpenBLAS picks its kernel per CPU and the kernels round
differently, so the record (made on one machine) is compared with the tolerances of each run's
:class:`Tolerance`, from its conditioning.  The hashes are compared only where bit identity is a
property of our code: a refactor's before and after on one machine (``record`` before the change,
``compare --exact`` after it, same machine), and the compiled backend against the interpreted one
in the same process (``tests/test_refactor_matrix.py``).

    python tests/refactor_matrix.py record tests/data/refactor_matrix.json   # (the code under test)
    python tests/refactor_matrix.py compare tests/data/refactor_matrix.json [--slow] [--exact]
"""
from __future__ import annotations

import hashlib
import json
import os
import platform
import re
import sys
from dataclasses import dataclass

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


@dataclass(frozen=True)
class Tolerance:
    """How far a run may move at round-off (another BLAS kernel, CPU or library build) and still be
    the same run.  Measured on one machine with ``OPENBLAS_CORETYPE`` unset, ``Prescott``,
    ``Haswell`` and ``SkylakeX`` against the record (``spread`` below prints it); each bound is set
    well above what was seen, and far below what a change of the equations or a solver moves.

    q_rtol: final state, relative to ``max(|q|, 1)`` per component (SI units).
    delta_E_rtol: ``delta_E``, relative, on top of the absolute round-off floor ``DELTA_E_FLOOR``.
    t_event: times of located switches and of the stop [s]; switches recorded at step points and
        the step grid itself are exact.
    count_rtol: solver counts (steps, RHS evaluations, Newton iterations), relative, with at least
        ``count_rtol > 0`` allowing one; 0 is exact.
    event_margin: how many switches may appear or vanish.
    """
    name: str
    q_rtol: float
    delta_E_rtol: float
    t_event: float = 1e-9
    count_rtol: float = 0.0
    event_margin: int = 0
    compare_q: bool = True


#: delta_E's own round-off: C is a sum of energies of size E, each rounded at every step
DELTA_E_FLOOR = 1e-13
#: fixed steps, explicit stages: seen 4e-19 in q at the end (the crane), delta_E unmoved
FIXED_STEP = Tolerance("fixed step", q_rtol=1e-12, delta_E_rtol=1e-9)
#: implicit stages solved by Newton to its tolerance: round-off moves the last iterate (seen 4e-15
#: in q and 3e-9 in delta_E on the crane, hht, 200 steps); a residual near the tolerance may take
#: one iteration more
NEWTON = Tolerance("Newton iterations", q_rtol=1e-10, delta_E_rtol=1e-6, count_rtol=0.01)
#: error-controlled steps: round-off in the error estimate moves the step sizes (seen 2e-13 in q on
#: the ball, DOP853; delta_E 3e-7 there, and 4e-4 relative where it is at the floor); an
#: accept/reject decision at the threshold may flip
ADAPTIVE = Tolerance("adaptive steps", q_rtol=1e-9, delta_E_rtol=1e-5, count_rtol=0.01)
#: C sampled on a located switch, where a gated element is on or off by the sign of a gap at
#: round-off: delta_E itself moves (seen 0.6 % on the bouncer, DOP853), the state does not (1e-14)
GRAZING = Tolerance("C on a switch", q_rtol=1e-9, delta_E_rtol=0.05, count_rtol=0.01,
                    event_margin=2)
#: runs that overflow on purpose: the status, the message's text and the step of the overflow
DIVERGING = Tolerance("diverging", q_rtol=np.inf, delta_E_rtol=np.inf, t_event=0.0,
                      compare_q=False)


def tolerance(entry: dict) -> Tolerance:
    """The :class:`Tolerance` of a matrix entry: declared (``cond``) or by its solver's family."""
    cond = entry.get("cond")
    if cond is not None:
        return {"grazing": GRAZING, "diverging": DIVERGING}[cond]
    name = entry["solver"].split(":", 1)[0]
    if name == "rk4":
        return FIXED_STEP
    if name.startswith(("newmark", "hht", "genalpha")):
        return NEWTON
    return ADAPTIVE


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

    def add(case, solver, backends=("python", "numba"), slow_numba=False, cond=None, **kw):
        for be in backends:
            key = f"{case}|{solver}|{json.dumps(kw, sort_keys=True)}|{be}"
            out.append(dict(id=key, case=case, solver=solver, kw=kw, backend=be, cond=cond,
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
    add("oscillator", "rk4", h=0.5, t_end=400.0, params={"mu": 0.0}, cond="diverging")
    add("oscillator", "newmark-linear", h=0.5, t_end=400.0, params={"mu": 0.0}, cond="diverging")
    # Newton failure
    add("pendulum", "genalpha:tol=1e-300:max_iter=2", h=0.01, t_end=1.0)
    add("ball", "newmark-avg:max_iter=1", h=1e-3, t_end=1.0)
    # (a singular mass matrix at t = 0 is refused before the run: tests/test_spatial_model.py)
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
    add("bouncer", "DOP853:rtol=1e-8:atol=1e-10", t_end=0.5, cond="grazing")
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
            "event_list": [[float(t), c, k, loc] for t, c, k, loc in ev],
            "n_out": int(len(r.t)), "t_stop": float(r.t_stop),
            "q_end": [float(x) for x in np.asarray(r.step_y)[-1]],
            "delta_E": float(r.delta_E), "backend": st["backend"]}


def execute(entry):
    from harness.simulate import run

    return run(_case(entry["case"]), entry["solver"], backend=entry["backend"], **entry["kw"])


def environment() -> dict:
    import numba
    import scipy

    cpu = ""
    if os.path.exists("/proc/cpuinfo"):
        with open("/proc/cpuinfo", encoding="utf-8", errors="replace") as fh:
            cpu = next((ln.split(":", 1)[1].strip() for ln in fh if ln.startswith("model name")), "")
    return {"python": platform.python_version(), "machine": platform.machine(),
            "numpy": np.__version__, "scipy": scipy.__version__, "numba": numba.__version__,
            "cpu": cpu or platform.processor(),
            "OPENBLAS_CORETYPE": os.environ.get("OPENBLAS_CORETYPE", "")}


def record(path):
    data = {"environment": environment(), "runs": {}}
    for e in runs():
        data["runs"][e["id"]] = fingerprint(execute(e))
        print(e["id"], data["runs"][e["id"]]["status"], flush=True)
    with open(path, "w", encoding="utf-8") as fh:
        json.dump(data, fh, indent=1, sort_keys=True)


_NUM = re.compile(r"[-+]?(?:\d+\.?\d*|\.\d+)(?:[eE][-+]?\d+)?")


def _close(a: float, b: float, rtol: float, atol: float = 0.0) -> bool:
    if a == b or (np.isnan(a) and np.isnan(b)):
        return True
    return bool(abs(a - b) <= rtol * max(abs(a), abs(b)) + atol)


def _counts_differ(a: dict, b: dict, rtol: float) -> bool:
    if sorted(a) != sorted(b):
        return True
    return any(abs(a[k] - b[k]) > (max(1, rtol * a[k]) if rtol else 0) for k in a)


def _events_differ(a: list, b: list, tol: Tolerance) -> str:
    if abs(len(a) - len(b)) > tol.event_margin:
        return f"{len(a)} switches recorded, {len(b)} now (margin {tol.event_margin})"
    if len(a) != len(b):
        return ""                     # within the margin: the lists cannot be paired
    for x, y in zip(a, b):
        if x[1:] != y[1:]:
            return f"switch {x} != {y}"
        if not _close(x[0], y[0], 0.0, tol.t_event if x[3] else 0.0):
            return f"switch time {x[0]!r} != {y[0]!r} (tolerance {tol.t_event if x[3] else 0} s)"
    return ""


def differences(expected: dict, got: dict, exact: bool, tol: Tolerance = FIXED_STEP) -> list[str]:
    """What differs between two fingerprints.  ``exact``: bit for bit (the hashes; only between runs
    on one machine).  Otherwise the run's :class:`Tolerance`: the status, the message's text, the
    output and step counts to its margins, the final state, ``delta_E`` and the switch times to its
    tolerances (numbers in the message as printed, 6 digits, to at least 1e-5 relative)."""
    bad = []
    keys = ["status", "n_out", "backend"] + (["arrays", "steps", "events", "message", "counts",
                                              "n_events"] if exact else [])
    for k in keys:
        if expected[k] != got[k]:
            bad.append(f"{k}: {expected[k]!r} != {got[k]!r}")
    if exact:
        a, b = np.array(expected["q_end"]), np.array(got["q_end"])
        if not (a.shape == b.shape and np.array_equal(a, b, equal_nan=True)):
            bad.append(f"q_end: {expected['q_end']} != {got['q_end']}")
        for k in ("t_stop", "delta_E"):
            if not _close(expected[k], got[k], 0.0):
                bad.append(f"{k}: {expected[k]!r} != {got[k]!r}")
        return bad
    ma, mb = expected["message"], got["message"]
    na, nb = [float(x) for x in _NUM.findall(ma)], [float(x) for x in _NUM.findall(mb)]
    rm = max(tol.q_rtol, 1e-5)
    if _NUM.sub("#", ma) != _NUM.sub("#", mb) or len(na) != len(nb) or not all(
            _close(x, y, rm, 1e-300) or tol is DIVERGING for x, y in zip(na, nb)):
        bad.append(f"message: {ma!r} != {mb!r}")
    if _counts_differ(expected["counts"], got["counts"], tol.count_rtol):
        bad.append(f"counts: {expected['counts']} != {got['counts']} (margin {tol.count_rtol:.0%})")
    why = _events_differ(expected["event_list"], got["event_list"], tol)
    if why:
        bad.append(f"events: {why}")
    if not _close(expected["t_stop"], got["t_stop"], 0.0, tol.t_event):
        bad.append(f"t_stop: {expected['t_stop']!r} != {got['t_stop']!r}")
    if not _close(expected["delta_E"], got["delta_E"], tol.delta_E_rtol, DELTA_E_FLOOR):
        bad.append(f"delta_E: {expected['delta_E']!r} != {got['delta_E']!r} "
                   f"({tol.name}: {tol.delta_E_rtol:g} relative + {DELTA_E_FLOOR:g})")
    a, b = np.array(expected["q_end"]), np.array(got["q_end"])
    if tol.compare_q and (a.shape != b.shape or not np.all(
            np.abs(a - b) <= tol.q_rtol * np.maximum(np.abs(a), 1.0))):
        bad.append(f"q_end: {expected['q_end']} != {got['q_end']} ({tol.name}: {tol.q_rtol:g} "
                   f"relative)")
    return bad


def spread(paths: list[str]) -> None:
    """Print, per run, how far the fingerprints of ``paths`` (records of the same matrix, e.g. made
    under several ``OPENBLAS_CORETYPE`` settings) move against the first: the measurement behind
    the :class:`Tolerance` classes."""
    recs = []
    for p in paths:
        with open(p, encoding="utf-8") as fh:
            recs.append(json.load(fh)["runs"])
    for e in runs():
        base = recs[0].get(e["id"])
        if base is None:
            continue
        tol = tolerance(e)
        worst_q = worst_e = 0.0
        for other in recs[1:]:
            g = other.get(e["id"])
            if g is None:
                continue
            a, b = np.array(base["q_end"]), np.array(g["q_end"])
            if a.shape == b.shape and np.all(np.isfinite(a)) and np.all(np.isfinite(b)):
                worst_q = max(worst_q, float(np.max(np.abs(a - b) / np.maximum(np.abs(a), 1.0))))
            if np.isfinite(base["delta_E"]) and base["delta_E"] > 0:
                worst_e = max(worst_e, abs(base["delta_E"] - g["delta_E"]) / base["delta_E"])
        print(f"{tol.name:18s} q {worst_q:8.1e} (<= {tol.q_rtol:7.1e})  delta_E {worst_e:8.1e} "
              f"(<= {tol.delta_E_rtol:7.1e})  {e['id']}")


def main(argv):
    if len(argv) >= 2 and argv[0] == "record":
        record(argv[1])
        return 0
    if len(argv) >= 3 and argv[0] == "spread":
        spread(argv[1:])
        return 0
    if len(argv) >= 2 and argv[0] == "compare":
        with open(argv[1], encoding="utf-8") as fh:
            data = json.load(fh)
        exact = "--exact" in argv
        n_bad = 0
        for e in runs():
            if e["slow"] and "--slow" not in argv:
                continue
            bad = differences(data["runs"][e["id"]], fingerprint(execute(e)), exact, tolerance(e))
            n_bad += bool(bad)
            print(("DIFF " if bad else "same ") + e["id"], *bad, sep="\n    " if bad else "", flush=True)
        print(f"{n_bad} runs differ" + (" (bit for bit)" if exact else " (at their tolerances)"))
        return 1 if n_bad else 0
    print(__doc__)
    return 2


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
