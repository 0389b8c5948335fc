"""Urgency: ten balls in the level's time, so a robot that waits for certain holes while the
clock runs out scores nothing with the balls it never plays."""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from batter.strokes.table import StrokeTable
from batter.world.model import CONTROL_DT

READY_WAIT = 0.2
"""The estimator's 10 still frames before a respawned ball counts as ready (s)."""


def shot_cycle(strokes: Sequence[StrokeTable]) -> float:
    """Median time from a decision until the next ball can be ready (s): the ball's time to
    the goal line, the recovery after it, and the estimator's wait for a resting ball."""
    times = []
    for s in strokes:
        goal = s.crossings[-1].t
        if not np.isfinite(goal):
            continue
        swing_end = s.setup_time + (s.frames["stroke"] + s.frames["pre_recover"]) * CONTROL_DT
        recover = s.frames["recover"] * CONTROL_DT
        times.append(max(goal, swing_end + recover) + READY_WAIT)
    return float(np.median(times)) if times else 3.0


def caution(time_left: float, balls_left: int, cycle: float, relaxed_slack: float) -> float:
    """How much of a stroke's spread counts against a shot now (0..1).

    With at least ``relaxed_slack`` shot cycles (s each) of ``time_left`` (s) per ball still to
    play, every shot is judged with full caution; with one cycle or less, on its mean path
    alone, where a shot beats no shot; linearly in between.
    """
    if balls_left <= 0:
        return 1.0
    slack = time_left / balls_left / cycle
    lo, hi = 1.0, relaxed_slack
    return float(np.clip((slack - lo) / (hi - lo), 0.0, 1.0)) if hi > lo else 1.0


def shot_threshold(caution: float, calm: float, urgent: float) -> float:
    """The least clearance worth a shot (m): ``calm`` (m) at full caution, ``urgent`` (m) at
    none, linearly in between. A ball never shot is lost for sure, so with one cycle or less
    left per ball a shot whose mean path grazes a goalie still beats waiting for a hole."""
    # Written from ``urgent`` so that equal thresholds give exactly that one at any caution.
    return urgent + (calm - urgent) * caution
