"""Mass-flow laws: where the mass a body sheds (``m' < 0``) goes, or where gained mass comes from.

Three instances of one mechanism, the momentum balance of the body and the mass that crosses its
boundary (Meshchersky): with ``w`` the absolute velocity of the crossing mass,
``d(m v_c)/dt = F + m' w`` (so ``m a_c = F + m' (w - v_c)``) and, about the mass centre in body
axes, the angular momentum the crossing mass carries (docs/method.md, "Mass flow"):

* :data:`PAPER` (``"paper"``): the shed mass ends at rest in the ground frame, ``w = 0`` and no
  angular momentum: ``d(m v)/dt = F``, ``d(I w)/dt (+ w x I w) = M``.  What Nielsen's and
  Lagrange's forms give with ``m(t)``, ``I(t)`` inside ``T``; the paper's law.
* :data:`COMOVING` (``"comoving"``): the shed mass leaves with the body's own velocity field, from
  wherever the mass and inertia laws say: ``m a_c = F`` and ``I w' (+ w x I w) = M`` (it takes its
  momentum ``m' v_c`` and its angular momentum ``(dI/dt) w``).
* :class:`Ejection` ``(velocity, point)``: the mass leaves (or arrives) at the body point ``point``
  (from the mass centre) with ``velocity`` relative to the body there, both in body axes, so
  ``w = v_c + R (velocity + w_B x point)``: ``m a_c = F + m' R (velocity + w_B x point)`` and
  ``d(I w)/dt (+ w x I w) = M + m' point x (velocity + w_B x point)``: the thrust, its moment
  about the mass centre, and the jet damping of mass that leaves at an offset point.

``Ejection((0, 0))`` (planar) / ``Ejection((0, 0, 0))`` translates as ``comoving`` does; its rotation
is the paper's (mass leaving at the mass centre takes no angular momentum about it).  The two
agree whenever the inertia changes as shedding mass at ``point`` changes it,
``dI/dt = m' (|p|^2 1 - p p^T)`` (then ``(dI/dt) w = m' p x (w x p)``): for a particle, a body of
constant inertia, or a consistent inertia law.
"""
from __future__ import annotations

from typing import Sequence

import sympy as sp

from .errors import ModelError

#: the names of the named laws
MASS_FLOW_LAWS = ("paper", "comoving")


class MassFlow:
    """A mass-flow law; :meth:`text` is its canonical text for the code-cache key."""

    name = "mass flow"

    def text(self, expression_text) -> str | None:
        """The canonical text of everything the generated code depends on; None: not cacheable
        (a subclass that does not define its own text is never taken from the cache)."""
        return None

    def __str__(self):
        return self.name


class Paper(MassFlow):
    name = "paper"

    def text(self, expression_text):
        return "paper" if type(self) is Paper else None


class Comoving(MassFlow):
    name = "comoving"

    def text(self, expression_text):
        return "comoving" if type(self) is Comoving else None


class Ejection(MassFlow):
    """Mass that leaves (``m' < 0``) or arrives (``m' > 0``) with ``velocity`` [m/s] relative to the
    body at ``point`` [m] from the mass centre, both in body axes: ``(y, z)`` components for a
    planar body, ``(x, y, z)`` for a spatial one; ``point`` None is the mass centre.  Components are
    numbers or expressions in law symbols, coordinates and ``t``."""

    name = "ejection"

    def __init__(self, velocity: Sequence, point: Sequence | None = None):
        try:
            self.velocity = tuple(sp.sympify(c) for c in velocity)
            self.point = None if point is None else tuple(sp.sympify(c) for c in point)
        except (TypeError, sp.SympifyError):
            raise ModelError(f"Ejection: velocity and point are sequences of numbers or "
                             f"expressions, got {velocity!r}, {point!r}") from None
        if len(self.velocity) not in (2, 3) or (self.point is not None
                                                and len(self.point) != len(self.velocity)):
            raise ModelError(f"Ejection: velocity (and point) need 2 components (y, z) for a planar "
                             f"body or 3 (x, y, z) for a spatial one, got {len(self.velocity)}"
                             + (f" and {len(self.point)}" if self.point is not None else ""))

    @property
    def offset(self) -> tuple:
        """``point``, the mass centre (zeros) when None."""
        return self.point if self.point is not None else (sp.S.Zero,) * len(self.velocity)

    def with_expressions(self, convert) -> "Ejection":
        """A copy whose components went through ``convert`` (the model's symbol canonicaliser)."""
        return type(self)([convert(c) for c in self.velocity],
                          None if self.point is None else [convert(c) for c in self.point])

    def text(self, expression_text):
        if type(self) is not Ejection:
            return None
        return (f"ejection velocity={expression_text(self.velocity)} "
                f"point={expression_text(self.offset)}")

    def __str__(self):
        def fmt(v):
            return "(" + ", ".join(f"{float(c):g}" if c.is_number else str(c) for c in v) + ")"
        return (f"ejection at {fmt(self.velocity)} m/s"
                + ("" if self.point is None else f" from {fmt(self.point)} m"))

    def __repr__(self):
        return f"Ejection({self.velocity!r}, {self.point!r})"


PAPER, COMOVING = Paper(), Comoving()


def as_mass_flow(law) -> MassFlow:
    """``law`` as a :class:`MassFlow`: a name of :data:`MASS_FLOW_LAWS` or an instance."""
    if isinstance(law, MassFlow):
        return law
    if law == "paper":
        return PAPER
    if law == "comoving":
        return COMOVING
    raise ModelError(f"mass_flow must be one of {', '.join(MASS_FLOW_LAWS)} or a "
                     f"harness.model.Ejection(velocity, point), got {law!r}")


def flow_text(law, expression_text) -> str | None:
    """The cache text of a body's or model's law as given (a name is its own text)."""
    if law is None or isinstance(law, str):
        return str(law)
    return law.text(expression_text)
