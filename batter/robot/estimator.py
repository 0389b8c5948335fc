"""State estimator: blobs in pixels -> ball and goalie positions in metres.

Goalies: the report's eq. (3) inverts the camera's projection at the goalie's known x. The blob
centre is the projection of the goalie's origin, its -y corner; the estimator reports that
corner's y, and ``centre_y`` adds the half width. Each blob edge is truncated after uniform
noise of +-0.5 px, and E[trunc(a + u)] = a - 0.5 exactly for a >= 0.5, so the centre is biased
by -0.5 px; we add it back.

Ball: assumed on the floor (z = its radius plus the contact margin) while at rest, so its depth
follows from the blob's row. "Ready" means at rest at its start: the estimate is within a few
centimetres of the start and the blob has stayed put for ``ready_frames`` steps, where "put"
is robust: most of those frames within ``still_px`` of their median, so that one outlying
frame of a heavy-tailed camera does not make a resting ball look as if it moved.

Calibration: the game always sets the ball down at a known spot, so each frame of a resting
ball there shows where the camera's image is off. A 20 % trimmed mean of those residuals (px)
is the camera's bias, and it is taken out of every blob. A camera without bias yields a
calibration of zero within a few hundredths of a pixel. The calibration settles over the first
frames of a resting ball, so each Estimate says which calibration it was computed under
(``Estimate.bias``): eq. (3) is linear in the pixel, and whoever keeps goalie positions for
long (the fits' ten seconds of samples) re-expresses them when it moves (``y_per_px``).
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
from batter.world.model import BALL_REST_Z, BALL_START, GOALIE_X

TRUNCATION_BIAS = 0.5
"""Mean shift of a blob centre caused by truncating noisy edges (px)."""
CALIBRATION_TRIM = 0.2
"""Fraction of calibration residuals cut from each end before averaging (1)."""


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
    bias: tuple[float, float] = (0.0, 0.0)
    """The camera calibration (px) these positions were computed with."""

    @property
    def goalie_centre_y(self) -> np.ndarray:
        return self.goalie_y + HALF_WIDTH


def y_per_px(x_g: float) -> float:
    """How far (m) one pixel of image x moves the corner y that eq. (3) gives at x = x_g."""
    return float((x_g - CAMERA_POS[0]) / FOCAL)


def goalie_y(blob: Blob, x_g: float, bias: tuple[float, float] = (0.0, 0.0)) -> float:
    """Eq. (3) with the truncation bias and a camera ``bias`` (px) removed: the corner y (m)
    of a goalie at x = x_g."""
    x_c = blob.x + TRUNCATION_BIAS - bias[0]
    return float(CAMERA_POS[1] + ((x_g - CAMERA_POS[0]) / FOCAL) * (WIDTH / 2 - x_c))


def ball_position(
    blob: Blob, z: float = BALL_REST_Z, bias: tuple[float, float] = (0.0, 0.0)
) -> np.ndarray | None:
    """Ball centre (m) from its blob, if it is at height ``z``; None if the row is unusable."""
    row = blob.y + TRUNCATION_BIAS - bias[1] - HEIGHT / 2
    if row <= 1.0:  # at or above the horizon of the camera: no depth from the row
        return None
    depth = FOCAL * (CAMERA_POS[2] - z) / row
    col = blob.x + TRUNCATION_BIAS - bias[0] - WIDTH / 2
    return np.array([CAMERA_POS[0] + depth, CAMERA_POS[1] - depth * col / FOCAL, z])


def _median(values: list[float]) -> float:
    """The median, as numpy's: the middle value, or the mean of the middle two."""
    v = sorted(values)
    n = len(v)
    return v[n // 2] if n % 2 else (v[n // 2 - 1] + v[n // 2]) / 2


def _trimmed_mean(a: np.ndarray, cut: float) -> np.ndarray:
    """Mean of each column of ``a`` without its lowest and highest ``cut`` fraction."""
    lo = int(cut * len(a))
    hi = len(a) - lo
    return np.asarray(np.mean(np.partition(a, (lo, hi - 1), axis=0)[lo:hi], axis=0))


def rest_pixel() -> np.ndarray:
    """Where the centre of a ball resting at its start projects (px, x and y)."""
    d = np.array([BALL_START[0], BALL_START[1], BALL_REST_Z]) - CAMERA_POS
    return np.array([FOCAL * -d[1] / d[0] + WIDTH / 2, FOCAL * -d[2] / d[0] + HEIGHT / 2])


class StateEstimator:
    """Turns each step's blobs into an Estimate. Survives missing blobs."""

    def __init__(
        self,
        ready_frames: int = 10,
        ready_radius: float = 0.03,
        still_px: float = 2.0,
        still_fraction: float = 0.8,
        calibrate_px: float = 6.0,
        calibration_samples: int = 500,
    ) -> None:
        self.ready_frames = ready_frames
        self.ready_radius = ready_radius
        """How far from the start a ready ball may be (m)."""
        self.still_px = still_px
        """How far its blob centre may stray from the window's median (px)."""
        self.still_fraction = still_fraction
        """Fraction of the window's frames that must stay within still_px (1)."""
        self.calibrate_px = calibrate_px
        """A resting ball's blob this close to where the start projects (px) calibrates."""
        self._history: deque[tuple[float, float]] = deque(maxlen=ready_frames)
        self._residuals = np.empty((calibration_samples, 2))
        """Calibration residuals (px), oldest first; the first ``_n_residuals`` rows hold data."""
        self._n_residuals = 0
        self.bias = (0.0, 0.0)
        """Camera bias (px, image x and y) estimated so far, taken out of every blob."""
        self._rest_px = rest_pixel()

    def update(self, t: float, blobs: tuple[Blob, ...]) -> Estimate:
        ball_blob = next((b for b in blobs if b.colour == BALL_COLOUR), None)
        still = False
        if ball_blob is None:
            self._history.clear()
        else:
            self._history.append((ball_blob.x, ball_blob.y))
            still = self._still()
            if still:
                self._calibrate(ball_blob)
        ys = np.full(3, np.nan)
        for b in blobs:
            for i, c in enumerate(GOALIE_COLOURS):
                if b.colour == c:
                    ys[i] = goalie_y(b, GOALIE_X[i], self.bias)
        ball = ball_position(ball_blob, bias=self.bias) if ball_blob is not None else None
        return Estimate(t, ys, ball, still and self._at_start(ball), self.bias)

    def _still(self) -> bool:
        if len(self._history) < self.ready_frames:
            return False
        # Ten pairs, every frame: plain Python is several times faster than numpy here.
        h = self._history
        mx, my = _median([p[0] for p in h]), _median([p[1] for p in h])
        px = self.still_px
        near = sum(abs(x - mx) <= px and abs(y - my) <= px for x, y in h)
        return near / len(h) >= self.still_fraction

    def _calibrate(self, blob: Blob) -> None:
        r = np.array([blob.x, blob.y]) + TRUNCATION_BIAS - self._rest_px
        if np.hypot(*r) > self.calibrate_px:
            return  # resting, but not at the start (a short ball); it says nothing of the camera
        res = self._residuals
        if self._n_residuals < len(res):
            res[self._n_residuals] = r
            self._n_residuals += 1
        else:
            res[:-1] = res[1:]
            res[-1] = r
        # A trimmed mean: the median of half-pixel steps would be off by up to a quarter pixel,
        # the plain mean would follow the heavy tails. (scipy's trim_mean computes the same,
        # but its dispatch costs half a millisecond a call, every frame of a resting ball.)
        est = _trimmed_mean(res[: self._n_residuals], CALIBRATION_TRIM)
        self.bias = (float(est[0]), float(est[1]))

    def _at_start(self, ball: np.ndarray | None) -> bool:
        return ball is not None and bool(
            np.hypot(*(ball[:2] - BALL_START[:2])) <= self.ready_radius
        )
