"""The oracle: energies, the checking function ``C(t)`` and the energetic error measures.

Pure functions on arrays; nothing here knows a solver or a model (method.md):

* ``E = T + V``,
* ``C(t) = E(t) - E(0) + Z_T(t) + Z(t)`` with ``Z_T(0) = Z(0) = 0`` (zero on every exact solution),
* ``delta_E = sup|C| / sup max(|E|, |Z_T|, |Z|)`` (the paper's measure; depends on the datum of V),
* ``delta_P = sup|C| / integral |dE/dt| + |dZ_T/dt| + |dZ/dt| dt`` over the run, a datum-free variant
  (the accumulated absolute power: what the balance has moved, independent of where V is zero),
* ``delta_K = sup|C| / (sup T_rel + sup range V_s)``: the error against the *dynamic* energy of the
  run, which the static gravity energy cannot hide (see docs/error_measure.md for the study behind it).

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


def absolute_power_integral(t, E, Z_T, Z) -> float:
    """``sum over steps |dE| + |dZ_T| + |dZ|`` [J]: the energy moved by the balance, datum-free."""
    d = np.abs(np.diff(E)) + np.abs(np.diff(Z_T)) + np.abs(np.diff(Z))
    return float(np.sum(d))


def delta_P(t, C, E, Z_T, Z) -> float:
    """Datum-free measure ``sup|C| / accumulated absolute power``."""
    C = np.asarray(C, float)
    if not np.all(np.isfinite(C)):
        return float("inf")
    return float(np.max(np.abs(C)) / max(absolute_power_integral(t, E, Z_T, Z), _TINY))


def dynamic_energy_scale(T_rel, V_s) -> float:
    """``sup T_rel + (max V_s - min V_s)`` [J]: kinetic energy of the generalized velocities plus the
    range of the elastic energy over the run."""
    T_rel = np.asarray(T_rel, float)
    V_s = np.asarray(V_s, float)
    rng = float(np.max(V_s) - np.min(V_s)) if V_s.size else 0.0
    return float(np.max(np.abs(T_rel))) + rng


def delta_K(C, T_rel, V_s) -> float:
    """Error against the dynamic energy of the run: ``sup|C| / (sup T_rel + range V_s)``."""
    C = np.asarray(C, float)
    if not np.all(np.isfinite(C)):
        return float("inf")
    return float(np.max(np.abs(C)) / max(dynamic_energy_scale(T_rel, V_s), _TINY))


def peak_time(t, C) -> float:
    """The time at which ``|C|`` is largest [s]."""
    return float(np.asarray(t)[int(np.argmax(np.abs(C)))])
