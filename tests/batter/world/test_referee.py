"""Referee rules, played in the real world with a hold-pose controller."""

import numpy as np
import pytest

from batter.world import tx90l
from batter.world.game import Game
from batter.world.interface import HoldPose
from batter.world.levels import get_level
from batter.world.model import BALL_START, CONTROL_DT
from batter.world.referee import MAX_BALLS, TOUCH_TIMEOUT, Outcome, Referee


def game(level="easy", rules="report", q=tx90l.HOME):
    return Game(get_level(level, rules), HoldPose(q), seed=0)


def put_ball(g, pos, vel=(0, 0, 0)):
    a, v = g.index.ball_qpos, g.index.ball_qvel
    g.data.qpos[a : a + 3] = pos
    g.data.qvel[v : v + 3] = vel


def test_ball_in_the_box_scores_once_and_respawns():
    g = game()
    put_ball(g, (3.5, 0.0, 0.3))
    g.step()
    assert g.referee.goals == 1
    assert g.referee.results[0].outcome is Outcome.SCORED
    assert np.allclose(g.ball_pos[:2], BALL_START[:2])  # back at the start
    for _ in range(50):
        g.step()
    assert g.referee.goals == 1 and g.referee.score == 10


def test_ball_that_rolls_off_respawns():
    g = game()
    put_ball(g, (0.0, 1.95, 0.0775), vel=(0.0, 2.0, 0.0))
    for _ in range(50):
        g.step()
    assert g.referee.results[0].outcome is Outcome.FELL_OFF
    assert g.referee.ball_index == 2
    assert abs(g.ball_pos[1] - BALL_START[1]) < 0.01


def test_three_second_rule_only_after_a_touch():
    ref = Referee(get_level("easy", "report"))
    # Never touched: never reset.
    for k in range(1000):
        assert not ref.ball_step(k * 0.01, 0.0, 0.0, 0.0775, None, 0, False)
    ref.ball_step(10.0, 0.0, 0.0, 0.0775, 10.0, 0, False)
    assert not ref.ball_step(10.0 + TOUCH_TIMEOUT - 0.01, 0.5, 0.0, 0.0775, None, 0, False)
    assert ref.ball_step(10.0 + TOUCH_TIMEOUT, 0.5, 0.0, 0.0775, None, 0, False)
    assert ref.results[-1].outcome is Outcome.TIMED_OUT


def test_blocked_and_wide_outcomes():
    ref = Referee(get_level("easy", "report"))
    ref.ball_step(0.0, 0.0, 0.0, 0.0775, 0.0, 0, False)
    ref.ball_step(0.5, 2.0, 0.0, 0.0775, None, 2, False)
    ref.ball_step(3.0, 1.0, 0.0, 0.0775, None, 0, False)
    assert ref.results[-1].outcome is Outcome.BLOCKED and ref.results[-1].goalie == 2
    ref.ball_step(4.0, 0.0, 0.0, 0.0775, 4.0, 0, False)
    ref.ball_step(5.0, 3.3, 1.3, 0.0775, None, 0, False)
    ref.ball_step(7.0, 3.5, 1.5, 0.0775, None, 0, False)
    assert ref.results[-1].outcome is Outcome.WIDE


def test_ten_balls_at_most():
    ref = Referee(get_level("easy", "report"))
    for k in range(15):
        ref.ball_step(float(k), 3.5, 0.0, 0.5, None, 0, False)
    assert ref.goals == MAX_BALLS and not ref.ball_in_play and ref.score == 100


def test_floor_contact_penalty():
    # A pose that lays the bat on the floor: 30 points per second.
    g = game(q=np.array([1.0, -1.6, 1.3, 1.57, 0.0, 0.0]))
    for _ in range(100):
        g.step()
    p = g.referee.penalties.contact
    assert p > 0
    assert p <= 30 * 100 * CONTROL_DT + 1e-9


def test_limit_and_speed_penalties():
    ref = Referee(get_level("easy", "final"))
    q = np.zeros((10, 6))
    qd = np.zeros((10, 6))
    q[3, 0] = tx90l.JOINT_UPPER[0] * 1.0005  # inside the 0.1 % slack
    q[4, 0] = tx90l.JOINT_UPPER[0] * 1.01
    qd[5, 5] = tx90l.MAX_SPEED[5] * 1.2
    assert ref.joint_violations(q, qd) == (1, 1)
    strict = Referee(get_level("easy", "report"))
    assert strict.joint_violations(q, qd) == (2, 1)
    ref.control_step(CONTROL_DT, np.zeros(6), 0.0, 0.002, 0.002)
    assert ref.penalties.joint_limit == pytest.approx(0.02)
    assert ref.penalties.speed == pytest.approx(0.02)


def test_compute_penalties_and_forfeit():
    ref = Referee(get_level("easy", "final"))
    ref.compute_time(0.5, 1.2)
    assert ref.penalties.compute == 1
    ref.compute_time(0.6, 4.0)
    assert ref.penalties.compute == 5 and ref.forfeited and ref.score == 0
