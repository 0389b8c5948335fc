"""Ctrl-C that stops a search between batches, not in the middle of a storage write.

A KeyboardInterrupt raised at an arbitrary bytecode can land inside Optuna's journal lock or
an RDB transaction and leave them torn. Inside ``GentleStop`` the first SIGINT only sets
``requested``; the search loop checks it at its safe points and stops there. A second SIGINT
raises KeyboardInterrupt at once, for a user who will not wait for the batch to finish.
"""

from __future__ import annotations

import signal
import threading
from types import FrameType, TracebackType
from typing import Any


class GentleStop:
    """``insists``: whether a second SIGINT raises at once. Not while a run's outputs are being
    written (``insists=False``): they are written whole, and the stop comes after them."""

    def __init__(self, insists: bool = True) -> None:
        self.requested = False
        self.insists = insists
        self._previous: Any = None
        self._installed = False

    def _handle(self, signum: int, frame: FrameType | None) -> None:
        if self.requested and self.insists:
            raise KeyboardInterrupt
        self.requested = True

    def install(self) -> None:
        # Signal handlers can only be set from the main thread; elsewhere Ctrl-C stays as is.
        if threading.current_thread() is threading.main_thread():
            self._previous = signal.signal(signal.SIGINT, self._handle)
            self._installed = True

    def restore(self) -> None:
        if self._installed:
            signal.signal(signal.SIGINT, self._previous)
            self._installed = False

    def __enter__(self) -> GentleStop:
        self.install()
        return self

    def __exit__(
        self,
        exc_type: type[BaseException] | None,
        exc: BaseException | None,
        tb: TracebackType | None,
    ) -> None:
        self.restore()
