"""The chooser: which stroke, if any, has the most open path right now.

For every loaded stroke and every goalie it predicts where the goalie's box will be when the
ball reaches that goalie's line (decision time + the table's crossing time, which already
includes the stroke's setup), and how far the ball's path clears it.

Under the final rules goalies chase: while a goalie is 0 to 1.5 m ahead of the ball in x it
moves toward the ball's line at up to the level's chase speed, and otherwise its offset decays
to zero at the same rate. The chooser steps that rate-limited offset through the stroke's
timeline (when the ball enters each goalie's zone, from its table), starting from the offset
observed now.

Clearance = distance from the path to the box's y-interval, taken as the worst over the time
the ball needs to pass the box, minus the ball's radius, minus ``sigma_k`` times the spread of
that distance. Three independent errors make that spread, added in quadrature: the stroke's
measured spread at that line; its crossing time's spread times the goalie's sine speed there
(a ball 0.1 s late meets a goalie at full speed 9 cm further on); and, where the robot says how
well it knows a goalie (``SineSpread``), the standard error of the goalie's predicted corner,
``pred_k`` times over: a fit of half a period, or one bent by a heavy-tailed camera, is trusted
only as far as its own covariance says. The timing's part is linear in the sine's speed: the
chase offset is taken at the table's crossing time, and at a turning point, where the speed
is nought, 0.13 s of timing spread moves a goalie on hard by 1.5 cm, which it leaves out.

The goal mouth counts as one more obstacle: its clearance is how far inside the mouth the
ball's centre crosses the goal line, less ``sigma_k`` spreads there, so that a stroke the
robot has learned goes wide in this game is not played for its open path.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np

from batter.base.errors import BatterError
from batter.strokes.table import StrokeTable
from batter.world.goalies import CHASE_RANGE, HALF_WIDTH
from batter.world.model import (
    BALL_RADIUS,
    CONTROL_DT,
    GOAL_LINE_X,
    GOALIE_SIZE,
    GOALIE_X,
    SCORING_BOX,
)

MOUTH = SCORING_BOX[1][1]
"""Half-width of the goal mouth (m): a ball whose centre crosses the goal line within it
scores (the posts stand outside it)."""

SineModel = Callable[[int, np.ndarray], np.ndarray]
"""(goalie index 0..2, times (s)) -> predicted corner y without chase (m)."""
SineSpread = Callable[[int, np.ndarray], np.ndarray]
"""(goalie index 0..2, times (s)) -> standard error of that prediction (m)."""


@dataclass(frozen=True)
class Shot:
    """The chooser's view of one stroke at one decision time."""

    stroke: str
    clearance: float
    """Smallest clearance over the goalies and the goal mouth (m); negative means a predicted
    block or a ball wide."""
    per_goalie: tuple[float, float, float]
    """Clearance to each goalie (m)."""
    predicted_y: tuple[float, float, float]
    """Predicted corner y of each goalie when the ball crosses its line (m), chase included."""
    t: float
    """Decision time (s)."""


def playable(table: StrokeTable) -> bool:
    """Whether a table says where and when its ball crosses every goalie line; a stroke whose
    balls mostly stop short has NaN there and is of no use to the chooser."""
    figures = [
        getattr(table.crossing(x), k) for x in GOALIE_X for k in ("t", "y", "t_std", "y_std")
    ]
    return all(math.isfinite(v) for v in figures)


class Chooser:
    """Ranks the strokes; ``choose`` returns the best one above ``threshold``, or None."""

    def __init__(
        self,
        strokes: Sequence[StrokeTable],
        chase_speed: float,
        chase_anchor: str,
        threshold: float,
        sigma_k: float,
        pred_k: float = 0.0,
    ) -> None:
        """``threshold`` (m), ``sigma_k`` and ``pred_k`` (1) are the robot's to set
        (``RobotConfig``)."""
        usable = [t for t in strokes if playable(t)]
        if not usable:
            names = ", ".join(t.name for t in strokes) or "none"
            raise BatterError(
                f"no stroke reaches all three goalie lines in its measurement ({names})"
            )
        self.strokes = usable
        self.chase_speed = chase_speed
        self.anchor = HALF_WIDTH if chase_anchor == "centre" else 0.0
        self.threshold = threshold
        """Least clearance (m) worth a shot."""
        self.sigma_k = sigma_k
        self.pred_k = pred_k
        """Standard errors of a goalie's prediction counted into the spread (1)."""
        s = self.strokes
        self.line_y = np.array([[t.crossing(x).y for x in GOALIE_X] for t in s])
        self.table_t = np.array([[t.crossing(x).t for x in GOALIE_X] for t in s])
        self.table_t_std = np.array([[t.crossing(x).t_std for x in GOALIE_X] for t in s])
        self.y_std = np.array([[t.crossing(x).y_std for x in GOALIE_X] for t in s])
        self.table_y, self.table_y_std = self.line_y.copy(), self.y_std.copy()
        goal = [t.crossing(GOAL_LINE_X) for t in s]
        self.table_goal_y = np.array([c.y for c in goal])
        self.table_goal_std = np.array([c.y_std for c in goal])
        self.goal_y, self.goal_std = self.table_goal_y.copy(), self.table_goal_std.copy()
        """Each stroke's crossing y at the goal line and its spread (m); NaN where its table
        does not say, and then the mouth is not checked."""
        self._timed(self.table_t, self.table_t_std)

    def _timed(self, t_cross: np.ndarray, t_std: np.ndarray) -> None:
        """Take each stroke's crossing times and their spreads (s, (strokes, 3)), and what
        follows from them."""
        self.t_cross, self.t_std = t_cross, t_std
        # Ball speed along x between the first and last goalie line; constant enough to time
        # the chase zone and the passage through each box.
        span = GOALIE_X[-1] - GOALIE_X[0]
        self.vx = span / np.maximum(self.t_cross[:, -1] - self.t_cross[:, 0], 1e-3)
        self.zone_start = self.t_cross - CHASE_RANGE / self.vx[:, None]
        self.passage = (GOALIE_SIZE[0] + 2 * BALL_RADIUS) / self.vx[:, None]
        """Half-width of the time a ball takes to pass a box (s)."""

    def learned(
        self,
        bias: np.ndarray,
        spread: np.ndarray,
        goal_bias: np.ndarray | None = None,
        goal_spread: np.ndarray | None = None,
        late: np.ndarray | None = None,
        t_spread: np.ndarray | None = None,
    ) -> None:
        """Use what the robot learned of its strokes in this game: each stroke's crossing y
        becomes the table's plus ``bias``, its spread ``spread`` (both (strokes, 3), m), at the
        goal line likewise (each (strokes,), m), and its crossing times the table's plus
        ``late``, their spread ``t_spread`` (both (strokes, 3), s)."""
        self.line_y = self.table_y + bias
        self.y_std = spread
        if goal_bias is not None and goal_spread is not None:
            self.goal_y = self.table_goal_y + goal_bias
            self.goal_std = goal_spread
        if late is not None and t_spread is not None:
            self._timed(self.table_t + late, t_spread)

    def evaluate(
        self,
        t: float,
        sine: SineModel,
        offset_now: np.ndarray,
        caution: float = 1.0,
        sine_std: SineSpread | None = None,
    ) -> list[Shot]:
        """A Shot per stroke, for a decision at ``t``. ``caution`` (0..1) scales how many
        spreads are counted against a shot: 1 is ``sigma_k``, 0 trusts the mean. ``sine_std``
        gives the goalie predictions' standard errors (none counted without it)."""
        ns = len(self.strokes)
        k = self.sigma_k * caution
        at_cross = self.chase_offsets(t, sine, offset_now)
        tc = t + self.t_cross
        worst = np.full((ns, 3), np.inf)
        sines = []
        for sgn in (-1.0, 0.0, 1.0):
            ts = tc + sgn * self.passage
            sines.append(np.column_stack([sine(i, ts[:, i]) for i in range(3)]))
            corner = sines[-1] + at_cross
            worst = np.minimum(worst, _gap(self.line_y, corner, corner + GOALIE_SIZE[1]))
        # A ball early or late by dt meets a goalie that has moved by its speed times dt there:
        # the crossing time's spread is a spread of the gap, independent of the path's own. The
        # speed is the sine's across the passage (0.06 s each way, against periods of 5 s on).
        speed = (sines[2] - sines[0]) / (2 * self.passage)
        variance = self.y_std**2 + (speed * self.t_std) ** 2
        if sine_std is not None and self.pred_k > 0:
            pred_std = np.column_stack([sine_std(i, tc[:, i]) for i in range(3)])
            variance = variance + (self.pred_k * pred_std) ** 2
        spread = np.sqrt(variance)
        # A prediction of unknown error clears nothing, however little caution is asked for.
        margin = np.full(spread.shape, np.inf)
        np.multiply(k, spread, out=margin, where=np.isfinite(spread))
        clear = worst - BALL_RADIUS - margin
        clear = np.where(np.isfinite(clear), clear, -np.inf)
        in_mouth = MOUTH - np.abs(self.goal_y) - k * self.goal_std
        in_mouth = np.where(np.isfinite(in_mouth), in_mouth, np.inf)
        pred = sines[1] + at_cross
        least = np.minimum(clear.min(axis=1), in_mouth)
        return [
            Shot(s.name, float(least[j]), tuple(clear[j]), tuple(pred[j]), t)
            for j, s in enumerate(self.strokes)
        ]

    def chase_offsets(self, t: float, sine: SineModel, offset_now: np.ndarray) -> np.ndarray:
        """Each goalie's chase offset (m) when the ball reaches its line, (strokes, 3).

        The world's rule, step by step at the control rate: until the ball is 1.5 m short of a
        goalie's x the offset decays toward zero at the chase speed; while the ball is in that
        zone the offset moves at the chase speed toward the ball's line minus the goalie's sine.
        The decay before the first zone is applied in one go; the zones are stepped through,
        all strokes and goalies at once.
        """
        o0 = np.asarray(offset_now, dtype=float)
        ns = len(self.strokes)
        if self.chase_speed <= 0:
            return np.broadcast_to(o0, (ns, 3)).copy()
        dt = CONTROL_DT
        cap = self.chase_speed * dt
        first = max(float(self.zone_start.min()), 0.0)
        k0 = int(np.floor(first / dt))
        k1 = int(np.ceil(float(self.t_cross.max()) / dt))
        rel = dt * np.arange(k0, k1 + 1)
        decayed = np.sign(o0) * np.maximum(np.abs(o0) - self.chase_speed * rel[0], 0.0)
        offset = np.broadcast_to(decayed, (ns, 3)).copy()
        at_cross = offset.copy()
        sine_k = np.column_stack([sine(i, t + rel) for i in range(3)])  # (K, 3)
        line = self.line_y - self.anchor
        for k in range(len(rel)):
            before = rel[k] < self.t_cross
            chasing = (rel[k] >= self.zone_start) & before
            want = np.where(chasing, line - sine_k[k], 0.0)
            offset += np.minimum(np.maximum(want - offset, -cap), cap)
            at_cross = np.where(before, offset, at_cross)
        return at_cross

    def choose(
        self,
        t: float,
        sine: SineModel,
        offset_now: np.ndarray,
        caution: float = 1.0,
        sine_std: SineSpread | None = None,
        threshold: float | None = None,
    ) -> Shot | None:
        """The stroke with the largest least clearance, if that clears ``threshold`` (m; the
        chooser's own when None)."""
        shots = self.evaluate(t, sine, offset_now, caution, sine_std)
        best = max(shots, key=lambda s: s.clearance)
        least = self.threshold if threshold is None else threshold
        return best if best.clearance > least else None


def _gap(y: np.ndarray, lo: np.ndarray, hi: np.ndarray) -> np.ndarray:
    """Signed distance from y to the interval [lo, hi]: positive outside, negative inside."""
    outside = np.maximum(lo - y, y - hi)
    inside = -np.minimum(y - lo, hi - y)
    return np.where(outside > 0, outside, inside)
