"""The stress level: every challenge at twice its named magnitude."""

import numpy as np
import pytest

from batter.play.cli import challenge_of, parser
from batter.world.challenges import CHALLENGES, STRESS


def test_all2x_is_all_with_every_magnitude_doubled():
    one, two = CHALLENGES["all"], CHALLENGES["all2x"]
    assert STRESS == 2.0
    assert two.camera_bias_px == (2 * one.camera_bias_px[0], 2 * one.camera_bias_px[1])
    assert two.camera_tail_px == 2 * one.camera_tail_px
    assert two.encoder_offset == 2 * one.encoder_offset
    assert two.ground_tilt_deg == 2 * one.ground_tilt_deg
    assert two.ground_bump_height == 2 * one.ground_bump_height
    # It plays the strokes searched under its base's preset.
    assert two.strokes == "all" and one.strokes == "all"


@pytest.mark.parametrize("seed", [0, 7, 1000])
def test_a_seed_draws_the_same_game_twice_as_hard(seed):
    one, two = CHALLENGES["all"].draw(seed), CHALLENGES["all2x"].draw(seed)
    assert np.allclose(two.encoder_offsets, 2 * one.encoder_offsets)
    assert two.terrain.tilt_deg == 2 * one.terrain.tilt_deg
    assert two.terrain.azimuth == one.terrain.azimuth
    for a, b in zip(one.terrain.bumps, two.terrain.bumps, strict=True):
        assert (b.x, b.y) == (a.x, a.y) and b.height == pytest.approx(2 * a.height)


def test_batter_play_takes_it_by_name():
    a = parser().parse_args(["--level", "hard", "--challenge", "all2x"])
    assert challenge_of(a) == CHALLENGES["all2x"]
