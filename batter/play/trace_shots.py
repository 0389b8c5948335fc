"""Observed shots from a played game: ``batter-play --trace`` rows and its ``--report`` shot log.

The trace has one row per 0.02 s control step and the robot's FSM state; it does not name the
stroke. The play report's ``play.json`` does: its ``shots`` hold each decision's time (the
control step's start, ``t``) and stroke, and ``balls`` how and when each ball ended. So a shot
here is:

* its decision: the first trace row in state ``pre_stroke`` after ``waiting``. That row ends the
  control step whose setpoint was the stroke's first, so the decision was 0.02 s before it;
  the report's shot at that time names the stroke (a shot the robot gave up is skipped);
* its samples: that row's ball and every later row's, sample times counted from the decision,
  until the ball in play ends (the referee's ``t_end``: scored, fell off, 3 s after the touch),
  the next decision, or the ball reaches the line of a goalie that touched it (rollouts have
  no goalies, so what a goalie did is not the world's physics).

Given the stroke tables (``strokes``), a shot whose swing started late (the robot settled
late, see the FSM) is skipped: its ball left later than its stroke's rollouts would have it.
"""

from __future__ import annotations

import csv
import io
import json
import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from batter.base.errors import BatterError
from batter.base.numbers import decimal_float
from batter.base.reading import read_json, read_text
from batter.play.observations import Shot
from batter.strokes.table import NAME_PATTERN, StrokeTable
from batter.world.model import BALL_RADIUS, CONTROL_DT, GOALIE_X

NEEDED = ("t", "ball_x", "ball_y", "ball_z", "state")
PLAY_JSON = "play.json"


@dataclass(frozen=True)
class Conversion:
    """The shots found, and why others were left out (one line each)."""

    shots: tuple[Shot, ...]
    skipped: tuple[str, ...]


def _trace_rows(path: Path) -> tuple[np.ndarray, np.ndarray, list[str]]:
    text = read_text(path, "trace")
    try:
        with io.StringIO(text, newline="") as f:
            reader = csv.DictReader(f)
            missing = [c for c in NEEDED if c not in (reader.fieldnames or ())]
            if missing:
                raise BatterError(f"trace {path} lacks the columns {', '.join(missing)}")
            t, pos, state = [], [], []
            width = len(reader.fieldnames or ())
            for row in reader:
                # A row cut short (a trace still being written) or run long is no sample.
                if None in row or any(v is None for v in row.values()):
                    got = width - sum(v is None for v in row.values()) + len(row.get(None) or [])
                    raise BatterError(
                        f"trace {path} line {reader.line_num}: {got} fields, expected {width}"
                    )
                try:
                    t.append(decimal_float(row["t"]))
                    pos.append([decimal_float(row[c]) for c in ("ball_x", "ball_y", "ball_z")])
                except (TypeError, ValueError):
                    raise BatterError(
                        f"trace {path} line {reader.line_num}: t or ball_* is not a number"
                    ) from None
                state.append(str(row["state"]))
    except csv.Error as e:  # a NUL byte, a field over the csv module's limit
        raise BatterError(f"trace {path} is not a readable CSV: {e}") from None
    if not t:
        raise BatterError(f"trace {path} has no rows")
    tt, pp = np.array(t), np.array(pos)
    if not (np.isfinite(tt).all() and np.isfinite(pp).all()):
        raise BatterError(f"trace {path} holds a value that is not finite")
    return tt, pp, state


def _play(report: Path) -> dict[str, Any]:
    path = report / PLAY_JSON if report.is_dir() else report
    data = read_json(path, "play report")
    if not isinstance(data, dict) or not isinstance(data.get("shots"), list):
        raise BatterError(f"{path} is not a play report's play.json (no shots)")
    if not isinstance(data.get("balls"), list):
        raise BatterError(f"{path} is not a play report's play.json (no balls)")
    return data


def _entry_float(d: object, key: str, what: str) -> float:
    v = d.get(key) if isinstance(d, dict) else None
    if isinstance(v, bool) or not isinstance(v, int | float) or not math.isfinite(v):
        raise BatterError(f"play report: {what} has no numeric {key!r}")
    return float(v)


def decisions(state: list[str]) -> list[int]:
    """Row indices where a stroke's setup starts: the first ``pre_stroke`` after ``waiting``."""
    return [
        i for i in range(1, len(state)) if state[i] == "pre_stroke" and state[i - 1] == "waiting"
    ]


def convert(
    trace: Path,
    report: Path,
    strokes: list[StrokeTable] | None = None,
    prefix: str = "",
) -> Conversion:
    """The observed shots of one game (see the module's documentation)."""
    t, pos, state = _trace_rows(Path(trace))
    play = _play(Path(report))
    seed = play.get("seed", 0)
    prefix = prefix or f"s{seed}-"
    shots_log = play["shots"]
    balls = play["balls"]
    tables = {s.name: s for s in strokes} if strokes is not None else None
    starts = decisions(state)
    found: list[Shot] = []
    skipped: list[str] = []
    for k, i in enumerate(starts):
        t_decision = t[i] - CONTROL_DT
        match = [
            (n, s)
            for n, s in enumerate(shots_log, start=1)
            if abs(_entry_float(s, "t", "a shot") - t_decision) < 1e-6
        ]
        if not match:
            raise BatterError(
                f"the trace's decision at t = {t_decision:.2f} s has no shot in the play report; "
                "are they of the same game?"
            )
        n, log = match[0]
        stroke = log.get("stroke")
        if not isinstance(stroke, str) or not NAME_PATTERN.fullmatch(stroke):
            raise BatterError(
                f"play report shot {n} names no stroke table (stroke {json.dumps(stroke)[:40]})"
            )
        name = f"{prefix}{n}"
        if not log.get("swung", True):
            skipped.append(f"{name}: the robot gave the shot up before its swing")
            continue
        ball = next(
            (
                b
                for b in balls
                if _entry_float(b, "t_spawn", "a ball") <= t_decision + 1e-9
                and t_decision < _entry_float(b, "t_end", "a ball")
            ),
            None,
        )
        t_end = _entry_float(ball, "t_end", "a ball") if ball is not None else math.inf
        stop = starts[k + 1] if k + 1 < len(starts) else len(t)
        rows = np.arange(i, stop)
        rows = rows[t[rows] < t_end - 1e-9]
        goalie = int(ball.get("goalie", 0) or 0) if ball is not None else 0
        if goalie:
            line = GOALIE_X[goalie - 1] - BALL_RADIUS
            hit = np.flatnonzero(pos[rows, 0] >= line)
            if hit.size:
                rows = rows[: hit[0]]
        if tables is not None:
            table = tables.get(stroke)
            if table is None:
                raise BatterError(f"shot {name} played stroke {stroke!r}, which is not given")
            swing = next((j for j in range(i, stop) if state[j] == "stroke"), None)
            if swing is None:
                skipped.append(f"{name}: no swing in the trace")
                continue
            late = (swing - i) - table.swing_start
            if late:
                skipped.append(f"{name}: its swing started {late * CONTROL_DT:.2f} s late")
                continue
        if len(rows) < 2:
            skipped.append(f"{name}: fewer than two samples")
            continue
        found.append(Shot(name, stroke, np.round(t[rows] - t_decision, 6), pos[rows].copy()))
    return Conversion(tuple(found), tuple(skipped))
