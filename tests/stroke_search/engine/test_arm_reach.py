"""The ball leaves the arm's part of a rollout once the rest of its program cannot touch it:
the same rollouts as handing it over only beyond the whole arm's reach."""

import math

import numpy as np
import pytest

from batter.world.physics import WorldPhysics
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


def both(specs, perts_of, ground=False, contacts=None):
    rest = specs[0].waypoints["postrecovery"]
    out = []
    for early in (False, True):
        eng = RolloutEngine(rest=rest, program_reach=early, ground=ground, contacts=contacts)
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
