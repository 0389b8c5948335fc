"""Observed ball paths: one CSV row per sample, the input of ``batter-calibrate``.

    shot,stroke,t,ball_x,ball_y,ball_z
    seed0-1,search_center,0.02,-1.000000,-0.500000,0.077500
    ...

| column | meaning |
| --- | --- |
| ``shot`` | the shot's name: every row of one shot carries it (letters, digits, ``._+-``) |
| ``stroke`` | the stroke table that was played (its ``name``), in the stroke directory given |
| ``t`` | time from the stroke's decision, its first ``pre_stroke`` setpoint (s) |
| ``ball_x``, ``ball_y``, ``ball_z`` | the ball's centre (m), in the game's frame |

Samples may come at any rate (a camera at 50 Hz or coarser), need not be evenly spaced and may
stop early; a shot's times must increase. A shot is one swing: the decision, then the ball
until it is caught, blocked, or leaves the field. Rows of different shots may interleave.
"""

from __future__ import annotations

import csv
import io
import math
import re
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from batter.base.atomic import write_text
from batter.base.errors import BatterError
from batter.base.numbers import decimal_float
from batter.base.reading import read_text

COLUMNS = ("shot", "stroke", "t", "ball_x", "ball_y", "ball_z")
NAME = re.compile(r"[A-Za-z0-9][A-Za-z0-9_.+-]{0,63}")
"""A shot's or a stroke's name: no separators or spaces, 1 to 64 characters."""
MAX_ROWS = 1_000_000
"""Most samples one file may hold."""
MAX_T = 60.0
"""Latest sample time from a decision (s): the longest game lasts 60 s."""
BOUNDS = ((-10.0, 10.0), (-10.0, 10.0), (-1.0, 10.0))
"""Where an observed ball centre may be, per coordinate (m): the floor spans x -4..4 and
y -2..2 with its top at z = 0, and a ball that falls off it is gone a metre below. A sample
outside these is a unit, sign or column mistake, not a path to fit."""


@dataclass(frozen=True)
class Shot:
    """One observed swing's ball path."""

    name: str
    stroke: str
    """Name of the stroke table played."""
    t: np.ndarray
    """(n,) sample times from the decision (s), increasing."""
    position: np.ndarray
    """(n, 3) ball centre at those times (m)."""

    @property
    def n(self) -> int:
        return len(self.t)


def _bad(source: str, line: int, why: str) -> BatterError:
    return BatterError(f"{source} line {line}: {why}")


def _rows(reader: Iterator[list[str]], source: str) -> Iterator[list[str]]:
    """The reader's rows; its refusal (a field over the csv module's limit, a stray quote)
    is one error naming the line."""
    while True:
        try:
            yield next(reader)
        except StopIteration:
            return
        except csv.Error as e:
            raise _bad(source, getattr(reader, "line_num", 0), str(e)) from None


def parse_observations(text: str, source: str) -> list[Shot]:
    """The shots of an observation CSV's text, in order of first appearance."""
    # A spreadsheet's UTF-8 export may begin with a byte-order mark: it is no part of the header.
    reader = csv.reader(io.StringIO(text.removeprefix("\ufeff")))
    try:
        header = next(reader)
    except StopIteration:
        raise BatterError(f"{source} is empty; expected the header {','.join(COLUMNS)}") from None
    except csv.Error as e:
        raise _bad(source, 1, str(e)) from None
    if tuple(h.strip() for h in header) != COLUMNS:
        raise BatterError(f"{source} line 1: the header must be {','.join(COLUMNS)}")
    rows: dict[str, tuple[str, list[float], list[list[float]]]] = {}
    count = 0
    for row in _rows(reader, source):
        line = reader.line_num
        if not row or all(not c.strip() for c in row):
            continue
        count += 1
        if count > MAX_ROWS:
            raise _bad(source, line, f"more than {MAX_ROWS} samples")
        if len(row) != len(COLUMNS):
            raise _bad(source, line, f"{len(row)} fields, expected {len(COLUMNS)}")
        shot, stroke = row[0].strip(), row[1].strip()
        for what, name in (("shot", shot), ("stroke", stroke)):
            if not NAME.fullmatch(name):
                raise _bad(source, line, f"{what} name {name[:40]!r} is not a valid name")
        values = []
        for col, cell in zip(COLUMNS[2:], row[2:], strict=True):
            try:
                v = decimal_float(cell)
            except ValueError:
                raise _bad(source, line, f"{col} {cell[:20]!r} is not a number") from None
            if not math.isfinite(v):
                raise _bad(source, line, f"{col} {cell[:20]!r} is not finite")
            values.append(v)
        t, pos = values[0], values[1:]
        if not 0.0 <= t <= MAX_T:
            raise _bad(source, line, f"t {t} is outside 0..{MAX_T} s")
        for col, v, (lo, hi) in zip(COLUMNS[3:], pos, BOUNDS, strict=True):
            if not lo <= v <= hi:
                raise _bad(source, line, f"{col} {v:g} is outside {lo:g}..{hi:g} m")
        entry = rows.setdefault(shot, (stroke, [], []))
        if entry[0] != stroke:
            raise _bad(source, line, f"shot {shot!r} names two strokes, {entry[0]} and {stroke}")
        if entry[1] and t <= entry[1][-1]:
            raise _bad(source, line, f"shot {shot!r}: t {t} does not follow {entry[1][-1]}")
        entry[1].append(t)
        entry[2].append(pos)
    if not rows:
        raise BatterError(f"{source} holds no samples")
    return [Shot(k, s, np.array(t), np.array(p)) for k, (s, t, p) in rows.items()]


def read_observations(path: Path) -> list[Shot]:
    path = Path(path)
    return parse_observations(read_text(path, "observations"), str(path))


def format_observations(shots: list[Shot]) -> str:
    out = io.StringIO()
    w = csv.writer(out, lineterminator="\n")
    w.writerow(COLUMNS)
    for s in shots:
        for t, (x, y, z) in zip(s.t, s.position, strict=True):
            w.writerow([s.name, s.stroke, f"{t:.4f}", f"{x:.6f}", f"{y:.6f}", f"{z:.6f}"])
    return out.getvalue()


def write_observations(path: Path, shots: list[Shot]) -> None:
    """Write ``shots`` as an observation CSV, whole or not at all."""
    for s in shots:
        if not NAME.fullmatch(s.name) or not NAME.fullmatch(s.stroke):
            raise BatterError(f"cannot write shot {s.name!r} of stroke {s.stroke!r}: bad name")
    write_text(path, format_observations(shots))
