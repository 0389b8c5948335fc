"""Which goalie samples reach the sine fits, and what the rest say about the chase.

A goalie chases only while the ball is within 1.5 m short of its line, and its offset then
decays at the chase speed, so for as long again at most. Samples from the moment the ball
enters the chase zone until that long after it leaves are kept out of the fits (a fit that
learned a chase would mispredict every later hole). The residuals of all samples against the
fits say how far each goalie is off its sine now: its chase offset.
"""

from __future__ import annotations

from collections import deque

import numpy as np

from batter.robot.estimator import Estimate, y_per_px
from batter.robot.predictor import SinePredictor
from batter.world.model import GOALIE_X

RESIDUALS_KEPT = 5
"""Residuals per goalie behind the chase-offset estimate (samples)."""
AFTER_ZONE = 0.1
"""Extra time kept out of the fits after the decay, for the estimator's lag (s)."""
RECALIBRATE_PX = 0.02
"""A calibration move (px) beyond which the fits' samples are re-expressed: 0.6 mm at the
last goalie line, far inside the blob noise, and a calibration that has settled moves less."""


class GoalieFeed:
    def __init__(self, chase_zone_x: float, offset_floor: float) -> None:
        self.chase_zone_x = chase_zone_x
        """While the ball is beyond this x (m) a goalie may chase."""
        self.offset_floor = offset_floor
        """A median residual above this (m) is a chase offset; below it, blob noise."""
        self._residuals: list[deque[float]] = [deque(maxlen=RESIDUALS_KEPT) for _ in range(3)]
        self._zone_start: float | None = None
        self._clean_after = 0.0
        self._bias_x = 0.0
        """The calibration (image x, px) the fits' samples are expressed under."""

    def feed(self, est: Estimate, predictor: SinePredictor) -> None:
        """Give ``predictor`` the goalie samples of ``est`` that can hold no chase offset."""
        t = est.t
        in_zone = est.ball is None and self._zone_start is not None
        if est.ball is not None and est.ball[0] > self.chase_zone_x:
            in_zone = True
        if in_zone:
            if self._zone_start is None:
                self._zone_start = t
            self._clean_after = t + (t - self._zone_start) + AFTER_ZONE
        elif self._zone_start is not None:
            self._zone_start = None
        clean = self._zone_start is None and t >= self._clean_after
        moved = est.bias[0] - self._bias_x
        if abs(moved) > RECALIBRATE_PX:
            for i in range(3):
                predictor.shift(f"goalie{i + 1}", y_per_px(GOALIE_X[i]) * moved)
            self._bias_x = est.bias[0]
        for i in range(3):
            y = est.goalie_y[i]
            if not np.isfinite(y):
                continue
            name = f"goalie{i + 1}"
            y += y_per_px(GOALIE_X[i]) * (self._bias_x - est.bias[0])
            fit = predictor.fits.get(name)
            if fit is not None:
                self._residuals[i].append(y - float(fit(t)))
            if clean:
                predictor.add_point(t, {name: y})

    def offsets(self) -> np.ndarray:
        """Each goalie's chase offset now (m): the median of its last residuals, if clearly one."""
        out = np.zeros(3)
        for i in range(3):
            r = self._residuals[i]
            if len(r) >= 3:
                m = float(np.median(r))
                out[i] = m if abs(m) > self.offset_floor else 0.0
        return out
