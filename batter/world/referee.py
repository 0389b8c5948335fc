"""The referee: ten balls, +10 a goal, respawns, penalties and each ball's outcome."""

from __future__ import annotations

from dataclasses import dataclass, field
from enum import StrEnum

import numpy as np

from batter.world import tx90l
from batter.world.levels import Level
from batter.world.model import GOAL_LINE_X, SCORING_BOX

MAX_BALLS = 10
POINTS_PER_GOAL = 10.0
TOUCH_TIMEOUT = 3.0
"""A ball respawns this long after the robot last touched it (s)."""

LIMIT_RATE = 10.0
"""Penalty for a joint outside its limits, per second (points/s)."""
SPEED_RATE = 10.0
"""Penalty for a joint over its speed limit, per second (points/s)."""
TORQUE_RATE = 10.0
"""Penalty for a torque over its limit, per second (points/s)."""
CONTACT_RATE = 30.0
"""Penalty for the robot touching the floor or the goal, per second (points/s)."""
COMPUTE_SOFT = (1.0, 1.0)
"""(seconds of controller compute in one simulated second, points lost)."""
COMPUTE_FORFEIT = (5.0, 5.0)
"""(seconds of compute in one simulated second, points lost) after which the game is forfeited."""


class Outcome(StrEnum):
    SCORED = "scored"
    BLOCKED = "blocked"
    WIDE = "wide"
    FELL_OFF = "fell_off"
    TIMED_OUT = "timed_out"


@dataclass(frozen=True)
class BallResult:
    """How one ball ended."""

    index: int
    """1..10."""
    outcome: Outcome
    goalie: int
    """The goalie that first touched it (1..3), 0 if none."""
    t_spawn: float
    """When it (re)spawned (s)."""
    t_end: float
    """When its outcome was decided (s)."""

    def describe(self) -> str:
        what = self.outcome.value
        if self.outcome is Outcome.BLOCKED:
            what = f"blocked by goalie {self.goalie}"
        return f"ball {self.index:2d}: {what} at t={self.t_end:.2f} s"


@dataclass
class Penalties:
    """Points lost, by rule."""

    joint_limit: float = 0.0
    speed: float = 0.0
    torque: float = 0.0
    contact: float = 0.0
    compute: float = 0.0

    @property
    def total(self) -> float:
        return self.joint_limit + self.speed + self.torque + self.contact + self.compute


@dataclass
class _Ball:
    index: int
    t_spawn: float
    touched: bool = False
    t_touch: float = 0.0
    goalie: int = 0
    wide: bool = False


@dataclass
class Referee:
    """Applies the rules. The game feeds it every physics step and every control step."""

    level: Level
    goals: int = 0
    penalties: Penalties = field(default_factory=Penalties)
    results: list[BallResult] = field(default_factory=list)
    forfeited: bool = False
    _ball: _Ball | None = None
    _compute_window: int = 0
    _compute_spent: float = 0.0
    _compute_charged: float = 0.0

    def __post_init__(self) -> None:
        self._ball = _Ball(index=1, t_spawn=0.0)
        lo, hi = tx90l.JOINT_LOWER, tx90l.JOINT_UPPER
        slack = self.level.joint_slack * np.maximum(np.abs(lo), np.abs(hi))
        self._lo, self._hi = lo - slack, hi + slack
        self._vmax = tx90l.MAX_SPEED * self.level.speed_slack

    @property
    def score(self) -> float:
        if self.forfeited:
            return 0.0
        return self.goals * POINTS_PER_GOAL - self.penalties.total

    @property
    def ball_in_play(self) -> bool:
        return self._ball is not None

    @property
    def ball_touched(self) -> bool:
        """The robot has touched the ball in play."""
        return self._ball is not None and self._ball.touched

    @property
    def ball_index(self) -> int:
        return self._ball.index if self._ball else MAX_BALLS

    def ball_step(
        self,
        t: float,
        x: float,
        y: float,
        z: float,
        t_touch: float | None,
        goalie_touch: int,
        goal_touch: bool,
    ) -> bool:
        """Account for the ball at (x, y, z) (m) at time ``t`` (s).

        ``t_touch`` is the last time the robot touched it since the previous call, if it did;
        ``goalie_touch`` the first goalie (1..3) that touched it, or 0. Returns True when this
        ball has ended and the game must respawn (or park) it.
        """
        ball = self._ball
        if ball is None:
            return False
        if t_touch is not None:
            ball.touched, ball.t_touch = True, t_touch
        if goalie_touch and not ball.goalie:
            ball.goalie = goalie_touch
        in_box = _in_box(x, y, z)
        if goal_touch or (x >= GOAL_LINE_X and not in_box):
            ball.wide = True
        if in_box:
            self.goals += 1
            return self._end(t, Outcome.SCORED)
        if z < 0.0:
            return self._end(t, self._miss_outcome(ball, Outcome.FELL_OFF))
        if ball.touched and t - ball.t_touch >= TOUCH_TIMEOUT:
            return self._end(t, self._miss_outcome(ball, Outcome.TIMED_OUT))
        return False

    def control_step(
        self,
        dt: float,
        torque: np.ndarray,
        env_contact_time: float,
        over_limit_time: float,
        over_speed_time: float,
    ) -> None:
        """Charge the per-second penalties for one control step of length ``dt`` (s).

        ``torque`` is sampled at the control step; the contact, limit and speed times are summed
        over its physics steps, so that a brief violation is not missed.
        """
        self.penalties.joint_limit += LIMIT_RATE * over_limit_time
        self.penalties.speed += SPEED_RATE * over_speed_time
        if np.any(np.abs(torque) > tx90l.MAX_TORQUE * (1 + 1e-9)):
            self.penalties.torque += TORQUE_RATE * dt
        self.penalties.contact += CONTACT_RATE * env_contact_time

    def joint_violations(self, q: np.ndarray, qd: np.ndarray) -> tuple[int, int]:
        """How many of the samples (rows of q, qd) are outside a joint limit, over a speed limit."""
        outside = ((q < self._lo) | (q > self._hi)).any(axis=-1)
        fast = (np.abs(qd) > self._vmax).any(axis=-1)
        return int(np.count_nonzero(outside)), int(np.count_nonzero(fast))

    def compute_time(self, t: float, seconds: float) -> None:
        """Charge controller compute of ``seconds`` (CPU time, see ``Game.step``) spent at
        simulated time ``t``.

        The one rule that reads a clock: it penalises thinking for too long, so the same game
        on a slower machine may be charged where another is not. Every other rule reads the
        simulation alone."""
        window = int(t)
        if window != self._compute_window:
            self._compute_window, self._compute_spent, self._compute_charged = window, 0.0, 0.0
        self._compute_spent += seconds
        for limit, points in (COMPUTE_SOFT, COMPUTE_FORFEIT):
            if self._compute_spent > limit and self._compute_charged < points:
                self.penalties.compute += points - self._compute_charged
                self._compute_charged = points
        if self._compute_spent > COMPUTE_FORFEIT[0]:
            self.forfeited = True

    def finish(self, t: float) -> None:
        """The time limit: a ball still in play has timed out."""
        if self._ball is not None:
            self._end(t, self._miss_outcome(self._ball, Outcome.TIMED_OUT), respawn=False)

    def _miss_outcome(self, ball: _Ball, default: Outcome) -> Outcome:
        if ball.goalie:
            return Outcome.BLOCKED
        if ball.wide:
            return Outcome.WIDE
        return default

    def _end(self, t: float, outcome: Outcome, respawn: bool = True) -> bool:
        ball = self._ball
        assert ball is not None
        self.results.append(BallResult(ball.index, outcome, ball.goalie, ball.t_spawn, t))
        if respawn and ball.index < MAX_BALLS:
            self._ball = _Ball(index=ball.index + 1, t_spawn=t)
        else:
            self._ball = None
        return True


def _in_box(x: float, y: float, z: float) -> bool:
    (x0, x1), (y0, y1), (z0, z1) = SCORING_BOX
    return bool(x0 < x < x1 and y0 < y < y1 and z0 < z < z1)
