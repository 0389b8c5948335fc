"""Games replay byte for byte across changes of the code's layout: the trace digests below were
recorded from the hand-tuned strokes (which no search rewrites), so any change to physics,
sensing or decisions shows here. Update them only for a change meant to alter games, or
the trace's layout.

The trace gained its ``ball`` and ``event`` columns after these games were first recorded;
without those two columns each trace is byte for byte the one recorded before, whose digests
were 84332e8a..., 3b8778ab..., 03b9e8df... and 205026ff... in the order below. The medium and
easy games changed again when the goalie fits were trusted from 0.35 of a period instead of
half (95ef23dd..., 70 points, and ba82f7d0... before)."""

import hashlib
import subprocess
import sys

import pytest

from stroke_search.loop.hand import HAND_DIR

GOLDEN = {
    ("hard", 3, "none"): ("4b66bbdef996342effdbafd74fd74032159a216d2d93ac1459591fd6b9c4b86c", "50"),
    ("medium", 7, "none"): (
        "2eef2dcf923c00b1a316d4bb9c0889c87783ffc43f4ffdc7059b0ca0ecc687cb",
        "80",
    ),
    ("hard", 5, "all"): ("55a285104f8b34be2f6a1cc8d16c9e95239c41441e37f7e6c7bf868595b02e8f", "20"),
    ("easy", 2, "camera"): (
        "5e686288273f3151e7fc7e771e21aec5ef33af9d8462425b8f772fbf0d10946f",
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
