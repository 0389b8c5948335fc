"""batter-play: the whole game from the command line, its trace and its errors."""

import csv
import subprocess
import sys

import pytest

from batter.play.cli import main
from batter.play.trace import COLUMNS


def run_cli(*args):
    return subprocess.run(
        [sys.executable, "-m", "batter.play", *args], capture_output=True, text=True, timeout=300
    )


@pytest.mark.parametrize(
    "args",
    [
        ["--level", "impossible"],
        ["--level", "hard", "--rules", "ancient"],
        ["--level", "hard", "--seed", "-1"],
        ["--level", "hard", "--seed", "x"],
        ["--level", "hard", "--trace", "/nonexistent/dir/t.csv"],
        ["--level", "hard", "--strokes", "/nonexistent"],
        ["--level", "hard", "--seed", "1", "--seeds", "0:2"],
        ["--level", "hard", "--video", "v.gif", "--video-size", "100000x100000"],
        ["--level", "hard", "--physics", "/dev/zero"],
        [],
    ],
)
def test_bad_input_is_one_line_and_exit_2(args):
    r = run_cli(*args)
    assert r.returncode == 2
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1, r.stderr
    assert "Traceback" not in r.stderr


def test_malformed_stroke_table_is_rejected(tmp_path):
    (tmp_path / "bad.json").write_text('{"schema_version": 1, "name": "x"}')
    r = run_cli("--level", "easy", "--strokes", str(tmp_path))
    assert (
        r.returncode == 2
        and "missing field" in r.stderr
        and len(r.stderr.strip().splitlines()) == 1
    )


def test_trace_and_score_line(tmp_path, capsys):
    out = tmp_path / "t.csv"
    assert main(["--level", "hard", "--seed", "2", "--trace", str(out)]) == 0
    text = capsys.readouterr().out.strip().splitlines()
    assert text[-1].startswith("score: ") and text[-1].endswith("/100")
    with out.open() as f:
        rows = list(csv.reader(f))
    assert tuple(rows[0]) == COLUMNS
    assert len(rows) == 1 + 2000  # one row per control step of the 40 s game
    assert float(rows[-1][0]) == pytest.approx(40.0)
    states = {r[COLUMNS.index("state")] for r in rows[1:]}
    assert "waiting" in states
    assert not list(tmp_path.glob(".*.tmp*"))  # nothing half-written left behind


def test_viewer_without_a_display_is_one_line():
    r = subprocess.run(
        [sys.executable, "-m", "batter.play", "--level", "easy", "--viewer"],
        capture_output=True,
        text=True,
        timeout=120,
        env={
            k: v
            for k, v in __import__("os").environ.items()
            if k not in ("DISPLAY", "WAYLAND_DISPLAY")
        },
    )
    assert r.returncode == 2 and "display" in r.stderr and len(r.stderr.strip().splitlines()) == 1
