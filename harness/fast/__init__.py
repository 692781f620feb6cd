"""Fast paths: generated fused right-hand sides and compiled (numba) fixed-step time loops.

Backends of a run (``run(..., backend=...)``, ``--backend``):

* ``python`` - the loop skeleton (:mod:`harness.fast.skeleton`) and the method's step kernel run
  as plain Python on the generated straight-line code (always available);
* ``numba`` - the same skeleton and kernel jitted into the model's compiled module (any solver that
  declares a step kernel), kernels and loop cached on disk (``cache=True``); the same steps,
  status and events as the interpreted loop;
* ``auto`` (default) - ``numba`` when it is importable, the run is one the compiled loop covers and
  either its compiled module is already cached or the run is long enough to pay for the JIT;
  ``python`` otherwise.
"""
from __future__ import annotations

BACKENDS = ("auto", "python", "numba")
