"""Many games at once: the table matches single games of the same seeds."""

import subprocess
import sys

import pytest

from batter.base.errors import BatterError
from batter.play.evaluate import GameSpec, parse_seeds, play_many, play_one, table_lines
from batter.strokes.table import DEFAULT_DIR
from batter.world.challenges import get_challenge


def spec(seed):
    return GameSpec("easy", "final", seed, (str(DEFAULT_DIR),), get_challenge("none"))


@pytest.mark.slow
def test_many_games_match_single_games():
    rows = play_many([spec(s) for s in (0, 1, 2)], jobs=2)
    assert [r.seed for r in rows] == [0, 1, 2]
    for r in rows:
        assert play_one(spec(r.seed)) == r  # bit for bit, in this process
        single = subprocess.run(
            [
                sys.executable,
                "-m",
                "batter.play",
                "--level",
                "easy",
                "--seed",
                str(r.seed),
                "--quiet",
            ],
            capture_output=True,
            text=True,
            timeout=300,
        )
        assert single.stdout.strip() == f"score: {r.score:g}/100"
        assert r.goals + r.blocked + r.wide + r.unplayed == 10
    lines = table_lines(rows)
    assert lines[0].split()[:2] == ["seed", "score"] and len(lines) == 5
    assert "3 games: mean" in lines[-1]
    r = subprocess.run(
        [sys.executable, "-m", "batter.play", "--level", "easy", "--seeds", "0:3", "--jobs", "2"],
        capture_output=True,
        text=True,
        timeout=600,
    )
    assert r.returncode == 0, r.stderr
    assert r.stdout.strip().splitlines()[1:] == lines


@pytest.mark.parametrize("text", ["x", "5:2", "-1:3", f"0:{2**32 + 1}", "0:100000"])
def test_bad_seed_ranges(text):
    with pytest.raises(BatterError):
        parse_seeds(text)


def test_seeds_refuses_one_game_outputs():
    r = subprocess.run(
        [
            sys.executable,
            "-m",
            "batter.play",
            "--level",
            "easy",
            "--seeds",
            "0:2",
            "--trace",
            "t.csv",
        ],
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert r.returncode == 2 and "--trace" in r.stderr
