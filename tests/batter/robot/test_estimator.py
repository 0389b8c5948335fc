"""The state estimator against the truth, across the field."""

import numpy as np

from batter.robot.estimator import StateEstimator, ball_position
from batter.world.camera import BALL_COLOUR, GOALIE_COLOURS, detect
from batter.world.model import BALL_START, GOALIE_X, GOALIE_Z

EXTENTS = np.array([[0.15, 0.15], [0.5, 0.4], [0.5, 0.4], [0.5, 0.4]])
COLOURS = (BALL_COLOUR, *GOALIE_COLOURS)


def frame(ball, ys, rng):
    org = np.array([ball, *[[x, y, GOALIE_Z] for x, y in zip(GOALIE_X, ys, strict=True)]])
    return detect(org, EXTENTS, COLOURS, rng)


def test_goalie_error_across_the_field():
    rng = np.random.default_rng(0)
    est = StateEstimator()
    errors = []
    for y in np.linspace(-1.8, 1.4, 300):
        ys = np.array([y, -y, 0.5 * y])
        e = est.update(0.0, frame(BALL_START, ys, rng))
        errors.append(e.goalie_y - ys)
    errors = np.array(errors)
    px = (np.array(GOALIE_X) + 1.5) / 160  # one pixel at each goalie's depth (m)
    assert np.all(np.abs(errors.mean(axis=0)) < 0.2 * px)
    assert np.all(np.abs(errors).max(axis=0) <= px + 1e-9)


def test_ball_ready_only_at_rest_at_start():
    rng = np.random.default_rng(1)
    est = StateEstimator()
    rest = np.array([BALL_START[0], BALL_START[1], 0.0775])
    flags = [est.update(k * 0.02, frame(rest, (0, 0, 0), rng)).ball_ready for k in range(15)]
    assert not flags[0] and all(flags[10:])
    e = est.update(0.3, frame(rest, (0, 0, 0), rng))
    assert np.linalg.norm(e.ball[:2] - BALL_START[:2]) < 0.02
    moved = rest + np.array([0.3, 0.0, 0.0])
    assert not est.update(0.32, frame(moved, (0, 0, 0), rng)).ball_ready


def test_missing_blobs_survive():
    est = StateEstimator()
    e = est.update(0.0, ())
    assert e.ball is None and not e.ball_ready and np.all(np.isnan(e.goalie_y))
    rng = np.random.default_rng(2)
    blobs = frame(BALL_START, (0.1, 0.2, 0.3), rng)
    e = est.update(0.02, blobs[1:])  # no ball blob this step
    assert e.ball is None and np.all(np.isfinite(e.goalie_y))


def test_ball_position_inverts_projection():
    rng = np.random.default_rng(3)
    for x in (-1.0, -0.5, 0.5):
        p = np.array([x, -0.3, 0.0775])
        b = frame(p, (0, 0, 0), rng)[0]
        est = ball_position(b)
        assert est is not None and np.linalg.norm(est[:2] - p[:2]) < 0.02 * (x + 1.5) / 0.5
