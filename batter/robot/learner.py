"""Learning, during a game, where the robot's own strokes really send the ball.

A stroke table gives a ball path's mean and spread over many worlds. In one game some causes
of that spread hold still: encoder offsets, a slope of the ground. The robot's camera sees its
balls roll, so after each shot it knows, roughly, where that stroke's ball crossed each goalie
line, and can learn the stroke's bias in this game.

The model, per stroke and goalie line: the table's spread s splits into a bias b that holds
for the game (prior N(0, s_b^2)) and a scatter from shot to shot, camera error included, of
``SHOT_SCATTER`` (s^2 = s_b^2 + SHOT_SCATTER^2). After n shots with mean residual r (seen
minus table), b's posterior mean is r n s_b^2 / (n s_b^2 + c^2) and its variance
s_b^2 c^2 / (n s_b^2 + c^2) (c = SHOT_SCATTER); the next shot's spread is that variance plus
c^2. With no shots this is the table exactly; a stroke whose table spread is already within the
scatter learns nothing.

Seeing a ball: the estimator's ball position assumes it rests on the floor, which a rolling
ball does; each line's crossing y comes from a line fitted to the samples within
``NEAR`` of the first line on (a rolling ball's path is close to straight over those 1.5 m),
after the swing and until the ball turns back, vanishes or is reset.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np

from batter.strokes.table import StrokeTable
from batter.world.camera import CAMERA_POS, FOCAL
from batter.world.model import BALL_REST_Z, GOALIE_X

SHOT_SCATTER = 0.03
"""Shot-to-shot scatter of a stroke's crossing in one game, camera error included (m)."""
NEAR = 0.35
"""Samples within this x of a line (m) measure its crossing."""
MIN_SAMPLES = 5
"""Fewest samples that measure a ball's crossings."""
REACH_ON = 0.6
"""How far past the last sample (m) the fitted line is trusted."""
TURN_BACK = 0.3
"""A ball whose x falls this far below its largest (m), beyond what the camera's depth error
allows there, was blocked or reset: the path ends there."""
_FH = FOCAL * (CAMERA_POS[2] - BALL_REST_Z)
"""A floor ball's depth d comes from its row r as d = F h / r (h the camera's height over the
ball's centre), so one pixel of row moves it by d^2 / (F h): 0.6 m at the last goalie line."""


@dataclass
class Observation:
    """One shot's ball, as the camera saw it."""

    stroke: str
    xs: list[float] = field(default_factory=list)
    """Ball x estimates (m)."""
    ys: list[float] = field(default_factory=list)
    """Ball y estimates (m)."""
    ended: bool = False

    def add(self, x: float, y: float) -> None:
        if self.ended:
            return
        if self.xs and x < max(self.xs) - TURN_BACK - _x_per_px(max(self.xs)):
            self.ended = True  # turned back: blocked, bounced off a post, or reset
            return
        self.xs.append(x)
        self.ys.append(y)

    def crossings(self) -> np.ndarray:
        """Seen y at each goalie line (m), from one line fitted to the samples from ``NEAR``
        short of the first goalie line on; NaN at a line the samples end too far short of
        (more than ``REACH_ON``) or with fewer than ``MIN_SAMPLES`` in all."""
        x, y = np.array(self.xs), np.array(self.ys)
        out = np.full(len(GOALIE_X), np.nan)
        keep = x >= GOALIE_X[0] - NEAR
        if keep.sum() < MIN_SAMPLES or np.ptp(x[keep]) < 0.2:
            return out
        xk, yk = x[keep], y[keep]
        slope, icept = np.polyfit(xk, yk, 1)
        # One pass of trimming: a heavy-tailed camera's outliers would tilt the line.
        r = yk - (slope * xk + icept)
        mad = 1.4826 * float(np.median(np.abs(r))) + 1e-6
        ok = np.abs(r) <= 4 * mad
        if ok.sum() >= MIN_SAMPLES and not ok.all() and np.ptp(xk[ok]) >= 0.2:
            slope, icept = np.polyfit(xk[ok], yk[ok], 1)
        for i, gx in enumerate(GOALIE_X):
            if xk.min() - NEAR <= gx <= xk.max() + REACH_ON:
                out[i] = float(slope * gx + icept)
        return out


def _x_per_px(x: float) -> float:
    """How far one pixel of row error moves a floor ball's x estimate at x (m)."""
    return float((x - CAMERA_POS[0]) ** 2 / _FH)


class StrokeLearner:
    """Per stroke and goalie line, the bias learned in this game and the spread left."""

    def __init__(self, strokes: Sequence[StrokeTable], scatter: float = SHOT_SCATTER) -> None:
        self.names = [s.name for s in strokes]
        self.scatter = scatter
        self.base_y = np.array([[s.crossing(x).y for x in GOALIE_X] for s in strokes])
        self.base_std = np.array([[s.crossing(x).y_std for x in GOALIE_X] for s in strokes])
        self.bias_var = np.maximum(self.base_std**2 - scatter**2, 0.0)
        """Prior variance of each stroke's bias at each line (m^2)."""
        self.n = np.zeros_like(self.base_y)
        self.residual_sum = np.zeros_like(self.base_y)

    def learn(self, obs: Observation) -> None:
        if obs.stroke not in self.names:
            return
        j = self.names.index(obs.stroke)
        seen = obs.crossings()
        ok = np.isfinite(seen)
        self.n[j, ok] += 1
        self.residual_sum[j, ok] += seen[ok] - self.base_y[j, ok]

    def corrections(self) -> tuple[np.ndarray, np.ndarray]:
        """(bias (m), spread for the next shot (m)), each (strokes, 3)."""
        c2 = self.scatter**2
        denom = self.n * self.bias_var + c2
        mean_r = np.divide(self.residual_sum, self.n, out=np.zeros_like(self.n), where=self.n > 0)
        bias = mean_r * self.n * self.bias_var / denom
        post_var = self.bias_var * c2 / denom
        spread = np.sqrt(post_var + np.minimum(c2, self.base_std**2))
        return bias, spread

    @property
    def shots_seen(self) -> int:
        return int(self.n.max(axis=1).sum()) if self.n.size else 0
