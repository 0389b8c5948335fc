"""The cost of a stroke from its noisy rollouts: target error + spread + penalties.

Every term is in metres-equivalent and reported on its own:

* ``target``: distance of the mean goal-line crossing y from the target (m), over the rollouts
  that reached the goal line;
* ``spread``: ``spread_weight`` x the standard deviation of that crossing (m);
* ``miss``: ``miss_weight`` x the fraction of balls that will not score: the fraction of
  rollouts that did not (post, wide, short, fell off), or, where it is larger, the chance a
  Gaussian with the goal-line crossing's mean and spread gives a centre outside the mouth.
  64 rollouts cannot see a 1 % miss rate; the tail can. A stroke near a post whose 64
  rollouts all scored (``ground``'s ``search_y+0.80``: 0.867 ± 0.050, no miss in 64) went wide
  with 0.7-1.5 % of its balls in 1024 rollouts and in games, and a lost ball is a tenth of a
  game;
* ``no_contact``, ``early_contact``, ``floor``, ``limits``: weights x the fraction of rollouts
  in which the robot missed the ball, touched it before its swing, touched the floor or goal,
  or broke a joint position or speed limit;
* ``slow``: ``slow_weight`` x how far the mean ball speed at the first goalie line falls short
  of ``fast_speed``, as a fraction of it. Chasing goalies punish slow balls.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass

import numpy as np

from batter.world.model import SCORING_BOX
from stroke_search.engine.outcomes import NO_CONTACT, SCORED, RolloutResult

GOAL_LINE = 3
TERMS = ("target", "spread", "miss", "no_contact", "early_contact", "floor", "limits", "slow")
"""The cost's terms, in the order reports list them; the cost is their sum."""


@dataclass(frozen=True)
class CostWeights:
    spread_weight: float = 2.0
    miss_weight: float = 10.0
    """A ball that will not score, in metres of target error: a 1 % miss rate weighs as much as
    10 cm off target. The chooser plays each stroke's measured mean, so a stroke off its target
    costs a game little, while every miss is a tenth of a game's points."""
    no_contact_weight: float = 2.0
    early_weight: float = 2.0
    floor_weight: float = 2.0
    limit_weight: float = 1.0
    slow_weight: float = 1.5
    fast_speed: float = 4.0
    """Ball speed at the first goalie line above which there is no slow penalty (m/s)."""
    unreached: float = 2.0
    """Target error charged when no rollout reaches the goal line (m)."""


@dataclass(frozen=True)
class CostTerms:
    """The cost of one candidate, term by term (m-equivalent)."""

    target: float
    spread: float
    miss: float
    no_contact: float
    early_contact: float
    floor: float
    limits: float
    slow: float
    success_rate: float
    """Fraction of rollouts that scored (1), for reports; not a cost term itself."""
    mean_y: float
    """Mean goal-line crossing y (m); NaN if none crossed."""
    std_y: float
    """Its standard deviation (m)."""
    speed: float
    """Mean ball speed at the first goalie line (m/s)."""

    @property
    def total(self) -> float:
        return float(sum(getattr(self, name) for name in TERMS))

    def as_dict(self) -> dict[str, float]:
        d = {k: float(v) for k, v in asdict(self).items()}
        d["total"] = self.total
        return d


def _goal_moments(y: np.ndarray) -> tuple[float, float]:
    """Mean and standard deviation (m) of the goal-line crossings that happened (NaN in ``y``
    is none); NaN, NaN if none did."""
    reached = y[np.isfinite(y)]
    if not reached.size:
        return float("nan"), float("nan")
    return float(np.mean(reached)), float(np.std(reached))


def stroke_cost(r: RolloutResult, target_y: float, w: CostWeights | None = None) -> CostTerms:
    w = w or CostWeights()
    y = r.cross_y[:, GOAL_LINE]
    reached = np.isfinite(y)
    mean_y, std_y = _goal_moments(y)
    target = abs(mean_y - target_y) if reached.any() else w.unreached
    speeds = r.speed[np.isfinite(r.speed)]
    speed = float(speeds.mean()) if speeds.size else 0.0
    scored = r.outcome == SCORED
    return CostTerms(
        target=target,
        spread=w.spread_weight * (std_y if reached.any() else 0.0),
        miss=w.miss_weight * max(float(np.mean(~scored)), _outside_mouth(mean_y, std_y)),
        no_contact=w.no_contact_weight * float(np.mean(r.outcome == NO_CONTACT)),
        early_contact=w.early_weight * float(np.mean(r.early_contact)),
        floor=w.floor_weight * float(np.mean(r.floor_contact > 0)),
        limits=w.limit_weight * float(np.mean((r.limit_time > 0) | (r.speed_time > 0))),
        slow=w.slow_weight * max(0.0, w.fast_speed - speed) / w.fast_speed,
        success_rate=float(np.mean(scored)),
        mean_y=mean_y,
        std_y=std_y,
        speed=speed,
    )


def _outside_mouth(mean_y: float, std_y: float) -> float:
    """Chance (1) that a crossing drawn from N(mean_y, std_y) (m) has its centre outside the
    goal mouth; 0 where the crossing is unknown or has no spread."""
    if not (math.isfinite(mean_y) and math.isfinite(std_y)) or std_y <= 0.0:
        return 0.0
    half = SCORING_BOX[1][1]
    root2 = math.sqrt(2.0) * std_y
    return 0.5 * (math.erfc((half - mean_y) / root2) + math.erfc((half + mean_y) / root2))


def rollout_costs(r: RolloutResult, target_y: float, w: CostWeights | None = None) -> np.ndarray:
    """One cost per rollout, for pruners that compare trials rollout by rollout (the same
    draw k in every trial): the rollout's own goal-line error and penalties, and an equal
    share of the tail past the posts where that exceeds the rollouts' miss rate (as
    ``stroke_cost`` charges it). Their mean weighs the spread less than ``stroke_cost`` does
    (|y - target| averages to the bias plus about 0.8 spreads), which ranks candidates alike."""
    w = w or CostWeights()
    y = r.cross_y[:, GOAL_LINE]
    speed = np.where(np.isfinite(r.speed), r.speed, 0.0)
    reached = np.isfinite(y)
    missed = r.outcome != SCORED
    tail = _outside_mouth(*_goal_moments(y))
    return (
        np.where(reached, np.abs(y - target_y), w.unreached)
        + w.miss_weight * missed
        + w.miss_weight * max(0.0, tail - float(np.mean(missed)))
        + w.no_contact_weight * (r.outcome == NO_CONTACT)
        + w.early_weight * r.early_contact
        + w.floor_weight * (r.floor_contact > 0)
        + w.limit_weight * ((r.limit_time > 0) | (r.speed_time > 0))
        + w.slow_weight * np.maximum(0.0, w.fast_speed - speed) / w.fast_speed
    )
