"""The recursive generator: Newton-Euler and the articulated-body algorithm over a joint tree
(:mod:`harness.tree`), extended to time-varying mass, with the checking function's rates, compiled
once for every tree (docs/recursive.md)."""
from .problem import RecursiveProblem

__all__ = ["RecursiveProblem"]
