"""Goalie motion: a sine per goalie, plus the final rules' chase of the ball."""

from __future__ import annotations

import math

import numpy as np

from batter.world.levels import Level
from batter.world.model import GOALIE_SIZE, GOALIE_START_Y, GOALIE_X

HALF_WIDTH = GOALIE_SIZE[1] / 2
"""Half of a goalie's y extent (m)."""
CHASE_RANGE = 1.5
"""A goalie chases while it is 0 to this far ahead of the ball in x (m)."""
MIN_X_SPEED = 0.1
"""The chase extrapolates with the ball's x speed taken as at least this (m/s)."""


class GoalieMotion:
    """The three goalies' y, as box origin corners (their -y edge), in metres.

    ``sine_y(t)`` is the level's formula; the chase adds a bounded-rate offset on top, updated
    once per control step by ``update_chase``.
    """

    def __init__(self, level: Level, rng: np.random.Generator) -> None:
        self.level = level
        self.x = np.array(GOALIE_X)
        start = np.array(GOALIE_START_Y)
        self.start_y = 0.7 * start - 0.2 if level.middle_shift else start
        self.phase = rng.uniform(0.0, 2.0 * math.pi, size=3) if level.random_phase else np.zeros(3)
        self.periods = np.array(level.periods)
        self.offset = np.zeros(3)
        """Chase offset of each goalie (m)."""

    def sine_y(self, t: float) -> np.ndarray:
        """Corner y of each goalie without the chase (m):
        y_i(0) + A sin(2 pi (t + i + phi_i) / P_i)."""
        i = np.arange(1, 4)
        return self.start_y + self.level.amplitude * np.sin(
            2.0 * math.pi * (t + i + self.phase) / self.periods
        )

    def corner_y_at(self, times: np.ndarray) -> np.ndarray:
        """Corner y (m) at each of ``times`` (s), len(times) x 3, with the current chase offset."""
        i = np.arange(1, 4)
        arg = 2.0 * math.pi * (times[:, None] + i + self.phase) / self.periods
        return self.start_y + self.level.amplitude * np.sin(arg) + self.offset

    def corner_y(self, t: float) -> np.ndarray:
        """Corner y of each goalie, chase included (m)."""
        return self.sine_y(t) + self.offset

    def centre_y(self, t: float) -> np.ndarray:
        """Box-centre y of each goalie (m)."""
        return self.corner_y(t) + HALF_WIDTH

    def update_chase(self, t: float, dt: float, ball_pos: np.ndarray, ball_vel: np.ndarray) -> None:
        """Move each chase offset toward the ball's line by at most chase_speed * dt."""
        cap = self.level.chase_speed * dt
        if cap <= 0:
            return
        ahead = self.x - ball_pos[0]
        vx = max(float(ball_vel[0]), MIN_X_SPEED)
        line_y = ball_pos[1] + ball_vel[1] * ahead / vx
        anchor = HALF_WIDTH if self.level.chase_anchor == "centre" else 0.0
        chasing = (ahead >= 0.0) & (ahead <= CHASE_RANGE)
        wanted = np.where(chasing, line_y - anchor - self.sine_y(t), 0.0)
        self.offset = self.offset + np.clip(wanted - self.offset, -cap, cap)
