"""Observations from a played game: batter-play --trace and --report, converted, are paths our
own rollouts reproduce (the same world), and batter-calibrate's bad input is one line."""

import json
import subprocess
import sys

import numpy as np
import pytest
from helpers import ROOT

from batter.base.errors import BatterError
from batter.play.observations import read_observations
from batter.play.trace_shots import convert
from batter.strokes.table import DEFAULT_DIR, load_dir
from batter.world.physics import PARAMETERS, WorldPhysics
from stroke_search.commands.calibrate import main as calibrate_main
from stroke_search.engine.world_paths import WorldRollouts
from stroke_search.loop.calib_holdout import observed_crossing
from stroke_search.loop.calib_problem import usable

STROKES = ROOT / "tests" / "data" / "calibration_strokes"
"""A set shipped once, whose strokes hit the ball cleanly: a stroke that lifts it (some of the
later sets') takes another bounce at the micrometre scale, shot by shot, and this test compares
single shots with single rollouts."""


@pytest.fixture(scope="module")
def game(tmp_path_factory):
    d = tmp_path_factory.mktemp("game")
    subprocess.run(
        [
            *(sys.executable, "-m", "batter.play.cli", "--level", "easy", "--seed", "0"),
            *("--strokes", str(STROKES)),
            *("--quiet", "--trace", str(d / "trace.csv"), "--report", str(d / "report")),
        ],
        check=True,
        capture_output=True,
    )
    return d


def test_converted_shots_are_what_our_rollouts_play(game, tmp_path):
    out = tmp_path / "obs.csv"
    assert (
        calibrate_main(
            [
                *("convert", str(game / "trace.csv"), "--report", str(game / "report")),
                *("--out", str(out), "--strokes", str(STROKES)),
            ]
        )
        == 0
    )
    shots = read_observations(out)
    play = json.loads((game / "report" / "play.json").read_text())
    # Every shot swung is converted but those whose swing started late (the robot settled
    # late): their balls left later than their strokes' rollouts would have them.
    skipped = convert(game / "trace.csv", game / "report", load_dir(STROKES)).skipped
    assert all("late" in why for why in skipped)
    assert len(shots) + len(skipped) == sum(s["swung"] for s in play["shots"]) > len(skipped)
    tables = {t.name: t for t in load_dir(STROKES)}
    for s in shots:
        assert s.stroke in tables
        # The decision's own control step ends 0.02 s after it; the ball sits still until the
        # bat arrives, past the setup.
        assert s.t[0] == pytest.approx(0.02)
        assert np.ptp(s.position[s.t < tables[s.stroke].setup_time, :2], axis=0).max() < 1e-3
    wr = WorldRollouts([tables[n] for n in sorted({s.stroke for s in shots})], draws=1, jitter=0.0)
    pred = wr.predict([WorldPhysics()])[0]
    rms, dt = [], []
    for s in shots:
        k = usable(s)
        rms.append(np.sqrt(np.mean((pred[s.stroke].path.at(s.t[k]) - s.position[k]) ** 2)))
        dt.append(abs(observed_crossing(s)[0] - pred[s.stroke].cross_t[-1]))
    # The same world: most shots to the trace's rounding and the 10 ms path's interpolation
    # (millimetres); a chaotic stroke may take another bounce (our world is chaotic at the
    # micrometre scale in a sliding ball's bounces), so the median is what must hold.
    assert np.median(rms) < 0.005
    assert np.median(dt) < 0.01


def test_conversion_needs_the_same_game(game, tmp_path):
    other = tmp_path / "report"
    other.mkdir()
    play = json.loads((game / "report" / "play.json").read_text())
    for s in play["shots"]:
        s["t"] += 0.5
    (other / "play.json").write_text(json.dumps(play))
    with pytest.raises(Exception, match="same game"):
        convert(game / "trace.csv", other)


def _code(args: list[str]) -> int:
    try:
        return calibrate_main(args)
    except SystemExit as e:  # argparse's own errors
        return int(e.code or 0)


@pytest.mark.parametrize(
    "args, why",
    [
        (["missing.csv", "--strokes", "strokes"], "no observations at"),
        (["synt", "--strokes", str(DEFAULT_DIR), "--out", "o.csv"], "did you mean synth"),
        (["synth", "--strokes", str(DEFAULT_DIR), "--out", f"{DEFAULT_DIR}/o.csv"], "inside"),
        (["obs.csv", "--strokes", str(DEFAULT_DIR), "--out", str(DEFAULT_DIR)], "--strokes input"),
        (["convert", "obs.csv", "--report", ".", "--out", "obs.csv"], "it is the trace input"),
        (["convert", "missing.csv", "--report", ".", "--out", "o.csv"], "no trace at"),
        (
            ["synth", "--strokes", str(DEFAULT_DIR), "--out", "o.csv", "--set", "spin=1"],
            "unknown parameter",
        ),
        (
            ["synth", "--strokes", str(DEFAULT_DIR), "--out", "o.csv", "--set", "rolling=1"],
            "outside its bounds",
        ),
        (["synth", "--strokes", str(DEFAULT_DIR), "--out", "o.csv", "--rate", "0"], "over 0"),
        (
            [
                *("synth", "--strokes", str(DEFAULT_DIR), "--out", "o.csv"),
                *("--set", "servo_gain=1", "--set", "servo_gain=2"),
            ],
            "given twice",
        ),
        (
            [
                *("synth", "--strokes", str(DEFAULT_DIR), "--out", "o.csv"),
                *("--only", "search_left,search_center,search_left"),
            ],
            "names search_left twice",
        ),
        (["obs.csv", "--strokes", "obs.csv"], "is not a directory of stroke tables"),
        (["/dev/zero", "--strokes", str(DEFAULT_DIR)], "not a regular file"),
        (["obs.csv", "--strokes", str(DEFAULT_DIR), "--params", "bat_spin"], "unknown parameter"),
        (
            ["obs.csv", "--strokes", str(DEFAULT_DIR), "--params", "default,servo_gain"],
            "default stands alone",
        ),
        (["obs.csv", "--strokes", str(DEFAULT_DIR), "--params", ","], "names no parameter"),
        (["obs.csv", "--strokes", str(DEFAULT_DIR), "--holdout", "nothing"], "no shots of nothing"),
        (["obs.csv", "--strokes", str(DEFAULT_DIR), "--trials", "2"], "outside 8.."),
    ],
)
def test_bad_input_is_one_line(tmp_path, monkeypatch, capsys, args, why):
    monkeypatch.chdir(tmp_path)
    (tmp_path / "obs.csv").write_text(
        "shot,stroke,t,ball_x,ball_y,ball_z\na,search_center,0.1,-1,-0.5,0.08\n"
        "a,search_center,0.2,-1,-0.5,0.08\n"
    )
    assert _code(args) == 2
    err = capsys.readouterr().err.strip()
    assert why in err and "\n" not in err
    assert not (tmp_path / "o.csv").exists()


@pytest.mark.slow
def test_a_fit_says_whether_it_predicts_its_held_out_shots(tmp_path, capsys):
    obs = tmp_path / "obs.csv"
    strokes = "search_center,search_right,search_y+0.35,search_y-0.35"
    synth = ["synth", "--strokes", str(STROKES), "--out", str(obs), "--only", strokes]
    assert calibrate_main([*synth, "--set", "floor_restitution=0.3", "--shots", "2"]) == 0
    out = tmp_path / "fit"
    args = [str(obs), "--strokes", str(STROKES), "--out", str(out), "--trials", "24"]
    assert calibrate_main([*args, "--holdout", "search_y-0.35", "--params", "floor_friction"]) == 0
    held = json.loads((out / "physics.json").read_text())["held_out"]
    assert held["read"] > 0
    worse = held["y_after"] > held["y_before"] + 0.01 or held["t_after"] > held["t_before"] + 0.02
    assert held["generalizes"] is (not worse)
    err = capsys.readouterr().err
    page = (out / "report" / "index.html").read_text()
    assert ("does not generalize" in page) == worse
    assert ("warning: the calibrated world predicts the held-out shots worse" in err) == worse
    # The six parameters not fitted are named with the values the fitted world keeps.
    kept = page.split("Not fitted, at our values:")[1].split("</p>")[0]
    assert "floor_friction" not in kept
    assert all(n in kept for n in PARAMETERS if n != "floor_friction")


def test_a_play_report_whose_shot_names_no_stroke_is_refused(game, tmp_path):
    play = json.loads((game / "report" / "play.json").read_text())
    swung = next(s for s in play["shots"] if s["swung"])
    swung["stroke"] = 5
    (tmp_path / "play.json").write_text(json.dumps(play))
    with pytest.raises(BatterError, match="names no stroke table"):
        convert(game / "trace.csv", tmp_path / "play.json", None)


def test_synth_says_when_a_change_is_our_own_value(tmp_path, capsys):
    ours = PARAMETERS["servo_gain"].get(WorldPhysics())
    args = ["synth", "--strokes", str(DEFAULT_DIR), "--only", "search_center", "--shots", "1"]
    assert (
        calibrate_main([*args, "--out", str(tmp_path / "a.csv"), "--set", f"servo_gain={ours}"])
        == 0
    )
    assert "servo_gain=1 is our own value: unchanged" in capsys.readouterr().err
    assert calibrate_main([*args, "--out", str(tmp_path / "b.csv"), "--set", "servo_gain=0.7"]) == 0
    assert "our own value" not in capsys.readouterr().err
