"""Ctrl-C and SIGTERM held from an installed command's first line of its own.

An entry module imports this before anything else; ``launch`` lets the held signals through
once the program has loaded, so that one arriving while the modules load ends the command in
one line, as later (``batter.base.cli``). Only what comes before the entry module, the
interpreter's own start, stays the interpreter's.
"""

from __future__ import annotations

import signal

HELD = frozenset({signal.SIGINT, signal.SIGTERM})

before: set[int] | None = None
"""The signal mask the command started with, while HELD is added to it; None when not held."""


def hold() -> None:
    global before
    if before is None and hasattr(signal, "pthread_sigmask"):
        before = {int(s) for s in signal.pthread_sigmask(signal.SIG_BLOCK, HELD)}


def hold_to_the_end(code: int) -> int:
    """``code``, with Ctrl-C and SIGTERM held from now on: an installed command has ended and
    said so, and a stop while the interpreter shuts down could only kill it by the signal
    (exit 143, no line) or pass unsaid. The entry functions call it; a caller in the same
    process (a test) keeps its signals."""
    if hasattr(signal, "pthread_sigmask"):
        signal.pthread_sigmask(signal.SIG_BLOCK, HELD)
    return code
