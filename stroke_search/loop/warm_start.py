"""Where a new study's first trials come from: the strokes known to play nearest its target.

A directory gives its table for the target: ``search_<target>.json``, or else any of its
searched tables aimed at exactly that y (``search_left`` for ``--target 0.6``). A directory
with none gives its searched tables aimed nearest the target on either side: a stroke that
sends the ball 0.17 m further left differs from a known one by a little more turn of the
paddle, and TPE finds that from there far more surely than from nothing (``y+0.17`` before it
was shipped, 500 trials with the defaults: cost 0.046 from the shipped ``center`` and
``y+0.35`` against 1.10 cold, spread 2.2 cm against 6.5). Of tables aimed alike the cheapest
is taken. A table file is taken as it is.
"""

from __future__ import annotations

import math
from pathlib import Path

from batter.base.errors import BatterError
from batter.strokes.table import StrokeTable, load, table_files
from stroke_search.loop.study import checked_params


def _searched(path: Path) -> StrokeTable | None:
    """The table at ``path`` if it can start a study: a target, and the parameters it was found
    with in this search's space. A hand-tuned table, or one from another space, starts none."""
    table = load(path)
    if table.target_y is None:
        return None
    try:
        checked_params(table.provenance.get("params"), table.name)
    except BatterError:
        return None
    return table


def _rank(t: StrokeTable, y: float) -> tuple[float, float, str]:
    """Nearest target first, then the cheapest, then by name."""
    assert t.target_y is not None
    cost = t.cost.get("total") if isinstance(t.cost, dict) else None
    c = float(cost) if isinstance(cost, (int, float)) and math.isfinite(cost) else math.inf
    return abs(t.target_y - y), c, t.name


def neighbours(directory: Path, y: float) -> list[StrokeTable]:
    """The searched tables of ``directory`` to start target ``y`` (m) from: the best aimed at
    exactly ``y`` if there is one; else the best aimed nearest it from below and from above, in
    that order (one where the target is beyond every table's; none in a directory of none)."""
    tables = [t for t in (_searched(p) for p in table_files(directory)) if t is not None]
    same = [t for t in tables if t.target_y == y]
    if same:
        return [min(same, key=lambda t: _rank(t, y))]
    below = [t for t in tables if t.target_y is not None and t.target_y < y]
    above = [t for t in tables if t.target_y is not None and t.target_y > y]
    return [min(side, key=lambda t: _rank(t, y)) for side in (below, above) if side]


def warm_tables(
    name: str, y: float, sources: list[Path], notes: list[str], named: bool = True
) -> list[StrokeTable]:
    """The tables whose parameters target ``name`` (goal-line ``y``, m) tries first, from each
    of ``sources`` in order (see the module's notes). A directory the user ``named`` that has no
    table for the target gets a note saying what was taken from it instead."""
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
        if named and not (len(near) == 1 and near[0].target_y == y):
            took = " and ".join(t.name for t in near) or "no searched table"
            notes.append(f"{name}: no {own.name} in {src}; from it: {took}")
        out.extend(near)
    return out
