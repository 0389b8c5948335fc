"""The per-control-step CSV trace of a game, written atomically."""

from __future__ import annotations

import csv
import os
import tempfile
from pathlib import Path
from types import TracebackType

from batter.errors import BatterError
from batter.world.game import StepRecord

COLUMNS = (
    "t",
    "ball_x",
    "ball_y",
    "ball_z",
    "goalie1_y",
    "goalie2_y",
    "goalie3_y",
    "q1",
    "q2",
    "q3",
    "q4",
    "q5",
    "q6",
    "state",
    "score",
)


def check_writable(path: Path) -> None:
    """Raise BatterError unless a file can be created at ``path``."""
    parent = path.resolve().parent
    if path.is_dir():
        raise BatterError(f"cannot write {path}: it is a directory")
    if not parent.is_dir() or not os.access(parent, os.W_OK):
        raise BatterError(
            f"cannot write {path}: directory {parent} does not exist or is not writable"
        )


class TraceWriter:
    """Collects rows in a temporary file beside ``path`` and renames it into place on close."""

    def __init__(self, path: Path) -> None:
        check_writable(path)
        self.path = path
        fd, tmp = tempfile.mkstemp(
            prefix=f".{path.name}.", suffix=".tmp", dir=path.resolve().parent
        )
        self._tmp = Path(tmp)
        self._file = os.fdopen(fd, "w", newline="")
        self._writer = csv.writer(self._file)
        self._writer.writerow(COLUMNS)

    def __call__(self, r: StepRecord) -> None:
        self._writer.writerow(
            [
                f"{r.t:.2f}",
                *(f"{v:.6f}" for v in r.ball),
                *(f"{v:.6f}" for v in r.goalie_centre_y),
                *(f"{v:.6f}" for v in r.q),
                r.state,
                f"{r.score:.4f}",
            ]
        )

    def __enter__(self) -> TraceWriter:
        return self

    def __exit__(
        self, kind: type[BaseException] | None, exc: BaseException | None, tb: TracebackType | None
    ) -> None:
        self._file.close()
        if kind is None:
            os.replace(self._tmp, self.path)
        else:
            self._tmp.unlink(missing_ok=True)
