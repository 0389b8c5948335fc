"""The ball leaves the arm's part of a rollout once the rest of its program cannot touch it:
the same rollouts as handing it over only beyond the whole arm's reach."""

import math

import numpy as np
import pytest

from batter.world.model import BALL_RADIUS
from batter.world.physics import WorldPhysics
from stroke_search.engine import arm_reach
from stroke_search.engine.measure import programs
from stroke_search.engine.noise import get_preset
from stroke_search.engine.rollout import GROUND_CHUNK, HORIZON, RolloutEngine
from stroke_search.engine.world_noise import world_perturbations
from stroke_search.loop.candidates import random_strokes

FLAT_TOLERANCE = 1e-4
"""Crossings differ between the two hand-overs by what the arm's and the ball's models round
differently, and by the crossings' linear interpolation between 2 ms steps (m)."""


def ground_tolerance(tilt_deg: float) -> float:
    """On a slope, the arm's part switches to the slope's gravity at chunk ends, up to
    GROUND_CHUNK steps late; the ball-only part never is. A rolling ball's speed then differs
    by at most 5/7 g sin(tilt) times that delay, its position by that times HORIZON (m)."""
    late = GROUND_CHUNK * 0.002
    return 5.0 / 7.0 * 9.81 * math.sin(math.radians(tilt_deg)) * late * HORIZON + FLAT_TOLERANCE


def both(specs, perts_of, ground=False, contacts=None, early=None):
    """The same rollouts handed over beyond the whole arm's reach, and as ``early`` says
    (default: as a search hands them over)."""
    rest = specs[0].waypoints["postrecovery"]
    out = []
    for kw in ({"program_reach": False, "directional": False}, early or {}):
        eng = RolloutEngine(rest=rest, ground=ground, contacts=contacts, **kw)
        out.append((eng, eng.run(programs(specs), perts_of(eng), [s.swing_start for s in specs])))
    return out


def same_rollouts(a, b, tolerance):
    for x, y in zip(a, b, strict=True):
        assert np.array_equal(x.outcome, y.outcome)
        assert np.array_equal(x.contact_t, y.contact_t, equal_nan=True)
        assert np.array_equal(np.isfinite(x.cross_t), np.isfinite(y.cross_t))
        ok = np.isfinite(x.cross_t)
        assert np.abs(x.cross_y - y.cross_y)[ok].max(initial=0) < tolerance
        # The arm's penalties: whatever it does after the hand-over must not have counted.
        for name in ("floor_contact", "limit_time", "speed_time"):
            assert np.array_equal(getattr(x, name) > 0, getattr(y, name) > 0), name


@pytest.mark.parametrize(("preset", "seed"), [("default", 21), ("high", 22), ("encoders", 23)])
def test_handing_over_early_changes_no_rollout(preset, seed):
    specs = random_strokes(12, seed)
    (late, a), (early, b) = both(specs, lambda e: e.perturbations(16, get_preset(preset), seed))
    same_rollouts(a, b, FLAT_TOLERANCE)
    # The point of it: the arm's part is much shorter.
    assert early.steps - early.ball_steps < 0.85 * (late.steps - late.ball_steps)


def test_a_ball_ahead_of_the_rest_of_the_program_leaves_sooner_than_one_out_of_its_reach():
    specs = random_strokes(12, 26)
    perts = lambda e: e.perturbations(16, get_preset("default"), 26)  # noqa: E731
    (_, everything), (reach, by_reach) = both(specs, perts, early={"directional": False})
    (_, _), (ahead, by_both) = both(specs, perts)
    same_rollouts(everything, by_reach, FLAT_TOLERANCE)
    same_rollouts(everything, by_both, FLAT_TOLERANCE)
    assert ahead.steps - ahead.ball_steps < 0.85 * (reach.steps - reach.ball_steps)


def ball_at(x, vx, y=0.0, vy=0.0, spin=None):
    """A free-joint state (13,): at (x, y) on the floor, moving at (vx, vy), rolling unless
    ``spin`` (rad/s, world frame; a unit quaternion, so world and ball frames agree) says."""
    b = np.zeros(13)
    b[:3] = (x, y, BALL_RADIUS)
    b[3] = 1.0
    b[7:9] = (vx, vy)
    b[10:13] = spin if spin is not None else (-vy / BALL_RADIUS, vx / BALL_RADIUS, 0.0)
    return b


def test_behind_asks_the_whole_rest_of_the_program_to_be_behind_the_balls_line():
    # One geom of radius 0.1: at x = 0.5 at the first setpoint, at x = 0 at the three after.
    centres = np.zeros((1, 4, 1, 2))
    centres[0, 0, 0, 0] = 0.5
    rbound, pad = np.array([0.1]), np.array([0.05])

    def ok(ball, first=0, slope=(0.0, 0.0)):
        return bool(
            arm_reach.behind(
                ball[None],
                centres,
                np.array([0]),
                np.array([first]),
                rbound,
                pad,
                np.array([slope]),
                np.array([2.0]),
            )[0]
        )

    # Ahead of all of it by more than the geom's radius and the pad: 0.5 + 0.1 + 0.05.
    assert not ok(ball_at(0.6, 3.0))
    assert ok(ball_at(0.7, 3.0))
    # Once the first setpoint is past, only those at x = 0 are left.
    assert ok(ball_at(0.6, 3.0), first=1)
    # Moving the other way, all of the program is ahead of it.
    assert not ok(ball_at(0.7, -3.0))
    # Backspin could take its speed back: a slip of 1.5 m/s, of which friction can undo 2/7.
    assert ok(ball_at(0.7, 0.5))
    assert not ok(ball_at(0.7, 0.5, spin=(0.0, -1.0 / BALL_RADIUS, 0.0)))
    # So could a slope before the time limit: 0.2 m/s^2 for 2 s.
    assert not ok(ball_at(0.7, 0.5), slope=(-0.2, 0.0))


def test_on_uneven_ground_too():
    specs = random_strokes(6, 24)
    preset = get_preset("ground")
    (_, a), (_, b) = both(specs, lambda e: e.perturbations(16, preset, 24), ground=True)
    same_rollouts(a, b, ground_tolerance(preset.ground_tilt_deg + preset.tilt_deg))


@pytest.mark.parametrize("servo", [0.3, 2.0])
def test_in_a_world_whose_servo_differs(servo):
    """A fitted servo is the rollouts' own, not the setpoints': the gap seen widens the reach."""
    specs = random_strokes(6, 25)
    world = WorldPhysics(servo_gain=servo)
    (_, a), (_, b) = both(
        specs,
        lambda e: world_perturbations(16, get_preset("default"), 25, world),
        contacts=world.contacts,
    )
    same_rollouts(a, b, FLAT_TOLERANCE)
