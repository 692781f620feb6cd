"""A long chain as a joint tree (harness.tree): ``links`` rods on hinges about x and y in turn,
hanging from the ground, each draining ``leak`` kg/s, a spring and a damper on every hinge.

It runs on either generator (``--generator nielsen|recursive|auto``; ``auto`` takes the recursive
one above 8 bodies):

    python -m harness run examples/long_chain.py:LongChain --set links=64 --solver rk4 --h 1e-3
    python -m harness run examples/long_chain.py:LongChain --set links=4 --generator nielsen

Units SI: masses [kg], lengths [m], angles [rad], stiffness [N m/rad], damping [N m s/rad].
"""
from __future__ import annotations

import math

from harness.case import Case, InputError
from harness.laws import Linear
from harness.tree import Revolute, Tree


def chain_tree(links: int, mass: float = 1.0, length: float = 0.5, leak: float = 0.0,
               stiffness: float = 0.0, damping: float = 0.0, mass_flow: str = "paper") -> Tree:
    """The chain's :class:`Tree`: rod ``k`` (thin, ``I = m l^2 / 12`` about its centre) hangs by a
    hinge about ``x`` (even ``k``) or ``y`` (odd ``k``) at the end of rod ``k - 1``."""
    tree = Tree(f"long-chain-{links}", mass_flow=mass_flow)
    I = mass * length ** 2 / 12.0
    for k in range(links):
        tree.add_body(f"rod{k}", None if k == 0 else f"rod{k - 1}",
                      Revolute((1.0, 0.0, 0.0) if k % 2 == 0 else (0.0, 1.0, 0.0)),
                      offset=(0.0, 0.0, 0.0 if k == 0 else -length),
                      mass=Linear(mass, -leak) if leak else mass, com=(0.0, 0.0, -0.5 * length),
                      inertia=(I, I, 1e-3 * I), coordinate=f"q{k}")
        if stiffness or damping:
            tree.add_joint_spring(f"q{k}", stiffness, 0.0, damping=damping)
    return tree


class LongChain(Case):
    name = "long-chain"
    description = "a chain of rods on alternating hinges (harness.tree): either generator"
    params = {"links": 16, "mass": 1.0, "length": 0.5, "leak": 0.05, "stiffness": 2.0,
              "damping": 0.01, "angle": 0.3, "mass_flow": "paper", "t_end": 10.0}
    choices = {"mass_flow": ("paper", "comoving")}
    param_info = {"links": ("", "number of rods, 1..512"), "mass": ("kg", "initial mass of each rod"),
                  "length": ("m", "length of each rod"),
                  "leak": ("kg/s", "mass each rod loses per second"),
                  "stiffness": ("N m/rad", "spring on every hinge"),
                  "damping": ("N m s/rad", "damper on every hinge"),
                  "angle": ("rad", "amplitude of the initial angles, angle sin(k + 1)"),
                  "mass_flow": ("", "paper | comoving: the rods' mass-flow law"),
                  "t_end": ("s", "end time")}
    state_params = ("angle", "t_end")
    h = 1e-3

    def check_params(self, p):
        if not 1 <= p["links"] <= 512:
            raise InputError(f"links={p['links']} must be 1..512")
        if p["mass"] - p["leak"] * p["t_end"] <= 0:
            raise InputError(f"leak={p['leak']} kg/s empties a rod of {p['mass']} kg before "
                             f"t_end={p['t_end']} s")

    def build_tree(self, p):
        return chain_tree(int(p["links"]), p["mass"], p["length"], p["leak"], p["stiffness"],
                          p["damping"], p["mass_flow"])

    def initial_state(self, problem, p):
        n = int(p["links"])
        return [p["angle"] * math.sin(k + 1) for k in range(n)], [0.0] * n
