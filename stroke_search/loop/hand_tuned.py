"""The report's three hand-tuned strokes, the baseline that searched strokes must beat."""

from __future__ import annotations

import math

from batter.world import tx90l

HALF_PI = math.pi / 2
PRE_STROKE_FRAMES = 20
"""Frames to move from the rest pose to a prestroke pose (0.4 s). Joint 6 of the right stroke
turns 1.6 rad; its viscous friction (2 N m s/rad) against its 10 N m torque limit caps it near
5 rad/s, so 0.3 s would saturate it and leave it lagging at the swing."""

HAND_TUNED: dict[str, dict[str, list[float]]] = {
    "left": {
        "prestroke": [1.0, -1.08, 1.187, HALF_PI, 0.0, 0.0],
        "poststroke": [2.0, -1.08, 1.187, HALF_PI, 0.0, 0.0],
    },
    "center": {
        "prestroke": [1.0, -0.98, 1.32, HALF_PI, 0.0, 0.0],
        "poststroke": [2.0, -0.98, 1.32, HALF_PI, 0.0, 0.0],
    },
    "right": {
        "prestroke": [1.0, -0.98, 1.40, 1.67, 0.0, 1.6],
        "poststroke": [2.0, -0.98, 1.40, 1.67, 0.0, 1.6],
    },
}
FRAMES = {"pre_stroke": PRE_STROKE_FRAMES, "stroke": 22, "pre_recover": 10, "recover": 25}


def hand_waypoints(name: str) -> dict[str, list[float]]:
    """All four waypoints of a hand-tuned stroke, recovering as the report's robot did."""
    w = dict(HAND_TUNED[name])
    w["prerecovery"] = [float(v) for v in tx90l.PRE_RECOVERY]
    w["postrecovery"] = [float(v) for v in tx90l.HOME]
    return w
