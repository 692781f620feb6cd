"""The n-link pendulum on a cart (cases/chain.py): generated equations against the closed form,
large sizes through the disk cache, and the trajectory against PyDy's model of the same machine.

Closed form (particles ``m_k`` at the link ends, absolute angles ``q_k``, link length ``l``; ``mu_i``
the mass at and beyond link ``i``, ``mu_ij = mu_max(i,j)``, ``mu_0`` the whole mass):
``M_00 = mu_0``, ``M_0j = -mu_j l sin q_j``, ``M_ij = mu_ij l^2 cos(q_i - q_j)``;
``r_0 = sum_j mu_j l cos q_j q_j'^2``, ``r_i = -sum_j mu_ij l^2 sin(q_i - q_j) q_j'^2 - mu_i g l cos q_i``.
"""
from __future__ import annotations

import math
import time

import numpy as np
import pytest

from cases.chain import ChainOnCart, chain_initial_state, chain_model
from harness.model import G_ACC
from harness.problem import compile_model

M_CART, M_LINK, L = 1.5, 0.7, 0.9


def closed_form(q, qd, n, sign=1.0):
    """``(M, r)`` of the chain from the module docstring (``sign=-1``: a wrong centripetal sign)."""
    th = np.asarray(q[1:])
    w2 = np.asarray(qd[1:]) ** 2
    mu = M_LINK * (n - np.arange(n))           # mass at and beyond link i (1-based i -> index i-1)
    mu_ij = np.minimum.outer(mu, mu)
    M = np.empty((n + 1, n + 1))
    M[0, 0] = M_CART + n * M_LINK
    M[0, 1:] = M[1:, 0] = -mu * L * np.sin(th)
    M[1:, 1:] = mu_ij * L ** 2 * np.cos(np.subtract.outer(th, th))
    r = np.empty(n + 1)
    r[0] = np.sum(mu * L * np.cos(th) * w2)
    r[1:] = (-sign * (mu_ij * L ** 2 * np.sin(np.subtract.outer(th, th))) @ w2
             - mu * G_ACC * L * np.cos(th))
    return M, r


def max_rel_difference(problem, n, rng, sign=1.0, states=4):
    d = 0.0
    for _ in range(states):
        q = rng.uniform(-math.pi, math.pi, n + 1)
        qd = rng.uniform(-2.0, 2.0, n + 1)
        M, r = problem.mass_matrix_and_rhs(0.0, q, qd)
        Mc, rc = closed_form(q, qd, n, sign)
        d = max(d, np.max(np.abs(M - Mc)) / np.max(np.abs(Mc)), np.max(np.abs(r - rc)) / np.max(np.abs(rc)))
    return d


@pytest.fixture(scope="module")
def chain8():
    return compile_model(chain_model(8, M_CART, M_LINK, L))


def test_chain_matches_closed_form(chain8):
    assert max_rel_difference(chain8, 8, np.random.default_rng(1)) < 1e-12


def test_twin_closed_form_check_sees_a_wrong_sign(chain8):
    """The same comparison against a closed form with the centripetal terms' sign flipped fails."""
    assert max_rel_difference(chain8, 8, np.random.default_rng(1), sign=-1.0) > 1e-3


@pytest.mark.slow
def test_32_link_chain_generates_caches_and_runs(tmp_path, monkeypatch):
    """32 links: no recursion limit or size blow-up on the way through generation, the disk cache
    (a second compile is a hit with the same numbers, its key text small) and a run."""
    from harness import cache
    from harness.simulate import run

    n = 32
    monkeypatch.setenv("HARNESS_CODE_CACHE", str(tmp_path))
    p = compile_model(chain_model(n, M_CART, M_LINK, L))
    assert not p.cache_hit
    assert max_rel_difference(p, n, np.random.default_rng(2)) < 1e-12
    t0 = time.perf_counter()
    hit = compile_model(chain_model(n, M_CART, M_LINK, L))
    hit_s = time.perf_counter() - t0
    assert hit.cache_hit and hit_s < 0.25 * p.generation_s
    assert len(cache.model_key_text(chain_model(n))) < 40_000
    y = np.concatenate(chain_initial_state(n, -1.0, 0.3) + ([0.0, 0.0],))
    assert np.array_equal(hit.rhs(0.3, y), p.rhs(0.3, y))
    r = run(ChainOnCart(), "rk4", h=1e-3, t_end=0.2, params={"links": n, "m_cart": M_CART,
                                                             "m_link": M_LINK, "l": L}, backend="python")
    assert r.status == "ok" and r.delta_E < 1e-10


@pytest.mark.slow
def test_16_link_chain_agrees_with_pydy():
    """Ours and PyDy's ``n_link_pendulum_on_cart(16)`` from the same state, DOP853 rtol = atol =
    1e-12 both, over 5 s: the trajectories agree to 1e-9 and our delta_E < 1e-10.  Twin: a link mass
    off by 1e-6 relative moves the trajectory by far more than the agreement found."""
    pytest.importorskip("pydy")
    from cases.chain import chain_trajectory_check

    dx, dE = chain_trajectory_check(16)
    assert dx < 1e-9 and dE < 1e-10, f"max |x - x_PyDy| = {dx:.2e}, delta_E = {dE:.2e}"
    dx_wrong, _ = chain_trajectory_check(16, m_link=1.0 + 1e-6)
    assert dx_wrong > 100 * max(dx, 1e-12), f"a 1e-6 mass error moved the trajectory by {dx_wrong:.2e} only"
