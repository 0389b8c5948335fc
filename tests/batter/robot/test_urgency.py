"""Urgency: full caution with time to spare, none when a ball has one shot cycle left."""

import itertools

import numpy as np
import pytest

from batter.robot.urgency import READY_WAIT, caution, shot_cycle, shot_threshold
from batter.strokes.table import DEFAULT_DIR, load_dir
from batter.world.model import CONTROL_DT


def test_caution_runs_from_full_to_none_as_time_per_ball_shrinks():
    cycle, slack = 1.6, 2.0
    assert caution(40.0, 10, cycle, slack) == 1.0  # 2.5 cycles a ball
    assert caution(cycle * 10, 10, cycle, slack) == 0.0  # one cycle a ball
    assert caution(1.5 * cycle * 10, 10, cycle, slack) == pytest.approx(0.5)
    assert caution(0.0, 3, cycle, slack) == 0.0
    assert caution(5.0, 0, cycle, slack) == 1.0  # nothing left to play
    times = np.linspace(0, 40, 81)
    c = [caution(t, 10, cycle, slack) for t in times]
    assert all(a <= b for a, b in itertools.pairwise(c))


def test_a_shot_cycle_is_the_median_strokes_decision_to_next_ready_ball():
    tables = load_dir(DEFAULT_DIR)
    cycle = shot_cycle(tables)
    per = []
    for s in tables:
        swing_end = s.setup_time + (s.frames["stroke"] + s.frames["pre_recover"]) * CONTROL_DT
        per.append(
            max(s.crossings[-1].t, swing_end + s.frames["recover"] * CONTROL_DT) + READY_WAIT
        )
    assert cycle == pytest.approx(float(np.median(per)))
    assert 1.0 < cycle < 3.0  # a ball reaches the goal in about a second, then rest and ready


def test_the_threshold_falls_from_calm_to_urgent_with_caution():
    assert shot_threshold(1.0, 0.03, -0.02) == pytest.approx(0.03)
    assert shot_threshold(0.0, 0.03, -0.02) == pytest.approx(-0.02)
    assert shot_threshold(0.5, 0.03, -0.02) == pytest.approx(0.005)
    c = np.linspace(0, 1, 11)
    t = [shot_threshold(x, 0.03, -0.02) for x in c]
    assert all(a < b for a, b in itertools.pairwise(t))
