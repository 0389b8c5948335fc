"""Predictors, fed by the real blob detector."""

import math

import numpy as np
import pytest

from batter.robot.estimator import StateEstimator
from batter.robot.predictor import LinearPredictor, SinePredictor
from batter.world.camera import GOALIE_COLOURS, detect
from batter.world.goalies import GoalieMotion
from batter.world.levels import LEVEL_NAMES, get_level
from batter.world.model import GOALIE_X, GOALIE_Z

EXT = np.array([[0.5, 0.4]] * 3)


def observe(level_name, seed, seconds):
    level = get_level(level_name)
    rng = np.random.default_rng(seed)
    g = GoalieMotion(level, rng)
    est = StateEstimator()
    pred = SinePredictor()
    for k in range(int(seconds / 0.02)):
        t = k * 0.02
        org = np.column_stack([GOALIE_X, g.corner_y(t), [GOALIE_Z] * 3])
        e = est.update(t, detect(org, EXT, GOALIE_COLOURS, rng))
        pred.add_point(t, {f"g{i}": e.goalie_y[i] for i in range(3)})
        for i in range(3):
            pred.predict(t + 1.0, f"g{i}")  # as the robot does every step
    return level, g, pred, t


@pytest.mark.parametrize("name", LEVEL_NAMES)
def test_sine_fit_recovers_amplitude_period_phase(name):
    level, g, pred, t = observe(name, 11, 12.0)
    for i in range(3):
        f = pred.fit(f"g{i}")
        assert f is not None
        assert f.a == pytest.approx(level.amplitude, rel=0.02)
        assert f.period == pytest.approx(level.periods[i], rel=0.01)
        # Phase: compare the fitted and true curves over the next two seconds.
        future = t + np.linspace(0, 2.0, 50)
        truth = np.array([g.sine_y(s)[i] for s in future])
        assert np.max(np.abs(f(future) - truth)) < 0.02
        assert f.rms < 0.02  # about the blob noise at these depths
        assert math.isfinite(f.c)


def test_prediction_error_at_chooser_horizons():
    _, g, pred, t = observe("hard", 5, 10.0)
    for horizon in (1.5, 2.0, 2.5):
        err = [abs(pred.predict(t + horizon, f"g{i}") - g.sine_y(t + horizon)[i]) for i in range(3)]
        assert max(err) < 0.03


def test_failed_fit_keeps_the_cache():
    pred = SinePredictor(min_span=0.5, refit_every=0.0)
    for k in range(100):
        t = k * 0.02
        pred.add_point(t, {"a": math.sin(2 * t)})
    good = pred.fit("a")
    assert good is not None
    for k in range(100, 110):
        pred.add_point(k * 0.02, {"a": math.nan})  # NaNs are skipped
    pred._fit = lambda *args: None  # every later fit fails
    pred.add_point(2.3, {"a": math.sin(4.6)})
    assert pred.fit("a") is good
    assert pred.failures >= 1
    assert pred.predict(2.5, "a") == pytest.approx(math.sin(5.0), abs=1e-3)


def test_linear_predictor():
    lin = LinearPredictor()
    assert math.isnan(lin.predict(1.0, "x"))
    for k in range(10):
        lin.add_point(k * 0.1, {"x": 2.0 * k * 0.1 + 1.0})
    assert lin.predict(2.0, "x") == pytest.approx(5.0)


def test_span_of_history():
    lin = LinearPredictor(window=5)
    assert lin.span("x") == 0.0
    for k in range(8):
        lin.add_point(k * 0.5, {"x": float(k)})
    assert lin.span("x") == pytest.approx(2.0)  # the window keeps the last five samples
