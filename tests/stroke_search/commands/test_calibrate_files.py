"""Calibration's files: observations, physics files, and what reads them."""

import json
import math

import numpy as np
import pytest
from helpers import physics_data

from batter.base.errors import BatterError
from batter.play.observations import (
    Shot,
    format_observations,
    parse_observations,
    read_observations,
    write_observations,
)
from batter.world.contacts import ContactParams, Surface
from batter.world.physics import (
    MIN_RESTITUTION,
    PARAMETERS,
    WorldPhysics,
    read_physics,
    with_values,
)
from stroke_search.loop.calib_holdout import observed_crossing
from stroke_search.loop.calib_problem import from_unit, to_unit, usable

HEADER = "shot,stroke,t,ball_x,ball_y,ball_z\n"


def test_observations_round_trip(tmp_path):
    shots = [
        Shot("a-1", "search_center", np.array([0.02, 0.04]), np.array([[-1, -0.5, 0.08]] * 2)),
        Shot("b+2", "search_left", np.array([0.5]), np.array([[0.1, 0.2, 0.3]])),
    ]
    path = tmp_path / "obs.csv"
    write_observations(path, shots)
    back = read_observations(path)
    assert [(s.name, s.stroke, s.n) for s in back] == [
        ("a-1", "search_center", 2),
        ("b+2", "search_left", 1),
    ]
    np.testing.assert_allclose(back[0].position, shots[0].position, atol=1e-6)
    assert format_observations(back) == path.read_text()


def test_observation_rows_of_shots_may_interleave():
    text = HEADER + "a,s,0.1,0,0,0\nb,s,0.1,1,1,1\na,s,0.2,2,2,2\n"
    shots = parse_observations(text, "x.csv")
    assert [s.n for s in shots] == [2, 1]


@pytest.mark.parametrize(
    "body, why",
    [
        ("", "holds no samples"),
        ("a,s,0.1,0,0\n", "5 fields"),
        ("a,s,0.1,x,0,0\n", "ball_x 'x' is not a number"),
        ("a,s,nan,0,0,0\n", "not finite"),
        ("a,s,-0.1,0,0,0\n", "outside 0..60"),
        ("a,s,0.2,0,0,0\na,s,0.1,0,0,0\n", "does not follow"),
        ("a,s,0.1,0,0,0\na,t,0.2,0,0,0\n", "names two strokes"),
        ("a/b,s,0.1,0,0,0\n", "not a valid name"),
        ("a,s,0.1,0,0,1000\n", "ball_z 1000 is outside"),
    ],
)
def test_bad_observations_are_one_line(body, why):
    with pytest.raises(BatterError) as e:
        parse_observations(HEADER + body, "x.csv")
    assert why in str(e.value) and "\n" not in str(e.value)


def test_observations_need_the_header():
    with pytest.raises(BatterError, match="header"):
        parse_observations("t,x,y,z\n0,0,0,0\n", "x.csv")


def test_physics_file_round_trip(tmp_path):
    world = WorldPhysics(ContactParams(bat=Surface(0.8, 0.3), rolling=0.002), 0.5)
    path = tmp_path / "p.json"
    path.write_text(json.dumps(physics_data(world, fit={"anything": [1, 2]})))
    f = read_physics(path)
    assert f.world.contacts == world.contacts
    assert f.world.servo_gain == 0.5
    assert f.world.uncertainty("bat_restitution") == 0.01
    assert len(f.sha256) == 64
    assert f.provenance == {"path": str(path), "sha256": f.sha256}


@pytest.mark.parametrize(
    "change, why",
    [
        (lambda d: d.update(format="other"), "not a physics file"),
        (lambda d: d.update(version=2), "version"),
        (lambda d: d["world"]["contacts"].update(rolling=-1), "rolling -1 is outside"),
        (lambda d: d["world"]["contacts"].update(extra=1), "unknown fields"),
        (lambda d: d["world"].update(gravity=[0, 0, -9]), "world has unknown fields"),
        (lambda d: d["world"]["contacts"]["bat"].update(spin=1), "bat has unknown fields"),
        (lambda d: d["parameters"].update(spin={"fitted": True}), "unknown parameter"),
        (lambda d: d["parameters"]["servo_gain"].update(value=3.0), "not what world holds"),
        (lambda d: d["world"].update(servo_gain="fast"), "finite number"),
        (lambda d: d.update(held_out={"generalizes": "yes"}), "generalizes must be"),
        (lambda d: d.update(version=True), "version True"),
        (lambda d: d["world"].update(servo_gain=10**400), "an integer of 401 digits"),
        (lambda d: d["world"].update(servo_gain=0.01), "servo_gain 0.01 is outside"),
        (lambda d: d["world"]["contacts"].update(stiffness=1e7), "stiffness 1e+07 is outside"),
        (lambda d: d["world"]["contacts"].update(ball_margin=0.05), "ball_margin 0.05"),
        (lambda d: d.update(held_out=[1]), "held_out must be"),
    ],
)
def test_bad_physics_files_are_one_line(tmp_path, change, why):
    data = physics_data(WorldPhysics())
    change(data)
    path = tmp_path / "p.json"
    path.write_text(json.dumps(data))
    with pytest.raises(BatterError) as e:
        read_physics(path)
    assert why in str(e.value) and "\n" not in str(e.value)


@pytest.mark.parametrize("said", [True, False, None])
def test_a_physics_file_says_whether_its_fit_generalizes(tmp_path, said):
    path = tmp_path / "p.json"
    path.write_text(json.dumps(physics_data(WorldPhysics(), held_out={"generalizes": said})))
    f = read_physics(path)
    assert f.generalizes is said
    # Only a fit that predicted its held-out shots worse than our world earns a caveat.
    assert (f.caveat() is not None) == (said is False)


def test_a_fit_generalizes_when_held_out_shots_are_no_worse_than_ours():
    from stroke_search.loop.calib_holdout import T_SLACK, Y_SLACK, Summary

    def held(y_before, y_after, t_before, t_after, read=3):
        return Summary(3, read, y_before, y_after, t_before, t_after, y_after, t_after)

    assert held(0.10, 0.08, 0.9, 0.2).generalizes is True
    assert held(0.01, 0.01 + Y_SLACK * 0.9, 0.05, 0.05 + T_SLACK * 0.9).generalizes is True
    assert held(0.012, 0.097, 0.106, 0.119).generalizes is False  # y 8.5 cm worse
    assert held(0.009, 0.010, 0.049, 0.088).generalizes is False  # t 39 ms worse
    assert held(math.nan, math.nan, math.nan, math.nan, read=0).generalizes is None


def test_physics_file_rejects_nan(tmp_path):
    path = tmp_path / "p.json"
    path.write_text(json.dumps(physics_data(WorldPhysics())).replace("0.01", "NaN", 1))
    with pytest.raises(BatterError, match="malformed"):
        read_physics(path)


def test_parameters_round_trip_their_unit_space():
    for name, p in PARAMETERS.items():
        for v in (p.lo, p.nominal, p.hi, 0.5 * (p.lo + p.hi)):
            assert from_unit(name, to_unit(name, v)) == pytest.approx(v, rel=1e-12, abs=1e-15)
        w = with_values((name,), np.array([p.hi]), WorldPhysics())
        assert p.get(w) == pytest.approx(p.hi)


def test_restitution_floor_is_the_contact_models():
    """Below its bound every restitution is the same world (the damping ratio is capped)."""
    from batter.world.contacts import damping_for_restitution

    k = 40000.0
    assert damping_for_restitution(0.05, k) == damping_for_restitution(MIN_RESTITUTION - 1e-4, k)
    assert damping_for_restitution(MIN_RESTITUTION + 0.02, k) < damping_for_restitution(0.05, k)


def test_observed_crossing_of_a_straight_roll():
    t = np.arange(0.0, 2.0, 0.1)
    pos = np.stack([-1 + 2.5 * t, 0.1 - 0.2 * t, np.full_like(t, 0.0775)], axis=1)
    tc, yc = observed_crossing(Shot("a", "s", t, pos))
    assert tc == pytest.approx(4.25 / 2.5)
    assert yc == pytest.approx(0.1 - 0.2 * 4.25 / 2.5)
    short = Shot("b", "s", t[:8], pos[:8])  # stops at x = 0.75, far short of the line
    assert all(math.isnan(v) for v in observed_crossing(short))


def test_observed_crossing_of_a_fast_ball_seen_at_10_hz_until_it_enters_the_goal():
    """Observations end at the goal: a 5 m/s ball at 10 Hz is seen last up to 0.5 m short of
    the line, and its crossing is still read; one seen last a metre short is not."""
    t = np.arange(0.0, 0.84, 0.1)  # last sample at x = -1 + 5 * 0.8 = 3.0
    pos = np.stack([-1 + 5.0 * t, 0.2 + 0.1 * t, np.full_like(t, 0.0775)], axis=1)
    tc, yc = observed_crossing(Shot("a", "s", t, pos))
    assert tc == pytest.approx(4.25 / 5.0) and yc == pytest.approx(0.2 + 0.1 * 4.25 / 5.0)
    early = Shot("b", "s", t[:-2], pos[:-2])  # last at x = 2.0, 1.25 m short
    assert all(math.isnan(v) for v in observed_crossing(early))


def test_a_ball_seen_to_stop_short_of_the_line_has_no_crossing():
    """At 50 Hz a ball seen last 0.3 m short of the line (blocked at the last goalie's, or
    lost) did not cross it: one step at its speed is 8 cm."""
    t = np.arange(0.0, 0.99, 0.02)  # last at x = -1 + 4 * 0.98 = 2.92
    pos = np.stack([-1 + 4.0 * t, 0.2 + 0.1 * t, np.full_like(t, 0.0775)], axis=1)
    assert all(math.isnan(v) for v in observed_crossing(Shot("a", "s", t, pos)))
    whole = np.arange(0.0, 1.07, 0.02)  # last at x = 3.24, a step short
    tc, _ = observed_crossing(
        Shot("b", "s", whole, np.stack([-1 + 4.0 * whole, 0 * whole, 0 * whole], axis=1))
    )
    assert tc == pytest.approx(4.25 / 4.0)


def test_a_fit_uses_samples_up_to_the_first_past_the_goal_line():
    x = np.array([2.0, 3.0, 3.3, 3.6, 3.7])
    keep = usable(Shot("a", "s", np.arange(5.0), np.stack([x, 0 * x, 0 * x], axis=1)))
    assert keep.tolist() == [True, True, True, False, False]
