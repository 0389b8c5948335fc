"""Ball paths of strokes in candidate worlds, with their times: what a calibration compares
with observed paths.

A rollout keeps its ball every ``PATH_EVERY`` physics steps from the first step of its swing
(``RolloutResult.paths``); sample j is at physics step ``swing_start * n_substeps + 1 +
PATH_EVERY * j``, so at that many steps times the timestep from the decision. Before its first
sample the ball rests where that sample has it; after its last (the ball passed the goal line
or stopped) it goes on at its last velocity.

A world's prediction of a stroke is the mean of ``draws`` rollouts: the first with the ball
exactly at its start, the others with its rest position moved by up to ``jitter`` in x and y
(the same draws in every world compared). Our world is chaotic at that scale for some
strokes: a sliding ball's bounce on the floor returns a share of its vertical speed that
depends on where within a 2 ms step the contact began, so 1 mm of placement can move a path
by centimetres and its timing by 0.1 s. One rollout is a sample of that; their mean is what a
world predicts, and a calibration fits it.
"""

from __future__ import annotations

from collections import OrderedDict
from dataclasses import dataclass

import numpy as np

from batter.base.errors import BatterError
from batter.strokes.table import Stroke
from batter.world.contacts import ContactParams
from batter.world.model import PHYSICS_DT, n_substeps
from batter.world.physics import WorldPhysics
from stroke_search.engine.ball_referee import PATH_EVERY
from stroke_search.engine.measure import programs
from stroke_search.engine.noise import Perturbation
from stroke_search.engine.outcomes import RolloutResult
from stroke_search.engine.rollout import RolloutEngine

GRAVITY = np.array([0.0, 0.0, -9.81])
ENGINES_KEPT = 24
"""Engines kept per rest pose and contact setup (each some 100 kB and its models)."""
ENGINE_ROLLOUTS = 2048
"""Perturbations one engine is given before it is built afresh: it keeps a model set for each
(a few tens of kB), and a calibration asks for thousands."""


@dataclass(frozen=True)
class TimedPath:
    """A ball path with its times."""

    t: np.ndarray
    """(k,) time from the decision (s), increasing."""
    position: np.ndarray
    """(k, 3) ball centre (m)."""

    def at(self, tq: np.ndarray) -> np.ndarray:
        """(n, 3) positions at times ``tq`` (s): linear between samples, the first sample
        before the path, the last velocity after it."""
        tq = np.asarray(tq, dtype=float)
        pos = np.stack([np.interp(tq, self.t, self.position[:, i]) for i in range(3)], axis=1)
        late = tq > self.t[-1]
        if late.any() and len(self.t) > 1:
            v = (self.position[-1] - self.position[-2]) / (self.t[-1] - self.t[-2])
            pos[late] = self.position[-1] + (tq[late] - self.t[-1])[:, None] * v
        return pos


def path_times(n: int, swing_start: int, substeps: int, dt: float) -> np.ndarray:
    """Times of a rollout's ``n`` path samples (s from the decision)."""
    return (swing_start * substeps + 1 + PATH_EVERY * np.arange(n)) * dt


@dataclass(frozen=True)
class Prediction:
    """What one world predicts for one stroke: the mean of its rollouts."""

    path: TimedPath
    """The mean path of the rollouts."""
    members: tuple[TimedPath, ...]
    """Each rollout's path, on the mean path's times."""
    member_end: np.ndarray
    """(draws,) time of each rollout's own last sample (s): where its ball ended."""
    cross_t: np.ndarray
    """(4,) mean time at each of LINES_X over the rollouts that reached it (s); NaN if none."""
    cross_y: np.ndarray
    """(4,) mean y there (m); NaN if none."""
    speed: float
    """Mean ball speed at the first goalie line (m/s); NaN if none reached it."""
    contact_t: float
    """Mean time of the first bat contact (s); NaN if none touched the ball."""

    @property
    def spread(self) -> float:
        """RMS distance of the rollouts' paths from their mean, over the path (m)."""
        d = np.stack([m.position for m in self.members]) - self.path.position
        return float(np.sqrt(np.mean(np.sum(d**2, axis=-1))))


def _nanmean(a: np.ndarray) -> np.ndarray | float:
    ok = np.isfinite(a)
    if a.ndim == 1:
        return float(a[ok].mean()) if ok.any() else float("nan")
    out = np.full(a.shape[1], np.nan)
    for i in range(a.shape[1]):
        if ok[:, i].any():
            out[i] = a[ok[:, i], i].mean()
    return out


def prediction(
    r: RolloutResult, rows: slice, swing_start: int, substeps: int, dt: float
) -> Prediction:
    """The mean of rollouts ``rows`` of one stroke's result."""
    paths = r.paths[rows]
    if any(len(p) < 2 for p in paths):
        raise BatterError("a rollout kept fewer than two ball positions")
    longest = max(len(p) for p in paths)
    t = path_times(longest, swing_start, substeps, dt)
    members = tuple(
        TimedPath(t, TimedPath(path_times(len(p), swing_start, substeps, dt), p).at(t))
        for p in paths
    )
    mean = TimedPath(t, np.mean([m.position for m in members], axis=0))
    return Prediction(
        mean,
        members,
        np.array([t[len(p) - 1] for p in paths]),
        np.asarray(_nanmean(r.cross_t[rows])),
        np.asarray(_nanmean(r.cross_y[rows])),
        float(_nanmean(r.speed[rows])),
        float(_nanmean(r.contact_t[rows])),
    )


def _engine_contacts(c: ContactParams) -> ContactParams:
    """What of a world's contacts its engine is built with: what sets where the ball rests
    before the swing (stiffness, margins, the friction rows' time constant). Restitution,
    friction and rolling resistance act from the swing on, through each rollout's own model;
    the ball at rest and the arm's approach, which never touches it, do not feel them."""
    return ContactParams(
        stiffness=c.stiffness,
        ball_margin=c.ball_margin,
        robot_margin=c.robot_margin,
        friction_timeconst=c.friction_timeconst,
    )


@dataclass
class _Slot:
    engine: RolloutEngine
    used: int = 0
    """Perturbations it was given."""


class WorldRollouts:
    """Predictions of a set of strokes in many candidate worlds, batched: the worlds that share
    an engine (the same contact stiffness and margins) are rolled out in one call."""

    def __init__(
        self,
        strokes: list[Stroke],
        draws: int = 4,
        jitter: float = 0.001,
        seed: int = 0,
        physics_dt: float = PHYSICS_DT,
        threads: int | None = None,
    ) -> None:
        if not strokes:
            raise BatterError("no strokes to roll out")
        if draws < 1:
            raise BatterError(f"draws {draws} must be at least 1")
        self.strokes = list(strokes)
        self.physics_dt = physics_dt
        self.substeps = n_substeps(physics_dt)
        self.threads = threads
        rng = np.random.default_rng(seed)
        offsets = rng.uniform(-1.0, 1.0, size=(draws, 2)) * jitter
        offsets[0] = 0.0  # the first rollout is the nominal one
        self.offsets = offsets
        """(draws, 2) ball rest offsets of the rollouts of every prediction (m)."""
        self._rests: dict[tuple[float, ...], list[int]] = {}
        for i, s in enumerate(self.strokes):
            self._rests.setdefault(tuple(np.round(s.pose("postrecovery"), 9)), []).append(i)
        self._programs = programs(self.strokes)
        self._engines: OrderedDict[tuple[object, ...], _Slot] = OrderedDict()
        self.rollouts = 0
        """Rollouts run so far."""

    def _engine(self, rest: tuple[float, ...], contacts: ContactParams, n: int) -> RolloutEngine:
        """The engine for ``rest`` and ``contacts``, about to be given ``n`` perturbations."""
        key = (rest, contacts)
        slot = self._engines.get(key)
        if slot is None or slot.used + n > ENGINE_ROLLOUTS:
            engine = RolloutEngine(
                contacts=contacts,
                physics_dt=self.physics_dt,
                threads=self.threads,
                rest=np.array(rest),
            )
            slot = self._engines[key] = _Slot(engine)
            while len(self._engines) > ENGINES_KEPT:
                self._engines.popitem(last=False)
        self._engines.move_to_end(key)
        slot.used += n
        return slot.engine

    def perturbations(self, world: WorldPhysics) -> list[Perturbation]:
        gains = np.full(6, world.servo_gain)
        return [
            Perturbation(o.copy(), np.zeros(6), gains, np.ones(6), world.contacts, GRAVITY)
            for o in self.offsets
        ]

    def predict(self, worlds: list[WorldPhysics]) -> list[dict[str, Prediction]]:
        """Per world, each stroke's prediction by name."""
        out: list[dict[str, Prediction]] = [{} for _ in worlds]
        k = len(self.offsets)
        groups: dict[ContactParams, list[int]] = {}
        for w, world in enumerate(worlds):
            groups.setdefault(_engine_contacts(world.contacts), []).append(w)
        for rest, idx in self._rests.items():
            progs = [self._programs[i] for i in idx]
            swing = [self.strokes[i].swing_start for i in idx]
            for contacts, members in groups.items():
                perts = [p for w in members for p in self.perturbations(worlds[w])]
                engine = self._engine(rest, contacts, len(perts))
                results = engine.run(progs, perts, swing)
                self.rollouts += len(perts) * len(progs)
                dt = engine.model.opt.timestep
                for j, w in enumerate(members):
                    for i, r in zip(idx, results, strict=True):
                        out[w][self.strokes[i].name] = prediction(
                            r,
                            slice(j * k, (j + 1) * k),
                            self.strokes[i].swing_start,
                            self.substeps,
                            dt,
                        )
        return out
