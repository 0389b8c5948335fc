"""A calibrated world in rollouts and games: path times, servo, noise about a fitted world."""

import dataclasses

import numpy as np
import pytest

from batter.strokes.table import DEFAULT_DIR, load_dir
from batter.world import tx90l
from batter.world.contacts import ContactParams, Surface
from batter.world.game import Game
from batter.world.interface import HoldPose
from batter.world.levels import get_level
from batter.world.model import LINES_X, load_model
from batter.world.physics import PARAMETERS, WorldPhysics, scale_servo
from stroke_search.engine.noise import get_preset
from stroke_search.engine.rollout import RolloutEngine
from stroke_search.engine.world_noise import SQRT3, world_perturbations
from stroke_search.engine.world_paths import WorldRollouts


@pytest.fixture(scope="module")
def center():
    return next(t for t in load_dir(DEFAULT_DIR) if t.name == "search_center")


def test_path_times_agree_with_the_crossings(center):
    """A path's samples, at the times world_paths gives them, cross each line when and where
    the rollout's referee says (it interpolates 2 ms steps, the path has 10 ms samples: the
    ball rolls straight there, so both agree to well under a millimetre)."""
    p = WorldRollouts([center], draws=1, jitter=0.0).predict([WorldPhysics()])[0]["search_center"]
    for i, x in enumerate(LINES_X):
        at = p.path.at(np.array([p.cross_t[i]]))[0]
        assert at[0] == pytest.approx(x, abs=5e-4)
        assert at[1] == pytest.approx(p.cross_y[i], abs=5e-4)


def test_a_prediction_is_its_rollouts_mean(center):
    wr = WorldRollouts([center], draws=3, jitter=0.002, seed=1)
    p = wr.predict([WorldPhysics()])[0]["search_center"]
    np.testing.assert_allclose(
        p.path.position, np.mean([m.position for m in p.members], axis=0), atol=1e-12
    )
    assert np.all(wr.offsets[0] == 0) and np.abs(wr.offsets).max() <= 0.002
    assert len(p.member_end) == 3 and np.all(p.member_end <= p.path.t[-1])


def test_worlds_batched_together_are_worlds_rolled_alone(center):
    a = WorldPhysics(ContactParams(bat=Surface(0.7, 0.4)))
    b = WorldPhysics(servo_gain=0.5)
    wr = WorldRollouts([center], draws=2, jitter=0.001)
    both = wr.predict([a, b])
    alone = [WorldRollouts([center], draws=2, jitter=0.001).predict([w])[0] for w in (a, b)]
    for x, y in zip(both, alone, strict=True):
        np.testing.assert_array_equal(
            x["search_center"].path.position, y["search_center"].path.position
        )


def test_servo_gain_scales_the_game_and_keeps_the_feed_forward():
    m = load_model()
    kp, kv = m.actuator_gainprm[:6, 0].copy(), m.actuator_biasprm[:6, 2].copy()
    scale_servo(m, 0.5)
    np.testing.assert_allclose(m.actuator_gainprm[:6, 0], 0.5 * kp)
    np.testing.assert_allclose(m.actuator_biasprm[:6, 2], 0.5 * kv)
    g = Game(get_level("easy"), HoldPose(tx90l.HOME), servo_gain=0.25)
    np.testing.assert_allclose(g.model.actuator_gainprm[:6, 0], 0.25 * kp)
    np.testing.assert_allclose(g.index.kv / g.index.kp, -kv / kp)


def test_noise_about_a_certain_world_is_the_presets_own():
    """Fitted uncertainties under the preset's spreads change nothing: the draws are the ones
    an engine built with the fitted contacts makes."""
    world = WorldPhysics(ContactParams(bat=Surface(0.7, 0.4)), 1.0)
    preset = get_preset("default")
    ours = world_perturbations(6, preset, 3, world)
    engine = RolloutEngine(contacts=world.contacts)
    theirs = engine.perturbations(6, preset, 3)
    for p, q in zip(ours, theirs, strict=True):
        assert p.contacts == q.contacts
        np.testing.assert_array_equal(p.gain_scale, q.gain_scale)
        np.testing.assert_array_equal(p.ball_offset, q.ball_offset)


def test_noise_about_an_uncertain_world_is_widened_to_its_sigma():
    sigma = (("bat_restitution", 0.1), ("rolling", 0.001), ("servo_gain", 0.2))
    world = WorldPhysics(ContactParams(bat=Surface(0.6, 0.4), rolling=0.002), 0.8, sigma)
    perts = world_perturbations(400, get_preset("low"), 0, world)
    e = np.array([p.contacts.bat.restitution for p in perts])
    r = np.array([p.contacts.rolling for p in perts])
    g = np.array([p.gain_scale for p in perts])
    # Uniform over +-sqrt(3) sigma: the standard deviation is sigma (400 draws: within 10 %).
    assert np.std(e) == pytest.approx(0.1, rel=0.1)
    assert np.abs(e - 0.6).max() <= SQRT3 * 0.1 + 1e-12
    assert np.std(r) == pytest.approx(0.001, rel=0.1)
    assert r.min() >= PARAMETERS["rolling"].lo
    assert np.std(g) == pytest.approx(0.2, rel=0.1)
    # Not widened: the bat's friction keeps the preset's 5 % about its fitted value.
    f = np.array([p.contacts.bat.friction for p in perts])
    assert np.abs(f / 0.4 - 1).max() <= get_preset("low").friction + 1e-12
    same = world_perturbations(400, get_preset("low"), 0, world)
    assert [p.contacts for p in same] == [p.contacts for p in perts]


def test_game_in_our_world_is_unchanged_by_the_hook():
    a = Game(get_level("easy"), HoldPose(tx90l.HOME), seed=1)
    b = Game(
        get_level("easy"), HoldPose(tx90l.HOME), seed=1, contacts=ContactParams(), servo_gain=1.0
    )
    for _ in range(20):
        ra, rb = a.step(), b.step()
    np.testing.assert_array_equal(ra.ball, rb.ball)
    np.testing.assert_array_equal(ra.q, rb.q)
    assert dataclasses.asdict(WorldPhysics()) == dataclasses.asdict(WorldPhysics(ContactParams()))
