"""The README's score tables: whole games over seeds, per level, rule set and challenge.

    python benchmarks/scores.py [--strokes DIR] [--seeds 0:20] [--levels easy,medium,hard]
                                [--rules final,report] [--challenges none,camera,...]
                                [--jobs N]

Each game is exactly what ``batter-play --level L --rules R --seed S --strokes DIR
--challenge C`` plays. ``--strokes`` may name one directory per challenge as
``C=DIR,C=DIR``; challenges not named use the first plain directory, or else the strokes
``batter-play --challenge C`` plays with (``strokes/C`` if it exists, else ``strokes/``).
"""

from __future__ import annotations

import argparse
import os
import sys

sys.path.insert(0, os.path.join(os.path.dirname(__file__), ".."))

import numpy as np

from batter.play.evaluate import GameSpec, play_many
from batter.strokes.table import default_dir
from batter.world.challenges import Challenge, get_challenge


def challenge_of(spec: str) -> Challenge:
    """``name`` or ``name@field=value@field=value``: a named challenge with other magnitudes
    (for instance ``encoders@encoder_offset=0.02`` or ``camera@camera_bias_px=4/2``)."""
    name, *changes = spec.split("@")
    values = {}
    for c in changes:
        k, v = c.split("=", 1)
        values[k] = tuple(float(x) for x in v.split("/")) if "/" in v else float(v)
    return get_challenge(name).with_overrides(**values)


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--strokes", default="")
    ap.add_argument("--seeds", default="0:20", help="start:stop")
    ap.add_argument("--levels", default="easy,medium,hard")
    ap.add_argument("--rules", default="final,report")
    ap.add_argument("--challenges", default="none")
    ap.add_argument("--jobs", type=int, default=os.cpu_count() or 1)
    a = ap.parse_args()
    lo, hi = (int(v) for v in a.seeds.split(":"))
    plain, per = "", {}
    for item in filter(None, a.strokes.split(",")):
        if "=" in item:
            k, v = item.split("=", 1)
            per[k] = v
        else:
            plain = item
    print(
        "| challenge | strokes | rules | level | mean | min | penalties | goals | blocked | wide | unplayed | first shot median / worst (s) |"
    )
    print("| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |")
    for challenge in a.challenges.split(","):
        base = challenge.split("@", 1)[0]
        strokes = per.get(challenge, plain or str(default_dir(get_challenge(base).strokes)))
        for rules in a.rules.split(","):
            for name in a.levels.split(","):
                specs = [
                    GameSpec(name, rules, s, (strokes,), challenge_of(challenge))
                    for s in range(lo, hi)
                ]
                rows = play_many(specs, a.jobs)
                scores = [r.score for r in rows]
                firsts = np.array([r.first_shot for r in rows])
                firsts = firsts[np.isfinite(firsts)]
                first = f"{np.median(firsts):.2f} / {firsts.max():.2f}" if firsts.size else "never"
                print(
                    f"| {challenge} | {strokes} | {rules} | {name} | {np.mean(scores):.1f} "
                    f"| {min(scores):.0f} | {sum(r.penalties for r in rows):.2f} "
                    f"| {sum(r.goals for r in rows)} | {sum(r.blocked for r in rows)} "
                    f"| {sum(r.wide for r in rows)} | {sum(r.unplayed for r in rows)} | {first} |",
                    flush=True,
                )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
