"""The README's score table: whole games over seeds, for each level and rule set.

    python benchmarks/scores.py [--strokes DIR] [--seeds 0:20] [--levels easy,medium,hard]
                                [--rules final,report]

Each game is exactly what ``batter-play --level L --rules R --seed S --strokes DIR`` plays.
"""

from __future__ import annotations

import argparse
import os
import sys

sys.path.insert(0, os.path.join(os.path.dirname(__file__), ".."))

import numpy as np

from batter.fsm import Robot
from batter.strokes import DEFAULT_DIR, load_dir
from batter.world.game import Game
from batter.world.levels import get_level


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--strokes", default=str(DEFAULT_DIR))
    ap.add_argument("--seeds", default="0:20", help="start:stop")
    ap.add_argument("--levels", default="easy,medium,hard")
    ap.add_argument("--rules", default="final,report")
    a = ap.parse_args()
    lo, hi = (int(v) for v in a.seeds.split(":"))
    tables = load_dir(a.strokes)
    print("| rules | level | mean | min | penalties | outcomes |")
    print("| --- | --- | --- | --- | --- | --- |")
    for rules in a.rules.split(","):
        for name in a.levels.split(","):
            level = get_level(name, rules)
            scores, penalties, outcomes = [], 0.0, {}
            for seed in range(lo, hi):
                r = Game(level, Robot(tables, level), seed=seed).run()
                scores.append(r.score)
                penalties += r.penalties.total
                for b in r.balls:
                    key = b.outcome.value + (f" by {b.goalie}" if b.goalie else "")
                    outcomes[key] = outcomes.get(key, 0) + 1
            text = ", ".join(f"{k} {v}" for k, v in sorted(outcomes.items()))
            print(
                f"| {rules} | {name} | {np.mean(scores):.1f} | {min(scores):.0f} | {penalties:.2f} | {text} |",
                flush=True,
            )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
