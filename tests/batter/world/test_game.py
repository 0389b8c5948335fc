"""Whole games: determinism, the hold-pose baseline, and the report's centre stroke."""

import numpy as np

from batter.strokes.motion import program_setpoints
from batter.strokes.table import load
from batter.world import tx90l
from batter.world.game import Game
from batter.world.interface import HoldPose
from batter.world.levels import get_level
from stroke_search.loop.hand import HAND_DIR


class Replay:
    """Plays a fixed list of setpoints, then holds the last."""

    state = "replay"

    def __init__(self, setpoints):
        self.setpoints = list(setpoints)

    def step(self, obs):
        return self.setpoints.pop(0) if len(self.setpoints) > 1 else self.setpoints[0]


def trace(level, seed, rules="final"):
    g = Game(get_level(level, rules), HoldPose(tx90l.HOME), seed=seed)
    rows = []
    g.run(lambda r: rows.append(np.r_[r.t, r.ball, r.goalie_centre_y, r.q]))
    return np.array(rows)


def test_same_seed_same_game_bit_for_bit():
    a, b = trace("hard", 3), trace("hard", 3)
    assert a.shape == (2000, 13)
    assert np.array_equal(a, b)
    assert not np.array_equal(a, trace("hard", 4))


def test_hold_pose_plays_a_whole_game():
    g = Game(get_level("hard"), HoldPose(tx90l.HOME), seed=0)
    r = g.run()
    assert r.sim_time == 40.0
    assert r.score == 0 and r.penalties.total == 0
    assert [b.outcome.value for b in r.balls] == ["timed_out"]  # never touched: never reset
    assert np.all(np.isfinite(g.data.qpos))


def test_report_centre_stroke_hits_the_ball_toward_the_goal():
    table = load(HAND_DIR / "hand_center.json")
    sp = program_setpoints(table.segments(tx90l.HOME))
    g = Game(get_level("easy", "report"), Replay(sp), seed=0)
    # Let the ball settle first, as the robot would.
    g.controller = HoldPose(tx90l.HOME)
    for _ in range(60):
        g.step()
    g.controller = Replay(sp)
    xs, touched = [], False
    for _ in range(120):
        g.step()
        touched = touched or g.referee.ball_touched
        xs.append(g.ball_pos)
    assert touched
    xs = np.array(xs)
    crossing = np.flatnonzero(xs[:, 0] >= 2.0)
    assert crossing.size, "the ball never reached the first goalie line"
    assert abs(xs[crossing[0], 1]) < 0.5  # toward the goal, not off to a side
