"""What every command line tool here shares: one-line errors with exit code 2, and an end
without a traceback on Ctrl-C, SIGTERM or a closed pipe."""

from __future__ import annotations

import argparse
import errno
import io
import math
import os
import re
import signal
import sys
import threading
from collections.abc import Callable
from types import FrameType
from typing import Any, NoReturn

from batter.base import early, plot_cache
from batter.base.errors import BatterError
from batter.base.numbers import decimal_float, decimal_int

EXIT_USAGE = 2


NEGATIVE_NUMBER = re.compile(r"^-(?:(?:\d+\.?\d*|\.\d+)(?:[eE][-+]?\d+)?|inf(?:inity)?|nan)$", re.I)
"""What argparse takes for a negative number rather than an option: its own pattern misses
exponents and infinities, so ``--target -1e-300`` or ``--seed -inf`` would read as an option."""


class ArgumentParser(argparse.ArgumentParser):
    """argparse, but a bad argument is one line on stderr (no usage block) and exit code 2."""

    def __init__(self, *args: Any, **kwargs: Any) -> None:
        super().__init__(*args, **kwargs)
        self._negative_number_matcher = NEGATIVE_NUMBER

    def error(self, message: str) -> NoReturn:
        print(f"{self.prog}: error: {one_line(message)}", file=sys.stderr)
        raise SystemExit(EXIT_USAGE)

    def _print_message(self, message: str, file: Any = None) -> None:
        # argparse drops an OSError here: --help into a closed stdout would exit 0 silently.
        if message:
            (file or sys.stderr).write(message)


def non_negative_int(text: str) -> int:
    try:
        v = decimal_int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not an integer") from None
    if v < 0:
        raise argparse.ArgumentTypeError(f"{v} is negative")
    return v


MAX_ROLLOUTS = 1024
"""Most noisy rollouts per stroke any command runs: each holds a ball path in memory."""
MAX_SEED = 2**32 - 1
"""Largest seed any command takes: NumPy's and Optuna's generators take 32-bit seeds."""


def seed_int(text: str) -> int:
    v = non_negative_int(text)
    if v > MAX_SEED:
        raise argparse.ArgumentTypeError(f"{v} is above the largest seed, {MAX_SEED}")
    return v


def positive_int(text: str) -> int:
    v = non_negative_int(text)
    if v == 0:
        raise argparse.ArgumentTypeError("must be at least 1")
    return v


def finite_float(text: str) -> float:
    try:
        v = decimal_float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not a number") from None
    if not math.isfinite(v):
        raise argparse.ArgumentTypeError(f"{text!r} is not finite")
    return v


def pixel_pair(text: str) -> tuple[float, float]:
    """``PX`` or ``PX,PY``: one value applies to x only."""
    parts = text.split(",")
    if len(parts) > 2:
        raise argparse.ArgumentTypeError(f"{text!r} is not PX or PX,PY")
    vals = [finite_float(p) for p in parts]
    return (vals[0], vals[1] if len(vals) == 2 else 0.0)


EXIT_INTERRUPTED = 130
"""Exit code after Ctrl-C or SIGTERM (128 + SIGINT)."""
EXIT_BROKEN_PIPE = 141
"""Exit code when the reader of stdout went away (128 + SIGPIPE), as a shell reports a program
that the pipe killed: ``set -o pipefail`` still sees that the output was cut short."""


def run(prog: str, body: Callable[[], int]) -> int:
    """Run ``body`` as a whole command, and return its exit code:

    - a BatterError is one line on stderr, exit code 2;
    - Ctrl-C, or SIGTERM (treated as Ctrl-C, so cleanup runs), is one line, exit code 130;
    - stdout closed by its reader (``batter-play | head -1``) ends the command quietly, exit
      code 141; its outputs are not written, as for any interrupted run.
    """
    if sys.stdout is None:  # started with stdout closed: a print fails as any write would
        sys.stdout = _ClosedStdout()
    previous = _terminate_as_interrupt()
    interrupt = _remember_interrupts()
    if not _DEPTH:  # a command's own run inside an installed command's is the same command
        _STOPPED.clear()
        _SAID.clear()
    _DEPTH.append(prog)
    unraisable = sys.unraisablehook
    sys.unraisablehook = _stop_or(unraisable)
    stops: tuple[Any, Any] | None = None
    try:
        code = body()
        sys.stdout.flush()  # so that a closed pipe shows here, not at the interpreter's exit
        if code == EXIT_INTERRUPTED or _STOPPED.is_set():
            # A stop the command handled itself (a search keeps what it did), or one that a
            # library swallowed (a KeyboardInterrupt raised inside a weakref callback is only
            # "ignored"): the command still ends as a stopped one, and says so on stderr.
            return _interrupted(prog)
        return code
    except BatterError as e:
        # One line, whatever a path or a value in the message holds.
        print(f"{prog}: error: {one_line(str(e))}", file=sys.stderr)
        return EXIT_USAGE
    except KeyboardInterrupt:
        if threading.current_thread() is threading.main_thread():
            stops = (signal.getsignal(signal.SIGINT), signal.getsignal(signal.SIGTERM))
        return _interrupted(prog)
    except BrokenPipeError:
        _stdout_to_nowhere()
        return EXIT_BROKEN_PIPE
    except OSError as e:
        if e.filename is not None:
            # A path no reader here foresaw (a name over the system's limit, a folder that may
            # not be listed): it is named, whether it was to be read or written.
            where = one_line(os.fsdecode(e.filename))
            print(f"{prog}: error: {where}: {e.strerror or e}", file=sys.stderr)
            return EXIT_USAGE
        # What a command writes to files fails as a BatterError; this is stdout itself (a full
        # disk behind it, a closed descriptor).
        _stdout_to_nowhere()
        print(f"{prog}: error: cannot write its output: {e.strerror or e}", file=sys.stderr)
        return EXIT_USAGE
    finally:
        _DEPTH.pop()
        sys.unraisablehook = unraisable
        if interrupt is not None:
            signal.signal(signal.SIGINT, interrupt)
        if stops is not None:  # a caller in the same process (a test) gets its handlers back
            signal.signal(signal.SIGINT, stops[0])
            signal.signal(signal.SIGTERM, stops[1])
        if previous is not None:
            signal.signal(signal.SIGTERM, previous)


class _ClosedStdout(io.TextIOBase):
    """stdout of a command started without one: as ``ls >&-`` does, what it would print is an
    error (EBADF), not lost in silence."""

    def write(self, text: str) -> int:
        raise OSError(errno.EBADF, "stdout is closed")

    def flush(self) -> None:
        pass


def _interrupted(prog: str) -> int:
    """The command is ending on a stop: further stops are ignored, so that one repeated while
    this line is written cannot end the process in a traceback."""
    while True:
        try:
            if threading.current_thread() is threading.main_thread():
                signal.signal(signal.SIGINT, signal.SIG_IGN)
                signal.signal(signal.SIGTERM, signal.SIG_IGN)
            if not _SAID.is_set():
                _SAID.set()
                print(f"{prog}: interrupted", file=sys.stderr)
            return EXIT_INTERRUPTED
        except KeyboardInterrupt:
            continue


def _stdout_to_nowhere() -> None:
    """As Python's documentation advises for a closed pipe: what is still buffered for stdout
    goes nowhere, instead of failing again when the interpreter flushes it on exit."""
    try:
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, sys.stdout.fileno())
        os.close(devnull)
    except (OSError, ValueError, AttributeError):  # no file descriptor (captured, replaced)
        pass


LONG_DIGITS = re.compile(r"[0-9]{41,}")
"""A run of digits too long to be read (an integer of 200 digits from someone's file)."""
LONG_WORD = re.compile(r"\S{201,}")
"""A run of characters without a space too long to be read (a 500,000-character value from
someone's file); a path or a value that long is cut to its first 100."""
LINE_CHARS = 2000
"""Most characters of one message line: what a terminal user can still read."""


def one_line(message: str) -> str:
    """``message`` as one line a terminal shows as it is: every control character (a line
    break, an escape sequence, which a file name or anyone's file may hold) written out as
    Python writes it (``\\n``, ``\\x1b``), any run of digits too long to read cut to its
    first 20 and its length, any word of over 200 characters to its first 100, and the whole
    to ``LINE_CHARS``."""
    message = LONG_DIGITS.sub(lambda m: f"{m.group()[:20]}...({len(m.group())} digits)", message)
    message = LONG_WORD.sub(lambda m: f"{m.group()[:100]}...({len(m.group())} characters)", message)
    line = "".join(c if c.isprintable() else repr(c)[1:-1] for c in message)
    return line if len(line) <= LINE_CHARS else f"{line[:LINE_CHARS]}...({len(line)} characters)"


_STOPPED = threading.Event()
"""Set by a Ctrl-C or SIGTERM that reached this process's default handlers while ``run`` ran."""
_SAID = threading.Event()
"""Set once the command has said that it was interrupted."""
_DEPTH: list[str] = []
"""The ``run`` calls under way, outermost first."""


def _on_interrupt(signum: int, frame: FrameType | None) -> None:
    _STOPPED.set()
    raise KeyboardInterrupt


def _stop_or(hook: Callable[[Any], object]) -> Callable[[Any], None]:
    """Python's hook for an exception it cannot raise (in a weakref callback, a finalizer): a
    stop that lands there is remembered, not printed as 'Exception ignored'; anything else goes
    to ``hook``, the one before."""

    def stop_or_report(info: Any) -> None:
        if isinstance(info.exc_value, KeyboardInterrupt):
            _STOPPED.set()
        else:
            hook(info)

    return stop_or_report


def _remember_interrupts() -> Any:
    """Put ``_on_interrupt`` in the place of Python's own Ctrl-C handler; return the handler to
    restore, if one was replaced. A handler a caller set (a test's, a search's) stays."""
    if threading.current_thread() is not threading.main_thread():
        return None
    if signal.getsignal(signal.SIGINT) is not signal.default_int_handler:
        return None
    return signal.signal(signal.SIGINT, _on_interrupt)


def _on_terminate(signum: int, frame: FrameType | None) -> None:
    # Whatever Ctrl-C does now, SIGTERM does: a search's gentle stop, or KeyboardInterrupt.
    handler = signal.getsignal(signal.SIGINT)
    if callable(handler):
        handler(signal.SIGINT, frame)
    else:
        _STOPPED.set()
        raise KeyboardInterrupt


def _terminate_as_interrupt() -> Any:
    """Route SIGTERM to the SIGINT handler; return the handler to restore, if one was replaced.
    A SIGTERM that the parent ignores stays ignored; outside the main thread nothing changes."""
    if threading.current_thread() is not threading.main_thread():
        return None
    if signal.getsignal(signal.SIGTERM) is not signal.SIG_DFL:
        return None
    return signal.signal(signal.SIGTERM, _on_terminate)


def launch(prog: str, module: str) -> int:
    """An installed command: import ``module`` and run its ``main`` inside ``run``, so that an
    interrupt while the heavy modules load is handled like one later.

    Ctrl-C and SIGTERM are held while the modules load: a KeyboardInterrupt raised inside an
    extension module's initialisation (MuJoCo's) comes out as an ImportError. Held, the signal
    arrives as soon as the import is done, and ends the command in one line as any other."""

    plot_cache.ensure_writable()

    def body() -> int:
        if not hasattr(signal, "pthread_sigmask"):  # no signal masks on this platform
            return int(_import(module).main())
        held = set(early.HELD)
        # Held already by the entry module, from its first line, or held here from now.
        old = (
            early.before
            if early.before is not None
            else signal.pthread_sigmask(signal.SIG_BLOCK, held)
        )
        early.before = None
        try:
            program = _import(module)
        finally:
            # Both kinds may be pending; unmasked, each would run its handler, the second
            # inside the first one's handling. Take them here, and stop once.
            caught = False
            while signal.sigpending() & held:
                info = signal.sigtimedwait(held, 0)
                # One the parent ignores (a script's background job ignores Ctrl-C) stays so.
                if info is not None and signal.getsignal(info.si_signo) is not signal.SIG_IGN:
                    caught = True
            signal.pthread_sigmask(signal.SIG_SETMASK, old)
        if caught:
            raise KeyboardInterrupt
        return int(program.main())

    return run(prog, body)


def _import(module: str) -> Any:
    from importlib import import_module

    try:
        return import_module(module)
    except RuntimeError as e:
        # MuJoCo refuses an unknown MUJOCO_GL as it loads, before any command can run.
        if "MUJOCO_GL" in str(e):
            raise BatterError(f"{e} (unset it, or set egl, osmesa or glfw)") from None
        raise


def add_seed(ap: argparse.ArgumentParser, default: int | None, what: str = "seed") -> None:
    """``--seed``: the same range and the same check in every command."""
    shown = "" if default is None else f" (default {default})"
    ap.add_argument("--seed", type=seed_int, default=default, help=f"{what}, 0..{MAX_SEED}{shown}")


def add_rollouts(ap: argparse.ArgumentParser, default: int | None) -> None:
    """``--rollouts``: noisy rollouts per stroke, bounded so that memory stays bounded."""
    shown = "" if default is None else f" (default {default})"
    ap.add_argument(
        "--rollouts",
        type=bounded_int(1, MAX_ROLLOUTS),
        default=default,
        help=f"noisy rollouts per stroke, 1..{MAX_ROLLOUTS}{shown}",
    )


def bounded_int(lo: int, hi: int) -> Callable[[str], int]:
    def parse(text: str) -> int:
        v = non_negative_int(text)
        if not lo <= v <= hi:
            raise argparse.ArgumentTypeError(f"{v} is outside {lo}..{hi}")
        return v

    return parse
