"""The harness's exceptions, at the bottom of its imports: this module imports nothing of ours but
:mod:`solvers.errors` (the solvers' own, which they raise without knowing the harness).

* Bad input, exit 2 with one line (what is wrong, what would be right): :class:`InputError`, its
  kind :class:`ModelError` (a model description that cannot be used), and the solvers'
  :class:`~solvers.errors.SettingsError`.  :data:`BAD_INPUT` is the tuple to catch.
* A write that failed, exit 1: :class:`OutputError`.
* A run that ends early is a status, not an exception (:class:`~solvers.errors.ConvergenceError`
  and :class:`~solvers.errors.SingularMassMatrix` become ``failed`` / ``diverged``).
"""
from __future__ import annotations

from solvers.errors import ConvergenceError, SettingsError, SingularMassMatrix  # noqa: F401


class InputError(ValueError):
    """Bad input from a user (CLI or API): the message is one line, what is wrong and what is right."""


class ModelError(InputError):
    """A model description that cannot be used (the message says what is wrong)."""


class OutputError(Exception):
    """Writing an output set failed (disk full, I/O error); the message names the path and the
    cause, and the previous set is intact."""


#: what a command reports as bad input (exit 2)
BAD_INPUT = (InputError, SettingsError)
