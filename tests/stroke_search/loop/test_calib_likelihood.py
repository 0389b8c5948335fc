"""A calibration's residuals in closed form: each sample over the camera's error and the
rollouts' scatter there, the likelihood's penalty, and the held-out errors per stroke."""

from __future__ import annotations

import math

import numpy as np
import pytest

from batter.play.observations import Shot
from stroke_search.engine.world_paths import Prediction, TimedPath
from stroke_search.loop.calib_fit import FittedParameter, held_at
from stroke_search.loop.calib_holdout import ShotError, by_stroke, summarize
from stroke_search.loop.calib_problem import CAMERA_SIGMA, CalibrationProblem, Evaluation

T = np.linspace(0.0, 1.0, 11)


def _path(offset: tuple[float, float, float]) -> TimedPath:
    base = np.stack([T, 0.5 * T, np.zeros_like(T)], axis=1)
    return TimedPath(T, base + np.asarray(offset))


def _prediction(offsets: list[tuple[float, float, float]]) -> Prediction:
    members = tuple(_path(o) for o in offsets)
    mean = TimedPath(T, np.mean([m.position for m in members], axis=0))
    nan4 = np.full(4, math.nan)
    return Prediction(mean, members, np.full(len(members), 1.0), nan4, nan4, math.nan, math.nan)


def _problem(shot: Shot) -> CalibrationProblem:
    p = object.__new__(CalibrationProblem)
    p.shots = [shot]
    p.keep = [np.ones(shot.n, dtype=bool)]
    return p


def _shot(dx: float) -> Shot:
    return Shot("s-1", "s", T.copy(), _path((dx, 0.0, 0.0)).position)


def test_rollouts_that_agree_leave_the_camera_alone():
    """Four identical rollouts: no scatter, each residual the error over 1 cm, no penalty."""
    shot = _shot(0.03)
    r, scatter = _problem(shot).residuals_of({"s": _prediction([(0.0, 0.0, 0.0)] * 4)})
    assert np.allclose(scatter, 0.0)
    x = r.reshape(-1, 3)
    assert np.allclose(x[:, 0], -0.03 / CAMERA_SIGMA) and np.allclose(x[:, 1:], 0.0)


def test_a_scattered_coordinate_weighs_less_and_pays_the_log_of_its_variance():
    """Rollouts 2 cm either side in x: that coordinate's variance is the camera's plus
    (1 + 1/4) times the rollouts' (ddof 1); y and z keep the camera's alone."""
    d = 0.02
    pred = _prediction([(d, 0, 0), (-d, 0, 0), (d, 0, 0), (-d, 0, 0)])
    shot = _shot(0.03)
    r, scatter = _problem(shot).residuals_of({"s": pred})
    var = np.var([d, -d, d, -d], ddof=1)
    extra = 1.25 * var / CAMERA_SIGMA**2
    x = scatter.reshape(-1, 3)
    assert np.allclose(x[:, 0], extra) and np.allclose(x[:, 1:], 0.0)
    assert np.allclose(r.reshape(-1, 3)[:, 0], -0.03 / (CAMERA_SIGMA * math.sqrt(1 + extra)))
    e = Evaluation(np.zeros(1), None, r, {"s": pred}, scatter)  # type: ignore[arg-type]
    assert np.allclose(e.penalty.reshape(-1, 3)[:, 0], math.log1p(extra))
    # The error in metres is still the error, whatever each sample's sigma.
    assert e.rms_m == pytest.approx(math.sqrt(0.03**2 / 3))


def test_one_rollout_has_no_scatter_to_count():
    r, scatter = _problem(_shot(0.01)).residuals_of({"s": _prediction([(0.0, 0.0, 0.0)])})
    assert np.allclose(scatter, 0.0) and np.allclose(r.reshape(-1, 3)[:, 0], -1.0)


def _err(shot: str, stroke: str, t: float, y: float) -> ShotError:
    return ShotError(shot, stroke, True, t, y, 1.0, 0.1, 1.2, 0.2, 0.01, 0.01)


def test_a_stroke_is_judged_by_the_mean_of_its_read_shots():
    """Two shots 0.1 s either side of the fitted world's time: each is 0.1 s off, the stroke
    not at all. A shot not read is left out, and a stroke with none read has no row."""
    errors = [
        _err("a-1", "a", 1.1, 0.25),
        _err("a-2", "a", 1.3, 0.15),
        _err("a-3", "a", math.nan, math.nan),
        _err("b-1", "b", math.nan, math.nan),
    ]
    rows = by_stroke(errors)
    assert [r.stroke for r in rows] == ["a"]
    assert rows[0].observed_t == pytest.approx(1.2) and rows[0].observed_y == pytest.approx(0.2)
    per_shot, per_stroke = summarize(errors), summarize(rows)
    assert per_shot.t_after == pytest.approx(0.1) and per_stroke.t_after == pytest.approx(0.0)
    assert per_stroke.y_after == pytest.approx(0.0)


def _param(value: float, nominal: float) -> FittedParameter:
    return FittedParameter(
        "stiffness", value, value, nominal, 1.0, 0, 0, 0, 0, 0, (value, value), False
    )


def test_where_an_undetermined_parameter_is_held_is_said_plainly():
    # 40000 through unit space and back is 39999.99999999997: still ours.
    assert held_at(_param(39999.99999999997, 40000.0)) == "kept at ours"
    assert held_at(_param(0.489, 0.5)).startswith("at 0.489, the allowed value nearest ours")
