"""Games replay byte for byte across changes of the code's layout: the trace digests below were
recorded from the hand-tuned strokes (which no search rewrites), so any change to physics,
sensing or decisions shows here. Update them only for a change meant to alter games."""

import hashlib
import subprocess
import sys

import pytest

from stroke_search.loop.hand import HAND_DIR

GOLDEN = {
    ("hard", 3, "none"): ("84332e8a4b4b145e7e7443bb8200e5903ded190acd477b2f29bc14933e28967a", "60"),
    ("medium", 7, "none"): (
        "3b8778ab21e7012481e3ea043d691f11afcf822a5ceac9beb1700811c792f90f",
        "70",
    ),
    ("hard", 5, "all"): ("03b9e8dfc4a19803ba657122928b46d6b897e9f89338eca08e696764b60980b3", "20"),
    ("easy", 2, "camera"): (
        "205026ffad18a50d2973af227fb48bf65b7a5c6ec2b23895f0dd5c4a5f018d44",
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
