"""Numbers read from text that a person wrote: plain ASCII decimals only.

Python's ``int`` and ``float`` also read ``1_0`` as 10 and any Unicode digits (``١٢`` as 12):
forms that no one means as a number in a command line or a CSV cell, and that would pass
silently. Surrounding blanks are allowed, and ``inf`` and ``nan`` still read, so that a caller
can say *not finite* rather than *not a number*.
"""

from __future__ import annotations

import re

_INT = re.compile(r"[+-]?[0-9]+", re.ASCII)
_FLOAT = re.compile(
    r"[+-]?(?:(?:[0-9]+\.?[0-9]*|\.[0-9]+)(?:[eE][+-]?[0-9]+)?|inf|infinity|nan)",
    re.ASCII | re.IGNORECASE,
)


def decimal_int(text: str) -> int:
    """``text`` as an integer, or ValueError."""
    s = text.strip()
    if not _INT.fullmatch(s):
        raise ValueError(f"not a decimal integer: {text!r}")
    return int(s)


def decimal_float(text: str) -> float:
    """``text`` as a number, or ValueError."""
    s = text.strip()
    if not _FLOAT.fullmatch(s):
        raise ValueError(f"not a decimal number: {text!r}")
    return float(s)
