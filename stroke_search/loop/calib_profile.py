"""Profile intervals: how far each fitted parameter can move before the observations object.

A parameter is stepped away from the fit, ``PROFILE_STEP`` of its range at a time, each side in
turn; at every step the others are fitted again (scipy's least squares, a short polish from the
previous step's values) and the robust cost (``CalibrationProblem.robust_cost``, the search's)
is compared with the fit's. A side ends where that rise has reached a shot's worth of the fit's
cost (``fit / shots``: the shots, not the samples, are the independent data, see
``calib_fit.NEAR_SHOTS``) at two steps in a row, the boundary put where the rise's root crosses
one between the first of them and the step before; one step over and the next under is the
cost's roughness, not a wall. A side that never rises so far within ``PROFILE_SPAN`` runs to
the parameter's bound.

This is the profile likelihood's interval. The probes (``calib_fit.probe_sigma``) move one
parameter with the others held at the fit, which measures how well a parameter is known *if
the others are right*: where two parameters trade against each other (a livelier floor and a
rougher one put a ball in the same place at the same time), each looked pinned and the fit was
confidently wrong. With the others free to follow, the profile sees the whole valley. It is
also honest about asymmetry: a floor restitution the data bound from above at 0.49 and not
from below until 0.29 is reported so, not as a symmetric sigma about one end of the valley.
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from typing import TYPE_CHECKING

import numpy as np

from stroke_search.loop.calib_problem import Evaluation

if TYPE_CHECKING:
    from stroke_search.loop.calib_fit import FitSettings
    from stroke_search.loop.calib_problem import CalibrationProblem

PROFILE_STEP = 0.05
"""A profile's step, in unit space (a twentieth of a parameter's range): fine enough that the
boundary is placed within a step of where the rise crosses, coarse enough that a step is
longer than the roughness a bounce's phase gives the cost (see ``calib_fit``)."""
PROFILE_POLISH = 4
"""Residual evaluations of the polish at each step: from the previous step's values the others
have little way to go."""
PROFILE_SPAN = 0.45
"""How far, in unit space, a side is walked before it is called open (runs to the bound): past
that the interval is already three times as wide as a determined one may be."""


@dataclass(frozen=True)
class Profile:
    """One parameter's profile interval, in unit space."""

    at: float
    """The fit's value (unit space, 0..1)."""
    lo: float
    """Lower boundary (unit space): the bound itself if the data never objected."""
    hi: float
    """Upper boundary (unit space)."""
    steps: tuple[tuple[float, float], ...]
    """Every step walked, in order of value: (unit value, rise in shots' worth)."""

    @property
    def sigma(self) -> float:
        """The farther boundary's distance from the fit (unit space), given as one sigma: a value
        inside the interval is within one sigma of the fit whichever side it is on."""
        return max(self.at - self.lo, self.hi - self.at)


def _side(
    problem: CalibrationProblem,
    at: Evaluation,
    i: int,
    sign: float,
    s: FitSettings,
    unit: float,
    seen: list[tuple[float, float]],
) -> float:
    """Walk parameter ``i`` from ``at`` in direction ``sign``: the side's boundary (unit
    space)."""
    # Imported here: calib_fit builds its sigmas on this module.
    from stroke_search.loop.calib_fit import polish

    name = problem.names[i]
    others = tuple(n for n in problem.names if n != name)
    keep = np.array([n != name for n in problem.names])
    c0 = problem.robust_cost(at)
    quick = replace(s, polish_evaluations=PROFILE_POLISH)
    bound = 1.0 if sign > 0 else 0.0
    u = at.u.copy()
    prev_x, prev_r = float(at.u[i]), 0.0
    first_over: float | None = None
    k = 0
    while True:
        k += 1
        x = float(at.u[i] + sign * PROFILE_STEP * k)
        if not 0.0 <= x <= 1.0 or PROFILE_STEP * k > PROFILE_SPAN + 1e-9:
            return bound if first_over is None else first_over
        u[i] = x
        if others:
            sub = problem.restricted(others, problem.world(u))
            end = polish(sub, sub.evaluate([u[keep]])[0], quick)
            u[keep] = end.u
        else:
            end = problem.evaluate([u.copy()])[0]
        r = (problem.robust_cost(replace(end, u=u.copy())) - c0) / unit
        seen.append((x, r))
        if r >= 1.0 and first_over is None:
            # Near a minimum the rise grows as the square of the distance: its root is
            # interpolated linearly between the last step under a shot's worth and this one.
            a, b = np.sqrt(max(prev_r, 0.0)), np.sqrt(r)
            first_over = prev_x + float((1.0 - a) / (b - a)) * (x - prev_x)
        elif r >= 1.0 and first_over is not None:
            return first_over
        elif first_over is not None:
            # One step over and the next under: a spike of the rough cost, not a wall.
            first_over = None
        prev_x, prev_r = x, r


def profiles(problem: CalibrationProblem, at: Evaluation, s: FitSettings) -> tuple[Profile, ...]:
    """Every fitted parameter's profile interval about ``at`` (see the module's documentation)."""
    unit = problem.robust_cost(at) / len(problem.shots)
    out = []
    for i in range(len(problem.names)):
        seen: list[tuple[float, float]] = [(float(at.u[i]), 0.0)]
        lo = _side(problem, at, i, -1.0, s, unit, seen)
        hi = _side(problem, at, i, 1.0, s, unit, seen)
        out.append(Profile(float(at.u[i]), lo, hi, tuple(sorted(seen))))
    return tuple(out)
