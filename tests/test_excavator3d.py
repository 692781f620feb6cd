"""The spatial excavator (``cases/excavator3d.py``, ``docs/cases/excavator3d.md``): its reduction to
the planar examples A and B, its static state, the tight swinging runs and seeded twins.

Independent reference: the planar case (``excavator``: its own kinematics, two pads instead of four
half pads, no swing).  The KanesMethod model of the specification (``tests/crane3d_kane.py``) is
compared in ``tests/test_crane3d_kane.py``.
"""
from __future__ import annotations

import numpy as np
import pytest

from harness import mutation as mu
from harness.case import get_case
from harness.simulate import run

TIGHT = "DOP853:rtol=1e-12:atol=1e-13"
#: the swinging runs: tight enough for delta_E ~1e-14, at a third of TIGHT's cost
SWING = "DOP853:rtol=1e-10:atol=1e-12"
CHECK_TIMES = np.arange(7.0)


def _col(r, name):
    return r.q[:, list(r.names).index(name)]


@pytest.mark.parametrize("example", ["A", "B"])
def test_reduction_to_the_planar_examples(example):
    """swing_law = 0: y, z, phi at the spec's check times t = 0, 1, ..., 6 s equal the planar
    example's to 1e-7 (m, rad; measured 4.4e-14 at rtol 1e-12, here at 1e-10), x, theta, chi stay
    below 1e-12."""
    r3 = run("excavator3d", SWING, params={"example": example, "swing_law": "0"}, output_dt=1.0)
    r2 = run("excavator", SWING, params={"example": example}, output_dt=1.0)
    at = np.isin(np.round(r2.t, 9), CHECK_TIMES)
    assert at.sum() == 7 and np.array_equal(r3.t, r2.t)
    for k, name in enumerate(("y", "z", "phi")):
        assert np.max(np.abs(_col(r3, name)[at] - r2.q[at, k])) < 1e-7, name
    for name in ("x", "theta", "chi"):
        assert np.max(np.abs(_col(r3, name))) < 1e-12, name
    assert r3.events == r2.events == []


def test_static_state_is_the_planar_one():
    """With psi(0) = 0 the static state is the planar q(0) (spec: 1.306e-3 m, -1.016e-2 m,
    -2.612e-3 rad) with x = theta = chi = 0; the four pads carry the machine's weight."""
    s = get_case("excavator3d").setup({})
    q = dict(zip(s.problem.names, s.q0))
    assert (q["y"], q["z"], q["phi"]) == pytest.approx((1.306e-3, -1.016e-2, -2.612e-3), rel=1e-3)
    assert max(abs(q[n]) for n in ("x", "theta", "chi")) < 1e-15
    u = s.problem.gaps(0.0, list(s.q0) + [0.0] * 6)
    assert sum(5.0e6 * np.asarray(u)) == pytest.approx(20700 * 9.81, rel=1e-9)


@pytest.fixture(scope="module")
def swinging():
    return {ex: run("excavator3d", SWING, params={"example": ex}, output_dt=0.01) for ex in "AB"}


def test_tight_swinging_runs_keep_C(swinging):
    """The 90-degree swing: delta_E <= 1e-10 in A and B (measured 4.3e-15, 3.3e-14; 1.6e-15 in both
    at rtol 1e-12); in B the rear right pad opens and closes twice between 2.39 s and 3.12 s (4
    located switches), with the shear springs as forces (shear=f)."""
    a, b = swinging["A"], swinging["B"]
    assert a.status == b.status == "ok"
    assert a.delta_E <= 1e-10 and b.delta_E <= 1e-10
    assert a.events == []
    assert {e["contact"] for e in b.events} == {"pad_rear_right_z"} and len(b.events) == 4
    assert np.max(np.abs(_col(a, "chi"))) > 1e-4     # the swing turns the undercarriage


def test_twin_shear_springs_in_V_make_C_jump(swinging):
    """Seeded: the same B run with the gated shear springs in V (shear=V): their energy vanishes
    when the pad opens (2.39 s), C jumps and delta_E rises by > 6 orders (measured 1.4e-6 against
    3.3e-14), and the summary's warning names the springs."""
    bad = run("excavator3d", SWING, params={"example": "B", "shear": "V", "t_end": 2.7})
    assert bad.delta_E > 1e6 * swinging["B"].delta_E
    assert any("pad_rear_right_y" in w for w in bad.warnings)


def test_twin_seeded_gyroscopic_error_is_flagged():
    """Seeded: the gyroscopic terms dropped (the swing is prescribed, so they do power): delta_E of
    a tight run through the swing's first ramp > 1e-8 (measured 2.8e-7; clean 3.3e-15)."""
    params = {"example": "A", "t_end": 1.5}
    clean = run("excavator3d", SWING, params=params)
    bad = run("excavator3d", SWING, params=params,
              setup=mu.seeded_setup("excavator3d", "drop_gyroscopic", params))
    assert clean.delta_E < 1e-12 and bad.delta_E > 1e-8
