"""How a number shown in the README or a doc page is compared with what the command prints.

Numbers at round-off differ between CPUs (OpenBLAS picks its kernel per CPU, and the kernels round
differently), so a shown output is never compared bit for bit.  Two forms are used on the pages:

* ``key=VALUE`` (``delta_E=4.069e-05``, ``t=5.05s``, ``max|C|=2.872e-05J``): a value far above
  round-off.  It matches when the printed value is within **one unit in the last digit shown**
  (``4.060e-11`` accepts 4.059e-11 .. 4.061e-11): the printed value's own rounding and a flip of
  that digit by round-off drift.  Show only digits that round-off cannot move by more than one unit
  (the adaptive runs' ``delta_E`` moves by about 1e-5 relative between kernels, so four digits are
  safe; a ``delta_E`` at 1e-14 moves by 40 %).
* ``key~VALUE`` (``delta_E~2e-14``): "about VALUE", a value at round-off.  It matches when the
  printed value is at most ten times VALUE: an upper bound, so a regression from round-off to a
  truncation error is still caught, while the CPU-dependent digits are not pinned.

Non-numeric values (``status=ok``, ``events_agree=True``) must be equal.
"""
from __future__ import annotations

import math
import re

#: an "about" value (``~``) at round-off may be printed up to this factor above the shown one
ABOUT_FACTOR = 10.0

_NUMBER = re.compile(r"^[+-]?(\d+\.?\d*|\.\d+)([eE][+-]?\d+)?$")
_TOKEN = re.compile(r"^(?P<key>[^=~\s]+)(?P<op>[=~])(?P<val>\S+)$")


def _number(text: str) -> str | None:
    """The numeric part of a shown value (a unit ``J`` or ``s`` stripped), or None."""
    core = text.rstrip("Js") if text[-1:] in "Js" else text
    return core if _NUMBER.match(core) else None


def last_digit_unit(number: str) -> float:
    """The value of one unit in the last digit of ``number`` as written (``4.060e-11`` -> 1e-14)."""
    mant, _, exp = number.lower().partition("e")
    decimals = len(mant.split(".", 1)[1]) if "." in mant else 0
    return 10.0 ** ((int(exp) if exp else 0) - decimals)


def value_matches(shown: str, printed: str, about: bool = False) -> bool:
    """``shown`` (as on the page) against ``printed`` (as the command prints it); see the module."""
    s, p = _number(shown), _number(printed)
    if s is None or p is None:
        return shown == printed
    v, w = float(s), float(p)
    if about:
        return math.isfinite(w) and abs(w) <= ABOUT_FACTOR * abs(v)
    return abs(w - v) <= last_digit_unit(s) * (1 + 1e-9)


def token(text: str):
    """``(key, op, value)`` of a ``key=value`` or ``key~value`` token, else None."""
    m = _TOKEN.match(text)
    return (m["key"], m["op"], m["val"]) if m else None


def mismatches(shown: str, printed_line: str) -> list[str]:
    """The ``key=value`` / ``key~value`` tokens of ``shown`` that ``printed_line`` does not match."""
    got = {}
    for kv in printed_line.split():
        tk = token(kv)
        if tk and tk[1] == "=":
            got.setdefault(tk[0], tk[2])
    bad = []
    for kv in shown.split():
        tk = token(kv)
        if tk is None:
            continue
        key, op, val = tk
        if key not in got or not value_matches(val, got[key], about=(op == "~")):
            bad.append(kv)
    return bad


def has_numbers(fragment: str) -> bool:
    """Whether ``fragment`` holds a ``key=number`` or ``key~number`` token."""
    return any((tk := token(w)) and _number(tk[2]) is not None for w in fragment.split())


def fragment_in(fragment: str, output: str) -> bool:
    """Whether the tokens of ``fragment`` appear consecutively on one line of ``output``, its numeric
    ``key=value`` / ``key~value`` tokens matched as above and the other tokens exactly."""
    want = fragment.split()
    for line in output.splitlines():
        words = line.split()
        for i in range(len(words) - len(want) + 1):
            if all(_word_matches(w, words[i + j]) for j, w in enumerate(want)):
                return True
    return False


def _word_matches(shown: str, printed: str) -> bool:
    tk, tp = token(shown), token(printed)
    if tk and tp and tp[1] == "=" and tk[0] == tp[0] and _number(tk[2]) is not None:
        return value_matches(tk[2], tp[2], about=(tk[1] == "~"))
    return shown == printed
