"""Learning a stroke's bias in one game from the camera's view of its balls; urgency."""

import numpy as np
import pytest
from helpers import table

from batter.robot.fsm import Robot, shot_cycle
from batter.robot.learner import SHOT_SCATTER, Observation, StrokeLearner
from batter.strokes.table import load_dir
from batter.world.challenges import Challenge
from batter.world.game import Game
from batter.world.levels import get_level
from batter.world.model import GOALIE_X


def test_crossings_from_a_noisy_straight_path():
    rng = np.random.default_rng(0)
    o = Observation("s")
    for x in np.linspace(1.4, 3.2, 30):
        o.add(float(x), float(0.2 + 0.1 * x + rng.normal(0, 0.01)))
    seen = o.crossings()
    want = 0.2 + 0.1 * np.array(GOALIE_X)
    # 30 samples of 1 cm noise: the fitted line is good to a few millimetres.
    assert np.allclose(seen, want, atol=0.006)


def test_a_ball_that_turns_back_ends_its_path():
    o = Observation("s")
    # At x = 2 one pixel of row moves a floor ball's x by 3.5^2 / (160 * 0.1725) = 0.44 m:
    # 1.6 is within the camera's error of 2.0, 0.9 is not.
    for x in (1.5, 1.8, 2.0, 1.6, 0.9, 2.5):
        o.add(x, 0.0)
    assert o.ended and o.xs == [1.5, 1.8, 2.0, 1.6]


def test_too_few_samples_measure_nothing():
    o = Observation("s")
    o.add(1.8, 0.0)
    o.add(1.9, 0.0)
    assert np.isnan(o.crossings()).all()


def _seen(stroke, offset):
    o = Observation(stroke)
    for x in np.linspace(1.5, 3.1, 20):
        o.add(float(x), 0.3 + offset)
    return o


def test_posterior_shrinks_the_bias_and_the_spread():
    wide, narrow = table("wide", [0.3] * 4, y_std=0.08), table("narrow", [0.3] * 4, y_std=0.02)
    learner = StrokeLearner([wide, narrow])
    bias, spread = learner.corrections()
    assert np.all(bias == 0) and np.allclose(spread, [[0.08] * 3, [0.02] * 3])
    sb2 = 0.08**2 - SHOT_SCATTER**2
    previous = 0.08
    for n in (1, 2, 3):
        learner.learn(_seen("wide", 0.05))
        learner.learn(_seen("narrow", 0.05))
        bias, spread = learner.corrections()
        # Balls that land on the same spot every time say the scatter is smaller than the
        # tables imply; the learner takes that at the game's scatter factor.
        c = learner.scatter_factor() * SHOT_SCATTER
        assert bias[0] == pytest.approx([0.05 * n * sb2 / (n * sb2 + c**2)] * 3)
        assert spread[0, 0] < previous and spread[0, 0] > c
        previous = spread[0, 0]
        # Within the shot scatter already: nothing to learn.
        assert np.all(bias[1] == 0) and np.allclose(spread[1], c)


def test_urgency_relaxes_caution_as_time_runs_out():
    level = get_level("hard")
    robot = Robot(load_dir(), level)
    c = robot.cycle
    assert c == pytest.approx(shot_cycle(robot.strokes)) and 1.0 < c < 3.0
    assert robot.caution(0.0) == 1.0  # 4 s a ball is more than 2 cycles
    # 10 balls left with 10 cycles of time: one cycle each, no caution left.
    assert robot.caution(level.time_limit - 10 * c) == pytest.approx(0.0)
    assert robot.caution(level.time_limit - 15 * c) == pytest.approx(0.5)


@pytest.mark.slow
def test_a_robot_learns_what_encoder_offsets_do_to_its_strokes():
    level = get_level("hard")
    robot = Robot(load_dir(), level)
    game = Game(level, robot, seed=1, challenge=Challenge("enc", encoder_offset=0.02))
    path = []
    game.run(lambda r: path.append((r.t, *r.ball)))
    p = np.array(path)
    checked = 0
    for shot in robot.shots:
        seg = p[(p[:, 0] > shot.t) & (p[:, 0] < shot.t + 3.5)]
        k = np.flatnonzero((seg[:-1, 1] < GOALIE_X[0]) & (seg[1:, 1] >= GOALIE_X[0]))
        if not k.size:
            continue
        j = robot.learner.names.index(shot.shot.stroke)
        true_offset = seg[k[0], 2] - robot.learner.base_y[j, 0]
        n = robot.learner.n[j, 0]
        if n == 0:
            continue
        seen = robot.learner.residual_sum[j, 0] / n
        # Shot-to-shot scatter and camera error are a few centimetres at 3.5 m.
        assert seen == pytest.approx(true_offset, abs=0.03)
        checked += 1
    assert checked >= 3
