"""A rolling ball's path in closed form: the same rollouts as simulating it to the end."""

import numpy as np
import pytest

from batter.world.contacts import ContactParams
from batter.world.model import BALL_RADIUS
from stroke_search.engine import rolling
from stroke_search.engine.measure import programs
from stroke_search.engine.noise import get_preset
from stroke_search.engine.rollout import HORIZON, RolloutEngine
from stroke_search.loop.candidates import random_strokes

POSITION_TOLERANCE = 2.0 / 7.0 * rolling.SLIP_TOLERANCE * HORIZON + 1e-4
"""What a slip within tolerance can move a ball by (m), the module's bound, plus the 0.1 mm
by which the simulated crossings' linear interpolation between 2 ms steps may differ."""


def both(specs, preset: str, seed: int, ground: bool = False, **engine):
    rest = specs[0].waypoints["postrecovery"]
    out = []
    for close in (False, True):
        eng = RolloutEngine(rest=rest, close_rolling=close, ground=ground, **engine)
        perts = eng.perturbations(16, get_preset(preset), seed)
        out.append((eng, eng.run(programs(specs), perts, [s.swing_start for s in specs])))
    return out


@pytest.mark.parametrize(("preset", "seed"), [("default", 11), ("high", 12)])
def test_closed_paths_end_every_rollout_as_simulation_does(preset, seed):
    specs = random_strokes(16, seed)
    (sim_eng, sim), (closed_eng, closed) = both(specs, preset, seed)
    for a, b in zip(sim, closed, strict=True):
        assert np.array_equal(a.outcome, b.outcome)
        assert np.array_equal(np.isfinite(a.cross_t), np.isfinite(b.cross_t))
        ok = np.isfinite(a.cross_t)
        assert np.abs(a.cross_y - b.cross_y)[ok].max(initial=0) < POSITION_TOLERANCE
        # In time, the same distance at the ball's speed (at least 2 x STOP_SPEED).
        speed = np.where(np.isfinite(a.speed), a.speed, 0.1)[:, None]
        dt = np.abs(a.cross_t - b.cross_t)
        assert np.all(dt[ok] < (POSITION_TOLERANCE / np.broadcast_to(speed, dt.shape))[ok])
        sa, sb = np.isfinite(a.speed), np.isfinite(b.speed)
        assert np.array_equal(sa, sb)
        # The paths, sample for sample (calibrations time samples by their index); the last
        # may fall either side of the end.
        for pa, pb in zip(a.paths, b.paths, strict=True):
            n = min(len(pa), len(pb))
            assert abs(len(pa) - len(pb)) <= 1
            assert np.abs(pa[:n] - pb[:n]).max(initial=0) < POSITION_TOLERANCE
    # The point of it: most of the ball's steps are no longer simulated.
    assert closed_eng.ball_steps < 0.4 * sim_eng.ball_steps


def test_uneven_ground_and_rolling_resistance_are_simulated_to_the_end():
    specs = random_strokes(4, 13)
    (a, ra), (b, rb) = both(specs, "ground", 13, ground=True)
    assert a.ball_steps == b.ball_steps > 0
    for x, y in zip(ra, rb, strict=True):
        assert np.array_equal(x.cross_y, y.cross_y, equal_nan=True)
    sticky = ContactParams(rolling=0.002)
    (a, _), (b, _) = both(specs, "default", 13, contacts=sticky)
    assert a.ball_steps == b.ball_steps > 0


def test_reach_is_the_first_forward_crossing():
    t = np.linspace(0.0, 10.0, 1000001)
    p0 = np.array([[0.0, 0.0, 0.08], [0.0, 0.3, 0.08], [1.0, 0.0, 0.08], [0.0, 0.0, 0.08]])
    v0 = np.array([[1.0, 0.0], [0.5, 0.1], [-0.2, 0.0], [2.0, 0.0]])
    a = np.array([[0.0, 0.0], [0.02, -0.01], [0.1, 0.0], [-0.5, 0.0]])
    paths = rolling.ClosedPaths(p0, v0, a)
    got = paths.reach(1.5)
    for k in range(len(p0)):
        x = p0[k, 0] + v0[k, 0] * t + 0.5 * a[k, 0] * t * t
        hit = np.flatnonzero((x[:-1] < 1.5) & (x[1:] >= 1.5))
        want = t[hit[0] + 1] if hit.size else np.inf
        assert got[k] == pytest.approx(want, abs=2e-5)


def test_a_path_near_a_post_or_the_edge_is_not_closed():
    z = BALL_RADIUS + 0.0025
    # Straight at the goal's middle; at the right post's inner face; toward the side edge.
    p0 = np.array([[1.0, 0.0, z], [1.0, -1.02, z], [1.0, 1.5, z]])
    v0 = np.array([[2.0, 0.0], [2.0, 0.0], [2.0, 0.4]])
    paths = rolling.ClosedPaths(p0, v0, np.zeros((3, 2)))
    until = paths.reach(3.30)
    assert paths.clear(until, 0.0025).tolist() == [True, False, False]


def _referee_with_ball(y: float, vy: float):
    from stroke_search.engine.ball_referee import BallReferee

    tr = BallReferee(1, 0.002, np.array([0]), np.array([2000]))
    tr.contact_t[0] = 0.5
    state = np.zeros((1, 14))
    state[0, 1:4] = (2.5, y, BALL_RADIUS + 0.0025)
    state[0, 4] = 1.0  # unit quaternion
    state[0, 8:10] = (2.0, vy)
    return tr, state


def test_a_path_past_the_box_side_is_left_to_simulate():
    """Just outside the box at the goal line and heading in: simulated, a sample before 5 cm
    past the line finds it inside (scored), so the closed form must not call it wide."""
    from stroke_search.engine.outcomes import SCORED

    tr, state = _referee_with_ball(1.077, -0.2)  # y 1.002 at the line, 0.997 at 3.30
    assert not tr.finish_rolling(np.array([0]), np.array([500]), state, np.zeros((1, 2)), 0.0025)[0]
    tr, state = _referee_with_ball(0.3, 0.0)  # well inside: closed, scored
    assert tr.finish_rolling(np.array([0]), np.array([500]), state, np.zeros((1, 2)), 0.0025)[0]
    assert tr.outcome[0] == SCORED
