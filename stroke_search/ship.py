"""Search every shipped target and install the winners into ``strokes/``.

    python -m stroke_search.ship [--trials 500] [--seed 0] [--runs runs/ship]
                                 [--targets left center right ...]

Each target is one ``batter-search`` run folder under ``--runs``; each winner's table is
copied into the stroke directory under the target's name.
"""

from __future__ import annotations

import shutil
import sys
from pathlib import Path

from batter.cli import ArgumentParser, non_negative_int, positive_int, run
from batter.strokes import DEFAULT_DIR, load
from stroke_search.cli import main as search_main
from stroke_search.search import parse_target

SHIPPED_TARGETS = ("left", "center", "right", "0.8", "0.35", "-0.35", "-0.8")


def ship(argv: list[str] | None) -> int:
    ap = ArgumentParser(prog="ship", description="Search the shipped targets; install the winners.")
    ap.add_argument("--trials", type=positive_int, default=500)
    ap.add_argument("--seed", type=non_negative_int, default=0)
    ap.add_argument("--runs", type=Path, default=Path("runs/ship"))
    ap.add_argument("--strokes", type=Path, default=DEFAULT_DIR)
    ap.add_argument("--targets", nargs="+", default=list(SHIPPED_TARGETS))
    a = ap.parse_args(argv)
    for target in a.targets:
        name, _ = parse_target(target)
        out = a.runs / name
        if out.exists():
            shutil.rmtree(out)
        code = search_main(
            [
                "--target",
                target,
                "--trials",
                str(a.trials),
                "--seed",
                str(a.seed),
                "--out",
                str(out),
                "--quiet",
            ]
        )
        if code != 0:
            print(f"search for {target} failed ({code})", file=sys.stderr)
            return code
        table = out / "strokes" / f"search_{name}.json"
        winner = load(table)
        shutil.copy(table, a.strokes / table.name)
        print(
            f"installed {winner.name}: goal line y {winner.crossings[-1].y:+.3f} ± "
            f"{winner.crossings[-1].y_std:.3f} m, {winner.ball_speed:.2f} m/s",
            flush=True,
        )
    return 0


def main(argv: list[str] | None = None) -> int:
    return run("ship", lambda: ship(argv))


if __name__ == "__main__":
    raise SystemExit(main())
