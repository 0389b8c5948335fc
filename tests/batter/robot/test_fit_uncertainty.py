"""How well the robot knows its goalies: samples under one camera calibration, the fits' own
standard errors, and what the chooser makes of them (and of the goal mouth)."""

import numpy as np
import pytest
from helpers import flat, table

from batter.robot.chooser import MOUTH, Chooser
from batter.robot.estimator import Estimate, y_per_px
from batter.robot.fsm import RobotConfig
from batter.robot.goalie_feed import RECALIBRATE_PX, GoalieFeed
from batter.robot.predictor import SinePredictor
from batter.world.model import BALL_RADIUS, GOALIE_X

_cfg = RobotConfig()
OURS = {"chase_anchor": "corner", "threshold": _cfg.threshold, "sigma_k": _cfg.sigma_k}


def still(corners):
    return lambda i, times: np.full(len(times), corners[i])


def test_samples_are_re_expressed_when_the_calibration_moves():
    """Goalies standing still, seen first under no calibration, then under a 2 px one: the fits'
    history ends as if every sample had been taken under the final calibration."""
    feed, pred = GoalieFeed(chase_zone_x=0.3, offset_floor=0.03), SinePredictor()
    true = np.array([-0.5, -0.25, 0.5])
    bias = 2.0
    for k in range(60):
        b = 0.0 if k < 10 else bias  # the calibration settles after ten frames
        # What the estimator reports: eq. (3) under its calibration of the moment; a camera
        # whose image is 2 px off reads each corner y_per_px * 2 m low until calibrated.
        seen = true - np.array([y_per_px(x) for x in GOALIE_X]) * (bias - b)
        feed.feed(Estimate(0.02 * k, seen, np.array([-1.0, -0.5, 0.08]), True, (b, 0.0)), pred)
    for i in range(3):
        _, vs = pred.history(f"goalie{i + 1}")
        assert np.allclose(vs, true[i], atol=1e-12)


def test_a_calibration_that_wanders_below_the_step_leaves_the_samples_alone():
    feed, pred = GoalieFeed(chase_zone_x=0.3, offset_floor=0.03), SinePredictor()
    y = np.array([0.0, 0.1, 0.2])
    for k, b in enumerate((0.0, 0.5 * RECALIBRATE_PX, 0.9 * RECALIBRATE_PX)):
        feed.feed(Estimate(0.02 * k, y, None, False, (b, 0.0)), pred)
    # Three samples, each taken as the estimator gave it, shifted back to the first calibration
    # only by eq. (3)'s exact factor: nothing was rewritten.
    _, vs = pred.history("goalie3")
    want = 0.2 + y_per_px(GOALIE_X[2]) * np.array([0.0, -0.5, -0.9]) * RECALIBRATE_PX
    assert np.allclose(vs, want, atol=1e-15)


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_standard_errors_of_a_half_period_fit_are_honest(seed):
    """An 8 s goalie seen for 4 s through 1 cm of noise, predicted 1.4 s ahead: the fit's
    standard error covers its error as a normal one would (within sampling)."""
    rng = np.random.default_rng(seed)
    z = []
    for _ in range(60):
        a, period, phase = 0.75, 8.0, rng.uniform(0, 2 * np.pi)
        pred = SinePredictor()
        ts = np.arange(0, 4.0, 0.02)
        for t in ts:
            y = a * np.sin(2 * np.pi / period * t + phase) + rng.uniform(-0.017, 0.017)
            pred.add_point(t, {"g": y})
        pred.start_cycle()
        f = pred.fit("g")
        assert f is not None and f.cov is not None
        ahead = ts[-1] + 1.4
        truth = a * np.sin(2 * np.pi / period * ahead + phase)
        z.append(abs(float(f(ahead)) - truth) / float(f.std(np.array([ahead]))[0]))
    # |z| of a normal: median 0.67, 95 % under 1.96. Sixty fits: allow sampling slack.
    assert 0.4 < np.median(z) < 1.0
    assert np.mean(np.array(z) < 1.96) > 0.85


def test_a_goalie_known_less_well_clears_less():
    strokes = [table("s", [0.0] * 4, y_std=0.03)]
    k = 2.0
    c = Chooser(strokes, 0.0, pred_k=k, **OURS)
    corners = [0.3, -1.2, 0.3]  # goalies 1 and 3 just left of the path, 2 far away
    sure = c.evaluate(0.0, still(corners), np.zeros(3))[0]
    unsure = c.evaluate(
        0.0, still(corners), np.zeros(3), sine_std=lambda i, t: np.full(len(t), 0.04)
    )[0]
    # Clearance to goalie 1: 0.3 - r - sigma_k spreads; the spread is the stroke's and k
    # standard errors of the prediction in quadrature (the goalie stands: its timing is none).
    sk = _cfg.sigma_k
    assert sure.per_goalie[0] == pytest.approx(0.3 - BALL_RADIUS - sk * 0.03)
    assert unsure.per_goalie[0] == pytest.approx(0.3 - BALL_RADIUS - sk * np.hypot(0.03, k * 0.04))


def test_a_stroke_learned_to_go_wide_is_not_played():
    strokes = [flat(0.8), flat(-0.8)]
    c = Chooser(strokes, 0.0, **OURS)
    open_right = still([-0.2, -0.2, -0.2])  # every box over y in [-0.2, 0.3]
    assert c.choose(0.0, open_right, np.zeros(3)).stroke in ("y+0.8", "y-0.8")
    # The robot saw y+0.8's balls cross the goal line at 1.02 and every goalie line 0.15 out.
    bias = np.array([[0.15] * 3, [0.0] * 3])
    c.learned(bias, np.full((2, 3), 0.01), np.array([0.22, 0.0]), np.array([0.01, 0.01]))
    shots = {s.stroke: s for s in c.evaluate(0.0, open_right, np.zeros(3))}
    assert shots["y+0.8"].clearance == pytest.approx(MOUTH - 1.02 - _cfg.sigma_k * 0.01)
    assert c.choose(0.0, open_right, np.zeros(3)).stroke == "y-0.8"
