"""Re-measure stroke tables in our world, optionally moving them to another rest pose.

    python -m stroke_search.remeasure DIR [--rest ready|home] [--rollouts 64] [--noise default]
                                         [--out DIR]

The swing (prestroke -> poststroke -> prerecovery) is kept; the moves from and back to the
rest pose get frame counts for the new rest; every figure of the table is measured again.
"""

from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np

from batter.cli import ArgumentParser, non_negative_int, positive_int, run
from batter.errors import choose
from batter.motion import frames_for_move
from batter.strokes import StrokeTable, load_dir, save
from batter.world import tx90l
from stroke_search.cost import stroke_cost
from stroke_search.measure import StrokeSpec, measure
from stroke_search.noise import get_preset
from stroke_search.rollout import RolloutEngine

RESTS = {"ready": tx90l.READY, "home": tx90l.HOME}


def moved(table: StrokeTable, rest: np.ndarray) -> StrokeSpec:
    w = dict(table.waypoints)
    w["postrecovery"] = [float(v) for v in rest]
    f = dict(table.frames)
    f["pre_stroke"] = frames_for_move(rest, table.pose("prestroke"))
    f["recover"] = frames_for_move(table.pose("prerecovery"), rest)
    return StrokeSpec(table.name, w, f, table.kind, table.target_y)


def remeasure(
    tables: list[StrokeTable], rest: np.ndarray, noise: str, rollouts: int, seed: int
) -> list[StrokeTable]:
    specs = [moved(t, rest) for t in tables]
    engine = RolloutEngine(rest=rest, ground=get_preset(noise).has_ground)
    new, results = measure(engine, specs, noise, rollouts, seed)
    out = []
    for old, t, r in zip(tables, new, results, strict=True):
        cost = stroke_cost(r, t.target_y if t.target_y is not None else 0.0).as_dict()
        provenance = {
            **old.provenance,
            "remeasured": {
                "rest": [float(v) for v in rest],
                "seed": seed,
                "rollouts": rollouts,
                "noise": noise,
            },
        }
        out.append(
            dataclasses.replace(
                t, cost={k: v for k, v in cost.items() if np.isfinite(v)}, provenance=provenance
            )
        )
    return out


def main(argv: list[str] | None = None) -> int:
    def body() -> int:
        ap = ArgumentParser(prog="remeasure", description=__doc__.splitlines()[0])
        ap.add_argument("directory", type=Path)
        ap.add_argument("--rest", default="ready")
        ap.add_argument("--rollouts", type=positive_int, default=64)
        ap.add_argument("--noise", default="default")
        ap.add_argument("--seed", type=non_negative_int, default=1)
        ap.add_argument("--out", type=Path)
        a = ap.parse_args(argv)
        rest = RESTS[choose("rest pose", a.rest, RESTS)]
        tables = remeasure(load_dir(a.directory), rest, a.noise, a.rollouts, a.seed)
        out = a.out or a.directory
        for t in tables:
            save(t, out / f"{t.name}.json")
            g = t.crossings[-1]
            print(
                f"{t.name}: goal y {g.y:+.3f} ± {g.y_std:.3f} m, success {t.success_rate:.2f}, "
                f"{t.ball_speed:.2f} m/s, setup {t.setup_time:.2f} s"
            )
        return 0

    return run("remeasure", body)


if __name__ == "__main__":
    raise SystemExit(main())
