"""What became of one rollout: its outcome codes, and the figures its rollouts leave.

The game's referee (``batter.world.referee.Outcome``) says how a ball of a game ended; a
rollout ends the same ways (scored, wide, fell off) and in a few only a search needs: it hit a
post, stopped short, was never touched, or its simulation diverged. Codes are small integers,
so that a batch's outcomes are one NumPy array.
"""

from __future__ import annotations

from dataclasses import dataclass
from enum import IntEnum

import numpy as np

from batter.world.referee import Outcome


class RolloutOutcome(IntEnum):
    SCORED = 0
    WIDE = 1
    POST = 2
    SHORT = 3
    FELL_OFF = 4
    NO_CONTACT = 5
    DIVERGED = 6
    """Its state went non-finite, or MuJoCo, finding an unstable acceleration, reset it (its
    clock jumps back); its other figures then mean nothing."""


SCORED, WIDE, POST, SHORT, FELL_OFF, NO_CONTACT, DIVERGED = (int(o) for o in RolloutOutcome)
OUTCOME_NAMES = tuple(o.name.lower() for o in RolloutOutcome)
"""Names by code; those a game's balls share are the referee's own."""
GAME_OUTCOME = {
    SCORED: Outcome.SCORED,
    WIDE: Outcome.WIDE,
    POST: Outcome.WIDE,
    FELL_OFF: Outcome.FELL_OFF,
    SHORT: Outcome.TIMED_OUT,
}
"""What the referee would call a rollout's outcome (a post is wide to it, a short ball times out)."""
assert all(GAME_OUTCOME[k].value == OUTCOME_NAMES[k] for k in (SCORED, WIDE, FELL_OFF))


ARRAY_FIELDS = (
    "cross_t",
    "cross_y",
    "speed",
    "contact_t",
    "early_contact",
    "outcome",
    "floor_contact",
    "limit_time",
    "speed_time",
)
"""RolloutResult's per-rollout arrays (all but the paths), in order."""


@dataclass(frozen=True)
class RolloutResult:
    """What the rollouts of one candidate did; arrays have one row per rollout."""

    cross_t: np.ndarray
    """(R, 4) time from the decision at which the ball crosses each line (s); NaN if never."""
    cross_y: np.ndarray
    """(R, 4) y at each crossing (m); NaN if never."""
    speed: np.ndarray
    """(R,) ball speed in the floor plane at the first goalie line (m/s); NaN if never."""
    contact_t: np.ndarray
    """(R,) time of first robot contact with the ball (s); NaN if none."""
    early_contact: np.ndarray
    """(R,) the robot touched the ball before its swing began."""
    outcome: np.ndarray
    """(R,) outcome code, see OUTCOME_NAMES."""
    floor_contact: np.ndarray
    """(R,) seconds the robot touched the floor or goal (s)."""
    limit_time: np.ndarray
    """(R,) seconds some joint was outside its limits (s)."""
    speed_time: np.ndarray
    """(R,) seconds some joint was over its speed limit (s)."""
    paths: tuple[np.ndarray, ...]
    """Per rollout, (k, 3) ball positions every PATH_EVERY physics steps (m)."""

    @property
    def n(self) -> int:
        return len(self.outcome)

    @classmethod
    def concat(cls, parts: list[RolloutResult]) -> RolloutResult:
        """One result of the rollouts of ``parts``, in order (each rollout is independent of
        the others run beside it, so the halves of a run are the run)."""
        arrays = {f: np.concatenate([getattr(p, f) for p in parts]) for f in ARRAY_FIELDS}
        return cls(**arrays, paths=tuple(q for p in parts for q in p.paths))

    @property
    def diverged(self) -> np.ndarray:
        """(R,) the rollout's simulation went unstable."""
        return np.asarray(self.outcome == DIVERGED)
