"""A calibration's least-squares problem: residuals of observed ball positions against the
positions a candidate world's rollouts predict at the same times.

Parameters are fitted in a unit space: each maps its bounds onto 0..1, linearly or, for a
factor (``Parameter.log``), logarithmically. The residuals are, for every sample of every
fitted shot up to the first one past the goal line, the predicted minus the observed position,
x, y and z each, over that sample's sigma (the prediction is the mean path of the world's
rollouts, ``world_paths``); and one prior residual per parameter, its distance from our
nominal value over ``PRIOR_WIDTH``. The prior is weak (a parameter is free to cross its whole
range for a few centimetres of path), but it keeps a parameter that no observation moves at
the value we have, instead of anywhere.

A sample's sigma is the camera's error (``CAMERA_SIGMA``, 1 cm) and the world's own scatter
there: an observed shot is one ball, the prediction the mean of a few, and after a bounce a
millimetre of where the ball sat moves it by centimetres. Over the camera's sigma alone, the
cost was that scatter's: in a slow world (bat restitution 0.15, servo 0.2; shot seed 11), the
true world cost more than the fit's wrong ones under two of three sets of draws, and a world
fitted to one set lost to the truth under the next (3.7 -> 8.0 against 4.4). Over the sigma
with the scatter, the truth cost least under five of six sets of 4 or 16 draws. The log of
each variance over the camera's is added (``Evaluation.penalty``): with it the sum is the
Gaussian likelihood's, so a world cannot buy a lower cost with a wider scatter.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from batter.base.errors import BatterError
from batter.play.observations import Shot
from batter.strokes.table import Stroke
from batter.world.model import GOAL_LINE_X
from batter.world.physics import PARAMETERS, WorldPhysics, with_values
from stroke_search.engine.world_paths import Prediction, WorldRollouts

CAMERA_SIGMA = 0.01
"""Scale of the position residuals (m): the error of one camera sample."""
PRIOR_WIDTH = 0.5
"""Width of the prior on each parameter, in unit space (half its range)."""
ROBUST_CAP = 100.0
"""Largest squared residual one sample adds to the global search's cost: a ball 10 cm off is
as wrong as one 10 m off, so one stroke in another mode does not swamp the rest."""


def to_unit(name: str, value: float) -> float:
    p = PARAMETERS[name]
    if p.log:
        return (math.log(value) - math.log(p.lo)) / (math.log(p.hi) - math.log(p.lo))
    return (value - p.lo) / (p.hi - p.lo)


def from_unit(name: str, u: float) -> float:
    p = PARAMETERS[name]
    u = min(max(float(u), 0.0), 1.0)
    if p.log:
        v = math.exp(math.log(p.lo) + u * (math.log(p.hi) - math.log(p.lo)))
    else:
        v = p.lo + u * (p.hi - p.lo)
    # exp(log) rounds: at u = 1 it lands an ulp past hi, outside what a physics file may hold.
    return float(min(max(v, p.lo), p.hi))


def unit_scale(name: str, value: float) -> float:
    """d value / d u at ``value``: turns a unit-space sigma into the parameter's unit."""
    p = PARAMETERS[name]
    if p.log:
        return value * (math.log(p.hi) - math.log(p.lo))
    return p.hi - p.lo


def usable(shot: Shot) -> np.ndarray:
    """Which samples a fit uses: up to and including the first one past the goal line (after
    it the ball is in the goal or off the field, neither of which a rollout follows)."""
    past = np.flatnonzero(shot.position[:, 0] > GOAL_LINE_X)
    keep = np.ones(shot.n, dtype=bool)
    if past.size:
        keep[past[0] + 1 :] = False
    return keep


@dataclass(frozen=True)
class Evaluation:
    """One candidate world, evaluated."""

    u: np.ndarray
    """Its parameters in unit space."""
    world: WorldPhysics
    residuals: np.ndarray
    """Position errors over each sample's sigma (1), samples x (x, y, z) of every fitted shot
    in order."""
    predictions: dict[str, Prediction]
    scatter: np.ndarray | None = None
    """Each residual's variance beyond the camera's, over the camera's (1, at least 0): its
    sigma is the camera's times sqrt(1 + scatter). None: all 0."""

    @property
    def penalty(self) -> np.ndarray:
        """The log of each residual's variance over the camera's, what a wider sigma costs (1):
        with it the sum of squares is the Gaussian likelihood's (up to a constant)."""
        return np.zeros_like(self.residuals) if self.scatter is None else np.log1p(self.scatter)

    @property
    def rms_m(self) -> float:
        """RMS position error of the fitted samples, per coordinate (m)."""
        d = self.residuals if self.scatter is None else self.residuals * np.sqrt(1.0 + self.scatter)
        return float(np.sqrt(np.mean(d**2)) * CAMERA_SIGMA)


class CalibrationProblem:
    """Residuals of ``shots`` in candidate worlds whose parameters ``names`` vary from
    ``base``."""

    def __init__(
        self,
        shots: list[Shot],
        strokes: dict[str, Stroke],
        names: tuple[str, ...],
        rollouts: WorldRollouts,
        base: WorldPhysics | None = None,
    ) -> None:
        if not shots:
            raise BatterError("no shots to fit")
        for n in names:
            if n not in PARAMETERS:
                raise BatterError(f"unknown parameter {n!r}; choose from {', '.join(PARAMETERS)}")
        missing = sorted({s.stroke for s in shots} - set(strokes))
        if missing:
            raise BatterError(f"the observations play strokes not given: {', '.join(missing)}")
        self.shots = shots
        self.names = names
        self.base = base or WorldPhysics()
        self.rollouts = rollouts
        self.keep = [usable(s) for s in shots]
        if sum(int(k.sum()) for k in self.keep) < 2 * len(names):
            raise BatterError("too few samples to fit that many parameters")
        self.u0 = np.array([to_unit(n, PARAMETERS[n].get(self.base)) for n in names])
        """Our nominal values, in unit space (the prior's centre and the search's start)."""
        self.shot_of_residual = np.concatenate(
            [np.full(3 * int(k.sum()), i) for i, k in enumerate(self.keep)]
        )
        """Which shot each data residual belongs to."""
        self.evaluations = 0

    def restricted(self, names: tuple[str, ...], base: WorldPhysics) -> CalibrationProblem:
        """The same shots and rollouts with only ``names`` free, the rest as in ``base``."""
        sub = object.__new__(type(self))
        sub.__dict__.update(self.__dict__)
        sub.names = names
        sub.base = base
        sub.u0 = np.array([self.u0[self.names.index(n)] for n in names])
        return sub

    def world(self, u: np.ndarray) -> WorldPhysics:
        values = np.array([from_unit(n, x) for n, x in zip(self.names, u, strict=True)])
        return with_values(self.names, values, self.base)

    def residuals_of(self, predictions: dict[str, Prediction]) -> tuple[np.ndarray, np.ndarray]:
        """Position errors of the fitted shots' samples over their sigmas, and each sample's
        variance beyond the camera's over the camera's (``Evaluation.scatter``). A sample's
        variance is the camera's and (1 + 1/n) times the n rollouts' variance there: the
        observed ball's own scatter about the world's mean, and the mean's about the true
        one."""
        parts, scatters = [], []
        for s, k in zip(self.shots, self.keep, strict=True):
            p = predictions[s.stroke]
            t = s.t[k]
            predicted = p.path.at(t)
            n = len(p.members)
            var = (
                np.var(np.stack([m.at(t) for m in p.members]), axis=0, ddof=1)
                if n > 1
                else np.zeros_like(predicted)
            )
            extra = (1.0 + 1.0 / n) * var / CAMERA_SIGMA**2
            parts.append(
                ((predicted - s.position[k]) / (CAMERA_SIGMA * np.sqrt(1.0 + extra))).ravel()
            )
            scatters.append(extra.ravel())
        return np.concatenate(parts), np.concatenate(scatters)

    def prior(self, u: np.ndarray) -> np.ndarray:
        return (np.asarray(u) - self.u0) / PRIOR_WIDTH

    def evaluate(self, us: list[np.ndarray]) -> list[Evaluation]:
        """Every candidate, batched through the rollouts."""
        worlds = [self.world(u) for u in us]
        preds = self.rollouts.predict(worlds)
        self.evaluations += len(us)
        out = []
        for u, w, p in zip(us, worlds, preds, strict=True):
            r, scatter = self.residuals_of(p)
            out.append(Evaluation(np.array(u, dtype=float), w, r, p, scatter))
        return out

    def robust_cost(self, e: Evaluation) -> float:
        """The global search's cost: the mean capped squared residual with its sigma's
        penalty, and the prior."""
        r = e.residuals
        data = np.minimum(r**2, ROBUST_CAP) + e.penalty
        return float(np.mean(data) + np.sum(self.prior(e.u) ** 2) / len(r))

    def stacked(self, e: Evaluation) -> np.ndarray:
        """Data residuals, the square roots of their sigmas' penalties, and the prior:
        what least squares minimises (its sum of squares is the likelihood's)."""
        return np.concatenate([e.residuals, np.sqrt(e.penalty), self.prior(e.u)])

    def jacobian(self, e: Evaluation, step: float) -> tuple[np.ndarray, list[Evaluation]]:
        """Forward differences of the stacked residuals at ``e``, all columns in one batch;
        a column whose step would leave 0..1 steps the other way."""
        us = []
        for i in range(len(self.names)):
            u = e.u.copy()
            u[i] += step if u[i] + step <= 1.0 else -step
            us.append(u)
        cols = self.evaluate(us)
        f0 = self.stacked(e)
        jac = np.stack(
            [(self.stacked(c) - f0) / (c.u[i] - e.u[i]) for i, c in enumerate(cols)], axis=1
        )
        return jac, cols
