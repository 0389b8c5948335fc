"""The play report's figures and tables, the trace's ball and event columns, the video's
options, the replay of one stroke, and what batter-play prints."""

import csv
import io
import re
import sys
from types import SimpleNamespace

import numpy as np
import pytest
from conftest import ROOT

from batter.play.cli import main as play_main
from batter.play.play_report import (
    crossings,
    format_score,
    num,
    prediction_data,
    shot_paths,
    shot_rows,
    timeline_data,
)
from batter.play.trace import COLUMNS, EVENTS, TraceWriter
from batter.world.game import StepRecord
from batter.world.referee import BallResult, Outcome

# --- numbers -----------------------------------------------------------------------------------


def test_numbers_print_plainly():
    assert num(-0.0001, "+.1f") == "+0.0" and num(-0.0, ".1f") == "0.0"
    assert num(-0.26, "+.2f") == "-0.26"
    assert format_score(100.0) == "100" and format_score(97.5) == "97.5"


# --- the timeline and the goalies --------------------------------------------------------------


def test_timeline_data_spans():
    spans = timeline_data([(0.5, "waiting"), (2.0, "pre_stroke"), (2.4, "stroke")], 3.0)
    assert [(s.state, s.start, s.end) for s in spans] == [
        ("precycle", 0.0, 0.5),
        ("waiting", 0.5, 2.0),
        ("pre_stroke", 2.0, 2.4),
        ("stroke", 2.4, 3.0),
    ]


def test_the_sine_models_error_is_apart_from_the_chase():
    t = np.arange(0, 10, 0.02)
    sine = np.column_stack([np.sin(t), np.cos(t), t * 0])
    chase = np.zeros_like(sine)
    chase[(t > 4) & (t < 5), 0] = 0.3  # goalie 1 chases a ball for a second
    truth = sine + chase
    pred = np.column_stack([np.sin(t + 1.0), np.cos(t + 1.0), t * 0 + 0.1])  # made 1 s ahead
    d = prediction_data(t, truth, sine, pred, 1.0)
    assert np.allclose(d.model_rms[:2], 0, atol=1e-9) and d.model_rms[2] == pytest.approx(0.1)
    assert d.total_rms[0] > 0.05  # against the truth, the chase counts
    assert d.chase_max[0] == pytest.approx(0.3) and d.chase_max[1] == 0
    assert np.allclose(d.chase, d.centre_y - d.sine_y)
    assert d.t[0] == pytest.approx(1.0)  # each prediction aligned with the time it is for


# --- shots -------------------------------------------------------------------------------------


def game_play():
    """Two balls: the first shot given up, the second scored; ball 2 blocked."""
    strokes = {"s": {"t": [1.0, 1.2, 1.4, 1.5], "y": [0.1, 0.2, 0.3, 0.35], "y_std": [0.01] * 4}}
    return {
        "strokes": strokes,
        "balls": [
            {"index": 1, "outcome": "scored", "goalie": 0, "t_spawn": 0.0, "t_end": 5.0},
            {"index": 2, "outcome": "blocked", "goalie": 2, "t_spawn": 5.0, "t_end": 9.0},
        ],
        "shots": [
            {
                "t": 1.0,
                "stroke": "s",
                "clearance": 0.1,
                "per_goalie": [0.1, 0.2, 0.3],
                "predicted_centre_y": [0.0, 0.1, 0.2],
                "swung": False,
            },
            {
                "t": 2.0,
                "stroke": "s",
                "clearance": 0.1,
                "per_goalie": [0.1, 0.2, 0.3],
                "predicted_centre_y": [0.0, 0.1, 0.2],
                "swung": True,
            },
            {
                "t": 6.0,
                "stroke": "s",
                "clearance": -0.1,
                "per_goalie": [0.1, -0.1, 0.3],
                "predicted_centre_y": [0.0, 0.1, 0.2],
                "swung": True,
            },
        ],
    }


def steps():
    t = np.round(np.arange(0.02, 10.0, 0.02), 2)
    ball = np.zeros((len(t), 3))
    ball[:, :2] = (-1.0, -0.5)
    rolling = (t > 3.0) & (t < 5.0)  # ball 1 rolls from x = -1 at 1.5 + 3.5 m/s
    ball[rolling, 0] = -1.0 + 3.0 * (t[rolling] - 3.0)
    ball[rolling, 1] = -0.5 + 0.5 * (t[rolling] - 3.0)
    ball[t >= 5.0, :2] = (-1.0, -0.5)  # ball 2 at the start (it is never seen rolling here)
    centre = np.tile([0.4, -0.2, 0.6], (len(t), 1))
    return t, centre, ball


def test_each_shot_names_its_ball_and_how_that_ended():
    t, centre, ball = steps()
    rows = shot_rows(game_play(), t, centre, ball)
    assert [(r.ball, r.outcome) for r in rows] == [
        (1, "given up"),
        (1, "scored"),
        (2, "blocked by goalie 2"),
    ]
    r = rows[1]
    assert r.table_y == (0.1, 0.2, 0.3)
    # The ball crosses x = 2.0 at t = 4.0 s, where y = -0.5 + 0.5 * 1.0 = 0.0.
    assert r.real_y[0] == pytest.approx(0.0, abs=1e-9)
    assert r.true_y == (0.4, -0.2, 0.6) and r.predicted_y == (0.0, 0.1, 0.2)
    assert all(np.isnan(rows[0].real_y))  # not swung: nothing crossed for it


def test_a_crossing_ignores_the_respawned_ball():
    t = np.array([1.0, 2.0, 3.0])
    ball = np.array([[1.5, 0.0, 0], [1.9, 0.1, 0], [-1.0, -0.5, 0]])  # at 3.0 a new ball
    assert np.isnan(crossings(t, ball, 0.0, 3.0)).all()
    ball[2] = (2.1, 0.3, 0)
    assert crossings(t, ball, 0.0, 3.1)[0] == pytest.approx(0.2)


def test_ball_paths_show_each_swing_against_its_table():
    t, _, ball = steps()
    paths = shot_paths(game_play(), t, ball)
    assert len(paths) == 2 and paths[0].label == "ball 1: s, scored"
    p = paths[0].path
    assert p[0, 0] == -1.0 and p[:, 0].max() < 5.0  # the ball's own path, not the next one's
    assert paths[0].fan_x.tolist() == [-1.0, 2.0, 2.5, 3.0, 3.25]
    assert paths[0].fan_y.tolist() == [-0.5, 0.1, 0.2, 0.3, 0.35]
    assert paths[0].fan_std[0] == 0


# --- the trace ---------------------------------------------------------------------------------


def test_the_trace_says_which_ball_and_what_happened(tmp_path):
    ref = SimpleNamespace(results=[], ball_in_play=True, ball_index=1)
    path = tmp_path / "t.csv"

    def record(t):
        return StepRecord(t, np.zeros(3), np.zeros(3), np.zeros(6), "waiting", 0.0)

    with TraceWriter(path, ref) as w:  # type: ignore[arg-type]
        w(record(0.02))
        w(record(0.04))
        ref.results.append(BallResult(1, Outcome.SCORED, 0, 0.0, 0.06))
        ref.ball_index = 2
        w(record(0.06))
        ref.results.append(BallResult(2, Outcome.BLOCKED, 1, 0.06, 0.08))
        ref.ball_in_play = False
        w(record(0.08))
        w(record(0.10))
    rows = list(csv.DictReader(io.StringIO(path.read_text())))
    assert list(rows[0]) == list(COLUMNS) and COLUMNS[-2:] == ("ball", "event")
    assert [(r["ball"], r["event"]) for r in rows] == [
        ("1", "spawn"),
        ("1", ""),
        ("2", "scored"),
        ("0", "blocked"),
        ("0", ""),
    ]
    assert {r["event"] for r in rows} - {""} <= set(EVENTS)


# --- batter-play's options ---------------------------------------------------------------------


@pytest.mark.parametrize(
    ("args", "says"),
    [
        (["--video-fps", "30"], "--video-fps 30 must divide"),
        (["--video-size", "10x10"], "within 32..1920"),
        (["--video-size", "big"], "WIDTHxHEIGHT"),
        (["--video-camera", "drone"], "unknown camera 'drone'"),
    ],
)
def test_video_options_are_checked_before_the_game(tmp_path, capsys, args, says):
    assert play_main(["--level", "hard", "--video", str(tmp_path / "v.gif"), *args]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and says in err[0]
    assert not (tmp_path / "v.gif").exists()


def test_video_options_need_a_video(capsys):
    assert play_main(["--level", "hard", "--video-fps", "10"]) == 2
    assert "--video-fps needs --video" in capsys.readouterr().err


def test_a_replay_needs_a_video_and_no_game_options(tmp_path, capsys):
    table = str(ROOT / "strokes" / "search_left.json")
    assert play_main(["--replay", table]) == 2
    assert "--replay needs --video" in capsys.readouterr().err
    assert play_main(["--replay", table, "--video", str(tmp_path / "v.gif"), "--seeds", "0:2"]) == 2
    assert "--seeds is for games" in capsys.readouterr().err
    assert play_main([]) == 2
    assert "give --level" in capsys.readouterr().err


@pytest.mark.slow
def test_a_replay_films_one_stroke_close_up(tmp_path, capsys):
    from PIL import Image

    gif = tmp_path / "stroke.gif"
    table = str(ROOT / "strokes" / "search_left.json")
    assert play_main(["--replay", table, "--video", str(gif), "--video-fps", "25"]) == 0
    out = capsys.readouterr().out
    assert "the ball is struck at" in out and f"wrote {gif}" in out
    im = Image.open(gif)
    assert im.size == (480, 360) and im.n_frames > 40


class Tty(io.StringIO):
    def isatty(self):
        return True


@pytest.mark.slow
def test_ball_lines_clear_the_progress_line_and_quiet_is_quiet(tmp_path, monkeypatch):
    screen = Tty()
    monkeypatch.setattr(sys, "stdout", screen)
    monkeypatch.setattr(sys, "stderr", screen)
    assert play_main(["--level", "hard", "--seed", "3"]) == 0
    text = screen.getvalue()
    assert "t =" in text
    for k in range(1, 11):
        at = text.index(f"ball {k:2d}:")
        before = text[:at]
        assert before.endswith("\n") or before.endswith("\r\033[K"), repr(before[-40:])
        assert "t =" not in before.rsplit("\n", 1)[-1].rsplit("\r\033[K", 1)[-1]
    quiet = Tty()
    monkeypatch.setattr(sys, "stdout", quiet)
    monkeypatch.setattr(sys, "stderr", quiet)
    args = ["--level", "hard", "--seed", "3", "--quiet", "--report", str(tmp_path / "r")]
    assert play_main([*args, "--video", str(tmp_path / "v.gif"), "--video-fps", "1"]) == 0
    assert re.fullmatch(r"score: [0-9.]+/100\n", quiet.getvalue()), quiet.getvalue()
    assert (tmp_path / "r" / "index.html").is_file() and (tmp_path / "v.gif").is_file()
    # What the command checks before the game is what the report writes.
    from batter.play.play_report import FILES

    assert sorted(p.name for p in (tmp_path / "r").iterdir()) == sorted(FILES)


def test_a_report_folder_that_holds_a_directory_where_a_file_goes_is_refused_before_the_game(
    tmp_path, capsys
):
    (tmp_path / "r" / "paths.png").mkdir(parents=True)
    assert play_main(["--level", "easy", "--quiet", "--report", str(tmp_path / "r")]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "paths.png is a directory" in err[0]
    assert [p.name for p in (tmp_path / "r").iterdir()] == ["paths.png"]


# --- many games --------------------------------------------------------------------------------


def test_the_games_figure_stacks_each_games_balls_by_outcome(tmp_path):
    import math

    from batter.play.evaluate import GameRow, GameSpec
    from batter.play.games_report import build_games_report, games_figure, rebuild_games_report
    from batter.world.challenges import get_challenge

    rows = [GameRow(0, 90.0, 9, 1, 0, 0, 0.0, 4.2), GameRow(1, 60.0, 6, 1, 2, 1, 0.5, math.nan)]
    d = games_figure(rows)
    assert d.seeds == (0, 1)
    assert d.counts == {"goals": (9, 6), "blocked": (1, 1), "wide": (0, 2), "unplayed": (0, 1)}
    assert all(sum(c[k] for c in d.counts.values()) <= 10 for k in range(2))
    spec = GameSpec("hard", "final", 0, ("strokes",), get_challenge("none"))
    page = build_games_report(tmp_path, spec, rows)
    assert "never" in page.read_text() and rebuild_games_report(tmp_path) == page
    # What batter-play --seeds --report checks before its games is what the report writes.
    from batter.play.games_report import FILES

    assert sorted(p.name for p in tmp_path.iterdir()) == sorted(FILES)
