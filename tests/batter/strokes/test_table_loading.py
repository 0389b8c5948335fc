"""Stroke-table loading as a property: any input gives a valid table or one BatterError."""

import json
import math
import subprocess
import sys

import numpy as np
import pytest
from helpers import flat
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from batter.base.errors import BatterError
from batter.strokes.table import SCHEMA_VERSION, WAYPOINTS, StrokeTable, load, save, validate
from batter.world import tx90l

json_values = st.recursive(
    st.none()
    | st.booleans()
    | st.integers(-(10**6), 10**6)
    | st.floats(allow_nan=True, allow_infinity=True)
    | st.text(max_size=8),
    lambda inner: (
        st.lists(inner, max_size=6) | st.dictionaries(st.text(max_size=8), inner, max_size=6)
    ),
    max_leaves=30,
)
VALID = flat(0.1).to_json()
KEYS = sorted(VALID)


def check_valid(t: StrokeTable) -> None:
    """What a table that loads promises the robot."""
    assert t.schema_version == SCHEMA_VERSION
    for w in WAYPOINTS:
        q = t.pose(w)
        assert q.shape == (tx90l.N_JOINTS,) and np.all(np.isfinite(q))
        assert np.all(q >= tx90l.JOINT_LOWER) and np.all(q <= tx90l.JOINT_UPPER)
    assert all(isinstance(v, int) and v >= 1 for v in t.frames.values())
    assert 0.0 <= t.success_rate <= 1.0
    assert len(t.crossings) == 4


def outcome(data: object) -> StrokeTable | None:
    try:
        t = validate(data, "test")
    except BatterError as e:
        assert "\n" not in str(e)
        return None
    check_valid(t)
    return t


@given(json_values)
def test_any_json_value_is_a_table_or_a_batter_error(data):
    outcome(data)


@given(st.sampled_from(KEYS), json_values)
def test_one_field_replaced_by_anything(key, value):
    d = json.loads(json.dumps(VALID))
    d[key] = value
    outcome(d)


@given(
    st.sampled_from(list(WAYPOINTS)),
    st.integers(0, tx90l.N_JOINTS - 1),
    st.floats(allow_nan=True, allow_infinity=True),
)
def test_a_joint_value_loads_only_inside_its_limits(w, j, v):
    d = json.loads(json.dumps(VALID))
    d["waypoints"][w][j] = v
    t = outcome(d)
    inside = math.isfinite(v) and tx90l.JOINT_LOWER[j] <= v <= tx90l.JOINT_UPPER[j]
    assert (t is not None) == inside


@settings(suppress_health_check=[HealthCheck.function_scoped_fixture], max_examples=60)
@given(st.data())
def test_truncated_or_corrupted_files_are_one_error(tmp_path, data):
    text = json.dumps(VALID).encode()
    cut = data.draw(st.integers(0, len(text) - 1))
    junk = data.draw(st.binary(max_size=8))
    p = tmp_path / "t.json"
    p.write_bytes(text[:cut] + junk)
    try:
        check_valid(load(p))
    except BatterError as e:
        assert "\n" not in str(e)


@given(st.floats(-3, 3), st.floats(0.0, 1.0))
def test_what_is_saved_loads_back_equal(y, rate):
    import dataclasses
    import tempfile
    from pathlib import Path

    t = dataclasses.replace(flat(y), success_rate=rate)
    with tempfile.TemporaryDirectory() as d:
        save(t, Path(d) / "a.json")
        assert load(Path(d) / "a.json") == t


def _with_joint(text, waypoint, j, value):
    d = json.loads(text)
    d["waypoints"][waypoint][j] = value
    return json.dumps(d)


@pytest.mark.parametrize(
    "mutate, message",
    [
        (lambda s: s[: len(s) // 2], "malformed"),
        (
            lambda s: s.replace(f'"schema_version": {SCHEMA_VERSION}', '"schema_version": 7'),
            "schema_version",
        ),
        (lambda s: _with_joint(s, "prestroke", 1, 9.5), "outside"),
    ],
)
def test_bad_tables_stop_batter_play_with_one_line(tmp_path, mutate, message):
    good = tmp_path / "good"
    save(flat(0.0), good / "a.json")
    text = (good / "a.json").read_text()
    bad = tmp_path / "bad"
    bad.mkdir()
    (bad / "a.json").write_text(mutate(text))
    r = subprocess.run(
        [sys.executable, "-m", "batter.play", "--level", "easy", "--strokes", str(bad)],
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert r.returncode == 2 and message in r.stderr, r.stderr
    assert len(r.stderr.strip().splitlines()) == 1 and "Traceback" not in r.stderr
