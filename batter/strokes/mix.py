"""The strokes a game plays with, from several directories or files mixed in order.

``batter-play --strokes A B C`` loads A, then B, then C. A later table replaces an earlier one
of the same name, the same target (goal-line y it was searched for) or the same stroke (poses
and frames: a search for a new target may find another target's stroke the best it has), and
says so. Two tables of one name in one source are an error naming both files; two of one
stroke in one source play once, under the name of the first by file name (the other is left
out before the mix, and its name and target with it), and that is said too: the robot learns a
stroke's bias in a game from its balls, and a stroke under two names would learn it from half
the balls under each.

The robot waits in one rest pose between shots and every table's timing counts from it, so a
mix of rest poses is refused with the command that re-measures the odd table from the others'
pose.
"""

from __future__ import annotations

import shlex
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from batter.base.cli import one_line
from batter.base.errors import StrokeSetError
from batter.strokes.table import StrokeTable, load, table_files
from batter.world import tx90l


@dataclass(frozen=True)
class LoadedTable:
    table: StrokeTable
    path: Path
    """The file it came from."""


@dataclass(frozen=True)
class StrokeSet:
    """The tables a game plays with, in a stable order (by name), and how they were mixed."""

    entries: tuple[LoadedTable, ...]
    replaced: tuple[str, ...]
    """One line per table a later source replaced, and per table of one source left out as the
    same stroke as another there."""
    doubts: tuple[str, ...] = ()
    """One line per table its own search judged not good enough to play (it still plays)."""

    @property
    def tables(self) -> list[StrokeTable]:
        return [e.table for e in self.entries]


def pose_name(q: np.ndarray) -> str:
    for name, pose in (("READY", tx90l.READY), ("HOME", tx90l.HOME)):
        if np.allclose(q, pose, atol=1e-6):
            return name
    return "[" + ", ".join(f"{v:.3f}" for v in q) + "]"


def _source_files(source: Path) -> list[Path]:
    if source.is_dir():
        files = table_files(source)
        if not files:
            raise StrokeSetError(f"no stroke tables (*.json) in {source}")
        return files
    if source.exists():
        return [source]
    raise StrokeSetError(f"stroke directory or table {source} does not exist")


def _same_target(a: StrokeTable, b: StrokeTable) -> bool:
    return a.target_y is not None and b.target_y is not None and abs(a.target_y - b.target_y) < 1e-9


def same_stroke(a: StrokeTable, b: StrokeTable) -> bool:
    """Whether two tables play the very same setpoints (their names and targets aside)."""
    return a.waypoints == b.waypoints and a.frames == b.frames and a.hold_frames == b.hold_frames


def load_set(sources: list[Path]) -> StrokeSet:
    """The mix of ``sources`` (stroke directories or table files), later ones first."""
    if not sources:
        raise StrokeSetError("no stroke sources given")
    entries: list[LoadedTable] = []
    replaced: list[str] = []
    for source in sources:
        mine: dict[str, LoadedTable] = {}
        named: dict[str, Path] = {}
        for path in _source_files(Path(source)):
            t = load(path)
            if t.name in named:
                raise StrokeSetError(
                    f"two stroke tables named {t.name!r}: {named[t.name]} and {path}"
                )
            named[t.name] = path
            twin = next((e for e in mine.values() if same_stroke(e.table, t)), None)
            if twin is not None:
                replaced.append(
                    f"{path} is the same stroke as {twin.path}: played once, as {twin.table.name}"
                )
                continue
            mine[t.name] = LoadedTable(t, path)
        for new in mine.values():
            keep = []
            for old in entries:
                if old.table.name == new.table.name or _same_target(old.table, new.table):
                    replaced.append(f"{new.path} replaces {old.path}")
                elif same_stroke(old.table, new.table):
                    replaced.append(f"{new.path} replaces {old.path} (the same stroke)")
                else:
                    keep.append(old)
            entries = [*keep, new]
    entries.sort(key=lambda e: e.table.name)
    check_rest(entries)
    return StrokeSet(tuple(entries), tuple(replaced), tuple(_doubts(entries)))


def _doubts(entries: list[LoadedTable]) -> list[str]:
    out = []
    for e in entries:
        verdict = e.table.provenance.get("verdict")
        if isinstance(verdict, dict) and verdict.get("playable") is False:
            problems = verdict.get("problems")
            listed = problems if isinstance(problems, list) else []
            why = "; ".join(str(p) for p in listed) or "no reason recorded"
            out.append(f"{e.path}: its search judged it NOT good enough to play ({_shown(why)})")
    return out


SHOWN_CHARS = 300
"""Most characters of a table's own words shown on a terminal."""


def _shown(text: str) -> str:
    """A table's words as they may reach a terminal (``one_line``), cut to SHOWN_CHARS: a
    table is anyone's file."""
    safe = one_line(text)
    return safe if len(safe) <= SHOWN_CHARS else safe[:SHOWN_CHARS] + "..."


def check_rest(entries: list[LoadedTable]) -> None:
    """Refuse a mix of rest poses, naming the odd table and the command that fixes it."""
    poses = [e.table.pose("postrecovery") for e in entries]
    counts = [sum(np.allclose(p, q, atol=1e-6) for q in poses) for p in poses]
    common = poses[int(np.argmax(counts))]
    for e, p in zip(entries, poses, strict=True):
        if not np.allclose(p, common, atol=1e-6):
            rest = pose_name(common)
            out = Path(f"remeasured-{rest.lower()}")
            fix = (
                f"batter-remeasure {shlex.quote(str(e.path))} --rest {rest.lower()} "
                f"--out {shlex.quote(str(out))}"
                if rest in ("READY", "HOME")
                else "batter-remeasure with the others' --rest"
            )
            raise StrokeSetError(
                f"{e.path} rests in {pose_name(p)}, the other strokes in {rest}; the robot "
                f"waits in one pose. Re-measure it from there: {fix}"
            )
