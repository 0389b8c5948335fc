"""The chooser in constructed situations."""

import numpy as np
import pytest
from helpers import flat, table

from batter.robot.chooser import Chooser
from batter.robot.fsm import RobotConfig
from batter.world.goalies import GoalieMotion
from batter.world.levels import get_level
from batter.world.model import CONTROL_DT

_cfg = RobotConfig()
OURS = {"chase_anchor": "corner", "threshold": _cfg.threshold, "sigma_k": _cfg.sigma_k}


def still(corners):
    """Goalies that stand with their corners at ``corners``."""
    return lambda i, times: np.full(len(times), corners[i])


def test_picks_the_open_path():
    strokes = [flat(-0.6), flat(0.0), flat(0.6)]
    c = Chooser(strokes, 0.0, **OURS)
    # Boxes cover [c, c + 0.5]: all three goalies sit over y in [-0.85, -0.35] and [0.35, 0.85].
    shot = c.choose(0.0, still([-0.85, 0.35, -0.85]), np.zeros(3))
    assert shot is not None and shot.stroke == "y+0.0"
    shot = c.choose(0.0, still([-0.4, -0.4, -0.4]), np.zeros(3))
    assert shot is not None and shot.stroke == "y+0.6"


def test_refuses_when_every_path_is_blocked():
    strokes = [flat(-0.6), flat(0.0), flat(0.6)]
    c = Chooser(strokes, 0.0, **OURS)
    assert c.choose(0.0, still([-0.8, -0.25, 0.4]), np.zeros(3)) is None
    shots = c.evaluate(0.0, still([-0.8, -0.25, 0.4]), np.zeros(3))
    assert all(s.clearance < 0 for s in shots)


def test_spread_counts_against_a_path():
    tight = table("tight", [0.0] * 4, y_std=0.01)
    loose = table("loose", [0.0] * 4, y_std=0.1)
    c = Chooser([tight, loose], 0.0, **{**OURS, "sigma_k": 2.0})
    shots = {s.stroke: s for s in c.evaluate(0.0, still([0.3, 0.3, 0.3]), np.zeros(3))}
    assert shots["tight"].clearance - shots["loose"].clearance == pytest.approx(0.18)


def test_moving_goalie_is_predicted_at_the_crossing_time():
    s = table("c", [0.0] * 4, t0=1.0)
    c = Chooser([s], 0.0, **{**OURS, "threshold": 0.0})
    # Goalie 1 sweeps through the path: at t = 1.0 its box covers y = 0.

    def sweep(i, times):
        return (times - 1.0) * 1.0 - 0.25 if i == 0 else np.full(len(times), 5.0)

    assert c.choose(0.0, sweep, np.zeros(3)) is None
    assert c.choose(1.0, sweep, np.zeros(3)) is not None  # a second later it has moved on


def test_chase_closes_a_gap_the_sine_alone_would_leave():
    s = table("c", [0.0] * 4, t0=1.0, speed=3.0)
    corners = [0.15, 5.0, 5.0]  # goalie 1's -y edge 0.15 m from the path's centre
    no_chase = Chooser([s], 0.0, **OURS).evaluate(0.0, still(corners), np.zeros(3))[0]
    chase = Chooser([s], 0.5, **OURS).evaluate(0.0, still(corners), np.zeros(3))[0]
    assert no_chase.per_goalie[0] > 0
    assert chase.per_goalie[0] < 0  # 1.5 m at 3 m/s is 0.5 s of chase at 0.5 m/s: 0.25 m


def test_chase_model_matches_the_world_rule():
    """The chooser's chase offset agrees with GoalieMotion's rule for a straight-line ball."""
    level = get_level("hard")
    g = GoalieMotion(level, np.random.default_rng(4))
    speed, t0, line = 3.0, 1.2, 0.1
    s = table("c", [line] * 4, t0=t0, speed=speed)
    c = Chooser([s], level.chase_speed, **OURS)

    def sine(i, times):
        return np.array([g.sine_y(t)[i] for t in times])

    predicted = c.chase_offsets(0.0, sine, np.zeros(3))[0]
    for k in range(int(2.5 / CONTROL_DT)):
        t = k * CONTROL_DT
        x = 2.0 + (t - t0) * speed
        g.update_chase(t, CONTROL_DT, np.array([x, line, 0.075]), np.array([speed, 0.0, 0.0]))
        for i, gx in enumerate((2.0, 2.5, 3.0)):
            if abs(t - (t0 + (gx - 2.0) / speed)) < CONTROL_DT / 2:
                # Within two control steps of chase: the zone's edges fall between steps.
                step = level.chase_speed * CONTROL_DT
                assert g.offset[i] == pytest.approx(predicted[i], abs=2 * step + 1e-9)


def test_a_threshold_given_to_choose_replaces_the_choosers_own():
    strokes = [flat(0.0)]
    c = Chooser(strokes, 0.0, **OURS)
    # Goalie 1's box [-0.56, -0.06] ends 0.06 m from the path: 0.06 - 0.075 of ball radius.
    goalies = still([-0.56, 5.0, 5.0])
    least = c.evaluate(0.0, goalies, np.zeros(3), caution=0.0)[0].clearance
    assert least == pytest.approx(0.06 - 0.075)
    assert c.choose(0.0, goalies, np.zeros(3), caution=0.0) is None
    assert c.choose(0.0, goalies, np.zeros(3), caution=0.0, threshold=least - 1e-3) is not None
    assert c.choose(0.0, goalies, np.zeros(3), caution=0.0, threshold=least + 1e-3) is None


def test_a_crossing_times_spread_counts_as_the_goalies_speed_times_it():
    # Goalie 1 moves at 0.5 m/s and the ball is due 0.3 m past its box's edge; the others are
    # far away. The crossing time's 0.1 s spread is 5 cm of the gap there, added in quadrature
    # to the path's 3 cm: 1.25 * 5.83 cm more margin than a punctual ball needs.
    def moving(i, times):
        return 0.5 * (times - 1.0) - 0.8 if i == 0 else np.full(len(times), 5.0)

    punctual = table("punctual", [0.0] * 4, y_std=0.03, t_std=0.0)
    spread = table("spread", [0.0] * 4, y_std=0.03, t_std=0.1)
    c = Chooser([punctual, spread], 0.0, **{**OURS, "sigma_k": 1.25})
    shots = {s.stroke: s for s in c.evaluate(0.0, moving, np.zeros(3))}
    want = 1.25 * (np.hypot(0.03, 0.05) - 0.03)
    assert shots["punctual"].per_goalie[0] - shots["spread"].per_goalie[0] == pytest.approx(
        want, rel=1e-6
    )
    # A goalie that stands still makes the time spread cost nothing.
    still_shots = c.evaluate(0.0, still([-0.8, 5.0, 5.0]), np.zeros(3))
    assert still_shots[0].per_goalie[0] == pytest.approx(still_shots[1].per_goalie[0])
