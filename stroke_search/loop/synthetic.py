"""Observations made in a world of our own with its physics changed in known ways: a
calibration's test, whose answer is known.

Each shot is one rollout of its stroke in that world with the ball's rest position moved by up
to ``jitter`` (the shot-to-shot placement a real field has), seen by a camera: samples at
``rate_hz`` from a random phase after the decision until the rollout's path ends, each
coordinate with Gaussian noise of ``noise``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from batter.base.errors import BatterError
from batter.play.observations import Shot
from batter.strokes.table import Stroke
from batter.world.physics import PARAMETERS, WorldPhysics, with_values
from stroke_search.engine.world_paths import Prediction, WorldRollouts

MAX_RATE_HZ = 500.0
"""Fastest camera (Hz): one sample per physics step."""


@dataclass(frozen=True)
class Camera:
    """How a synthetic world is seen."""

    rate_hz: float = 50.0
    """Samples per second (Hz)."""
    noise: float = 0.01
    """Standard deviation of each coordinate's error (m)."""

    def __post_init__(self) -> None:
        if not 0.0 < self.rate_hz <= MAX_RATE_HZ:
            raise BatterError(
                f"camera rate {self.rate_hz} Hz must be over 0 and at most {MAX_RATE_HZ}"
            )
        if not 0.0 <= self.noise <= 1.0:
            raise BatterError(f"camera noise {self.noise} m must be within 0..1")


def changed_world(changes: dict[str, float], base: WorldPhysics | None = None) -> WorldPhysics:
    """``base`` (our world) with the named parameters set, each within its bounds."""
    for name, v in changes.items():
        p = PARAMETERS.get(name)
        if p is None:
            raise BatterError(f"unknown parameter {name!r}; choose from {', '.join(PARAMETERS)}")
        if not p.lo <= v <= p.hi:
            raise BatterError(
                f"{name} {v} is outside its bounds {p.lo:g}..{p.shown(p.hi, digits=6)}"
            )
    names = tuple(changes)
    return with_values(names, np.array([changes[n] for n in names]), base or WorldPhysics())


def synthetic_shots(
    world: WorldPhysics,
    strokes: list[Stroke],
    shots_per_stroke: int,
    camera: Camera,
    seed: int,
    jitter: float = 0.001,
) -> list[Shot]:
    """``shots_per_stroke`` observed shots of every stroke in ``world``."""
    if shots_per_stroke < 1:
        raise BatterError("at least one shot per stroke")
    rollouts = WorldRollouts(strokes, draws=shots_per_stroke, jitter=jitter, seed=seed + 1)
    pred = rollouts.predict([world])[0]
    rng = np.random.default_rng(seed)
    out = []
    for s in strokes:
        p = pred[s.name]
        for k, (member, t_end) in enumerate(zip(p.members, p.member_end, strict=True)):
            phase = rng.uniform(0.0, 1.0 / camera.rate_hz)
            t = np.arange(phase, t_end, 1.0 / camera.rate_hz)
            pos = member.at(t) + rng.normal(0.0, camera.noise, size=(len(t), 3))
            out.append(Shot(f"{s.name}-{k + 1}", s.name, np.round(t, 6), pos))
    return out


LAUNCH_WINDOW = 0.1
"""How long after the bat's first touch a ball's launch speed is read (s)."""


def launch_ratio(world: WorldPhysics, strokes: list[Stroke]) -> float:
    """How fast ``world`` sends the ball off the bat, as a factor of our world (1): the mean
    over ``strokes`` of the ball's fastest floor-plane speed in the ``LAUNCH_WINDOW`` after the
    bat's first touch, in ``world`` over ours (one rollout each, the ball exactly at rest). It
    depends on the strokes: a ball that leaves the paddle rolling gains less from a livelier
    bat than one struck squarely."""
    ours, theirs = WorldRollouts(strokes, draws=1, jitter=0.0).predict([WorldPhysics(), world])

    def launch(p: Prediction) -> float:
        path = p.members[0]
        v = np.linalg.norm(np.diff(path.position[:, :2], axis=0), axis=1) / np.diff(path.t)
        after = (path.t[1:] > p.contact_t) & (path.t[1:] < p.contact_t + LAUNCH_WINDOW)
        return float(v[after].max())

    return float(np.mean([launch(theirs[s.name]) / launch(ours[s.name]) for s in strokes]))
