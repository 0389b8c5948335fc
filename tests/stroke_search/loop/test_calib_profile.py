"""Profile intervals on problems whose cost is known in closed form: the logic of the walk (the
others fitted again at every step, a side closed only by a wall, not a spike), not the physics.

The fake problem's residuals are functions of two restitutions, ``bat`` and ``floor``. Nine
"shots" see their sum (a ball that a livelier bat or a livelier floor sends alike) to 1 cm;
a tenth, weak one sees their difference.
"""

from __future__ import annotations

import numpy as np
import pytest

from batter.world.physics import PARAMETERS, WorldPhysics
from stroke_search.loop.calib_fit import FitSettings, polish, probe_sigma
from stroke_search.loop.calib_problem import CalibrationProblem, Evaluation, to_unit
from stroke_search.loop.calib_profile import PROFILE_STEP, profiles

WEAK = 5.0
"""The tenth shot's residual per unit of bat minus floor restitution."""
NAMES = ("bat_restitution", "floor_restitution")
TRUTH = (0.5, 0.5)
"""Ours too: the prior's pull, the same in every world, is not what these tests are about."""


class Valley(CalibrationProblem):
    """Residuals in closed form of the two restitutions; ``spike`` adds a narrow wall across
    floor restitution at that value (unit space), the kind of jump a bounce's phase gives."""

    def __init__(self, weak: float, spike: float | None = None, flat_below: float | None = None):
        self.names = NAMES
        self.base = WorldPhysics()
        self.u0 = np.array([to_unit(n, PARAMETERS[n].get(self.base)) for n in NAMES])
        self.shots = list(range(10))
        self.shot_of_residual = np.arange(10)
        self.evaluations = 0
        self.weak, self.spike, self.flat_below = weak, spike, flat_below
        rng = np.random.default_rng(3)
        self.noise = rng.normal(0.0, 1.0, 10)
        self.noise[9] = 0.5  # a typical draw: the test is of the walk, not of a lucky shot

    def evaluate(self, us: list[np.ndarray]) -> list[Evaluation]:
        out = []
        for u in us:
            w = self.world(np.asarray(u, dtype=float))
            b, f = (PARAMETERS[n].get(w) for n in NAMES)
            if self.flat_below is not None:
                f = max(f, self.flat_below)
            r = np.empty(10)
            r[:9] = ((b + f) - sum(TRUTH)) / 0.01 + self.noise[:9]
            r[9] = ((b - f) - (TRUTH[0] - TRUTH[1])) * self.weak + self.noise[9]
            uf = to_unit("floor_restitution", f)
            if self.spike is not None and abs(uf - self.spike) < 0.01:
                r[9] += 30.0
            out.append(Evaluation(np.asarray(u, dtype=float), w, r, {}))
            self.evaluations += 1
        return out


def _fit(p: Valley) -> Evaluation:
    u = np.array([to_unit(n, v) for n, v in zip(NAMES, TRUTH, strict=True)])
    return polish(p, p.evaluate([u])[0], FitSettings(polish_evaluations=30))


def test_a_parameter_another_makes_up_for_gets_the_whole_valley():
    """Held where the fit put the other, floor restitution looks pinned to a few thousandths
    (the nine shots of the sum see it); let the bat follow, and only the weak tenth shot bounds
    it: the interval is many times the probe's sigma, and holds the truth."""
    p = Valley(weak=WEAK)
    at = _fit(p)
    fl = profiles(p, at, FitSettings())[1]
    held = probe_sigma(p, at, FitSettings())[1]
    truth = to_unit("floor_restitution", TRUTH[1])
    assert fl.lo < truth < fl.hi
    assert fl.sigma > 5 * held
    # The weak shot does bound it, both ways.
    assert fl.lo > 0.0 and fl.hi < 1.0


def test_a_side_the_data_never_bound_runs_to_the_bound():
    """Below the truth floor restitution changes nothing: its lower side is open, the interval runs
    to the parameter's bound, and its sigma says undetermined."""
    p = Valley(weak=WEAK, flat_below=TRUTH[1])
    at = _fit(p)
    fl = profiles(p, at, FitSettings())[1]
    assert fl.lo == pytest.approx(0.0) or fl.at - fl.lo >= 0.45 - 1e-9
    assert fl.sigma > FitSettings().determined_below


def test_a_single_spike_does_not_close_a_side():
    """A wall one step wide on the way is stepped over; the side ends where the cost stays
    up."""
    p = Valley(weak=WEAK)
    at = _fit(p)
    clean = profiles(p, at, FitSettings())[1]
    spike = at.u[1] - PROFILE_STEP
    spiked = profiles(Valley(weak=WEAK, spike=spike), at, FitSettings())[1]
    assert spiked.lo == pytest.approx(clean.lo, abs=1e-6)
    assert any(abs(x - spike) < 1e-9 and r >= 1.0 for x, r in spiked.steps)


def test_an_undetermined_parameter_stays_at_ours_unless_the_observations_rule_ours_out():
    """The fitted world: the estimate where determined; ours where not and ours is allowed;
    the allowed value nearest ours where the interval excludes it, on either side."""
    from stroke_search.loop.calib_fit import world_values

    fitted = np.array([0.30, 0.20, 0.70, 0.45])
    ours = np.array([0.50, 0.50, 0.50, 0.50])
    determined = np.array([True, False, False, False])
    intervals = [(0.25, 0.35), (0.10, 0.60), (0.60, 0.90), (0.05, 0.30)]
    u = world_values(fitted, ours, determined, intervals)
    assert u.tolist() == pytest.approx([0.30, 0.50, 0.60, 0.30])
