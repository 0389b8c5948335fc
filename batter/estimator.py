"""State estimator: blobs in pixels -> ball and goalie positions in metres.

Goalies: the report's eq. (3) inverts the camera's projection at the goalie's known x. The blob
centre is the projection of the goalie's origin, its -y corner; the estimator reports that
corner's y, and ``centre_y`` adds the half width. Each blob edge is truncated after uniform
noise of +-0.5 px, and E[trunc(a + u)] = a - 0.5 exactly for a >= 0.5, so the centre is biased
by -0.5 px; we add it back.

Ball: assumed on the floor (z = its radius plus the contact margin) while at rest, so its depth
follows from the blob's row. "Ready" means at rest at its start: the estimate is within a few
centimetres of the start and the blob has not moved for ``ready_frames`` steps.
"""

from __future__ import annotations

from collections import deque
from dataclasses import dataclass

import numpy as np

from batter.world.camera import (
    BALL_COLOUR,
    CAMERA_POS,
    FOCAL,
    GOALIE_COLOURS,
    HEIGHT,
    WIDTH,
    Blob,
)
from batter.world.goalies import HALF_WIDTH
from batter.world.model import BALL_START, GOALIE_X

TRUNCATION_BIAS = 0.5
"""Mean shift of a blob centre caused by truncating noisy edges (px)."""
BALL_REST_Z = 0.0775
"""Height of a resting ball's centre: radius plus the ball's contact margin (m)."""


@dataclass(frozen=True)
class Estimate:
    """One step's estimate of the world."""

    t: float
    """Time (s)."""
    goalie_y: np.ndarray
    """Corner y of each goalie (m); NaN where its blob was missing."""
    ball: np.ndarray | None
    """Ball centre (m), assuming it rests on the floor; None if no ball blob."""
    ball_ready: bool
    """The ball is at rest at its start."""

    @property
    def goalie_centre_y(self) -> np.ndarray:
        return self.goalie_y + HALF_WIDTH


def goalie_y(blob: Blob, x_g: float) -> float:
    """Eq. (3) with the truncation bias removed: the corner y (m) of a goalie at x = x_g."""
    x_c = blob.x + TRUNCATION_BIAS
    return float(CAMERA_POS[1] + ((x_g - CAMERA_POS[0]) / FOCAL) * (WIDTH / 2 - x_c))


def ball_position(blob: Blob, z: float = BALL_REST_Z) -> np.ndarray | None:
    """Ball centre (m) from its blob, if it is at height ``z``; None if the row is unusable."""
    row = blob.y + TRUNCATION_BIAS - HEIGHT / 2
    if row <= 1.0:  # at or above the horizon of the camera: no depth from the row
        return None
    depth = FOCAL * (CAMERA_POS[2] - z) / row
    col = blob.x + TRUNCATION_BIAS - WIDTH / 2
    return np.array([CAMERA_POS[0] + depth, CAMERA_POS[1] - depth * col / FOCAL, z])


class StateEstimator:
    """Turns each step's blobs into an Estimate. Survives missing blobs."""

    def __init__(
        self, ready_frames: int = 10, ready_radius: float = 0.03, still_px: float = 2.0
    ) -> None:
        self.ready_frames = ready_frames
        self.ready_radius = ready_radius
        """How far from the start a ready ball may be (m)."""
        self.still_px = still_px
        """How far its blob centre may wander over ready_frames steps (px)."""
        self._history: deque[tuple[float, float]] = deque(maxlen=ready_frames)

    def update(self, t: float, blobs: tuple[Blob, ...]) -> Estimate:
        ys = np.full(3, np.nan)
        ball_blob = None
        for b in blobs:
            if b.colour == BALL_COLOUR:
                ball_blob = b
            else:
                for i, c in enumerate(GOALIE_COLOURS):
                    if b.colour == c:
                        ys[i] = goalie_y(b, GOALIE_X[i])
        ball = ball_position(ball_blob) if ball_blob is not None else None
        if ball_blob is None:
            self._history.clear()
        else:
            self._history.append((ball_blob.x, ball_blob.y))
        return Estimate(t, ys, ball, self._ready(ball))

    def _ready(self, ball: np.ndarray | None) -> bool:
        if ball is None or len(self._history) < self.ready_frames:
            return False
        if np.hypot(*(ball[:2] - BALL_START[:2])) > self.ready_radius:
            return False
        h = np.array(self._history)
        return bool(np.all(np.ptp(h, axis=0) <= self.still_px))
