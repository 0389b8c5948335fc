"""Games replay byte for byte across changes of the code's layout: the trace digests below were
recorded from the hand-tuned strokes (which no search rewrites), so any change to physics,
sensing or decisions shows here. Update them only for a change meant to alter games, or
the trace's layout.

The trace gained its ``ball`` and ``event`` columns after these games were first recorded;
without those two columns each trace is byte for byte the one recorded before, whose digests
were 84332e8a..., 3b8778ab..., 03b9e8df... and 205026ff... in the order below. The medium and
easy games changed again when the goalie fits were trusted from 0.35 of a period instead of
half (95ef23dd..., 70 points, and ba82f7d0... before). All four changed, their scores not,
when the chooser came to add a clearance's errors in quadrature and count 1.25 spreads
(4b66bbde..., 2eef2dcf..., 55a28510... and 5e686288... before)."""

import hashlib
import subprocess
import sys

import pytest

from stroke_search.loop.hand import HAND_DIR

GOLDEN = {
    ("hard", 3, "none"): ("29603cf4178ce9117603af4db7bf4069787d7821bfea7748155a6cbc3382e3ea", "50"),
    ("medium", 7, "none"): (
        "56fae6beb7eb13edb631df200e14977310b1ed4bc2411030314525442f4ab053",
        "80",
    ),
    ("hard", 5, "all"): ("31711e62c481e8d3dbda4877c0507c05899fd281fd17132bbd35b8219f43efe2", "20"),
    ("easy", 2, "camera"): (
        "2a7985659be796dae479e5cffa04f2fc482835b0e2813b3b4f2f722dda821efd",
        "100",
    ),
}


@pytest.mark.slow
@pytest.mark.parametrize("level, seed, challenge", sorted(GOLDEN))
def test_trace_is_byte_for_byte_the_recorded_one(tmp_path, level, seed, challenge):
    trace = tmp_path / "t.csv"
    r = subprocess.run(
        [
            sys.executable,
            "-m",
            "batter.play",
            "--level",
            level,
            "--seed",
            str(seed),
            "--challenge",
            challenge,
            "--strokes",
            str(HAND_DIR),
            "--trace",
            str(trace),
            "--quiet",
        ],
        capture_output=True,
        text=True,
        timeout=300,
    )
    digest, score = GOLDEN[(level, seed, challenge)]
    assert r.stdout.strip() == f"score: {score}/100", r.stderr
    assert hashlib.sha256(trace.read_bytes()).hexdigest() == digest
