"""Command-line argument types shared by the subcommands (``run``, ``check``, ``sweep``): ``--set``
items and positive numbers, bad ones as one-line errors."""
from __future__ import annotations

import argparse
import math

from solvers.base import parse_number

from .errors import InputError


def parse_sets(items) -> dict:
    """``['k=v', ...]`` -> dict; a malformed item is bad input."""
    out = {}
    for it in items or []:
        if "=" not in it:
            raise InputError(f"--set {it!r} is not KEY=VALUE")
        k, v = it.split("=", 1)
        out[k.strip()] = v.strip()
    return out


def positive_float(name):
    """argparse type: a finite number > 0."""
    def conv(text):
        try:
            v = parse_number(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"{text!r} is not a number") from None
        if not math.isfinite(v) or v <= 0:
            raise argparse.ArgumentTypeError(f"must be a finite number > 0, got {text}")
        return v
    return conv
