"""Measure stroke tables again, optionally from another rest pose (``batter-remeasure``).

The swing (prestroke -> poststroke -> prerecovery) is kept; the moves from and back to the
rest pose get frame counts for the new rest; every figure of the table is measured again.
"""

from __future__ import annotations

import dataclasses

import numpy as np

from batter.strokes.motion import frames_for_move
from batter.strokes.table import Stroke, StrokeTable
from stroke_search.engine.measure import measure
from stroke_search.engine.noise import get_preset
from stroke_search.engine.rollout import RolloutEngine
from stroke_search.loop.cost import stroke_cost


def moved(table: Stroke, rest: np.ndarray) -> Stroke:
    """``table``'s swing from and back to ``rest``: the moves there get frame counts of their
    own; everything else (its hold included) stays."""
    w = dict(table.waypoints)
    w["postrecovery"] = [float(v) for v in rest]
    f = dict(table.frames)
    f["pre_stroke"] = frames_for_move(rest, table.pose("prestroke"))
    f["recover"] = frames_for_move(table.pose("prerecovery"), rest)
    return dataclasses.replace(table.stroke(), waypoints=w, frames=f)


def remeasure(
    tables: list[StrokeTable], rest: np.ndarray, noise: str, rollouts: int, seed: int
) -> list[StrokeTable]:
    specs = [moved(t, rest) for t in tables]
    engine = RolloutEngine(rest=rest, ground=get_preset(noise).has_ground)
    new, results = measure(engine, specs, noise, rollouts, seed)
    out = []
    for old, t, r in zip(tables, new, results, strict=True):
        cost = stroke_cost(r, t.target_y if t.target_y is not None else 0.0).as_dict()
        # The old verdict judged the old measurement; a new one is not judged.
        kept = {k: v for k, v in old.provenance.items() if k != "verdict"}
        provenance = {
            **kept,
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
