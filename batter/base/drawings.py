"""A report's figures drawn side by side: they are independent of one another, and each takes
a core for a few tenths of a second, so two cores draw a page's worth in about half the time.

Each figure is drawn in a process forked from this one (matplotlib holds the GIL while it
draws, so threads would not overlap). A fork is only safe with no other thread running, so a
process that has one, or a platform without ``fork``, draws them one after another in order:
the figures are the same either way, only their wall time differs.

The command stays the one that stops: a drawing process ignores Ctrl-C (which the terminal
sends to the whole process group) and dies of SIGTERM, and it is killed when the command ends,
even by ``kill -9``. A drawing process that dies midway (out of memory) costs nothing but time:
every figure is then drawn again here.
"""

from __future__ import annotations

import multiprocessing
import os
import signal
import threading
from collections.abc import Callable
from concurrent.futures import Future, ProcessPoolExecutor
from concurrent.futures.process import BrokenProcessPool
from typing import Any

WORKERS = 2
"""Processes drawing at once, at most (the machines here have two cores)."""


class Drawings:
    """Figure-drawing calls collected while a page is built, then made together by ``run``.

    A call's return value is not kept: a figure is what it writes. An error in any call is
    raised by ``run``, as the call itself would have raised it, after every call has ended."""

    def __init__(self, workers: int | None = None) -> None:
        self.workers = min(workers or WORKERS, os.cpu_count() or 1)
        self._calls: list[tuple[Callable[..., Any], tuple[Any, ...], dict[str, Any]]] = []

    def add(self, draw: Callable[..., Any], *args: Any, **kwargs: Any) -> None:
        """Draw ``draw(*args, **kwargs)`` when the page's figures are drawn; ``draw`` and its
        arguments must pickle (a module's function, data classes, arrays)."""
        self._calls.append((draw, args, kwargs))

    def run(self, meanwhile: Callable[[], Any] | None = None) -> Any:
        """Make every call collected, and ``meanwhile()`` in this process while they are made
        (for work that must stay here, e.g. an offscreen GL context); returns what it returns."""
        calls, self._calls = self._calls, []
        if not self._forkable() or len(calls) < 2:
            _draw_here(calls)
            return meanwhile() if meanwhile is not None else None
        context = multiprocessing.get_context("fork")
        pool = ProcessPoolExecutor(
            min(self.workers, len(calls)),
            mp_context=context,
            initializer=_worker_start,
            initargs=(os.getpid(),),
        )
        futures: list[Future[Any]] = []
        try:
            futures = [pool.submit(draw, *args, **kwargs) for draw, args, kwargs in calls]
            here = meanwhile() if meanwhile is not None else None
            errors = [e for f in futures if (e := f.exception()) is not None]
        except BaseException:
            # A stop or an error here: nothing more is drawn, and no worker is left behind.
            pool.shutdown(wait=True, cancel_futures=True)
            raise
        pool.shutdown(wait=True)
        if any(isinstance(e, BrokenProcessPool) for e in errors):
            _draw_here(calls)  # a worker died; each figure is rewritten whole, in order
        elif errors:
            raise errors[0]
        return here

    def _forkable(self) -> bool:
        return (
            self.workers > 1
            and "fork" in multiprocessing.get_all_start_methods()
            and threading.active_count() == 1
        )


def _draw_here(calls: list[tuple[Callable[..., Any], tuple[Any, ...], dict[str, Any]]]) -> None:
    for draw, args, kwargs in calls:
        draw(*args, **kwargs)


def _worker_start(parent: int) -> None:
    """In a drawing process forked from ``parent``: the command handles the stops (its
    handlers came along with the fork), and its end ends this process (Linux's parent-death
    signal)."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    signal.signal(signal.SIGTERM, signal.SIG_DFL)
    try:
        import ctypes

        libc = ctypes.CDLL(None, use_errno=True)
        pr_set_pdeathsig = 1
        libc.prctl(pr_set_pdeathsig, signal.SIGKILL)
    except (OSError, AttributeError):  # not Linux: no such call
        pass
    if os.getppid() != parent:  # the command ended before the call above: end now
        os._exit(0)
