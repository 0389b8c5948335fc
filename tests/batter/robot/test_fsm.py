"""FSM transitions against a fake world: blobs from the real detector, a scripted arm."""

import dataclasses
import math

import numpy as np
from helpers import flat

from batter.robot.fsm import Robot, RobotConfig
from batter.world.camera import BALL_COLOUR, GOALIE_COLOURS, detect
from batter.world.interface import Observation
from batter.world.levels import get_level
from batter.world.model import CONTROL_DT, GOALIE_X, GOALIE_Z

EXTENTS = np.array([[0.15, 0.15], [0.5, 0.4], [0.5, 0.4], [0.5, 0.4]])
REST_BALL = np.array([-1.0, -0.5, 0.0775])


class FakeWorld:
    """The arm reaches each setpoint at once (or lags by ``lag`` rad on joint 1)."""

    def __init__(self, goalie_y, lag=0.0, seed=0):
        self.goalie_y = goalie_y
        self.lag = lag
        self.rng = np.random.default_rng(seed)
        self.q = np.array(flat(0).pose("postrecovery")) + 0.3
        self.t = 0.0

    def observe(self):
        ys = [self.goalie_y(i, self.t) for i in range(3)]
        org = np.array([REST_BALL, *[[x, y, GOALIE_Z] for x, y in zip(GOALIE_X, ys, strict=True)]])
        blobs = detect(org, EXTENTS, (BALL_COLOUR, *GOALIE_COLOURS), self.rng)
        return Observation(self.t, self.q.copy(), np.zeros(6), blobs)

    def run(self, robot, steps):
        states = []
        for _ in range(steps):
            sp = robot.step(self.observe())
            self.q = sp.q + np.r_[self.lag, np.zeros(5)]
            self.t = round(self.t + CONTROL_DT, 9)
            states.append(robot.state)
        return states


def far(i, t):
    return 1.3 + 0.1 * math.sin(t + i)


def blocking(i, t):
    return -0.25 + 0.05 * math.sin(t + i)


def robot():
    return Robot([flat(0.0)], get_level("hard", "report"), RobotConfig(threshold=0.05))


CYCLE = ["waiting", "pre_stroke", "stroke", "pre_recover", "recover", "waiting"]
"""One shot's states, from waiting back to waiting."""


def runs(states):
    out = []
    for s in states:
        if not out or out[-1][0] != s:
            out.append([s, 0])
        out[-1][1] += 1
    return out


def test_full_cycle_when_the_path_is_open():
    r = robot()
    states = FakeWorld(far).run(r, 400)
    order = [s for s, _ in runs(states)]
    assert order[:7] == ["precycle", *CYCLE]
    lengths = dict((s, n) for s, n in runs(states)[:6])
    table = r.strokes[0]
    assert lengths["stroke"] == table.frames["stroke"]
    assert lengths["pre_stroke"] == table.frames["pre_stroke"] + table.hold_frames
    assert r.shots and r.shots[0].swung and r.shots[0].shot.stroke == "y+0.0"


def test_no_shot_when_blocked():
    r = robot()
    states = FakeWorld(blocking).run(r, 300)
    assert set(states) == {"precycle", "waiting"}
    assert not r.shots


def test_waits_for_convergence_and_gives_up_when_it_never_comes():
    r = robot()
    states = FakeWorld(far, lag=0.1).run(r, 300)
    assert "stroke" not in states  # never close enough to the prestroke pose to swing
    assert "precycle" in states  # a lagging arm never even arrives at rest


def test_user_state_and_resume():
    r = robot()
    w = FakeWorld(far)
    w.run(r, 20)
    r.enter_user()
    states = w.run(r, 30)
    assert set(states) == {"user"}
    r.user_move(w.q + 0.1, frames=5)
    w.run(r, 10)
    assert np.allclose(w.q, r.queue.target)
    r.leave_user()
    states = w.run(r, 100)
    assert states[0] == "precycle" and "waiting" in states


def test_transitions_are_recorded_in_time_order():
    r = robot()
    FakeWorld(far).run(r, 400)
    times = [t for t, _ in r.transitions]
    assert times == sorted(times)
    assert r.transitions[0][1] == "waiting" and r.transitions[0][0] > 0
    assert [s for _, s in r.transitions][:6] == CYCLE


def test_a_short_game_end_to_end_scores():
    """The robot with the shipped strokes, in the real world, for the first 15 s of a hard game."""
    from batter.strokes.table import load_dir
    from batter.world.game import Game

    level = get_level("hard")
    r = Robot(load_dir(), level)
    g = Game(level, r, seed=5)
    for _ in range(int(15 / CONTROL_DT)):
        g.step()
    assert g.referee.goals >= 1
    assert g.referee.penalties.total == 0
    assert r.shots and all(s.shot.clearance > r.config.threshold for s in r.shots)


def grazing(i, t):
    """Goalie 1's box ends 0.09 m short of the path, 1.5 cm of clearance past the ball's
    radius: under the calm threshold, over the urgent one; the others far away."""
    return -0.59 + 0.002 * math.sin(t) if i == 0 else far(i, t)


def test_a_narrow_hole_is_taken_only_when_time_runs_short():
    config = RobotConfig(threshold=0.05, urgent_threshold=-0.02)
    hard = get_level("hard", "report")
    calm = Robot([flat(0.0)], hard, config)
    FakeWorld(grazing).run(calm, 300)
    assert not calm.shots
    # Ten balls and 12 s: under one shot cycle a ball, so every shot is judged on its mean.
    rushed = Robot([flat(0.0)], dataclasses.replace(hard, time_limit=12.0), config)
    FakeWorld(grazing).run(rushed, 300)
    assert rushed.shots and rushed.shots[0].swung
    assert -0.02 < rushed.shots[0].shot.clearance < 0.05
