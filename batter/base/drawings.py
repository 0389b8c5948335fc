"""A report's figures drawn side by side: they are independent of one another, and each takes
a core for a few tenths of a second, so two cores draw a page's worth in about half the time.

Each figure is drawn in a process forked from this one (matplotlib holds the GIL while it
draws, so threads would not overlap). A fork is only safe with no other thread running, so a
process that has one, or a platform without ``fork``, draws them one after another in order:
the figures are the same either way, only their wall time differs.
"""

from __future__ import annotations

import multiprocessing
import os
import threading
from collections.abc import Callable
from concurrent.futures import Future, ProcessPoolExecutor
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
            for draw, args, kwargs in calls:
                draw(*args, **kwargs)
            return meanwhile() if meanwhile is not None else None
        context = multiprocessing.get_context("fork")
        futures: list[Future[Any]] = []
        with ProcessPoolExecutor(min(self.workers, len(calls)), mp_context=context) as pool:
            try:
                futures = [pool.submit(draw, *args, **kwargs) for draw, args, kwargs in calls]
                here = meanwhile() if meanwhile is not None else None
            except BaseException:
                for f in futures:
                    f.cancel()
                raise
            errors = [e for f in futures if (e := f.exception()) is not None]
        if errors:
            raise errors[0]
        return here

    def _forkable(self) -> bool:
        return (
            self.workers > 1
            and "fork" in multiprocessing.get_all_start_methods()
            and threading.active_count() == 1
        )
