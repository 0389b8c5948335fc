"""The per-control-step CSV trace of a game, written atomically."""

from __future__ import annotations

import csv
from pathlib import Path
from types import TracebackType

from batter.base.atomic import Replacement, check_output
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
    """Raise BatterError unless a trace can be written at ``path``."""
    check_output(path, "trace")


class TraceWriter:
    """Collects rows in a temporary file beside ``path`` and puts it in place on close
    (see batter.base.atomic: a special file or a link's target is written as it is)."""

    def __init__(self, path: Path) -> None:
        check_writable(path)
        self.path = path
        self._out = Replacement(path)
        with self._out.errors():
            try:
                # Open for the whole game; __exit__ closes it.
                self._file = open(self._out.tmp, "w", newline="")  # noqa: SIM115
            except BaseException:
                self._out.abort()
                raise
        self._writer = csv.writer(self._file)
        self._writer.writerow(COLUMNS)  # into the file's buffer: nothing to fail yet

    def __call__(self, r: StepRecord) -> None:
        with self._out.errors():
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
        try:
            with self._out.errors():
                self._file.close()
        except BaseException:
            self._out.abort()
            raise
        if kind is None:
            self._out.commit()
        else:
            self._out.abort()
