"""The blob detector, and eq. (3) recovering goalie y from it."""

import numpy as np
import pytest

from batter.robot.estimator import goalie_y
from batter.world.camera import GOALIE_COLOURS, WIDTH, detect, goalie_y_from_blob
from batter.world.levels import LEVEL_NAMES, get_level
from batter.world.model import GOALIE_X, GOALIE_Z

EXT = np.array([[0.5, 0.4]])


def goalie_blobs(x, y, rng, n):
    org = np.array([[x, y, GOALIE_Z]])
    return [detect(org, EXT, GOALIE_COLOURS[:1], rng) for _ in range(n)]


def test_blob_centre_is_the_corner():
    rng = np.random.default_rng(0)
    (b,) = goalie_blobs(3.0, 0.2, rng, 1)[0]
    expected = 160 - 160 * (0.2 + 0.5) / 4.5
    assert abs(b.x - expected) <= 1.5  # truncation and +-0.5 px noise per edge
    assert b.w == pytest.approx(160 * 0.5 / 4.5, abs=2)


@pytest.mark.parametrize("name", LEVEL_NAMES)
def test_eq3_recovers_goalie_y_everywhere_it_goes(name):
    """Mean over noisy blobs within 0.02 m at every y the goalie reaches (plus any chase)."""
    level = get_level(name)
    rng = np.random.default_rng(1)
    reach = level.amplitude + 0.5
    for i, x in enumerate(GOALIE_X):
        for y in np.linspace(-reach - 0.5, reach + 0.3, 15):
            blobs = [bs[0] for bs in goalie_blobs(x, y, rng, 200) if bs]
            assert len(blobs) == 200
            raw = np.mean([goalie_y_from_blob(b.x, x) for b in blobs])
            corrected = np.array([goalie_y(b, x) for b in blobs])
            assert abs(raw - y) < 0.02, (i, y)
            # With the truncation bias removed the estimator is unbiased to a fraction of a pixel.
            px = (x + 1.5) / 160
            assert abs(corrected.mean() - y) < 0.15 * px
            assert np.max(np.abs(corrected - y)) <= 1.0 * px + 1e-9


def test_out_of_range_and_clipping():
    rng = np.random.default_rng(2)
    behind = np.array([[-2.0, 0.0, 0.2]])
    assert detect(behind, EXT, GOALIE_COLOURS[:1], rng) == ()
    far_side = np.array([[0.0, -20.0, 0.2]])  # projects far right of the image
    assert detect(far_side, EXT, GOALIE_COLOURS[:1], rng) == ()
    edge = np.array([[0.5, -2.5, 0.2]])  # straddles the right edge: clipped
    (b,) = detect(edge, EXT, GOALIE_COLOURS[:1], rng)
    assert b.x + b.w / 2 <= WIDTH - 1


def test_same_generator_same_blobs():
    org = np.array([[2.0, 0.0, GOALIE_Z]])
    a = detect(org, EXT, GOALIE_COLOURS[:1], np.random.default_rng(5))
    b = detect(org, EXT, GOALIE_COLOURS[:1], np.random.default_rng(5))
    assert a == b
