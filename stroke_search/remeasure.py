"""``batter-remeasure``: measure stroke tables again, optionally from another rest pose.

    batter-remeasure TABLE|DIR ... [--rest ready|home] [--rollouts 64] [--noise NAME]
                     [--seed 1] [--out DIR]

The swing (prestroke -> poststroke -> prerecovery) is kept; the moves from and back to the
rest pose get frame counts for the new rest; every figure of the table is measured again.
"""

from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np

from batter.cli import ArgumentParser, non_negative_int, positive_int, run
from batter.errors import BatterError, choose
from batter.motion import frames_for_move
from batter.strokes import StrokeTable, load, save
from batter.world import tx90l
from stroke_search.cost import stroke_cost
from stroke_search.measure import StrokeSpec, measure
from stroke_search.noise import PRESETS, get_preset
from stroke_search.rollout import RolloutEngine

RESTS = {"ready": tx90l.READY, "home": tx90l.HOME}
MAX_ROLLOUTS = 1024
"""Most rollouts per table: each holds a ball path in memory."""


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
        ap = ArgumentParser(prog="batter-remeasure", description=__doc__.splitlines()[0])
        ap.add_argument("sources", type=Path, nargs="+", help="stroke tables or directories")
        ap.add_argument("--rest", default="ready", help="ready (default) or home")
        ap.add_argument("--rollouts", type=positive_int, default=64)
        ap.add_argument("--noise", help="noise preset (default: each table's own, or 'default')")
        ap.add_argument("--seed", type=non_negative_int, default=1)
        ap.add_argument("--out", type=Path, help="directory to write into (default: in place)")
        a = ap.parse_args(argv)
        rest = RESTS[choose("rest pose", a.rest, RESTS)]
        if a.rollouts > MAX_ROLLOUTS:
            raise BatterError(f"--rollouts {a.rollouts} must be within 1..{MAX_ROLLOUTS}")
        found: list[tuple[Path, StrokeTable]] = []
        for src in a.sources:
            if src.is_dir():
                found += [(p.parent, load(p)) for p in sorted(src.glob("*.json")) if p.is_file()]
            else:
                found.append((src.parent, load(src)))
        if not found:
            raise BatterError("no stroke tables (*.json) in " + ", ".join(map(str, a.sources)))

        def noise_of(t: StrokeTable) -> str:
            return (
                get_preset(a.noise).name
                if a.noise
                else (t.noise if t.noise in PRESETS else "default")
            )

        tables = []
        for noise in sorted({noise_of(t) for _, t in found}):
            part = [t for _, t in found if noise_of(t) == noise]
            tables += remeasure(part, rest, noise, a.rollouts, a.seed)
        where = {t.name: d for d, t in found}
        for t in tables:
            out = a.out or where[t.name]
            save(t, out / f"{t.name}.json")
            g = t.crossings[-1]
            print(
                f"{t.name}: goal y {g.y:+.3f} ± {g.y_std:.3f} m, success {t.success_rate:.2f}, "
                f"{t.ball_speed:.2f} m/s, setup {t.setup_time:.2f} s"
            )
        return 0

    return run("batter-remeasure", body)


if __name__ == "__main__":
    raise SystemExit(main())
