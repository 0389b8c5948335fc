"""The search's default storage: Optuna's journal file, made durable once a batch.

Optuna's file backend calls ``fsync`` after every operation it appends, and a trial appends
about sixteen (its ask, eight parameters, its worker, its figures, its tell): a 500-trial search
spent 9 to 10 s of its 50 to 60 s waiting on the disk, on one core, with the other idle. Here
each operation is appended the same way (one JSON line, under the same lock, the file closed
after it), but the file is synced once a batch (``JournalFile.sync``, called by the search).

What is written is in the page cache at once, so other processes on the machine read it at
once, and a worker killed (even by SIGKILL) loses nothing it appended. Only a crash of the
machine itself can lose the operations appended since the last sync. A torn or zeroed tail is
then cut off when the journal is opened again (``workers.repair_journal``) and those trials run
again; but the disk may have kept later pages of the batch and not earlier ones, and a journal
damaged before good lines is refused (with Optuna's per-operation sync that could happen only
within one operation's line).
"""

from __future__ import annotations

import json
import os
from pathlib import Path
from typing import Any

import optuna
from optuna.storages.journal import JournalFileBackend, JournalFileSymlinkLock


class _Appender(JournalFileBackend):
    """Optuna's file backend, appending without an fsync per operation."""

    def __init__(self, path: str) -> None:
        self._path = path
        self._append_lock = JournalFileSymlinkLock(path)
        self._named = False
        """Whether the folder's entry for the file has been synced (once is enough)."""
        super().__init__(path, lock_obj=self._append_lock)

    def append_logs(self, logs: list[dict[str, Any]]) -> None:
        # The same bytes Optuna writes: one compact JSON object per line.
        text = "".join(json.dumps(log, separators=(",", ":")) + "\n" for log in logs)
        self._append_lock.acquire()
        try:
            with open(self._path, "ab") as f:
                f.write(text.encode("utf-8"))
        finally:
            self._append_lock.release()

    def sync(self) -> None:
        _fsync(self._path)
        if not self._named:
            # A new journal's name lives in its folder: without this a crash could keep the
            # folder's config and lose the study itself.
            _fsync(os.path.dirname(os.path.abspath(self._path)))
            self._named = True


def _fsync(path: str) -> None:
    fd = os.open(path, os.O_RDONLY)
    try:
        os.fsync(fd)
    finally:
        os.close(fd)


class JournalFile(optuna.storages.JournalStorage):
    """A journal storage on one file; ``sync`` makes every operation appended so far durable."""

    def __init__(self, path: Path) -> None:
        self._appender = _Appender(str(path))
        super().__init__(self._appender)

    def sync(self) -> None:
        self._appender.sync()


def sync(storage: optuna.storages.BaseStorage) -> None:
    """Make what ``storage`` holds durable, where that is ours to do (an RDB commits each
    operation itself)."""
    if isinstance(storage, JournalFile):
        storage.sync()
