"""Search targets: where on the goal line a stroke should send the ball."""

from __future__ import annotations

import math

from batter.base.errors import BatterError
from batter.base.numbers import decimal_float

TARGETS = {"left": 0.6, "center": 0.0, "right": -0.6}
"""Named targets: goal-line y (m). Left is +y (the robot's left looking at the goal); the
scoring box spans |y| < 1 and a ball touches a post beyond about 0.97."""
MAX_TARGET = 0.9
"""Largest |y| a target may ask for (m)."""
SET_TARGETS = ("left", "center", "right", "0.8", "0.35", "-0.35", "-0.8", "0.17", "-0.17")
"""The shipped set's targets: the three named ones, and six more that open more holes between
and beside the goalies. The two either side of the centre fill the widest gaps between the
others (0.35 m at the goal line), where three goalies can leave no path of seven open for
seconds (README, the challenge notes)."""


def parse_target(text: str) -> tuple[str, float]:
    """``left``, ``center``, ``right``, or a y in metres inside the goal: (name, y).

    A numeric target's name keeps two decimals where they say it exactly (``y+0.35``) and
    every digit otherwise (``y+0.351``), so two targets never share a name."""
    text = text.strip()  # " left" as "0.35 ": space around a word is no part of it
    if text in TARGETS:
        return text, TARGETS[text]
    try:
        y = decimal_float(text)
    except ValueError:
        raise BatterError(
            f"unknown target {text!r}; choose left, center, right or a y in metres"
        ) from None
    if not math.isfinite(y) or abs(y) > MAX_TARGET:
        raise BatterError(f"target y {text} m is outside the goal; use |y| <= {MAX_TARGET}")
    y = y + 0.0  # -0.0 is 0.0
    short = f"{y:+.2f}"
    return f"y{short if float(short) == y else f'{y:+}'}", y


def parse_targets(text: str) -> list[tuple[str, float]]:
    """A comma-separated list of targets, each once."""
    items = [s.strip() for s in text.split(",")]
    if not items or any(not s for s in items):
        raise BatterError(f"--targets {text!r} must be a comma-separated list of targets")
    out = [parse_target(s) for s in items]
    names = [n for n, _ in out]
    dup = sorted({n for n in names if names.count(n) > 1})
    if dup:
        raise BatterError(f"--targets names {', '.join(dup)} more than once")
    ys = [y for _, y in out]
    twice = [n for n, y in out if ys.count(y) > 1]
    if twice:
        # Two tables for one target y: the robot would play one and never the other.
        same = next(y for y in ys if ys.count(y) > 1)
        raise BatterError(f"--targets {', '.join(twice)} aim at the same y ({same:+g} m)")
    return out


def is_target(name: object, y: object) -> bool:
    """Whether (``name``, ``y``) is a target ``parse_target`` makes: what a run folder's
    config or a set's file may name (a name becomes a folder and a table's file name)."""
    if not isinstance(name, str) or isinstance(y, bool) or not isinstance(y, (int, float)):
        return False
    try:
        return parse_target(name if name in TARGETS else repr(float(y))) == (name, float(y))
    except BatterError:
        return False
