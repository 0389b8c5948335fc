"""Search every shipped target and install the winners into ``strokes/``.

    python -m stroke_search.ship [--trials 500] [--seed 0] [--runs runs/ship]
                                 [--targets left center right ...] [--noise default]
                                 [--strokes DIR]

With a challenge's noise preset (``--noise encoders --strokes strokes/encoders``) it ships the
strokes ``batter-play --challenge encoders`` plays with.

Each target is one ``batter-search`` run folder under ``--runs`` (strokes searched from the
report's rest pose); each winner is then re-measured from the READY rest pose, where the robot
waits, and its table written into the stroke directory.
"""

from __future__ import annotations

import shutil
import sys
from pathlib import Path

from batter.cli import ArgumentParser, non_negative_int, positive_int, run
from batter.strokes import DEFAULT_DIR, load, save
from batter.world import tx90l
from stroke_search.cli import main as search_main
from stroke_search.noise import get_preset
from stroke_search.remeasure import remeasure
from stroke_search.search import parse_target

SHIPPED_TARGETS = ("left", "center", "right", "0.8", "0.35", "-0.35", "-0.8")
"""Targets of the shipped strokes: the three named ones, and four more that open more holes."""


def ship(argv: list[str] | None) -> int:
    ap = ArgumentParser(prog="ship", description="Search the shipped targets; install the winners.")
    ap.add_argument("--trials", type=positive_int, default=500)
    ap.add_argument("--seed", type=non_negative_int, default=0)
    ap.add_argument("--runs", type=Path, default=Path("runs/ship"))
    ap.add_argument("--strokes", type=Path, default=DEFAULT_DIR)
    ap.add_argument("--targets", nargs="+", default=list(SHIPPED_TARGETS))
    ap.add_argument("--noise", default="default", help="noise preset of searches and tables")
    ap.add_argument(
        "--warm-start",
        type=Path,
        help="a stroke directory whose search_<target>.json each search tries first",
    )
    ap.add_argument(
        "--rest",
        default="home",
        help="rest pose the searches start from: home (then moved to ready) or ready",
    )
    a = ap.parse_args(argv)
    get_preset(a.noise)
    for target in a.targets:
        name, _ = parse_target(target)
        out = a.runs / name
        if out.exists():
            shutil.rmtree(out)
        warm = []
        if a.warm_start is not None:
            warm = ["--warm-start", str(a.warm_start / f"search_{name}.json")]
        code = search_main(
            [
                *warm,
                "--target",
                target,
                "--trials",
                str(a.trials),
                "--seed",
                str(a.seed),
                "--out",
                str(out),
                "--noise",
                a.noise,
                "--rest",
                a.rest,
                "--quiet",
            ]
        )
        if code != 0:
            print(f"search for {target} failed ({code})", file=sys.stderr)
            return code
        # Searched from the report's rest pose, played from READY: re-measure from there.
        (winner,) = remeasure(
            [load(out / "strokes" / f"search_{name}.json")], tx90l.READY, a.noise, 64, a.seed + 1
        )
        save(winner, a.strokes / f"{winner.name}.json")
        g = winner.crossings[-1]
        print(
            f"installed {winner.name}: goal line y {g.y:+.3f} ± {g.y_std:.3f} m, "
            f"{winner.ball_speed:.2f} m/s, setup {winner.setup_time:.2f} s",
            flush=True,
        )
    return 0


def main(argv: list[str] | None = None) -> int:
    return run("ship", lambda: ship(argv))


if __name__ == "__main__":
    raise SystemExit(main())
