"""Stroke tables: the contract between the stroke search and the robot that plays.

A stroke table is one JSON file. It holds the stroke's waypoints and frame counts, which with
the motion queue define the exact setpoints played, and what rollouts measured about it: where
and when the ball crosses each goalie line and the goal line, with spread, and its success rate
under noise. Times are measured from the first setpoint of the stroke's setup (the decision).
"""

from __future__ import annotations

import json
import math
import os
import tempfile
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from batter.errors import BatterError
from batter.motion import Segment
from batter.world import tx90l
from batter.world.model import CONTROL_DT

SCHEMA_VERSION = 1
DEFAULT_DIR = Path(__file__).resolve().parent.parent / "strokes"
"""The shipped stroke tables."""
HOLD_FRAMES = 5
"""Control steps the arm holds its prestroke pose before swinging, to settle (0.1 s)."""
LINES_X = (2.0, 2.5, 3.0, 3.25)
"""The goalie lines and the goal line (m) whose crossings a table records."""
WAYPOINTS = ("prestroke", "poststroke", "prerecovery", "postrecovery")
FRAME_KEYS = ("pre_stroke", "stroke", "pre_recover", "recover")


@dataclass(frozen=True)
class Crossing:
    """Where and when the ball crosses one line x = const, over the rollouts that reached it."""

    x: float
    """The line (m)."""
    t: float
    """Mean time from the decision (start of setup) to the crossing (s)."""
    t_std: float
    """Standard deviation of that time (s)."""
    y: float
    """Mean crossing y (m)."""
    y_std: float
    """Standard deviation of the crossing y (m)."""
    reached: float
    """Fraction of rollouts that crossed this line (1)."""


@dataclass(frozen=True)
class StrokeTable:
    """One stroke: how to play it and what it does."""

    name: str
    waypoints: dict[str, list[float]]
    """prestroke, poststroke, prerecovery, postrecovery poses, joints 1..6 (rad)."""
    frames: dict[str, int]
    """Control steps of the pre_stroke, stroke, pre_recover and recover moves."""
    crossings: tuple[Crossing, ...]
    """One per line of LINES_X, in order."""
    success_rate: float
    """Fraction of noisy rollouts that scored (1)."""
    rollouts: int
    """Rollouts behind the figures."""
    noise: str
    """Noise preset of the rollouts."""
    kind: str = "searched"
    """'hand-tuned' or 'searched'."""
    target_y: float | None = None
    """Goal-line y the stroke was searched for (m)."""
    ball_speed: float = 0.0
    """Mean ball speed at the first goalie line (m/s)."""
    contact_time: float = 0.0
    """Mean time from the decision to first bat contact (s)."""
    hold_frames: int = HOLD_FRAMES
    cost: dict[str, float] = field(default_factory=dict)
    """Cost terms of the search, if any."""
    provenance: dict[str, Any] = field(default_factory=dict)
    schema_version: int = SCHEMA_VERSION

    @property
    def setup_time(self) -> float:
        """Time from the decision to the first setpoint of the swing (s)."""
        return (self.frames["pre_stroke"] + self.hold_frames) * CONTROL_DT

    def pose(self, name: str) -> np.ndarray:
        return np.array(self.waypoints[name], dtype=float)

    def crossing(self, x: float) -> Crossing:
        for c in self.crossings:
            if abs(c.x - x) < 1e-9:
                return c
        raise BatterError(f"stroke {self.name!r} has no crossing at x = {x}")

    def segments(self, start: np.ndarray) -> list[Segment]:
        """The whole program from ``start`` (the arm's pose at the decision) back to rest."""
        pre, post = self.pose("prestroke"), self.pose("poststroke")
        prerec, postrec = self.pose("prerecovery"), self.pose("postrecovery")
        f = self.frames
        return [
            Segment(np.array(start, dtype=float), pre, f["pre_stroke"], "pre_stroke"),
            Segment(pre, pre, self.hold_frames, "pre_stroke"),
            Segment(pre, post, f["stroke"], "stroke"),
            Segment(post, prerec, f["pre_recover"], "pre_recover"),
            Segment(prerec, postrec, f["recover"], "recover"),
        ]

    def to_json(self) -> dict[str, Any]:
        d = asdict(self)
        d["crossings"] = [asdict(c) for c in self.crossings]
        return d


def validate(data: Any, source: str) -> StrokeTable:
    """Build a StrokeTable from parsed JSON, or raise BatterError saying what is wrong."""

    def bad(why: str) -> BatterError:
        return BatterError(f"malformed stroke table {source}: {why}")

    if not isinstance(data, dict):
        raise bad("top level must be an object")
    version = data.get("schema_version")
    if version != SCHEMA_VERSION:
        raise bad(f"schema_version {version!r}, expected {SCHEMA_VERSION}")
    for key in ("name", "waypoints", "frames", "crossings", "success_rate", "rollouts", "noise"):
        if key not in data:
            raise bad(f"missing field {key!r}")
    waypoints = data["waypoints"]
    if not isinstance(waypoints, dict):
        raise bad("waypoints must be an object")
    for w in WAYPOINTS:
        q = waypoints.get(w)
        if not isinstance(q, list) or len(q) != tx90l.N_JOINTS:
            raise bad(f"waypoint {w!r} must be a list of {tx90l.N_JOINTS} numbers")
        if not all(isinstance(v, (int, float)) and math.isfinite(v) for v in q):
            raise bad(f"waypoint {w!r} has a non-number")
        arr = np.array(q, dtype=float)
        outside = np.flatnonzero((arr < tx90l.JOINT_LOWER) | (arr > tx90l.JOINT_UPPER))
        if outside.size:
            j = int(outside[0])
            raise bad(
                f"waypoint {w!r} joint {j + 1} = {arr[j]:.4f} rad is outside "
                f"[{tx90l.JOINT_LOWER[j]:.4f}, {tx90l.JOINT_UPPER[j]:.4f}]"
            )
    frames = data["frames"]
    if not isinstance(frames, dict):
        raise bad("frames must be an object")
    for k in FRAME_KEYS:
        v = frames.get(k)
        if not isinstance(v, int) or v < 1:
            raise bad(f"frames[{k!r}] must be a positive integer")
    raw = data["crossings"]
    if not isinstance(raw, list) or len(raw) != len(LINES_X):
        raise bad(f"crossings must list the {len(LINES_X)} lines x = {LINES_X}")
    crossings = []
    for c, x in zip(raw, LINES_X, strict=True):
        try:
            crossing = Crossing(
                **{k: float(c[k]) for k in ("x", "t", "t_std", "y", "y_std", "reached")}
            )
        except (KeyError, TypeError, ValueError) as e:
            raise bad(f"crossing at x = {x}: {e}") from None
        if abs(crossing.x - x) > 1e-9:
            raise bad(f"crossing at x = {crossing.x}, expected {x}")
        crossings.append(crossing)
    try:
        table = StrokeTable(
            name=str(data["name"]),
            waypoints={w: [float(v) for v in waypoints[w]] for w in WAYPOINTS},
            frames={k: int(frames[k]) for k in FRAME_KEYS},
            crossings=tuple(crossings),
            success_rate=float(data["success_rate"]),
            rollouts=int(data["rollouts"]),
            noise=str(data["noise"]),
            kind=str(data.get("kind", "searched")),
            target_y=None if data.get("target_y") is None else float(data["target_y"]),
            ball_speed=float(data.get("ball_speed", 0.0)),
            contact_time=float(data.get("contact_time", 0.0)),
            hold_frames=int(data.get("hold_frames", HOLD_FRAMES)),
            cost={str(k): float(v) for k, v in dict(data.get("cost", {})).items()},
            provenance=dict(data.get("provenance", {})),
        )
    except (TypeError, ValueError) as e:
        raise bad(str(e)) from None
    if not 0.0 <= table.success_rate <= 1.0:
        raise bad("success_rate must be within [0, 1]")
    if table.hold_frames < 0:
        raise bad("hold_frames must not be negative")
    return table


def load(path: Path) -> StrokeTable:
    try:
        data = json.loads(Path(path).read_text())
    except FileNotFoundError:
        raise BatterError(f"no stroke table at {path}") from None
    except (OSError, ValueError, RecursionError) as e:  # ValueError: bad JSON or bad UTF-8
        raise BatterError(f"malformed stroke table {path}: {e}") from None
    return validate(data, str(path))


def default_dir(challenge: str = "none") -> Path:
    """Where the shipped strokes for playing under ``challenge`` are: ``strokes/<challenge>``
    when strokes were searched under that challenge's preset, else ``strokes/``."""
    d = DEFAULT_DIR / challenge
    return d if challenge != "none" and d.is_dir() and any(d.glob("*.json")) else DEFAULT_DIR


def load_dir(directory: Path | str = DEFAULT_DIR) -> list[StrokeTable]:
    """Every stroke table (``*.json``) directly in ``directory``, sorted by name."""
    d = Path(directory)
    if not d.is_dir():
        raise BatterError(f"stroke directory {d} does not exist")
    tables = [load(p) for p in sorted(d.glob("*.json"))]
    if not tables:
        raise BatterError(f"no stroke tables (*.json) in {d}")
    names = [t.name for t in tables]
    if len(set(names)) != len(names):
        raise BatterError(f"stroke directory {d} has two tables with one name")
    rest = tables[0].pose("postrecovery")
    for t in tables[1:]:
        if not np.allclose(t.pose("postrecovery"), rest, atol=1e-6):
            # The robot waits in one rest pose; each table's timing assumes it starts there.
            raise BatterError(
                f"stroke tables in {d} rest in different poses ({tables[0].name} and {t.name})"
            )
    return tables


def save(table: StrokeTable, path: Path) -> None:
    """Write atomically: a temporary file in the same directory, then a rename."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
    try:
        with os.fdopen(fd, "w") as f:
            json.dump(table.to_json(), f, indent=2)
            f.write("\n")
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise
