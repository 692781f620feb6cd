"""The oracle: energies, the checking function ``C(t)`` and the energetic error measures.

Pure functions on arrays; nothing here knows a solver or a model (method.md):

* ``E = T + V``,
* ``C(t) = E(t) - E(0) + Z_T(t) + Z(t)`` with ``Z_T(0) = Z(0) = 0`` (zero on every exact solution),
* ``delta_E = sup|C| / sup max(|E|, |Z_T|, |Z|)`` (the paper's measure; depends on the datum of V),
* ``delta_P = sup|C| / integral |dE/dt| + |dZ_T/dt| + |dZ/dt| dt`` over the run, a datum-free variant
  (the accumulated absolute power: what the balance has moved, independent of where V is zero),
* ``delta_K = sup|C| / sup T_rel``: the error against the peak kinetic energy of the generalized
  velocities (``T_rel = 1/2 q'^T M q'``, the motion the integrator has to resolve), which neither the
  static gravity energy nor the drive work nor a quasi-static change of the elastic energy can hide
  (docs/error_measure.md has the study behind the choice).

Units: energies in J, times in s; the measures are dimensionless.
"""
from __future__ import annotations

import numpy as np

_TINY = 1e-300


def energy(T, V):
    """``E = T + V`` [J]."""
    return np.asarray(T, float) + np.asarray(V, float)


def checking_function(E, Z_T, Z):
    """``C(t) = E(t) - E(0) + Z_T(t) + Z(t)`` [J], the first sample taken as ``t = 0``."""
    E = np.asarray(E, float)
    return E - E[0] + np.asarray(Z_T, float) + np.asarray(Z, float)


def energy_scale(E, Z_T, Z) -> float:
    """``sup_t max(|E|, |Z_T|, |Z|)`` [J], the paper's denominator."""
    return float(np.max(np.maximum(np.abs(E), np.maximum(np.abs(Z_T), np.abs(Z)))))


def delta_E(C, E, Z_T, Z) -> float:
    """The paper's energetic error measure ``sup|C| / sup max(|E|, |Z_T|, |Z|)``.

    Non-finite samples make the measure ``inf`` (a diverged run is never "correct").
    """
    C = np.asarray(C, float)
    if not np.all(np.isfinite(C)):
        return float("inf")
    return float(np.max(np.abs(C)) / max(energy_scale(E, Z_T, Z), _TINY))


def absolute_power_integral(E, Z_T, Z) -> float:
    """``sum over steps |dE| + |dZ_T| + |dZ|`` [J]: the energy moved by the balance, datum-free."""
    d = np.abs(np.diff(E)) + np.abs(np.diff(Z_T)) + np.abs(np.diff(Z))
    return float(np.sum(d))


def delta_P(C, E, Z_T, Z) -> float:
    """Datum-free measure ``sup|C| / accumulated absolute power``."""
    C = np.asarray(C, float)
    if not np.all(np.isfinite(C)):
        return float("inf")
    return float(np.max(np.abs(C)) / max(absolute_power_integral(E, Z_T, Z), _TINY))


def dynamic_energy_scale(T_rel) -> float:
    """``sup_t T_rel`` [J]: the peak kinetic energy of the generalized velocities,
    ``T_rel = 1/2 q'^T M(q, t) q'`` (the part of ``T`` of degree 2 in ``q'``).

    The range of the elastic energy was measured as a candidate scale and rejected, because a quasi-static redistribution of spring
    loads (the excavator's pads as the boom rises: 167 J against 0.08 J of vibration) hides the
    error as the gravity energy does (docs/error_measure.md).
    """
    T_rel = np.asarray(T_rel, float)
    return float(np.max(np.abs(T_rel))) if T_rel.size else 0.0


def delta_K(C, T_rel) -> float:
    """Error against the dynamic energy of the run: ``sup|C| / sup T_rel`` (dimensionless).

    Datum-free and blind to gravity energy and drive work: on the excavator it reads 5e-4 at
    ``h = 0.005`` and 6e-2 at ``h = 0.03`` (algorithmically damped base), where ``delta_E`` reads
    1e-10 and 1e-8.  Non-finite ``C`` gives ``inf``.
    """
    C = np.asarray(C, float)
    if not np.all(np.isfinite(C)):
        return float("inf")
    return float(np.max(np.abs(C)) / max(dynamic_energy_scale(T_rel), _TINY))


def peak_time(t, C) -> float:
    """The time at which ``|C|`` is largest [s]."""
    return float(np.asarray(t)[int(np.argmax(np.abs(C)))])
