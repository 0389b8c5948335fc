"""How well a world predicts shots: the goal-line y and time of each observed shot against what
the world's rollouts of its stroke say, before (our world) and after calibration.

An observed shot's goal-line crossing is read off its samples near the line: a straight line
fitted to x(t) and y(t) over the samples from ``APPROACH`` short of x = 3.25 to ``REACH`` past
it (a ball there rolls straight at nearly constant speed), solved for x = 3.25. The camera loses
a ball that scores in the goal, and one at 10 Hz sees a ball of 5 m/s last up to half a metre
short of the line, so a shot's last sample may be short of it by up to one sample step at the
fitted speed (and ``REACH`` at most): a shot seen to stop further short, one blocked at the
last goalie's line, has no observed crossing, nor has one with fewer than two such samples.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from batter.play.observations import Shot
from batter.world.model import GOAL_LINE_X
from stroke_search.engine.world_paths import Prediction
from stroke_search.loop.calib_problem import usable

REACH = 0.6
"""How far short of the goal line (m) a shot's last sample may be at most (one 10 Hz step of a
fast ball), and how far past it samples still count."""
APPROACH = 2 * REACH
"""Samples from this far short of the goal line (m) make its observed crossing: two such
steps, so that a ball seen last a step short still has two samples."""
SEEN_NOISE = 0.02
"""A camera's error on a sample's x (m), allowed on the step from the last sample."""


def observed_crossing(shot: Shot, x_line: float = GOAL_LINE_X) -> tuple[float, float]:
    """(time (s), y (m)) at which ``shot`` crosses x = ``x_line``; NaN if it cannot be read."""
    x = shot.position[:, 0]
    near = (x >= x_line - APPROACH) & (x <= x_line + REACH)
    # Only the approach: samples after the ball came back (a rebound) do not count.
    first_far = np.flatnonzero(x > x_line + REACH)
    if first_far.size:
        near[first_far[0] :] = False
    if near.sum() < 2 or x[near].max() < x_line - REACH:
        return math.nan, math.nan
    t, xs, ys = shot.t[near], x[near], shot.position[near, 1]
    bx, ax = np.polyfit(t, xs, 1)
    if bx <= 0.05:
        return math.nan, math.nan
    step = float(np.median(np.diff(shot.t))) if len(shot.t) > 1 else 0.0
    if xs.max() + bx * step < x_line - SEEN_NOISE:
        return math.nan, math.nan  # seen to stop short of the line: it never crossed
    tc = (x_line - ax) / bx
    by, ay = np.polyfit(t, ys, 1)
    return float(tc), float(ay + by * tc)


@dataclass(frozen=True)
class ShotError:
    """One shot's goal-line crossing, observed and predicted by two worlds."""

    shot: str
    stroke: str
    held_out: bool
    observed_t: float
    """Observed time of the goal-line crossing from the decision (s); NaN if unread."""
    observed_y: float
    """Observed y there (m)."""
    before_t: float
    """Predicted by our world (s); NaN if its balls never got there."""
    before_y: float
    after_t: float
    """Predicted by the calibrated world (s)."""
    after_y: float
    rms_before: float
    """RMS position error of the shot's samples in our world (m, per coordinate)."""
    rms_after: float
    """In the calibrated world (m)."""

    @property
    def dy_before(self) -> float:
        return self.before_y - self.observed_y

    @property
    def dy_after(self) -> float:
        return self.after_y - self.observed_y

    @property
    def dt_before(self) -> float:
        return self.before_t - self.observed_t

    @property
    def dt_after(self) -> float:
        return self.after_t - self.observed_t


def _rms(shot: Shot, keep: np.ndarray, p: Prediction) -> float:
    d = p.path.at(shot.t[keep]) - shot.position[keep]
    return float(np.sqrt(np.mean(d**2))) if keep.any() else math.nan


def shot_errors(
    shots: list[Shot],
    held_out: set[str],
    before: dict[str, Prediction],
    after: dict[str, Prediction],
) -> list[ShotError]:
    out = []
    for s in shots:
        t, y = observed_crossing(s)
        b, a = before[s.stroke], after[s.stroke]
        keep = usable(s)
        out.append(
            ShotError(
                s.name,
                s.stroke,
                s.name in held_out,
                t,
                y,
                float(b.cross_t[-1]),
                float(b.cross_y[-1]),
                float(a.cross_t[-1]),
                float(a.cross_y[-1]),
                _rms(s, keep, b),
                _rms(s, keep, a),
            )
        )
    return out


@dataclass(frozen=True)
class Summary:
    """Worst and mean absolute goal-line errors of a set of shots (NaN where none were read)."""

    shots: int
    read: int
    """Shots whose crossing was read and predicted by both worlds."""
    y_before: float
    """Mean |predicted - observed| goal-line y in our world (m)."""
    y_after: float
    t_before: float
    """Mean |predicted - observed| time at x = 3.25 in our world (s)."""
    t_after: float
    y_worst_after: float
    t_worst_after: float

    @property
    def generalizes(self) -> bool | None:
        """Whether the fitted world predicts the held-out shots no worse than ours, within
        ``Y_SLACK`` and ``T_SLACK``; None without held-out shots read. A fit that does not
        generalize found values that explain its own shots only: its values and sigmas are
        not to be trusted, however small the sigmas."""
        if not self.read:
            return None
        return bool(
            self.y_after <= self.y_before + Y_SLACK and self.t_after <= self.t_before + T_SLACK
        )


Y_SLACK = 0.01
"""How much worse than ours a fitted world's held-out goal-line y may be and still count as
no worse (m): a centimetre, the camera's error on a sample."""
T_SLACK = 0.02
"""The same for the time at x = 3.25 (s): one control step."""


def _read(e: ShotError) -> bool:
    return all(
        math.isfinite(v)
        for v in (e.observed_t, e.observed_y, e.before_t, e.after_t, e.before_y, e.after_y)
    )


def by_stroke(errors: list[ShotError]) -> list[ShotError]:
    """One row per stroke: the mean of its read shots' observed crossings against what each
    world predicts for the stroke (a world predicts one crossing per stroke, the mean of its
    rollouts). A single shot scatters about its stroke's mean by as much as a bounce's phase
    moves it (in the slow world 0.05 s at the goal line, with 1 mm of ball placement); the
    mean of a stroke's shots is what a table records and the chooser aims with. A row's
    ``held_out`` and predictions are its first shot's: pass the held-out shots or the fitted
    ones, not both. A stroke none of whose shots was read has no row."""
    groups: dict[str, list[ShotError]] = {}
    for e in errors:
        if _read(e):
            groups.setdefault(e.stroke, []).append(e)
    out = []
    for stroke, g in groups.items():
        first = g[0]

        def mean(attr: str, g: list[ShotError] = g) -> float:
            return float(np.mean([getattr(e, attr) for e in g]))

        out.append(
            ShotError(
                f"{stroke} ({len(g)} shots)",
                stroke,
                first.held_out,
                mean("observed_t"),
                mean("observed_y"),
                first.before_t,
                first.before_y,
                first.after_t,
                first.after_y,
                mean("rms_before"),
                mean("rms_after"),
            )
        )
    return out


def held_out_per_stroke(errors: list[ShotError]) -> Summary:
    """The summary of the held-out strokes among ``errors``, each its shots averaged."""
    return summarize(by_stroke([e for e in errors if e.held_out]))


def summarize(errors: list[ShotError]) -> Summary:
    ok = [e for e in errors if _read(e)]

    def mean(vals: list[float]) -> float:
        return float(np.mean(np.abs(vals))) if vals else math.nan

    def worst(vals: list[float]) -> float:
        return float(np.max(np.abs(vals))) if vals else math.nan

    return Summary(
        len(errors),
        len(ok),
        mean([e.dy_before for e in ok]),
        mean([e.dy_after for e in ok]),
        mean([e.dt_before for e in ok]),
        mean([e.dt_after for e in ok]),
        worst([e.dy_after for e in ok]),
        worst([e.dt_after for e in ok]),
    )
