"""Stroke tables: every shipped table loads and validates; bad ones are rejected."""

import json
import shutil
from pathlib import Path

import numpy as np
import pytest
from helpers import flat

from batter.base.errors import BatterError
from batter.strokes.table import DEFAULT_DIR, load, load_dir, save
from batter.world import tx90l
from stroke_search.loop.hand import HAND_DIR


@pytest.mark.parametrize("directory", [DEFAULT_DIR, HAND_DIR])
def test_shipped_tables_load(directory):
    tables = load_dir(directory)
    assert len(tables) >= 3
    for t in tables:
        for w in ("prestroke", "poststroke", "prerecovery", "postrecovery"):
            q = t.pose(w)
            assert np.all(q >= tx90l.JOINT_LOWER) and np.all(q <= tx90l.JOINT_UPPER)
        assert all(np.isfinite([c.t, c.y]).all() for c in t.crossings)
        assert 0 <= t.success_rate <= 1 and t.rollouts > 0


def test_hand_baseline_is_the_report():
    names = {t.name for t in load_dir(HAND_DIR)}
    assert names == {"hand_left", "hand_center", "hand_right"}
    center = load(HAND_DIR / "hand_center.json")
    assert center.pose("prestroke") == pytest.approx([1.0, -0.98, 1.32, np.pi / 2, 0, 0])
    assert center.frames["stroke"] == 22 and center.kind == "hand-tuned"


def test_round_trip(tmp_path):
    t = flat(0.2)
    save(t, tmp_path / "a.json")
    assert load(tmp_path / "a.json") == t


def test_a_key_given_twice_is_refused(tmp_path):
    """Python's JSON parser keeps the last of two equal keys silently; a table, a physics file
    and every other JSON input refuse it (one parser, ``strict_json``)."""
    from batter.world.physics import read_physics

    save(flat(0.2), tmp_path / "a.json")
    text = (tmp_path / "a.json").read_text()
    (tmp_path / "a.json").write_text(text.replace('"name":', '"name": "x", "name":', 1))
    with pytest.raises(BatterError, match="'name' given twice"):
        load(tmp_path / "a.json")
    (tmp_path / "p.json").write_text('{"format": 1, "format": 2}')
    with pytest.raises(BatterError, match="'format' given twice"):
        read_physics(tmp_path / "p.json")


def test_a_killed_writers_temporary_is_not_a_table(tmp_path):
    """A writer killed before its rename leaves a hidden temporary (``.NAME.PID-X.tmp.json``,
    whole or torn): the directory still loads as its tables, and the temporary shadows none."""
    t = flat(0.2)
    save(t, tmp_path / "a.json")
    text = (tmp_path / "a.json").read_text()
    (tmp_path / ".a.json.123-abc.tmp.json").write_text(text)
    (tmp_path / ".b.json.456-def.tmp.json").write_text(text[:40])
    assert load_dir(tmp_path) == [t]


@pytest.mark.parametrize(
    "change, message",
    [
        (lambda d: d.pop("crossings"), "missing field"),
        (lambda d: d.update(schema_version=99), "schema_version"),
        (lambda d: d.clear(), "missing field 'schema_version'"),
        (lambda d: d["waypoints"]["prestroke"].__setitem__(1, 3.0), "outside"),
        (lambda d: d["waypoints"].__setitem__("poststroke", [0, 0]), "6 numbers"),
        (lambda d: d["frames"].__setitem__("stroke", 0), "positive integer"),
        (lambda d: d.update(success_rate=2.0), "success_rate"),
        (lambda d: d.update(bogus=1), "unknown fields in the top level: 'bogus'"),
        (lambda d: d["waypoints"].update(bogus=[0] * 6), "unknown fields in waypoints"),
        (lambda d: d["frames"].update(bogus=3), "unknown fields in frames"),
        (lambda d: d["crossings"][0].update(bogus=3), "unknown fields in crossing at x = 2.0"),
    ],
)
def test_malformed_tables(tmp_path, change, message):
    d = flat(0.0).to_json()
    change(d)
    p = tmp_path / "bad.json"
    p.write_text(json.dumps(d))
    with pytest.raises(BatterError, match=message):
        load(p)


def test_not_json(tmp_path):
    p = tmp_path / "x.json"
    p.write_text("{not json")
    with pytest.raises(BatterError, match="malformed"):
        load(p)
    with pytest.raises(BatterError, match="no stroke tables"):
        load_dir(tmp_path / "empty" if (tmp_path / "empty").mkdir() is None else tmp_path)


def test_remeasure_moves_a_table_to_another_rest(tmp_path):
    from stroke_search.loop.remeasure import remeasure

    hand = load(HAND_DIR / "hand_center.json")
    (moved,) = remeasure([hand], tx90l.READY, "low", 4, 0)
    assert moved.pose("postrecovery") == pytest.approx(tx90l.READY)
    assert moved.pose("prestroke") == pytest.approx(hand.pose("prestroke"))  # the swing is kept
    assert moved.frames["stroke"] == hand.frames["stroke"]
    assert moved.rollouts == 4 and moved.noise == "low"
    assert moved.provenance["remeasured"]["rest"] == pytest.approx(list(tx90l.READY))
    save(moved, tmp_path / "m.json")
    assert load(tmp_path / "m.json") == moved


def test_remeasure_refuses_two_tables_for_one_file(tmp_path, capsys):
    """Two folders' tables of one name into one --out: one measurement would be lost."""
    from batter.strokes.table import DEFAULT_DIR
    from stroke_search.commands.remeasure import main

    out = tmp_path / "out"
    code = main([str(DEFAULT_DIR), str(DEFAULT_DIR / "encoders"), "--out", str(out)])
    err = capsys.readouterr().err.strip().splitlines()
    assert code == 2 and len(err) == 1 and "would both be written" in err[0]
    assert not out.exists()


def test_remeasure_refuses_a_table_of_an_unknown_noise(tmp_path, capsys):
    """Before, a table measured under a noise no preset names was measured under 'default',
    silently."""
    import dataclasses

    from stroke_search.commands.remeasure import main

    t = dataclasses.replace(flat(0.2), noise="nonsense")
    save(t, tmp_path / "a.json")
    before = (tmp_path / "a.json").read_bytes()
    code = main([str(tmp_path / "a.json"), "--rollouts", "2"])
    err = capsys.readouterr().err.strip().splitlines()
    assert code == 2 and len(err) == 1 and "noise 'nonsense'" in err[0] and "--noise" in err[0]
    assert (tmp_path / "a.json").read_bytes() == before


@pytest.mark.skipif(shutil.which("setpriv") is None, reason="needs setpriv to drop privileges")
def test_an_unreadable_stroke_directory_says_so():
    """Before, a folder its reader may not list looked empty: "no stroke tables"."""
    import os
    import subprocess
    import sys
    import tempfile

    top = Path(tempfile.mkdtemp(dir="/tmp"))
    try:
        top.chmod(0o755)
        d = top / "strokes"
        d.mkdir()
        save(flat(0.2), d / "a.json")
        d.chmod(0o000 if os.geteuid() == 0 else 0o300)
        code = f"from batter.strokes.table import load_dir; load_dir({str(d)!r})"
        drop = ["setpriv", "--reuid=nobody", "--regid=nogroup", "--clear-groups"]
        cmd = [*(drop if os.geteuid() == 0 else []), sys.executable, "-c"]
        env = {**os.environ, "HOME": "/"}
        probe = subprocess.run([*cmd, "import batter.strokes.table"], capture_output=True, env=env)
        if probe.returncode != 0:
            pytest.skip("the checkout is not readable by the unprivileged user")
        r = subprocess.run([*cmd, code], capture_output=True, text=True, env=env)
        assert "cannot read stroke directory" in r.stderr and "Permission denied" in r.stderr
    finally:
        (top / "strokes").chmod(0o755)
        shutil.rmtree(top)


def test_remeasure_in_place_writes_each_table_over_its_own_file(tmp_path, capsys):
    """A table in a file not named after it was written beside it under its name, and the
    folder then held two tables of one name, which no command loads."""
    import shutil

    from stroke_search.commands.remeasure import main

    d = tmp_path / "mine"
    d.mkdir()
    shutil.copy(HAND_DIR / "hand_center.json", d / "my_centre.json")
    before = load(d / "my_centre.json")
    assert main([str(d), "--rollouts", "4", "--noise", "low"]) == 0
    assert sorted(p.name for p in d.iterdir()) == ["my_centre.json"]
    after = load_dir(d)[0]
    assert after.name == before.name and after.rollouts == 4 and after.noise == "low"
    out = tmp_path / "out"
    assert main([str(d), "--rollouts", "4", "--out", str(out)]) == 0
    assert sorted(p.name for p in out.iterdir()) == ["my_centre.json"]
