"""The ball's path converges as the physics timestep shrinks."""

import numpy as np
import pytest

from batter.world import tx90l
from stroke_search.engine.measure import programs
from stroke_search.engine.noise import get_preset
from stroke_search.engine.rollout import RolloutEngine
from stroke_search.loop.hand import hand_specs


def goal_line(dt):
    specs = [s for s in hand_specs() if s.name == "hand_center"]
    eng = RolloutEngine(physics_dt=dt, rest=tx90l.HOME)
    (r,) = eng.run(
        programs(specs), eng.perturbations(1, get_preset("none"), 0), [specs[0].swing_start]
    )
    return r.cross_y[0], r.cross_t[0]


@pytest.mark.slow
def test_centre_stroke_converges():
    ref_y, ref_t = goal_line(0.0005)
    for dt in (0.002, 0.001):
        y, t = goal_line(dt)
        assert np.all(np.isfinite(y))
        # Within 2 cm of the 0.5 ms path at every line (a ball radius is 7.5 cm), and within
        # 0.1 s in time: the pinch between paddle and floor makes timing the touchier figure.
        assert np.max(np.abs(y - ref_y)) < 0.02
        assert np.max(np.abs(t - ref_t)) < 0.1
