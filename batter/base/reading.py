"""Reading an input file whole, safely: a regular file of bounded size, or one clear error.

A user may name anything as an input: a FIFO (opening it would wait for a writer forever), a
device (``/dev/zero`` never ends), a directory, a file of gigabytes. Every input reader goes
through ``read_bytes`` so that each of these is one line, not a hang or an exhausted memory.
"""

from __future__ import annotations

import json
import os
import stat
from pathlib import Path
from typing import Any, NoReturn

from batter.base.errors import BatterError

MAX_INPUT_BYTES = 64 * 1024 * 1024
"""Largest input file read whole (bytes): a 40 s trace at 50 Hz is about 0.5 MB."""


def read_bytes(
    path: Path | str,
    what: str,
    limit: int = MAX_INPUT_BYTES,
    error: type[BatterError] = BatterError,
) -> bytes:
    """The bytes of the regular file ``path`` (``what`` names it in errors, e.g. "trace"),
    at most ``limit`` of them; ``error`` (a BatterError) if it is missing, not a regular
    file, unreadable or larger."""
    path = Path(path)
    try:
        # O_NONBLOCK: opening a FIFO must not wait for a writer before it can be refused.
        fd = os.open(path, os.O_RDONLY | os.O_NONBLOCK)
    except FileNotFoundError:
        raise error(f"no {what} at {path}") from None
    except OSError as e:
        raise error(f"cannot read {what} {path}: {e.strerror or e}") from None
    try:
        if not stat.S_ISREG(os.fstat(fd).st_mode):
            raise error(f"{what} {path} is not a regular file")
        with os.fdopen(fd, "rb", closefd=False) as f:
            data = f.read(limit + 1)
    except OSError as e:
        raise error(f"cannot read {what} {path}: {e.strerror or e}") from None
    finally:
        os.close(fd)
    if len(data) > limit:
        raise error(f"{what} {path} is over {limit} bytes")
    return data


def read_text(
    path: Path | str,
    what: str,
    limit: int = MAX_INPUT_BYTES,
    error: type[BatterError] = BatterError,
) -> str:
    """``read_bytes`` decoded as UTF-8, or ``error`` if it is not UTF-8 text."""
    try:
        return read_bytes(path, what, limit, error).decode("utf-8")
    except UnicodeDecodeError:
        raise error(f"{what} {path} is not UTF-8 text") from None


MAX_INT_DIGITS = 30
"""Most digits of an integer in a JSON input: more is no count, seed or figure of ours, and
turning it into a float would overflow."""


def strict_json(text: str) -> Any:
    """``text`` parsed as strict JSON: no NaN or Infinity, no integer of more than
    ``MAX_INT_DIGITS`` digits, no key twice in one object (Python's parser keeps the last one
    silently), nesting Python can follow. ValueError or RecursionError otherwise."""

    def refuse_constant(name: str) -> NoReturn:
        raise ValueError(f"{name} is not a JSON number")

    def bounded_int(digits: str) -> int:
        if len(digits.lstrip("-")) > MAX_INT_DIGITS:
            raise ValueError(f"an integer of {len(digits)} digits")
        return int(digits)

    def once(pairs: list[tuple[str, Any]]) -> dict[str, Any]:
        out: dict[str, Any] = {}
        for k, v in pairs:
            if k in out:
                raise ValueError(f"key {k[:40]!r} given twice in one object")
            out[k] = v
        return out

    return json.loads(
        text, parse_constant=refuse_constant, parse_int=bounded_int, object_pairs_hook=once
    )


def read_json(
    path: Path | str,
    what: str,
    limit: int = MAX_INPUT_BYTES,
    error: type[BatterError] = BatterError,
) -> Any:
    """``read_text`` parsed as ``strict_json``, or ``error``."""
    text = read_text(path, what, limit, error)
    try:
        return strict_json(text)
    except (ValueError, RecursionError) as e:
        why = "it nests too deeply" if isinstance(e, RecursionError) else str(e)
        raise error(f"{what} {path} is not readable JSON: {why}") from None
