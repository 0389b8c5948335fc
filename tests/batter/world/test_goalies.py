"""Goalie motion: the level's formula, the hard shift, and the chase's speed cap."""

import math

import numpy as np
import pytest

from batter.world.goalies import HALF_WIDTH, GoalieMotion
from batter.world.levels import LEVEL_NAMES, get_level
from batter.world.model import CONTROL_DT, GOALIE_START_Y


@pytest.mark.parametrize("name", LEVEL_NAMES)
@pytest.mark.parametrize("rules", ["final", "report"])
def test_formula_with_chase_off(name, rules):
    level = get_level(name, rules)
    g = GoalieMotion(level, np.random.default_rng(7))
    start = np.array(GOALIE_START_Y)
    if level.middle_shift:
        start = 0.7 * start - 0.2
    for t in np.linspace(0, level.time_limit, 101):
        expected = [
            start[i]
            + level.amplitude * math.sin(2 * math.pi * (t + i + 1 + g.phase[i]) / level.periods[i])
            for i in range(3)
        ]
        assert np.allclose(g.corner_y(t), expected, atol=1e-12)
        assert np.allclose(g.centre_y(t), np.array(expected) + HALF_WIDTH)


def test_phases_from_seed():
    level = get_level("hard")
    a = GoalieMotion(level, np.random.default_rng(1)).phase
    b = GoalieMotion(level, np.random.default_rng(1)).phase
    c = GoalieMotion(level, np.random.default_rng(2)).phase
    assert np.array_equal(a, b) and not np.array_equal(a, c)
    assert np.all((a >= 0) & (a < 2 * math.pi))
    assert np.array_equal(
        GoalieMotion(get_level("hard", "report"), np.random.default_rng(1)).phase, np.zeros(3)
    )


def test_report_hard_is_milder():
    r = get_level("hard", "report")
    assert r.amplitude == 0.6 and r.periods == (6.5, 8.0, 9.5) and r.chase_speed == 0


@pytest.mark.parametrize("name", LEVEL_NAMES)
def test_chase_speed_cap(name):
    level = get_level(name)
    g = GoalieMotion(level, np.random.default_rng(3))
    ball, vel = np.array([1.0, -0.5, 0.075]), np.array([2.0, 1.5, 0.0])
    offsets = []
    for k in range(100):
        ball = ball + vel * CONTROL_DT
        g.update_chase(k * CONTROL_DT, CONTROL_DT, ball, vel)
        offsets.append(g.offset.copy())
    steps = np.abs(np.diff(np.array(offsets), axis=0))
    assert steps.max() <= level.chase_speed * CONTROL_DT + 1e-12
    assert steps.max() == pytest.approx(level.chase_speed * CONTROL_DT)  # it does chase, at the cap


def test_chase_only_in_range_and_decays():
    level = get_level("hard")
    g = GoalieMotion(level, np.random.default_rng(3))
    far = np.array([-1.0, 0.0, 0.075])  # 3 m short of goalie 1: no chase
    g.update_chase(0.0, CONTROL_DT, far, np.array([0.0, 0.0, 0.0]))
    assert np.all(g.offset == 0)
    g.offset = np.array([0.1, -0.1, 0.0])
    for k in range(20):
        g.update_chase(k * CONTROL_DT, CONTROL_DT, far, np.zeros(3))
    assert np.allclose(g.offset, 0.0)  # 0.1 m decays at 0.5 m/s in 0.2 s
