"""Levels and rules as data: one table per rule set, no branches on level names."""

from __future__ import annotations

from dataclasses import dataclass

from batter.base.errors import BatterError, choose


@dataclass(frozen=True)
class Level:
    """Everything that makes one level of one rule set."""

    name: str
    rules: str
    amplitude: float
    """Goalie sine amplitude A (m)."""
    periods: tuple[float, float, float]
    """Goalie periods P_1..P_3 (s)."""
    time_limit: float
    """Game length (s); the score is read then."""
    random_phase: bool
    """Draw each goalie's phase uniformly on [0, 2 pi) from the game's seed."""
    middle_shift: bool
    """Pull the goalies' start y toward the middle: y -> 0.7 y - 0.2."""
    chase_speed: float
    """Cap on a chasing goalie's speed (m/s); 0 turns the chase off."""
    joint_slack: float
    """Relative slack on the joint limits before a penalty (1)."""
    speed_slack: float
    """Factor on the speed limits before a penalty (1)."""
    chase_anchor: str = "corner"
    """Which part of the box a chase steers onto the ball's line: 'corner' (the original's
    origin corner, its -y edge) or 'centre' (stricter)."""


LEVEL_NAMES = ("easy", "medium", "hard")
RULES = ("final", "report")

FINAL_SPEED_SLACK = 1.1
"""Under the final rules a joint may move this much faster than its limit before a penalty (1)."""
FINAL_JOINT_SLACK = 0.001
"""...and this much (relative) past its position limits (1)."""

# Per level and rule set: amplitude (m), periods (s), time limit (s), chase speed cap (m/s),
# and whether the middle goalie shifts. The report was scored under milder rules: phases just
# i, no shift, no chase, a milder hard, and limits without slack.
_TABLE: dict[tuple[str, str], dict[str, object]] = {
    ("easy", "final"): dict(
        amplitude=1.2,
        periods=(7.0, 9.0, 11.0),
        time_limit=60.0,
        chase_speed=0.3,
        middle_shift=False,
    ),
    ("medium", "final"): dict(
        amplitude=0.9,
        periods=(6.0, 8.0, 10.0),
        time_limit=50.0,
        chase_speed=0.4,
        middle_shift=False,
    ),
    ("hard", "final"): dict(
        amplitude=0.75, periods=(5.0, 6.5, 8.0), time_limit=40.0, chase_speed=0.5, middle_shift=True
    ),
    ("easy", "report"): dict(
        amplitude=1.2,
        periods=(7.0, 9.0, 11.0),
        time_limit=60.0,
        chase_speed=0.0,
        middle_shift=False,
    ),
    ("medium", "report"): dict(
        amplitude=0.9,
        periods=(6.0, 8.0, 10.0),
        time_limit=50.0,
        chase_speed=0.0,
        middle_shift=False,
    ),
    ("hard", "report"): dict(
        amplitude=0.6, periods=(6.5, 8.0, 9.5), time_limit=40.0, chase_speed=0.0, middle_shift=False
    ),
}
_RULES: dict[str, dict[str, object]] = {
    "final": dict(random_phase=True, joint_slack=FINAL_JOINT_SLACK, speed_slack=FINAL_SPEED_SLACK),
    "report": dict(random_phase=False, joint_slack=0.0, speed_slack=1.0),
}


def _build() -> dict[tuple[str, str], Level]:
    return {
        (name, rules): Level(name=name, rules=rules, **row, **_RULES[rules])  # type: ignore[arg-type]
        for (name, rules), row in _TABLE.items()
    }


LEVELS = _build()


def get_level(name: str, rules: str = "final") -> Level:
    """The level ``name`` under ``rules``; raises BatterError listing the choices."""
    choose("level", name, LEVEL_NAMES)
    choose("rules", rules, RULES)
    level = LEVELS.get((name, rules))
    if level is None:  # pragma: no cover - the table covers every pair
        raise BatterError(f"no level {name!r} under rules {rules!r}")
    return level
