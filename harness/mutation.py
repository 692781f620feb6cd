"""Mutation tests of the oracle: realistic coding errors injected into the equations of motion.

Each mutation of :data:`CATALOGUE` changes ``M q'' = r`` only; the checking-function rates
``Z_T'``, ``Z'`` and the energies keep the correct ``T, V, f`` (as a wrong hand-coded or generated
EOM would be judged by a correct oracle).  Two oracles judge each mutated run:

* ``C`` / ``delta_E`` along the mutated trajectory (a tight solver), flagged when ``delta_E`` exceeds
  a threshold set from the clean runs (``THRESHOLD_FACTOR`` x the largest clean ``delta_E``);
* the second formulation: the accelerations ``q''`` of the mutated equations against those of
  Lagrange's form of the *correct* model at random states, flagged when they differ by more than
  ``SECOND_FORM_TOL`` (relative).

``C' = q'^T e`` for an error ``e`` in the equations (method.md), so an error that does no power
(``q'^T e = 0``: a skew-symmetric ``G q'``, a transposed momentum Jacobian) leaves ``C`` at the
integration error: only the second formulation sees it.

Model-level mutations (``offset_wrong_frame``, ``transposed_rotation``) derive the EOM from a wrong
model, built by the case with the parameter ``offset_frame`` (the ``random-tree`` case has it), and
the rates from the correct one.  :func:`detection_matrix` runs the whole catalogue on random trees.

:data:`SPATIAL_CATALOGUE` holds the coding errors of spatial rotation (``drop_gyroscopic``,
``inertia_ground_axes``, ``rate_ground_axes``, ``transposed_rotation_3d``): transforms of any
spatial model (the wrong model, or ``nielsen.derive(model, spatial_error=...)``), no case parameter
needed; a planar model has nothing for them to act on (:class:`NotApplicable`, a row marked so).
The gyroscopic errors ``+-om_i . (w x I w)`` do the power ``-+w_drive . (w x I w)``, where
``w_drive`` is the part of a body's angular velocity that no ``q'`` carries: zero on a model whose
rotations depend on ``q`` only (:func:`driven_rotation`), so ``C`` sees them only where a rotation is
prescribed.  :func:`case_trial` and :func:`case_matrix` run both catalogues on any cases.
"""
from __future__ import annotations

import copy
import dataclasses
import math
import time
from dataclasses import dataclass

import numpy as np
import sympy as sp

from . import nielsen
from .case import get_case
from .model import Model
from .problem import Problem
from .settings import MUTATION_SOLVER

#: the tight solver of the detection runs (:mod:`harness.settings`)
SOLVER = MUTATION_SOLVER
#: delta_E flags a mutation when above this factor times the largest clean delta_E of the sample
THRESHOLD_FACTOR = 10.0
#: the second formulation flags a relative difference of q'' above this
SECOND_FORM_TOL = 1e-7
#: an equation change below this (relative, in q'') counts as no change: the mutation is inert
INERT_TOL = 1e-10
#: a mutated run whose final state is within this of the clean run's never met the error [SI]
EXERCISED_TOL = 1e-6


@dataclass(frozen=True)
class Mutation:
    """A seeded coding error: ``level`` 'eom' (a change of ``r``) or 'model' (EOM of a wrong model).

    ``offset_frame``: the wrong model is the case's own, built with that parameter; ``spatial``: the
    wrong equations are a transform of any spatial model (:func:`spatial_wrong_equations`);
    ``power_free_if_scleronomic``: the error does no power on a model without a prescribed rotation
    (:func:`driven_rotation`), and does on one with it."""

    name: str
    description: str
    power_free: bool = False
    level: str = "eom"
    offset_frame: str | None = None
    spatial: bool = False
    power_free_if_scleronomic: bool = False


class NotApplicable(ValueError):
    """The mutation has nothing to act on in this model or case (a spatial error in a planar model,
    a wrong offset frame in a case that cannot build one)."""


CATALOGUE = {m.name: m for m in [
    Mutation("drop_mass_rate", "every term with a mass or inertia rate m', j' dropped from r "
             "(the N q' term of d/dt(M q'))"),
    Mutation("drop_dT_dq", "the -2 dT/dq term of Nielsen's equation dropped"),
    Mutation("nielsen_factor_1", "factor 1 instead of 2 before dT/dq in Nielsen's equation"),
    Mutation("transposed_jacobian", "the momentum Jacobian P = d(dT/dq')/dq used transposed in "
             "d/dt(dT/dq') = ... + P q' (the Coriolis term): P^T q'", power_free=True),
    Mutation("gravity_sign", "wrong sign of gravity in dV/dq"),
    Mutation("missing_dV_dt", "V's explicit time dependence (mass laws, prescribed coordinates, "
             "offsets) frozen at t = 0 in dV/dq: a V(q) without dV/dt"),
    Mutation("ungated_dampers", "contact dampers acting outside contact (gate dropped)"),
    Mutation("offset_wrong_frame", "mass-centre offset rotated with the parent's angle instead of "
             "the body's", level="model", offset_frame="parent"),
    Mutation("transposed_rotation", "mass-centre offset rotated with R(theta)^T instead of R(theta)",
             level="model", offset_frame="transposed"),
    Mutation("skew", "a power-free skew-symmetric term G q' (G^T = -G) added to the equations "
             "(trees with >= 2 coordinates)", power_free=True),
]}

#: coding errors of spatial rotation, applicable to any spatial model (planar ones skip them)
SPATIAL_CATALOGUE = {m.name: m for m in [
    Mutation("drop_gyroscopic", "the gyroscopic torque w x (I w) dropped from the rotational terms "
             "(nielsen.derive(spatial_error='drop_gyroscopic'))", level="model", spatial=True,
             power_free_if_scleronomic=True),
    Mutation("inertia_ground_axes", "the body-axes inertia used as if in ground axes: "
             "T_rot = 1/2 w_G^T I w_G with w_G = R w_B, the model with inertia R^T I R",
             level="model", spatial=True),
    Mutation("rate_ground_axes", "the inertia rate taken in ground axes: R^T d(R I R^T)/dt R w = "
             "I' w + w x (I w) for I' w, the gyroscopic torque counted twice "
             "(nielsen.derive(spatial_error='rate_ground_axes'))", level="model", spatial=True,
             power_free_if_scleronomic=True),
    Mutation("transposed_rotation_3d", "each body's rotation used transposed (R^T for R; positions "
             "unchanged): w_B becomes -R w_B, torques are taken to body axes by R",
             level="model", spatial=True),
]}
#: both catalogues, by name
ALL_MUTATIONS = {**CATALOGUE, **SPATIAL_CATALOGUE}


def _lookup(name: str) -> Mutation:
    if name not in ALL_MUTATIONS:
        raise ValueError(f"unknown mutation {name!r} (valid: {', '.join(ALL_MUTATIONS)})")
    return ALL_MUTATIONS[name]


# ---------------------------------------------------------------------------------------------
def inertia_in_ground_axes(model: Model) -> Model:
    """The wrong model of ``inertia_ground_axes``: each spatial body's inertia ``I`` (body axes)
    replaced by ``R^T I R``, so that ``T_rot = 1/2 w_B^T R^T I R w_B = 1/2 w_G^T I w_G``, the body-axes
    tensor applied to the ground-axes angular velocity ``w_G = R w_B`` (a tensor that depends on
    ``q``).  Everything else is shared with ``model``."""
    m = copy.copy(model)
    m.bodies = [dataclasses.replace(b, inertia=sp.ImmutableMatrix(b.rotation.T * b.inertia * b.rotation))
                if b.spatial and not b.is_particle else b for b in model.bodies]
    return m


def transposed_rotations(model: Model) -> Model:
    """The wrong model of ``transposed_rotation_3d``: each spatial body's rotation ``R`` replaced by
    ``R^T`` (the mass-centre positions, built from the correct frames, unchanged).  Then
    ``vee(R R'^T) = -w_G``: the rotational energy is ``1/2 w_G^T I w_G`` as in
    :func:`inertia_in_ground_axes` (the two give the same equations where no torque acts on a
    body and the mass flow is ``paper``), and an applied torque (ground axes) is taken to body axes
    by ``R`` instead of ``R^T``."""
    m = copy.copy(model)
    m.bodies = [dataclasses.replace(b, rotation=sp.ImmutableMatrix(b.rotation.T)) if b.spatial else b
                for b in model.bodies]
    return m


#: the wrong-model transforms of the spatial catalogue (the others are nielsen's spatial_error)
WRONG_MODELS = {"inertia_ground_axes": inertia_in_ground_axes,
                "transposed_rotation_3d": transposed_rotations}


def not_applicable(name: str, model: Model, case=None) -> str | None:
    """Why mutation ``name`` cannot act on ``model`` (built by ``case``), or None when it can."""
    mut = _lookup(name)
    if mut.spatial and model.dimension != 3:
        return "not applicable: planar model (a spatial rotation error)"
    if mut.spatial and all(b.is_particle for b in model.bodies):
        return "not applicable: no rigid body (particles only)"
    if mut.offset_frame is not None and case is not None and "offset_frame" not in case.params:
        return (f"not applicable: case {case.name!r} has no parameter offset_frame to build the "
                f"wrong model")
    return None


def driven_rotation(model: Model) -> bool:
    """True when a rigid spatial body's rotation depends on a law or on ``t`` (a prescribed
    rotation): its angular velocity then has a part ``w_drive`` that no ``q'`` carries, and the
    gyroscopic errors do the power ``-+w_drive . (w x I w)`` (scleronomic rotations: none)."""
    from .model import t as t_sym

    drive = {ls.symbol for ls in model.laws} | {t_sym}
    return any(b.spatial and not b.is_particle
               and any(sp.sympify(e).free_symbols & drive for e in b.rotation)
               for b in model.bodies)


def power_free_on(name: str, model: Model) -> bool:
    """The theory's prediction: mutation ``name`` does no power along ``q'`` on ``model``
    (``q'^T e = 0`` at every state), so ``C`` cannot see it there."""
    mut = _lookup(name)
    return bool(mut.power_free or (mut.power_free_if_scleronomic and not driven_rotation(model)))


def spatial_wrong_equations(model: Model, name: str) -> nielsen.Equations:
    """The equations (``M``, ``r``) of spatial mutation ``name`` on ``model``: Nielsen's seeded
    rotational error (``drop_gyroscopic``, ``rate_ground_axes``) or the correct derivation of the
    wrong model (:data:`WRONG_MODELS`).  :class:`NotApplicable` on a planar model."""
    mut = _lookup(name)
    if not mut.spatial:
        raise ValueError(f"{name!r} is not a spatial mutation (valid: {', '.join(SPATIAL_CATALOGUE)})")
    why = not_applicable(name, model)
    if why is not None:
        raise NotApplicable(f"mutation {name!r} on model {model.name!r}: {why}")
    if name in WRONG_MODELS:
        return nielsen.derive(WRONG_MODELS[name](model))
    return nielsen.derive(model, spatial_error=name)


# ---------------------------------------------------------------------------------------------
def mass_rate_symbols(model: Model, S: nielsen.Symbols) -> list:
    """The rate symbols of the laws a body mass or inertia depends on."""
    used = set()
    for b in model.bodies:
        used |= sp.sympify(b.mass).free_symbols | sp.sympify(b.inertia).free_symbols
    return [sd for ls, sd in zip(model.laws, S.law_d) if ls.symbol in used]


def skew_matrix(n: int, scale: float, rng) -> list:
    """A random ``n x n`` skew-symmetric matrix (entries ~ ``scale``) as nested lists."""
    A = rng.normal(size=(n, n)) * scale
    G = 0.5 * (A - A.T)
    return [[float(G[i, j]) for j in range(n)] for i in range(n)]


def mutate_equations(eq: nielsen.Equations, model: Model, name: str, *, skew=None,
                     eom_eq: nielsen.Equations | None = None) -> nielsen.Equations:
    """``eq`` with mutation ``name`` applied to ``M`` and ``r`` (rates untouched).

    ``skew``: the matrix ``G`` of the ``skew`` mutation; ``eom_eq``: the equations of the wrong model
    for a model-level mutation (a spatial one derives them from ``model`` when not given:
    :func:`spatial_wrong_equations`).
    """
    S = eq.S
    n = len(S.q)
    r = list(eq.r)
    M = eq.M
    if name == "drop_mass_rate":
        zero = {s: 0 for s in mass_rate_symbols(model, S)}
        r = [ri.xreplace(zero) for ri in r]
    elif name == "drop_dT_dq":
        r = [ri - 2 * d for ri, d in zip(r, eq.dT_dq)]
    elif name == "nielsen_factor_1":
        r = [ri - d for ri, d in zip(r, eq.dT_dq)]
    elif name == "transposed_jacobian":
        p = nielsen.gradient(eq.en.T, S.qd)
        P = [[sp.diff(p[i], S.q[j]) for j in range(n)] for i in range(n)]
        r = [ri + sum(((P[i][j] - P[j][i]) * S.qd[j] for j in range(n)), sp.S.Zero)
             for i, ri in enumerate(r)]
    elif name == "gravity_sign":
        r = [ri + 2 * d for ri, d in zip(r, nielsen.gradient(eq.en.V_g, S.q))]
    elif name == "missing_dV_dt":
        frozen = {S.t: 0.0}
        for ls in model.laws:
            frozen[ls.symbol] = ls.law.evaluate(0.0)[0]
        V0 = eq.en.V.xreplace(frozen)
        r = [ri + a - b for ri, a, b in zip(r, nielsen.gradient(eq.en.V, S.q), nielsen.gradient(V0, S.q))]
    elif name == "ungated_dampers":
        f_wrong = nielsen.energies(model, S, gate_dampers=False).f
        r = [ri + a - b for ri, a, b in zip(r, f_wrong, eq.en.f)]
    elif name == "skew":
        G = skew if skew is not None else [[0] * n for _ in range(n)]
        r = [ri - sum((G[i][j] * S.qd[j] for j in range(n)), sp.S.Zero) for i, ri in enumerate(r)]
    elif name in SPATIAL_CATALOGUE:
        if eom_eq is None:
            eom_eq = spatial_wrong_equations(model, name)
        M, r = eom_eq.M, list(eom_eq.r)
    elif CATALOGUE.get(name) is not None and CATALOGUE[name].level == "model":
        if eom_eq is None:
            raise ValueError(f"mutation {name!r} needs the equations of the wrong model (eom_eq)")
        M, r = eom_eq.M, list(eom_eq.r)
    else:
        raise ValueError(f"unknown mutation {name!r} (valid: {', '.join(ALL_MUTATIONS)})")
    # a plain Equations (``eq`` may be the lazy equations of a cached problem)
    fields = {f.name: getattr(eq, f.name) for f in dataclasses.fields(nielsen.Equations)}
    return nielsen.Equations(**{**fields, "M": M, "r": r})


def compile_equations(model: Model, eq: nielsen.Equations, share: Problem | None = None) -> Problem:
    """A :class:`harness.problem.Problem` from given equations (:meth:`Problem.from_equations`):
    ``share`` reuses a clean problem's post-processing, gap and ``eom`` functions."""
    return Problem.from_equations(model, eq, share=share)


def mutated_problem(case, params: dict, clean: Problem, name: str, skew=None) -> Problem:
    """``clean`` (the problem of ``case`` at ``params``) with mutation ``name`` of :data:`CATALOGUE`
    or :data:`SPATIAL_CATALOGUE` in its equations of motion; a model-level mutation derives them
    from the wrong model that the case builds with ``offset_frame``, a spatial one from a transform
    of ``clean.model``.  :class:`NotApplicable` when the mutation has nothing to act on."""
    mut = _lookup(name)
    why = not_applicable(name, clean.model, case)
    if why is not None:
        raise NotApplicable(f"mutation {name!r} on case {case.name!r}: {why}")
    eom_eq = None
    if mut.spatial:
        eom_eq = spatial_wrong_equations(clean.model, name)
    elif mut.level == "model":
        wrong = case.build_model(case.resolve({**params, "offset_frame": mut.offset_frame}))
        eom_eq = nielsen.derive(wrong)
    eq = mutate_equations(clean.eq, clean.model, name, skew=skew, eom_eq=eom_eq)
    return compile_equations(clean.model, eq, share=clean)


def seeded_setup(case, name: str, params: dict | None = None, *, skew=None):
    """The setup of ``case`` (any form :func:`harness.case.get_case` takes) at ``params`` with
    mutation ``name`` seeded into its equations of motion, the oracle's rates left correct: pass it
    to :func:`harness.simulate.run` as ``setup=`` to see whether ``C`` catches the error.  ``skew``
    is the matrix ``G`` of the ``skew`` mutation (nested lists, ``G^T = -G``).  A spatial mutation
    on a planar case raises :class:`NotApplicable`."""
    cs = get_case(case)
    p = dict(params or {})
    setup = cs.setup(p)
    return dataclasses.replace(setup, problem=mutated_problem(cs, p, setup.problem, name, skew))


def random_states(problem: Problem, q0, t_end: float, k: int, rng):
    """``k`` random ``(t, y, lv, J)`` around ``q0``: q +- 0.3, q' ~ N(0, 1), t in [0, t_end], J in {0, 1}."""
    n = problem.n
    out = []
    for _ in range(k):
        t = float(rng.uniform(0.0, t_end))
        y = np.concatenate([np.asarray(q0) + rng.normal(0.0, 0.3, n), rng.normal(0.0, 1.0, n)])
        J = [float(rng.integers(0, 2)) for _ in problem.contact_names]
        out.append((t, y, problem.law_values(t), J))
    return out


def accel_difference(pa: Problem, pb: Problem, states) -> float:
    """``max |q''_a - q''_b| / max(|q''_b|, 1e-12)`` over ``states``; ``inf`` where ``a`` fails."""
    worst = 0.0
    for t, y, lv, J in states:
        ab = np.asarray(pb.accel(t, y, lv, J)[0])
        try:
            aa = np.asarray(pa.accel(t, y, lv, J)[0])
        except ArithmeticError:
            return math.inf
        worst = max(worst, float(np.max(np.abs(aa - ab)) / max(float(np.max(np.abs(ab))), 1e-12)))
    return worst


# ---------------------------------------------------------------------------------------------
def error_power(clean: Problem, mutated: Problem, states) -> float:
    """The largest ``|q'^T e| / (|q'| |e|)`` over ``states``, ``e = M (q''_mutated - q''_clean)``
    (``M`` of the correct model): the residual the mutated accelerations leave in the correct
    equations, whose power ``q'^T e`` is ``C'`` along the mutated motion (method.md).  0 (round-off)
    for a power-free error, however large ``e``; 0 where ``e = 0``."""
    worst = 0.0
    n = clean.n
    for t, y, lv, J in states:
        a0 = np.asarray(clean.accel(t, y, lv, J)[0])
        a1 = np.asarray(mutated.accel(t, y, lv, J)[0])
        M, _ = clean.mass_matrix_and_rhs(t, y[:n], y[n:], lv, J)
        e = np.asarray(M) @ (a1 - a0)
        v = np.asarray(y[n:])
        size = float(np.linalg.norm(e) * np.linalg.norm(v))
        if size > 0.0:
            worst = max(worst, abs(float(v @ e)) / size)
    return worst


def _trial_rows(cs, p: dict, seed: int, mutations, n_states: int, solver: str, with_power: bool = False):
    """The rows of :func:`tree_trial` / :func:`case_trial` for case ``cs`` at ``p`` (states and the
    skew matrices drawn from ``default_rng([seed, 2024])``), with the field ``power``
    (:func:`error_power`) if ``with_power``; returns ``(rows, clean problem)``."""
    from .simulate import run

    setup = cs.setup(p)
    clean = setup.problem
    model = clean.model
    ml = cs.build_model(cs.resolve(p))
    lagrange = compile_equations(ml, nielsen.derive(ml, form="lagrange"))  # not via the disk cache
    rng = np.random.default_rng([seed, 2024])
    states = random_states(clean, setup.q0, setup.t_end, n_states, rng)
    t_run = time.perf_counter()
    r0 = run(cs, solver, setup=setup)
    rows = [dict(seed=seed, mutation="clean", n_q=clean.n, n_bodies=len(model.bodies), inert=False,
                 delta_E=r0.delta_E, status=r0.status,
                 second_form_diff=accel_difference(clean, lagrange, states), eq_change=0.0,
                 gen_s=clean.generation_s, run_s=time.perf_counter() - t_run, traj_diff=0.0,
                 exercised=True)]
    M0, _ = clean.mass_matrix_and_rhs(0.0, setup.q0, setup.qd0)
    scale = float(np.mean(np.diag(M0)))
    for name in mutations:
        why = not_applicable(name, model, cs)
        if why is not None:  # said so in the row; counted as neither applicable nor flagged
            rows.append(dict(seed=seed, mutation=name, n_q=clean.n, n_bodies=len(model.bodies),
                             inert=True, eq_change=math.nan, second_form_diff=math.nan, gen_s=0.0,
                             delta_E=math.nan, status=why, traj_diff=0.0, exercised=False, run_s=0.0))
            continue
        t_gen = time.perf_counter()
        G = skew_matrix(clean.n, scale, rng) if name == "skew" else None
        pm = mutated_problem(cs, p, clean, name, G)
        gen_s = time.perf_counter() - t_gen
        change = accel_difference(pm, clean, states)
        row = dict(seed=seed, mutation=name, n_q=clean.n, n_bodies=len(model.bodies),
                   inert=bool(change <= INERT_TOL), eq_change=change,
                   second_form_diff=accel_difference(pm, lagrange, states), gen_s=gen_s)
        t_run = time.perf_counter()
        if row["inert"]:
            row.update(delta_E=math.nan, status="inert", traj_diff=0.0, exercised=False)
        else:
            su = dataclasses.replace(setup, problem=pm)
            try:
                rm = run(cs, solver, setup=su)
                same_end = rm.status == "ok" and abs(rm.t_stop - r0.t_stop) < 1e-12
                dq = (float(np.max(np.abs(np.concatenate([rm.q[-1] - r0.q[-1], rm.qd[-1] - r0.qd[-1]]))))
                      if same_end else math.inf)
                row.update(delta_E=rm.delta_E, status=rm.status, traj_diff=dq,
                           exercised=bool(dq > EXERCISED_TOL))
            except Exception as exc:  # noqa: BLE001  (a mutated EOM may break anything: flagged)
                row.update(delta_E=math.inf, status=f"error: {type(exc).__name__}", traj_diff=math.inf,
                           exercised=True)
        row["run_s"] = time.perf_counter() - t_run
        if with_power:
            try:
                row["power"] = error_power(clean, pm, states) if not row["inert"] else 0.0
            except ArithmeticError:  # a singular mutated mass matrix
                row["power"] = math.nan
        rows.append(row)
    return rows, clean


def tree_trial(seed: int, case: str = "random-tree", mutations=None, n_states: int = 8,
               solver: str = SOLVER, params: dict | None = None) -> list[dict]:
    """Clean and mutated runs of one random tree: one row per mutation (plus ``clean``).

    Row fields: ``seed, mutation, n_q, n_bodies, inert`` (the mutation does not change this tree's
    equations), ``delta_E`` (of the run with the mutated EOM), ``status``, ``traj_diff`` (largest
    difference of the final ``q, q'`` to the clean run) and ``exercised`` (it exceeds
    ``EXERCISED_TOL``: the changed equations acted on this trajectory), ``second_form_diff``
    (relative ``q''`` difference to Lagrange's form of the correct model), ``eq_change`` (to the
    clean Nielsen equations), ``gen_s``, ``run_s``.  ``mutations``: default :data:`CATALOGUE`; a
    mutation that cannot act on the tree (a spatial one on a planar tree) gets a row with
    ``inert=True`` and ``status`` saying why.
    """
    cs = get_case(case)
    p = {"seed": seed, **(params or {})}
    mutations = list(CATALOGUE) if mutations is None else list(mutations)
    rows, _ = _trial_rows(cs, p, seed, mutations, n_states, solver)
    return rows


def case_label(case, params: dict | None = None) -> str:
    """``name`` or ``name:key=value:...`` (the form :func:`parse_case_spec` reads back)."""
    cs = get_case(case)
    return ":".join([cs.name, *(f"{k}={v}" for k, v in sorted((params or {}).items()))])


def case_trial(case, params: dict | None = None, mutations=None, n_states: int = 8,
               solver: str = SOLVER, seed: int = 0) -> list[dict]:
    """:func:`tree_trial` on any case (``case`` in any form :func:`harness.case.get_case` takes) at
    ``params``; ``mutations`` default both catalogues (:data:`ALL_MUTATIONS`).

    Extra row fields: ``model`` (:func:`case_label`), ``power_free`` (the theory's prediction,
    :func:`power_free_on`), ``power`` (:func:`error_power` at the random states: round-off for a
    power-free error).  Rows of mutations that cannot act on the model say why in ``status``
    (``not applicable: ...``)."""
    cs = get_case(case)
    mutations = list(ALL_MUTATIONS) if mutations is None else list(mutations)
    rows, clean = _trial_rows(cs, dict(params or {}), seed, mutations, n_states, solver, with_power=True)
    label = case_label(cs, params)
    for row in rows:
        row["model"] = label
        row["power_free"] = (False if row["mutation"] == "clean"
                             else power_free_on(row["mutation"], clean.model))
        row.setdefault("power", math.nan if row["mutation"] != "clean" else 0.0)
    return rows


def case_matrix(df) -> "pandas.DataFrame":
    """The spatial detection matrix from :func:`case_trial` rows: one row per model and mutation.

    The threshold rules of :func:`summarize`: ``C_flag`` when ``delta_E`` exceeds
    ``THRESHOLD_FACTOR`` x the largest clean ``delta_E`` of the sample (``threshold``), ``second_flag``
    when the second formulation's ``q''`` differs by more than ``SECOND_FORM_TOL``; ``ratio`` is the
    mutated over the same model's clean ``delta_E``; ``applicable`` False for inert and
    not-applicable rows (no flags then)."""
    import pandas as pd

    clean = df[df.mutation == "clean"].set_index("model")
    thr = THRESHOLD_FACTOR * float(clean.delta_E.max())
    out = []
    for _, r in df.iterrows():
        applicable = not bool(r.inert) or r.mutation == "clean"
        c0 = float(clean.loc[r.model, "delta_E"])
        out.append(dict(model=r.model, mutation=r.mutation, n_q=int(r.n_q), applicable=applicable,
                        status=r.status, power_free=bool(r.power_free), power=float(r.power),
                        delta_E=float(r.delta_E), clean_delta_E=c0,
                        ratio=float(r.delta_E) / c0 if applicable and c0 > 0 else math.nan,
                        threshold=thr,
                        C_flag=bool(applicable and r.delta_E > thr),
                        second_form_diff=float(r.second_form_diff),
                        second_flag=bool(applicable and r.second_form_diff > SECOND_FORM_TOL),
                        eq_change=float(r.eq_change), traj_diff=float(r.traj_diff)))
    return pd.DataFrame(out)


def parse_case_spec(spec: str) -> tuple[str, dict]:
    """``'CASE[:key=value...]'`` -> ``(CASE, params)``; CASE is any :func:`harness.case.get_case`
    spec (``name``, ``file.py:Class``, ``module:Class``): the trailing ``:``-parts with ``=`` are the
    parameters (strings, converted by the case)."""
    parts = spec.split(":")
    k = len(parts)
    while k > 1 and "=" in parts[k - 1]:
        k -= 1
    params = dict(part.split("=", 1) for part in parts[k:])
    return ":".join(parts[:k]), params


def write_case_matrix(path, specs, mutations=None) -> "pandas.DataFrame":
    """:func:`case_matrix` of :func:`case_trial` on each ``'CASE[:key=value...]'`` of ``specs``,
    written as CSV to ``path``; returns it."""
    import pandas as pd

    rows = []
    for spec in specs:
        case, params = parse_case_spec(spec)
        rows += case_trial(get_case(case), params, mutations=mutations)
    mat = case_matrix(pd.DataFrame(rows))
    mat.to_csv(path, index=False)
    return mat


def trials(n_trees: int, seed: int = 0, mutations=None, progress=None, rows_path=None) -> "pandas.DataFrame":
    """:func:`tree_trial` on the trees ``seed, seed + 1, ..., seed + n_trees - 1`` (long format).

    ``rows_path``: append each tree's rows to this CSV as they come (a long run can be summarized
    while it goes on: ``summarize(pandas.read_csv(rows_path))``).  ``progress``: a bar on stderr,
    None (only on a terminal), True or False (:mod:`harness.progress`), or a callable
    ``progress(done, n_trees)``."""
    import pandas as pd

    from .progress import Bar

    rows = []
    bar = None if callable(progress) else Bar(n_trees, "mutation matrix", enabled=progress, unit="tree")
    for k in range(n_trees):
        new = tree_trial(seed + k, mutations=mutations)
        rows += new
        if rows_path is not None:
            pd.DataFrame(new).to_csv(rows_path, mode="a", index=False, header=(k == 0))
        if bar is None:
            progress(k + 1, n_trees)
        else:
            bar.update(f"tree {seed + k}")
    return pd.DataFrame(rows)


def summarize(df) -> "pandas.DataFrame":
    """The detection matrix from :func:`trials` rows: one row per mutation.

    Columns: ``mutation, power_free, n_trees, n_applicable`` (trees whose equations it changes),
    ``n_exercised`` (of those, trees whose run it changed: a damper outside contact is not exercised
    on a run whose contacts never open), ``C_detect_exercised`` (C's rate over those), ``threshold`` (the delta_E threshold: THRESHOLD_FACTOR x the largest clean delta_E),
    ``C_detect`` and ``second_detect`` (fraction of applicable trees flagged), ``min_ratio`` and
    ``median_ratio`` (mutated / clean delta_E over the applicable trees), ``n_failed_runs``.
    """
    import pandas as pd

    clean = df[df.mutation == "clean"].set_index("seed")
    thr = THRESHOLD_FACTOR * float(clean.delta_E.max())
    out = [dict(mutation="clean", power_free=False, n_trees=len(clean), n_applicable=len(clean),
                n_exercised=0, threshold=thr, C_detect_exercised=math.nan, C_detect=float(np.mean(clean.delta_E > thr)),
                second_detect=float(np.mean(clean.second_form_diff > SECOND_FORM_TOL)),
                min_ratio=1.0, median_ratio=1.0, n_failed_runs=int(np.sum(clean.status != "ok")),
                max_clean_delta_E=float(clean.delta_E.max()),
                max_clean_second_diff=float(clean.second_form_diff.max()))]
    for name, mut in CATALOGUE.items():
        d = df[(df.mutation == name)]
        if d.empty:
            continue
        a = d[~d.inert]
        ratio = a.delta_E.values / clean.loc[a.seed, "delta_E"].values if len(a) else np.array([])
        ex = a[a.exercised.astype(bool)] if "exercised" in a else a
        out.append(dict(mutation=name, power_free=mut.power_free, n_trees=len(d), n_applicable=len(a),
                        n_exercised=len(ex), threshold=thr,
                        C_detect_exercised=float(np.mean(ex.delta_E > thr)) if len(ex) else math.nan,
                        C_detect=float(np.mean(a.delta_E > thr)) if len(a) else math.nan,
                        second_detect=float(np.mean(a.second_form_diff > SECOND_FORM_TOL)) if len(a) else math.nan,
                        min_ratio=float(np.min(ratio)) if len(a) else math.nan,
                        median_ratio=float(np.median(ratio)) if len(a) else math.nan,
                        n_failed_runs=int(np.sum(~a.status.isin(["ok"])))))
    return pd.DataFrame(out)


def detection_matrix(n_trees: int, seed: int = 0) -> "pandas.DataFrame":
    """Per mutation, the fraction of random trees in which ``C`` (delta_E) and the second formulation
    flag it, and the smallest ratio of mutated to clean ``delta_E`` (see :func:`summarize`)."""
    return summarize(trials(n_trees, seed))


def write_detection_matrix(path, n_trees: int, seed: int = 0, trials_path=None) -> "pandas.DataFrame":
    """Compute the detection matrix and write it as CSV to ``path`` (and the per-tree rows to
    ``trials_path`` if given); returns the matrix."""
    import os

    if trials_path is not None and os.path.exists(trials_path):
        os.remove(trials_path)
    df = trials(n_trees, seed, rows_path=trials_path)
    mat = summarize(df)
    mat.to_csv(path, index=False)
    return mat


if __name__ == "__main__":
    # python -m harness.mutation N SEED OUT.csv                (the matrix on random trees)
    # python -m harness.mutation cases OUT.csv CASE[:k=v...]...  (both catalogues on given cases)
    import sys

    if len(sys.argv) > 1 and sys.argv[1] == "cases":
        if len(sys.argv) < 4:
            sys.exit("usage: python -m harness.mutation cases OUT.csv CASE[:key=value...] ...")
        mat = write_case_matrix(sys.argv[2], sys.argv[3:])
        cols = ["model", "mutation", "status", "power_free", "power", "delta_E", "ratio", "C_flag",
                "second_form_diff", "second_flag"]
        print(mat[cols].to_string(index=False))
    else:
        n, s = int(sys.argv[1]) if len(sys.argv) > 1 else 20, int(sys.argv[2]) if len(sys.argv) > 2 else 0
        out = sys.argv[3] if len(sys.argv) > 3 else "detection_matrix.csv"
        mat = write_detection_matrix(out, n, s, trials_path=out.replace(".csv", "_trials.csv"),)
        print(mat.to_string(index=False))
