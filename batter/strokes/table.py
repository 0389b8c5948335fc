"""Stroke tables: the contract between the stroke search and the robot that plays.

A stroke table is one JSON file. It holds the stroke's waypoints and frame counts, which with
the motion queue define the exact setpoints played, and what rollouts measured about it: where
and when the ball crosses each goalie line and the goal line, with spread, and its success rate
under noise. Times are measured from the first setpoint of the stroke's setup (the decision).

A table is strict JSON (no NaN or Infinity). What was not measured is ``null``: the crossing
of a line no rollout reached, the contact time of a stroke that never touched the ball; in
memory those are NaN. Every field is checked for its type and its physical range when a
table is loaded, so a table that loads plays: the bounds are the constants below.
"""

from __future__ import annotations

import json
import math
import os
import re
from dataclasses import asdict, dataclass, field, fields
from importlib.resources import files
from itertools import pairwise
from pathlib import Path
from typing import Any, NoReturn

import numpy as np

from batter.base.atomic import write_text
from batter.base.errors import TableError
from batter.base.reading import read_bytes, strict_json
from batter.strokes.motion import Segment
from batter.world import tx90l
from batter.world.model import CONTROL_DT, LINES_X, SCORING_BOX

SCHEMA_VERSION = 1
DEFAULT_DIR = Path(str(files("batter.strokes.shipped")))
"""The shipped stroke tables (package data; the top-level ``strokes/`` of a checkout)."""
HOLD_FRAMES = 5
"""Control steps the arm holds its prestroke pose before swinging, to settle (0.1 s)."""
"""The goalie lines and the goal line (m) whose crossings a table records."""
WAYPOINTS = ("prestroke", "poststroke", "prerecovery", "postrecovery")
FRAME_KEYS = ("pre_stroke", "stroke", "pre_recover", "recover")
KINDS = ("hand-tuned", "searched")

MAX_FRAMES = 500
"""Most control steps in one move of a stroke, the hold included (10 s at 50 Hz; the shipped
strokes use at most 28). The least is 1: the motion queue needs a frame to move in, and the
hold is the settling time that the robot's timing counts on."""
MAX_TIME = 60.0
"""Latest crossing or contact time from the decision, and the largest spread of one (s): the
longest game (easy) lasts 60 s."""
MAX_ABS_Y = 5.0
"""Largest crossing y either side, and the largest spread of one (m): the floor spans 2 m
either side of the centre line, so a ball out here has fallen off the world."""
MAX_TARGET_Y = SCORING_BOX[1][1]
"""Largest target y either side (m): the goal mouth's half width."""
MAX_BALL_SPEED = 100.0
"""Fastest mean ball speed a table may claim (m/s): twenty times what the arm gives a ball."""
MAX_ROLLOUTS = 1_000_000
"""Most rollouts a table may claim (1): far over any search's budget (64 for a shipped one)."""
MAX_COST_TERMS = 64
"""Most cost terms a table may hold (1)."""
MAX_TABLE_BYTES = 1 << 20
"""Largest table file read (bytes); a shipped table is under 4 kB."""
NAME_PATTERN = re.compile(r"[A-Za-z0-9][A-Za-z0-9_.+-]{0,63}")
"""A stroke's name (and its noise preset's, and a cost term's): it names files, so no path
separators and no leading dot, 1 to 64 characters."""
UNMEASURED = ("t", "t_std", "y", "y_std")
"""Crossing fields that are ``null`` (NaN in memory) when no rollout reached the line."""


@dataclass(frozen=True)
class Crossing:
    """Where and when the ball crosses one line x = const, over the rollouts that reached it.
    With ``reached`` 0 the rest is NaN."""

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
class Stroke:
    """How to play one stroke: its poses and frame counts, which with the motion queue define
    the exact setpoints played. A search builds these; measuring one makes a StrokeTable."""

    name: str
    waypoints: dict[str, list[float]]
    """prestroke, poststroke, prerecovery, postrecovery poses, joints 1..6 (rad)."""
    frames: dict[str, int]
    """Control steps of the pre_stroke, stroke, pre_recover and recover moves."""
    kind: str = "searched"
    """'hand-tuned' or 'searched'."""
    target_y: float | None = None
    """Goal-line y the stroke was searched for (m)."""
    hold_frames: int = HOLD_FRAMES
    """Control steps the arm holds its prestroke pose before the swing."""

    @property
    def setup_time(self) -> float:
        """Time from the decision to the first setpoint of the swing (s)."""
        return self.swing_start * CONTROL_DT

    @property
    def swing_start(self) -> int:
        """Control step, from the decision, at which the swing begins."""
        return self.frames["pre_stroke"] + self.hold_frames

    def pose(self, name: str) -> np.ndarray:
        return np.array(self.waypoints[name], dtype=float)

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

    def stroke(self) -> Stroke:
        """Just how to play it (a table without its measurements)."""
        return Stroke(
            self.name, self.waypoints, self.frames, self.kind, self.target_y, self.hold_frames
        )

    def measured(self, **figures: Any) -> StrokeTable:
        """This stroke with what rollouts measured of it."""
        return StrokeTable(
            name=self.name,
            waypoints=self.waypoints,
            frames=self.frames,
            kind=self.kind,
            target_y=self.target_y,
            hold_frames=self.hold_frames,
            **figures,
        )


@dataclass(frozen=True, kw_only=True)
class StrokeTable(Stroke):
    """One stroke: how to play it and what it does."""

    crossings: tuple[Crossing, ...]
    """One per line of LINES_X, in order."""
    success_rate: float
    """Fraction of noisy rollouts that scored (1)."""
    rollouts: int
    """Rollouts behind the figures."""
    noise: str
    """Noise preset of the rollouts."""
    ball_speed: float = 0.0
    """Mean ball speed at the first goalie line (m/s)."""
    contact_time: float = 0.0
    """Mean time from the decision to first bat contact (s); NaN if the bat never touched it."""
    cost: dict[str, float] = field(default_factory=dict)
    """Cost terms of the search, if any."""
    provenance: dict[str, Any] = field(default_factory=dict)
    schema_version: int = SCHEMA_VERSION

    def crossing(self, x: float) -> Crossing:
        for c in self.crossings:
            if abs(c.x - x) < 1e-9:
                return c
        raise TableError(f"stroke {self.name!r} has no crossing at x = {x}")

    def to_json(self) -> dict[str, Any]:
        """The table as JSON values; what was not measured (NaN) is None."""
        d = asdict(self)
        d["crossings"] = [
            {k: None if k in UNMEASURED and _nan(v) else v for k, v in asdict(c).items()}
            for c in self.crossings
        ]
        if _nan(self.contact_time):
            d["contact_time"] = None
        return d


def _nan(v: object) -> bool:
    return isinstance(v, float) and math.isnan(v)


class _Bad(Exception):
    """What is wrong with a table, in words."""


def _fail(why: str) -> NoReturn:
    raise _Bad(why)


def _number(v: object, what: str, lo: float, hi: float) -> float:
    """``v`` as a float if it is a JSON number within [lo, hi]."""
    # bool is an int to Python, not a number to anyone writing JSON.
    if isinstance(v, bool) or not isinstance(v, (int, float)):
        _fail(f"{what} must be a number, not {_kind(v)}")
    if isinstance(v, float) and not math.isfinite(v):
        _fail(f"{what} must be finite, not {v}")
    # Checked before float(): a 400-digit integer compares exactly but overflows a float.
    if not (lo <= v <= hi):
        shown = f"{v:.6g}" if isinstance(v, float) else _show(v)
        _fail(f"{what} = {shown} is outside [{lo:g}, {hi:g}]")
    try:
        return float(v)
    except OverflowError:  # an integer within unbounded limits, too large for a float
        _fail(f"{what} = huge is not a finite number")


def _integer(v: object, what: str, lo: int, hi: int) -> int:
    if isinstance(v, bool) or not isinstance(v, int):
        _fail(f"{what} must be an integer, not {_kind(v)}")
    if not (lo <= v <= hi):
        _fail(f"{what} must be a positive integer of at most {hi}")
    return v


def _label(v: object, what: str) -> str:
    if not isinstance(v, str):
        _fail(f"{what} must be a string, not {_kind(v)}")
    if NAME_PATTERN.fullmatch(v) is None:
        _fail(f"{what} {_show(v)} must be 1 to 64 letters, digits or _ . + - (no leading dot)")
    return v


def _show(v: object) -> str:
    """``v`` for a one-line message: huge or long values cut short."""
    if isinstance(v, int) and not isinstance(v, bool) and abs(v) >= 10**15:
        return "huge"
    text = repr(v)
    return text if len(text) <= 40 else text[:37] + "..."


def _kind(v: object) -> str:
    names = {bool: "true/false", int: "an integer", float: "a number", str: "a string"}
    names |= {list: "a list", dict: "an object", type(None): "null"}
    return names.get(type(v), type(v).__name__)


def _object(v: object, what: str) -> dict[str, Any]:
    if not isinstance(v, dict):
        _fail(f"{what} must be an object, not {_kind(v)}")
    return v


def _crossing(c: object, x: float) -> Crossing:
    where = f"crossing at x = {x}"
    c = _object(c, where)
    _known(c, {"x", "reached", *UNMEASURED}, where)
    for k in ("x", "reached", *UNMEASURED):
        if k not in c:
            _fail(f"{where}: missing field {k!r}")
    cx = _number(c["x"], f"{where}: x", -math.inf, math.inf)
    if abs(cx - x) > 1e-9:
        _fail(f"crossing at x = {cx}, expected {x}")
    reached = _number(c["reached"], f"{where}: reached", 0.0, 1.0)
    bounds = {"t": (0.0, MAX_TIME), "t_std": (0.0, MAX_TIME)}
    bounds |= {"y": (-MAX_ABS_Y, MAX_ABS_Y), "y_std": (0.0, MAX_ABS_Y)}
    values = {}
    for k in UNMEASURED:
        if reached == 0.0:
            if c[k] is not None:
                _fail(f"{where}: no rollout reached it, so {k} must be null")
            values[k] = math.nan
        else:
            values[k] = _number(c[k], f"{where}: {k}", *bounds[k])
    return Crossing(cx, values["t"], values["t_std"], values["y"], values["y_std"], reached)


def _known(d: dict[str, Any], known: set[str], where: str) -> None:
    """A field the schema does not have is refused, not ignored: it is a typo or another
    program's, and either way the table does not say what its writer meant."""
    extra = sorted(set(d) - known)
    if extra:
        _fail(f"unknown fields in {where}: {', '.join(repr(k[:40]) for k in extra[:5])}")


def _table(data: object) -> StrokeTable:
    """The table ``data`` (parsed JSON) describes, or _Bad saying what is wrong."""
    d = _object(data, "top level")
    if "schema_version" not in d:
        _fail(f"missing field 'schema_version' (this is version {SCHEMA_VERSION})")
    version = d["schema_version"]
    if isinstance(version, bool) or version != SCHEMA_VERSION:
        _fail(f"schema_version {_show(version)}, expected {SCHEMA_VERSION}")
    for key in ("name", "waypoints", "frames", "crossings", "success_rate", "rollouts", "noise"):
        if key not in d:
            _fail(f"missing field {key!r}")
    _known(d, {f.name for f in fields(StrokeTable)} | {"schema_version"}, "the top level")
    waypoints = _object(d["waypoints"], "waypoints")
    _known(waypoints, set(WAYPOINTS), "waypoints")
    poses = {}
    for w in WAYPOINTS:
        q = waypoints.get(w)
        if not isinstance(q, list) or len(q) != tx90l.N_JOINTS:
            _fail(f"waypoint {w!r} must be a list of {tx90l.N_JOINTS} numbers")
        poses[w] = [
            _number(v, f"waypoint {w!r} joint {j + 1} (rad)", lo, hi)
            for j, (v, lo, hi) in enumerate(
                zip(q, tx90l.JOINT_LOWER.tolist(), tx90l.JOINT_UPPER.tolist(), strict=True)
            )
        ]
    frames = _object(d["frames"], "frames")
    _known(frames, set(FRAME_KEYS), "frames")
    counts = {k: _integer(frames.get(k), f"frames[{k!r}]", 1, MAX_FRAMES) for k in FRAME_KEYS}
    raw = d["crossings"]
    if not isinstance(raw, list) or len(raw) != len(LINES_X):
        _fail(f"crossings must list the {len(LINES_X)} lines x = {LINES_X}")
    crossings = tuple(_crossing(c, x) for c, x in zip(raw, LINES_X, strict=True))
    # A ball reaches each line after the one before it: lines every rollout reached must say
    # so (a mean over fewer rollouts at a farther line may lean to the fast ones).
    whole = [c for c in crossings if c.reached == 1.0]
    for a, b in pairwise(whole):
        if not b.t > a.t:
            _fail(f"the ball crosses x = {b.x} at t = {b.t} s, not after x = {a.x} (t = {a.t} s)")
    target = d.get("target_y")
    contact = d.get("contact_time", 0.0)
    if (
        contact is not None
        and whole
        and _number(contact, "contact_time", 0.0, MAX_TIME) >= whole[0].t
    ):
        _fail(f"contact_time {contact} s is not before the ball crosses x = {whole[0].x}")
    cost = _object(d.get("cost", {}), "cost")
    if len(cost) > MAX_COST_TERMS:
        _fail(f"cost has {len(cost)} terms, more than {MAX_COST_TERMS}")
    kind = d.get("kind", "searched")
    if kind not in KINDS:
        _fail(f"kind {_show(kind)} must be one of {', '.join(KINDS)}")
    return StrokeTable(
        name=_label(d["name"], "name"),
        waypoints=poses,
        frames=counts,
        crossings=crossings,
        success_rate=_number(d["success_rate"], "success_rate", 0.0, 1.0),
        rollouts=_integer(d["rollouts"], "rollouts", 1, MAX_ROLLOUTS),
        noise=_label(d["noise"], "noise"),
        kind=kind,
        target_y=(
            None if target is None else _number(target, "target_y", -MAX_TARGET_Y, MAX_TARGET_Y)
        ),
        ball_speed=_number(d.get("ball_speed", 0.0), "ball_speed", 0.0, MAX_BALL_SPEED),
        contact_time=(
            math.nan if contact is None else _number(contact, "contact_time", 0.0, MAX_TIME)
        ),
        hold_frames=_integer(d.get("hold_frames", HOLD_FRAMES), "hold_frames", 1, MAX_FRAMES),
        cost={
            _label(k, "cost term"): _number(v, f"cost[{k!r}]", -math.inf, math.inf)
            for k, v in cost.items()
        },
        provenance=_object(d.get("provenance", {}), "provenance"),
    )


def validate(data: Any, source: str) -> StrokeTable:
    """Build a StrokeTable from parsed JSON, or raise BatterError saying what is wrong."""
    try:
        return _table(data)
    except _Bad as e:
        raise TableError(f"malformed stroke table {source}: {e}") from None


def _read(path: Path) -> bytes:
    """The bytes of a regular file, refusing others (a FIFO would block, a device not end)."""
    return read_bytes(path, "stroke table", MAX_TABLE_BYTES, TableError)


def load(path: Path) -> StrokeTable:
    raw = _read(Path(path))
    try:
        data = strict_json(raw.decode("utf-8"))
    except (ValueError, RecursionError) as e:  # ValueError: bad JSON, bad UTF-8, NaN
        raise TableError(f"malformed stroke table {path}: {e}") from None
    return validate(data, str(path))


def default_dir(challenge: str = "none") -> Path:
    """Where the shipped strokes for playing under ``challenge`` are: ``strokes/<challenge>``
    when strokes were searched under that challenge's preset, else ``strokes/``."""
    d = DEFAULT_DIR / challenge
    return d if challenge != "none" and d.is_dir() and table_files(d) else DEFAULT_DIR


def table_files(directory: Path) -> list[Path]:
    """The entries of ``directory`` that name stroke tables (``*.json``, not hidden), sorted.
    Each must be one: an entry so named that is a folder or a broken link is refused when it
    is loaded, by every command alike, rather than skipped by some. Hidden files are not
    tables: a writer killed before its rename leaves its temporary under a hidden name
    (``batter.base.atomic``), and that must not shadow the table it was to replace. A folder
    that may not be listed is a TableError (pathlib's glob would find nothing in it)."""
    d = Path(directory)
    try:
        names = os.listdir(d)
    except OSError as e:
        raise TableError(f"cannot read stroke directory {d}: {e.strerror or e}") from None
    return sorted(d / n for n in names if n.endswith(".json") and not n.startswith("."))


def load_dir(directory: Path | str = DEFAULT_DIR) -> list[StrokeTable]:
    """Every stroke table (``*.json``) directly in ``directory``, sorted by name."""
    d = Path(directory)
    if not d.is_dir():
        if d.exists():
            raise TableError(f"{d} is not a directory of stroke tables")
        raise TableError(f"stroke directory {d} does not exist")
    files = table_files(d)
    tables = [load(p) for p in files]
    if not tables:
        raise TableError(f"no stroke tables (*.json) in {d}")
    seen: dict[str, Path] = {}
    for p, t in zip(files, tables, strict=True):
        if t.name in seen:
            raise TableError(
                f"stroke directory {d} has two tables named {t.name!r}: "
                f"{seen[t.name].name} and {p.name}"
            )
        seen[t.name] = p
    rest = tables[0].pose("postrecovery")
    for t in tables[1:]:
        if not np.allclose(t.pose("postrecovery"), rest, atol=1e-6):
            # The robot waits in one rest pose; each table's timing assumes it starts there.
            raise TableError(
                f"stroke tables in {d} rest in different poses ({tables[0].name} and {t.name})"
            )
    return tables


def save(table: StrokeTable, path: Path) -> None:
    """Write ``table`` as strict JSON, whole or not at all (batter.base.atomic). A table that would
    not load back is a BatterError, and nothing is written."""
    data = table.to_json()
    try:
        _table(data)
        text = json.dumps(data, indent=2, allow_nan=False) + "\n"
    except _Bad as e:
        raise TableError(f"cannot write stroke table {path}: {e}") from None
    except (TypeError, ValueError) as e:  # in the free-form provenance
        raise TableError(f"cannot write stroke table {path}: {e}") from None
    write_text(path, text)
