"""Games replay byte for byte across changes of the code's layout: the trace digests below were
recorded from the hand-tuned strokes (which no search rewrites), so any change to physics,
sensing or decisions shows here. Update them only for a change meant to alter games, or
the trace's layout.

The trace gained its ``ball`` and ``event`` columns after these games were first recorded;
without those two columns each trace is byte for byte the one recorded before, whose digests
were 84332e8a..., 3b8778ab..., 03b9e8df... and 205026ff... in the order below."""

import hashlib
import subprocess
import sys

import pytest

from stroke_search.loop.hand import HAND_DIR

GOLDEN = {
    ("hard", 3, "none"): ("34e765b9a4188e6d8bbd667b6a7a04a3c52eedb2f773e93df728015eaaf4d38e", "60"),
    ("medium", 7, "none"): (
        "95ef23dd223f4edc2e0e233043c144c91105953f90411159d2d7b7aee07cdd3e",
        "70",
    ),
    ("hard", 5, "all"): ("a0839def6f6bac9b495b44aded9b49e484c10e485a0a0143645947813717d794", "20"),
    ("easy", 2, "camera"): (
        "3eee9c08ac434db7b50767776ddd74580484ea8394093e2b9e3b0c7352b7d6a0",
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
