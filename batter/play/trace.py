"""The per-control-step CSV trace of a game, written atomically.

One row per 0.02 s control step, the state at the step's end. Two things jump within a row:

* a ball that ends (scored, blocked, wide, fell off, timed out) is replaced in the same step,
  so the row that carries its ``event`` already shows the next ball at its start (-1, -0.5)
  and the next ``ball`` index: the ended ball's last position is the row before;
* after the tenth ball the ball is parked off the field at (0, -10, -10), with ``ball`` 0.

A ball still in play when time runs out times out at the end of the game, after the last row:
no row carries that event.
"""

from __future__ import annotations

import csv
from pathlib import Path
from types import TracebackType

from batter.base.atomic import Replacement, check_output
from batter.world.game import StepRecord
from batter.world.referee import Referee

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
    "ball",
    "event",
)
EVENTS = ("spawn", "scored", "blocked", "wide", "fell_off", "timed_out")
"""What the ``event`` column says: ``spawn`` on the first row (the first ball is in place), a
ball's outcome on the row of the step it ended in, else nothing."""


def check_writable(path: Path) -> None:
    """Raise BatterError unless a trace can be written at ``path``."""
    check_output(path, "trace")


class TraceWriter:
    """Collects rows in a temporary file beside ``path`` and puts it in place on close
    (see batter.base.atomic: a special file or a link's target is written as it is).

    ``referee`` (the game's, only read) gives the ``ball`` and ``event`` columns; without it
    they are empty."""

    def __init__(self, path: Path, referee: Referee | None = None) -> None:
        check_writable(path)
        self.path = path
        self.referee = referee
        self._ended = 0
        self._rows = 0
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
        ball, event = self._ball_and_event()
        with self._out.errors():
            self._writer.writerow(
                [
                    f"{r.t:.2f}",
                    *(f"{v:.6f}" for v in r.ball),
                    *(f"{v:.6f}" for v in r.goalie_centre_y),
                    *(f"{v:.6f}" for v in r.q),
                    r.state,
                    f"{r.score:.4f}",
                    ball,
                    event,
                ]
            )

    def _ball_and_event(self) -> tuple[str, str]:
        ref = self.referee
        self._rows += 1
        if ref is None:
            return "", ""
        ended = ref.results[self._ended :]
        self._ended = len(ref.results)
        event = ended[-1].outcome.value if ended else ("spawn" if self._rows == 1 else "")
        return str(ref.ball_index if ref.ball_in_play else 0), event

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
