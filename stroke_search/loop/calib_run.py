"""One calibration from observations to its verdict: split the shots, fit, predict every shot in
our world and in the fitted one, and judge the held-out ones (what ``batter-calibrate`` runs)."""

from __future__ import annotations

from dataclasses import dataclass

from batter.base.errors import BatterError
from batter.play.observations import Shot
from batter.strokes.table import Stroke
from batter.world.physics import WorldPhysics
from stroke_search.engine.world_paths import Prediction, WorldRollouts
from stroke_search.loop.calib_fit import Calibration, FitSettings, calibrate
from stroke_search.loop.calib_holdout import (
    ShotError,
    Summary,
    held_out_per_stroke,
    shot_errors,
    summarize,
)
from stroke_search.loop.calib_problem import CalibrationProblem


@dataclass(frozen=True)
class CalibrationRun:
    calibration: Calibration
    held_out: frozenset[str]
    """Names of the shots predicted, not fitted."""
    before: dict[str, Prediction]
    """Every observed stroke in our world."""
    after: dict[str, Prediction]
    """In the calibrated world."""
    errors: tuple[ShotError, ...]
    """Every shot's goal-line crossing, observed and predicted."""
    summary: Summary
    """Of the held-out shots."""
    stroke_summary: Summary
    """Of the held-out strokes, each the mean of its shots (``by_stroke``)."""


def split_holdout(shots: list[Shot], spec: str) -> frozenset[str]:
    """Names of the held-out shots: ``none``; ``auto``, the later half of the strokes by name
    (every third shot if there is one stroke); or comma-separated stroke names."""
    strokes = sorted({s.stroke for s in shots})
    if spec == "none":
        return frozenset()
    if spec == "auto":
        if len(strokes) >= 2:
            held = set(strokes[len(strokes) - len(strokes) // 2 :])
            return frozenset(s.name for s in shots if s.stroke in held)
        return frozenset(s.name for k, s in enumerate(shots) if k % 3 == 2)
    held = {n.strip() for n in spec.split(",") if n.strip()}
    unknown = held - set(strokes)
    if unknown:
        raise BatterError(
            f"--holdout: no shots of {', '.join(sorted(unknown))} in the observations"
        )
    return frozenset(s.name for s in shots if s.stroke in held)


def run_calibration(
    shots: list[Shot],
    tables: dict[str, Stroke],
    names: tuple[str, ...],
    held_out: frozenset[str],
    settings: FitSettings,
    draws: int = 4,
    jitter: float = 0.001,
) -> CalibrationRun:
    fitted = [s for s in shots if s.name not in held_out]
    if not fitted:
        raise BatterError("--holdout leaves no shots to fit")
    missing = sorted({s.stroke for s in shots} - set(tables))
    if missing:
        raise BatterError(f"the observations play strokes not given: {', '.join(missing)}")
    fit_strokes = sorted({s.stroke for s in fitted})
    rollouts = WorldRollouts([tables[n] for n in fit_strokes], draws, jitter, settings.seed)
    c = calibrate(CalibrationProblem(fitted, tables, names, rollouts), settings)
    every = WorldRollouts(
        [tables[n] for n in sorted({s.stroke for s in shots})], draws, jitter, settings.seed
    )
    before, after = every.predict([WorldPhysics(), c.world])
    errors = shot_errors(shots, set(held_out), before, after)
    summary = summarize([e for e in errors if e.held_out])
    return CalibrationRun(
        c, held_out, before, after, tuple(errors), summary, held_out_per_stroke(errors)
    )
