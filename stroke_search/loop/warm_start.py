"""Where a new study's first trials come from: the strokes known to play nearest its target.

A directory gives its table for the target (``search_<target>.json``). A directory without one
gives its searched tables aimed nearest the target on either side: a stroke that sends the
ball 0.17 m further left differs from a known one by a little more turn of the paddle, and TPE
finds that from there far more surely than from nothing (``y+0.17``, 500 trials with the
defaults: cost 0.046 from the shipped ``center`` and ``y+0.35`` against 1.10 cold, spread
2.2 cm against 6.5). A table file is taken as it is.
"""

from __future__ import annotations

import math
from pathlib import Path

from batter.strokes.table import StrokeTable, load, table_files


def _searched(path: Path) -> StrokeTable | None:
    """The table at ``path`` if it records the search parameters it was found with and a
    finite target; a hand-tuned or remeasured-only table starts nothing."""
    table = load(path)
    y = table.target_y
    if y is None or not math.isfinite(y) or not isinstance(table.provenance.get("params"), dict):
        return None
    return table


def neighbours(directory: Path, y: float) -> list[StrokeTable]:
    """The searched tables of ``directory`` aimed nearest ``y`` (m) from below and from above,
    in that order; one where the target is beyond every table's, none in a directory of none."""
    tables = [t for t in (_searched(p) for p in table_files(directory)) if t is not None]
    below = [t for t in tables if t.target_y is not None and t.target_y < y]
    above = [t for t in tables if t.target_y is not None and t.target_y > y]
    out = []
    if below:
        out.append(max(below, key=lambda t: (t.target_y, t.name)))
    if above:
        out.append(min(above, key=lambda t: (t.target_y, t.name)))
    return out


def warm_tables(
    name: str, y: float, sources: list[Path], notes: list[str], named: bool = True
) -> list[StrokeTable]:
    """The tables whose parameters target ``name`` (goal-line ``y``, m) tries first, from each
    of ``sources`` in order (see the module's notes). A directory the user ``named`` that has no
    table for the target gets a note saying what was taken instead."""
    out: list[StrokeTable] = []
    for src in sources:
        if not src.is_dir():
            out.append(load(src))
            continue
        own = src / f"search_{name}.json"
        if own.is_file():
            out.append(load(own))
            continue
        near = neighbours(src, y)
        if named:
            took = " and ".join(t.name for t in near) if near else "nothing"
            notes.append(f"{name}: no {own.name} in {src}; starting from {took}")
        out.extend(near)
    return out
