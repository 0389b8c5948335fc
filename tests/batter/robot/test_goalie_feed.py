"""Goalie samples reach the fits only while no chase can be in them."""

import numpy as np

from batter.robot.estimator import Estimate
from batter.robot.goalie_feed import AFTER_ZONE, GoalieFeed


class Recorder:
    """Stands in for the predictor: what the gating passes on is all this test is about."""

    def __init__(self, fit=None):
        self.fits = {} if fit is None else {f"goalie{i + 1}": fit for i in range(3)}
        self.times: list[float] = []

    def add_point(self, t, observation):
        if "goalie1" in observation:
            self.times.append(t)


def est(t, ball_x, y=(0.1, 0.2, 0.3)):
    ball = None if ball_x is None else np.array([ball_x, -0.5, 0.0775])
    return Estimate(t, np.array(y), ball, False)


def test_samples_from_the_chase_zone_and_its_decay_are_kept_out():
    feed, rec = GoalieFeed(chase_zone_x=0.3, offset_floor=0.03), Recorder()
    for k in range(250):
        t = k * 0.02
        ball_x = 2.0 if 1.0 <= t < 2.0 else -1.0  # in the chase zone from 1 s to 2 s
        feed.feed(est(t, ball_x), rec)  # type: ignore[arg-type]
    ts = np.array(rec.times)
    # Nothing from entering the zone until as long again after its last sample there (1.98 s,
    # 0.98 s in it), and the margin: the first sample back is at 1.98 + 0.98 + AFTER_ZONE.
    back = 1.98 + 0.98 + AFTER_ZONE
    assert not np.any((ts >= 1.0 - 1e-9) & (ts < back - 1e-9))
    assert (
        ts[ts >= 1.0].min() == np.round(back / 0.02) * 0.02
        or abs(ts[ts >= 1.0].min() - back) < 0.021
    )


def test_a_chase_offset_is_the_median_residual_above_the_noise_floor():
    def fit(t):
        return np.zeros_like(np.asarray(t, dtype=float))

    feed, rec = GoalieFeed(chase_zone_x=0.3, offset_floor=0.03), Recorder(fit)
    assert np.all(feed.offsets() == 0.0)
    for k in range(5):  # goalie 1 pushed 0.2 m off its sine; goalie 2 within blob noise
        feed.feed(est(k * 0.02, 2.0, (0.2, 0.01, 0.0)), rec)  # type: ignore[arg-type]
    off = feed.offsets()
    assert off[0] == 0.2 and off[1] == 0.0 and off[2] == 0.0
