"""A stroke table that loads plays: every field is checked for its type and its range.

Real shipped tables are mutated with extreme values (huge integers, booleans, 1e308, NaN,
negative numbers, wrong types, long strings); every mutant either loads into a table whose
every field is in range and whose program is of bounded size, or is one BatterError.
"""

import json
import math
import os
import threading
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from batter.base.errors import BatterError
from batter.strokes import table as strokes
from batter.strokes.motion import program_setpoints
from batter.strokes.table import (
    DEFAULT_DIR,
    FRAME_KEYS,
    KINDS,
    LINES_X,
    MAX_ABS_Y,
    MAX_BALL_SPEED,
    MAX_FRAMES,
    MAX_ROLLOUTS,
    MAX_TARGET_Y,
    MAX_TIME,
    WAYPOINTS,
    StrokeTable,
    load,
    save,
    validate,
)
from batter.world import tx90l

SHIPPED = sorted(DEFAULT_DIR.rglob("*.json"))
BASES = [json.loads(p.read_text()) for p in SHIPPED]
PROPERTY = settings(
    derandomize=True,
    max_examples=400,
    deadline=None,
    suppress_health_check=[HealthCheck.function_scoped_fixture, HealthCheck.too_slow],
)

extremes = st.one_of(
    st.none(),
    st.booleans(),
    st.integers(),
    st.sampled_from([0, -1, 1, 500, 501, 10**9, 2**63, 10**400, -(10**400)]),
    st.floats(allow_nan=True, allow_infinity=True),
    st.sampled_from([1e308, -1e308, -1000.0, 5e-324, -0.0, 0.5, 60.0, 60.0000001, 1e-300]),
    st.text(max_size=200),
    st.sampled_from(["", "x" * 65, "x" * 10_000, "../etc/x", "a/b", ".hidden", "a\nb", "ok"]),
    st.sampled_from(list(KINDS)),
    st.lists(st.integers() | st.floats(), max_size=8),
    st.dictionaries(st.text(max_size=6), st.integers() | st.none(), max_size=4),
)


def paths(value, prefix=()):
    """Every place in a JSON value: (path, value there)."""
    yield prefix, value
    if isinstance(value, dict):
        for k, v in value.items():
            yield from paths(v, (*prefix, k))
    elif isinstance(value, list):
        for i, v in enumerate(value):
            yield from paths(v, (*prefix, i))


@st.composite
def mutants(draw):
    """A shipped table with one to three places replaced, deleted or given a new key."""
    d = json.loads(json.dumps(draw(st.sampled_from(BASES))))
    for _ in range(draw(st.integers(1, 3))):
        places = [p for p, _ in paths(d) if p and "provenance" not in p]
        where = draw(st.sampled_from(places))
        parent = d
        for k in where[:-1]:
            parent = parent[k]
        action = draw(st.sampled_from(["replace", "replace", "replace", "delete"]))
        if action == "delete" and isinstance(parent, dict):
            del parent[where[-1]]
        else:
            parent[where[-1]] = draw(extremes)
    return d


def is_number(v) -> bool:
    return isinstance(v, float) and math.isfinite(v)


def check_in_range(t: StrokeTable) -> None:
    """What a table that loads promises, checked field by field apart from validate()."""
    assert isinstance(t.name, str) and 1 <= len(t.name) <= 64
    assert "/" not in t.name and "\\" not in t.name and not t.name.startswith(".")
    assert isinstance(t.noise, str) and 1 <= len(t.noise) <= 64 and "/" not in t.noise
    assert t.kind in KINDS
    for w in WAYPOINTS:
        q = t.waypoints[w]
        assert len(q) == tx90l.N_JOINTS and all(is_number(v) for v in q)
        assert np.all(t.pose(w) >= tx90l.JOINT_LOWER) and np.all(t.pose(w) <= tx90l.JOINT_UPPER)
    for k in FRAME_KEYS:
        v = t.frames[k]
        assert type(v) is int and 1 <= v <= MAX_FRAMES
    assert type(t.hold_frames) is int and 1 <= t.hold_frames <= MAX_FRAMES
    assert [c.x for c in t.crossings] == list(LINES_X)
    for c in t.crossings:
        assert is_number(c.reached) and 0.0 <= c.reached <= 1.0
        if c.reached == 0.0:
            assert all(math.isnan(v) for v in (c.t, c.t_std, c.y, c.y_std))
        else:
            assert all(is_number(v) for v in (c.t, c.t_std, c.y, c.y_std))
            assert 0.0 <= c.t <= MAX_TIME and 0.0 <= c.t_std <= MAX_TIME
            assert abs(c.y) <= MAX_ABS_Y and 0.0 <= c.y_std <= MAX_ABS_Y
    assert is_number(t.success_rate) and 0.0 <= t.success_rate <= 1.0
    assert type(t.rollouts) is int and 1 <= t.rollouts <= MAX_ROLLOUTS
    assert is_number(t.ball_speed) and 0.0 <= t.ball_speed <= MAX_BALL_SPEED
    assert math.isnan(t.contact_time) or 0.0 <= t.contact_time <= MAX_TIME
    assert t.target_y is None or (is_number(t.target_y) and abs(t.target_y) <= MAX_TARGET_Y)
    assert all(isinstance(k, str) and is_number(v) for k, v in t.cost.items())
    assert isinstance(t.provenance, dict) and t.schema_version == strokes.SCHEMA_VERSION


def check_program(t: StrokeTable) -> None:
    """The motion the robot would queue for it: bounded, finite, inside the joint limits."""
    setpoints = program_setpoints(t.segments(t.pose("postrecovery")))
    assert len(setpoints) == sum(t.frames.values()) + t.hold_frames <= 5 * MAX_FRAMES
    q = np.array([s.q for s in setpoints])
    assert np.all(np.isfinite(q))
    assert np.all(q >= tx90l.JOINT_LOWER - 1e-9) and np.all(q <= tx90l.JOINT_UPPER + 1e-9)


def outcome(data) -> StrokeTable | None:
    try:
        t = validate(data, "test")
    except BatterError as e:
        assert "\n" not in str(e) and len(str(e)) < 400
        return None
    check_in_range(t)
    check_program(t)
    return t


@pytest.mark.parametrize("path", SHIPPED, ids=[str(p.relative_to(DEFAULT_DIR)) for p in SHIPPED])
def test_every_shipped_table_loads_in_range(path):
    t = load(path)
    check_in_range(t)
    check_program(t)


@PROPERTY
@given(mutants())
def test_a_mutated_table_loads_in_range_or_is_one_batter_error(data):
    outcome(data)


@PROPERTY
@given(mutants())
def test_a_mutated_file_loads_in_range_or_is_one_batter_error(tmp_path, data):
    p = tmp_path / "t.json"
    p.write_text(json.dumps(data, allow_nan=True))  # NaN and Infinity literals, as Python writes
    try:
        t = load(p)
    except BatterError as e:
        assert "\n" not in str(e)
        return
    check_in_range(t)
    save(t, tmp_path / "again.json")  # what loads, saves, and loads back the same
    again = load(tmp_path / "again.json")
    assert json.dumps(again.to_json()) == json.dumps(t.to_json())


@settings(derandomize=True, max_examples=10, deadline=None)
@given(
    st.sampled_from(BASES),
    st.fixed_dictionaries({k: st.integers(1, MAX_FRAMES) for k in FRAME_KEYS}),
    st.integers(1, MAX_FRAMES),
    # Crossing times grow with x, after the contact (under a second from the decision).
    st.lists(st.floats(1.0, MAX_TIME), min_size=4, max_size=4, unique=True).map(sorted),
    st.lists(st.floats(-MAX_ABS_Y, MAX_ABS_Y), min_size=4, max_size=4),
    st.floats(0.0, MAX_TIME),
)
def test_a_table_at_its_bounds_plays(base, frames, hold, ts, ys, std):
    """Extreme but valid tables: the robot builds its chooser and plays a stretch of a game."""
    from batter.robot.fsm import Robot
    from batter.world.game import Game
    from batter.world.levels import get_level

    d = json.loads(json.dumps(base))
    d["frames"], d["hold_frames"] = frames, hold
    for c, t, y in zip(d["crossings"], ts, ys, strict=True):
        c.update(t=t, y=y, t_std=std, y_std=min(std, MAX_ABS_Y))
    table = validate(d, "test")
    level = get_level("hard", "final")
    try:
        robot = Robot([table], level)
    except BatterError as e:
        assert "\n" not in str(e)
        return
    game = Game(level, robot, seed=0)
    for _ in range(450):  # 9 s: a shipped stroke is first played within 7 s
        record = game.step()
        assert np.all(np.isfinite(record.q)) and np.all(np.isfinite(record.ball))


BASE = BASES[SHIPPED.index(DEFAULT_DIR / "search_center.json")]


def _set(path, value):
    def change(d):
        parent = d
        for k in path[:-1]:
            parent = parent[k]
        parent[path[-1]] = value

    return change


@pytest.mark.parametrize(
    "change, message",
    [
        (_set(("hold_frames",), 0), "hold_frames must be a positive integer"),
        (_set(("crossings", 0, "t"), 1e308), "outside [0, 60]"),
        (_set(("crossings", 0, "t"), -1000), "outside [0, 60]"),
        (_set(("crossings", 1, "y"), 10**400), "outside [-5, 5]"),
        (_set(("ball_speed",), 10**400), "ball_speed = huge is outside"),
        (_set(("frames", "stroke"), 10**9), "at most 500"),
        (_set(("frames", "stroke"), 22.0), "must be an integer"),
        (_set(("success_rate",), True), "success_rate must be a number, not true/false"),
        (_set(("rollouts",), True), "rollouts must be an integer"),
        (_set(("schema_version",), True), "schema_version"),
        (_set(("waypoints", "prestroke", 0), False), "must be a number"),
        (_set(("crossings", 2, "reached"), 1.5), "reached = 1.5"),
        (_set(("crossings", 2, "t_std"), -0.1), "t_std"),
        (_set(("crossings", 2, "x"), 2.7), "expected 3.0"),
        (_set(("crossings", 3, "reached"), 0.0), "must be null"),
        (_set(("name",), 5), "name must be a string"),
        (_set(("name",), "../../etc/passwd"), "name"),
        (_set(("name",), "x" * 65), "name"),
        (_set(("noise",), ["default"]), "noise must be a string"),
        (_set(("kind",), "other"), "kind"),
        (_set(("target_y",), 2.0), "target_y"),
        (_set(("contact_time",), -1.0), "contact_time"),
        # A ball that reaches a line before the one in front of it, or before its contact.
        (_set(("crossings", 2, "t"), 0.5), "not after x = 2.5"),
        (_set(("contact_time",), 30.0), "is not before the ball crosses x = 2.0"),
        (_set(("cost", "total"), "1.0"), "must be a number"),
        (_set(("provenance",), []), "provenance must be an object"),
    ],
)
def test_what_the_tester_found_is_one_batter_error(change, message):
    d = json.loads(json.dumps(BASE))
    change(d)
    with pytest.raises(BatterError) as e:
        validate(d, "t.json")
    assert message in str(e.value) and "\n" not in str(e.value)


@pytest.mark.parametrize("literal", ["NaN", "Infinity", "-Infinity"])
def test_nan_and_infinity_literals_are_refused(tmp_path, literal):
    p = tmp_path / "t.json"
    p.write_text(json.dumps(BASE).replace('"success_rate": 1.0', f'"success_rate": {literal}'))
    assert literal in p.read_text()
    with pytest.raises(BatterError, match=f"{literal} is not a JSON number"):
        load(p)


def test_an_unreached_line_is_null_and_loads():
    d = json.loads(json.dumps(BASE))
    d["crossings"][3] = {"x": 3.25, "t": None, "t_std": None, "y": None, "y_std": None}
    d["crossings"][3]["reached"] = 0.0
    t = validate(d, "t")
    assert math.isnan(t.crossings[3].t) and t.crossings[3].reached == 0.0


def _load_within(path: Path, seconds: float = 5.0) -> BaseException | None:
    box: list[BaseException | None] = []

    def go() -> None:
        try:
            load(path)
            box.append(None)
        except BaseException as e:
            box.append(e)

    thread = threading.Thread(target=go, daemon=True)
    thread.start()
    thread.join(seconds)
    assert box, f"loading {path} did not return"
    return box[0]


def test_a_fifo_named_like_a_table_is_refused_at_once(tmp_path):
    fifo = tmp_path / "x.json"
    os.mkfifo(fifo)
    e = _load_within(fifo)
    assert isinstance(e, BatterError) and "not a regular file" in str(e)


@pytest.mark.parametrize("device", ["/dev/zero", "/dev/null"])
def test_a_device_is_refused(device):
    e = _load_within(Path(device))
    assert isinstance(e, BatterError) and "not a regular file" in str(e)


def test_an_oversized_file_is_refused_unread(tmp_path):
    p = tmp_path / "big.json"
    p.write_text(" " * (strokes.MAX_TABLE_BYTES + 1))
    with pytest.raises(BatterError, match="over"):
        load(p)


def test_a_table_that_would_not_load_is_not_saved(tmp_path):
    import dataclasses

    from helpers import flat

    p = tmp_path / "a.json"
    for bad in (
        dataclasses.replace(flat(0.0), hold_frames=0),
        dataclasses.replace(flat(0.0), name="a/b"),
        dataclasses.replace(flat(0.0), ball_speed=math.inf),
        dataclasses.replace(flat(0.0), cost={"total": math.nan}),
    ):
        with pytest.raises(BatterError, match="cannot write stroke table"):
            save(bad, p)
    assert list(tmp_path.iterdir()) == []
