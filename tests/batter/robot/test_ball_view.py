"""What the robot learns from watching its own balls: crossings by the ball's bearing (a
bouncing ball's depth is no guide), balls a goalie stopped, balls wide of the posts, the time to
the goal line, and how much a stroke scatters in this game."""

import numpy as np
import pytest
from helpers import table

from batter.robot.estimator import StateEstimator
from batter.robot.learner import SHOT_SCATTER, StrokeLearner
from batter.world.camera import CameraNoise, detect
from batter.world.game import _COLOURS, _EXTENTS
from batter.world.model import (
    BALL_REST_Z,
    BALL_START,
    CONTROL_DT,
    GOALIE_SIZE,
    GOALIE_X,
    GOALIE_Z,
    LINES_X,
)

SPEED = 4.0
"""The ball's speed along x in these paths (m/s); the tables below say the same."""
CONTACT = 0.4
"""Decision to contact (s); the ball leaves the start then."""
FAR = np.array([-1.8, 1.5, -1.8])
"""Goalie corners out of every path's way (m)."""


def stroke(name="s", y_goal=0.3, late=0.0):
    """A table whose ball goes from the start straight to y_goal at the goal line at SPEED,
    ``late`` (s) earlier than the real ball below does."""
    slope = (y_goal - BALL_START[1]) / (LINES_X[-1] - BALL_START[0])
    ys = [BALL_START[1] + slope * (x - BALL_START[0]) for x in LINES_X]
    t_first = CONTACT + (GOALIE_X[0] - BALL_START[0]) / SPEED - late
    return table(name, ys, t0=t_first, speed=SPEED, y_std=0.08, t_std=0.1), slope


def watch(
    learner,
    name,
    slope,
    *,
    bounce=0.0,
    back_at=None,
    goalies=FAR,
    late=0.0,
    seed=0,
    camera=None,
    respawn=True,
    turn_at=None,
    turn_slope=0.0,
):
    """One swing decided at t = 0 of a ball rolling along y = y0 + slope (x - x0) at SPEED from
    CONTACT + late on, through the real camera and a calibrated estimator; bouncing ``bounce``
    m high until x = 2.2 (restitution-like halving), turning back at x = ``back_at`` if given,
    or turned aside at x = ``turn_at`` onto ``turn_slope`` (dy/dx) and rolling on. Returns what the learner's observation saw."""
    rng, tails = np.random.default_rng(seed), np.random.default_rng(seed + 1)
    noise = camera or CameraNoise()
    est = StateEstimator()
    rest = np.array([BALL_START[0], BALL_START[1], BALL_REST_Z])
    goal_origins = np.column_stack([GOALIE_X, goalies, [GOALIE_Z] * 3])

    def frame(t, p):
        origins = np.vstack([p, goal_origins])
        return est.update(t, detect(origins, _EXTENTS, _COLOURS, rng, noise, tails))

    for k in range(-60, 0):  # a second of the ball at rest: the camera calibrates
        frame(k * CONTROL_DT, rest)
    obs = learner.observe(name, 0.0)
    t_goal = CONTACT + late + (LINES_X[-1] - BALL_START[0]) / SPEED
    for k in range(1, 200):
        t = k * CONTROL_DT
        s = max(t - CONTACT - late, 0.0) * SPEED
        if back_at is not None and BALL_START[0] + s > back_at:
            s = 2 * (back_at - BALL_START[0]) - s  # straight back at the same speed
        x = BALL_START[0] + s
        z = BALL_REST_Z
        if bounce and x < 2.2:
            hop = (x - BALL_START[0]) / 0.8
            z += bounce * 0.5 ** int(hop) * abs(np.sin(np.pi * hop))
        y = BALL_START[1] + slope * s
        if turn_at is not None and x > turn_at:
            y += (turn_slope - slope) * (x - turn_at)
        p = np.array([x, y, z])
        if respawn and t > t_goal:
            obs.add(*frame(t, rest + np.array([0, 0, 0.07])).ball[:2], t)  # the next ball, dropped
            break
        e = frame(t, p)
        if e.ball is not None and not e.ball_ready:
            obs.add(float(e.ball[0]), float(e.ball[1]), t, e.goalie_y)
    return obs


def true_y(slope, lines=LINES_X):
    return np.array([BALL_START[1] + slope * (x - BALL_START[0]) for x in lines])


@pytest.mark.parametrize("camera", [None, CameraNoise((2.0, 1.5), tail_px=0.5)])
def test_a_bouncing_ball_is_seen_by_its_bearing(camera):
    t, slope = stroke(y_goal=0.45)
    learner = StrokeLearner([t])
    obs = watch(learner, "s", slope, bounce=0.15, camera=camera)
    seen = obs.crossings(LINES_X, obs.goal_late())
    # The depths of a ball 15 cm up are metres off; the bearings are good to a pixel at 4.75 m
    # (3 cm), and dozens of them fit the path to about a centimetre.
    assert np.allclose(seen, true_y(slope), atol=0.015)
    # The depths alone (no table timing) are fooled by the bounces.
    obs.timing = None
    assert not np.allclose(obs.crossings(LINES_X), true_y(slope), atol=0.015)


def test_a_ball_a_goalie_stopped_teaches_only_the_way_there():
    t, slope = stroke(y_goal=0.0)
    learner = StrokeLearner([t])
    y1 = true_y(slope, (GOALIE_X[0],))[0]
    in_the_way = np.array([y1 - 0.25, 1.5, -1.8])  # goalie 1's box centred on the path
    obs = watch(learner, "s", slope, back_at=GOALIE_X[0] - 0.1, goalies=in_the_way, respawn=False)
    seen, blocked = obs.seen(LINES_X, 0.0)
    assert blocked == 0
    assert seen[0] == pytest.approx(y1, abs=0.015) and np.isnan(seen[1:]).all()
    learner.learn(obs)
    assert learner.n[0].tolist() == [1, 0, 0]


@pytest.mark.parametrize("camera", [None, CameraNoise((2.0, 1.5), tail_px=0.5)])
@pytest.mark.parametrize("turn_slope", [-2.0, 2.0])
def test_a_ball_a_goalie_turned_aside_teaches_only_the_way_there(camera, turn_slope):
    t, slope = stroke(y_goal=0.0)
    learner = StrokeLearner([t])
    y3 = true_y(slope, (GOALIE_X[2],))[0]
    # Goalie 3's edge in the ball's way: it glances off, turned sharply aside, and rolls on
    # into the goal. Its frames after the turn are of no stroke: a line through them all
    # misses even the lines the ball crossed untouched, by decimetres.
    edge = y3 + 0.05 if turn_slope < 0 else y3 - 0.05 - GOALIE_SIZE[1]
    goalies = np.array([-1.8, 1.5, edge])
    obs = watch(
        learner,
        "s",
        slope,
        goalies=goalies,
        camera=camera,
        turn_at=GOALIE_X[2] - 0.1,
        turn_slope=turn_slope,
    )
    seen, blocked = obs.seen(LINES_X, obs.goal_late() or 0.0)
    assert blocked == 2
    assert np.allclose(seen[:3], true_y(slope, GOALIE_X), atol=0.015) and np.isnan(seen[3])
    learner.learn(obs)
    assert learner.n[0].tolist() == [1, 1, 1]
    assert learner.goal_corrections()[0][0] == 0.0  # the goal line: nothing seen of the path


def test_a_wide_ball_is_learned_and_its_stroke_given_up_at_the_mouth():
    t, slope = stroke(y_goal=0.85)
    learner = StrokeLearner([t])
    # This game sends the stroke's ball 20 cm further left: wide of the post.
    wide = slope * (1.05 - BALL_START[1]) / (0.85 - BALL_START[1])
    obs = watch(learner, "s", wide, respawn=False)
    learner.learn(obs)
    bias, _ = learner.goal_corrections()
    sb2 = 0.08**2 - SHOT_SCATTER**2
    shrink = sb2 / (sb2 + (learner.scatter_factor() * SHOT_SCATTER) ** 2)
    assert bias[0] == pytest.approx(0.2 * shrink, abs=0.015)
    assert t.crossing(LINES_X[-1]).y + bias[0] > 1.0  # past the mouth: the chooser refuses it


def test_a_goal_times_the_stroke():
    t, slope = stroke(late=0.0)
    learner = StrokeLearner([t])
    obs = watch(learner, "s", slope, late=0.15)  # the ball is 0.15 s behind its table
    assert obs.goal_late() == pytest.approx(0.15, abs=CONTROL_DT)
    learner.learn(obs)
    late, spread = learner.timing_corrections()
    # One goal, a 0.1 s table spread of which 0.07 s is shot to shot: 0.51 of it is learned,
    # in proportion to the time since contact at each line.
    var = 0.1**2 - 0.07**2
    share = (np.array([c.t for c in t.crossings[:3]]) - t.contact_time) / (
        t.crossings[-1].t - t.contact_time
    )
    assert late[0] == pytest.approx(obs.goal_late() * var / (var + 0.07**2) * share, abs=1e-9)
    assert np.all(spread[0] < 0.1)


def test_strokes_that_scatter_widely_in_this_game_are_trusted_less():
    tables = [stroke(f"s{k}", y_goal=y)[0] for k, y in enumerate((-0.6, 0.0, 0.6))]
    learner = StrokeLearner(tables)
    assert learner.scatter_factor() == pytest.approx(1.0)
    # Two balls of each stroke, 7 to 10 cm apart (first goalie line to goal line), where the
    # tables imply 2 cm: each ball is 3.5 to 5 cm, 1.8 to 2.5 scatters, off its stroke's mean.
    # Three strokes' three degrees of freedom against the prior's four shots at 1:
    # (4 + 3 * 2 * 4.75) / (4 + 3) = 4.6, a factor of 2.15.
    for k, y in enumerate((-0.6, 0.0, 0.6)):
        for dy in (-0.05, 0.05):
            _, slope = stroke(y_goal=y + dy)
            learner.learn(watch(learner, f"s{k}", slope, seed=k))
    assert learner.scatter_factor() == pytest.approx(2.15, abs=0.2)
    _, spread = learner.corrections()
    assert np.all(spread > 2 * SHOT_SCATTER)


def test_balls_that_land_alike_prove_little():
    tables = [stroke("s", y_goal=0.3)[0]]
    learner = StrokeLearner(tables)
    _, slope = stroke(y_goal=0.3)
    for k in range(12):
        learner.learn(watch(learner, "s", slope, seed=k))
    assert learner.scatter_factor() >= 0.5
