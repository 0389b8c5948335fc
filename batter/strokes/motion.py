"""The motion queue: linear interpolation in configuration space, one setpoint per control step.

Play and the stroke search both turn a stroke into setpoints here, so the stroke that the search
evaluated is exactly the stroke that play executes.
"""

from __future__ import annotations

from collections import deque
from dataclasses import dataclass

import numpy as np

from batter.world.interface import Setpoint
from batter.world.model import CONTROL_DT


@dataclass(frozen=True)
class Segment:
    """A move from ``start`` to ``end`` (rad) over ``frames`` control steps."""

    start: np.ndarray
    end: np.ndarray
    frames: int
    label: str = ""

    def setpoints(self) -> list[Setpoint]:
        """The ``frames`` setpoints: q_k = start + (end - start) k / frames, k = 1..frames, with
        the segment's constant velocity as feedforward, and zero velocity on the last frame."""
        if self.frames < 1:
            raise ValueError("a segment needs at least one frame")
        velocity = (self.end - self.start) / (self.frames * CONTROL_DT)
        out = []
        for k in range(1, self.frames + 1):
            q = self.start + (self.end - self.start) * (k / self.frames)
            qd = velocity if k < self.frames else np.zeros_like(velocity)
            out.append(Setpoint(q, qd))
        return out


class MotionQueue:
    """Feeds one setpoint per control step from queued segments; holds the last one when empty."""

    def __init__(self, hold: np.ndarray) -> None:
        self._queue: deque[tuple[Setpoint, str]] = deque()
        self._last = Setpoint(np.array(hold, dtype=float), np.zeros(len(hold)))
        self._label = ""

    def push(self, segment: Segment) -> None:
        for sp in segment.setpoints():
            self._queue.append((sp, segment.label))

    def clear(self) -> None:
        self._queue.clear()

    @property
    def empty(self) -> bool:
        return not self._queue

    @property
    def target(self) -> np.ndarray:
        """Where the queue ends up (rad)."""
        return self._queue[-1][0].q if self._queue else self._last.q

    @property
    def label(self) -> str:
        """Label of the segment the last setpoint came from."""
        return self._label

    def next(self) -> Setpoint:
        if self._queue:
            self._last, self._label = self._queue.popleft()
        return self._last


def program_setpoints(segments: list[Segment]) -> list[Setpoint]:
    """All setpoints of a sequence of segments, as the queue feeds them."""
    queue = MotionQueue(segments[0].start)
    for s in segments:
        queue.push(s)
    out = []
    while not queue.empty:
        out.append(queue.next())
    return out


def frames_for_move(start: np.ndarray, end: np.ndarray, fraction: float = 0.6) -> int:
    """Fewest control steps for a linear move that keeps every joint under ``fraction`` of its
    usable speed: the speed limit, or the speed at which viscous joint friction alone would
    eat the joint's whole torque limit, whichever is lower."""
    from batter.world import tx90l

    usable = np.minimum(tx90l.MAX_SPEED, tx90l.MAX_TORQUE / tx90l.VISCOUS_FRICTION)
    seconds = float(np.max(np.abs(np.asarray(end) - np.asarray(start)) / (fraction * usable)))
    return max(1, int(np.ceil(seconds / CONTROL_DT - 1e-9)))
