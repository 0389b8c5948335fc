"""``batter-remeasure``: measure stroke tables again, optionally from another rest pose.

    batter-remeasure TABLE|DIR ... [--rest ready|home] [--rollouts 64] [--noise NAME]
                     [--seed 1] [--out DIR]
    batter-remeasure --hand-tuned [--out strokes/hand] [--rollouts 64] [--noise default]

The swing (prestroke -> poststroke -> prerecovery) is kept; the moves from and back to the rest
pose get frame counts for the new rest; every figure of the table is measured again.
``--hand-tuned`` measures the report's three strokes from their definitions, from the report's
rest pose, and writes their tables (the shipped ``strokes/hand``).
"""

from __future__ import annotations

from pathlib import Path

from batter.base.atomic import check_output
from batter.base.cli import ArgumentParser, add_rollouts, add_seed, run
from batter.base.errors import BatterError
from batter.strokes.table import StrokeTable, load, save, table_files
from stroke_search.engine.measure import measure
from stroke_search.engine.noise import PRESETS, get_preset
from stroke_search.loop.config import RESTS
from stroke_search.loop.hand import HAND_DIR, hand_engine, hand_specs
from stroke_search.loop.remeasure import remeasure

PROG = "batter-remeasure"


def parser() -> ArgumentParser:
    ap = ArgumentParser(prog=PROG, description=__doc__.splitlines()[0])
    ap.add_argument("sources", type=Path, nargs="*", help="stroke tables or directories")
    ap.add_argument("--hand-tuned", action="store_true", help="the report's strokes instead")
    ap.add_argument("--rest", default="ready", help="ready (default) or home")
    add_rollouts(ap, 64)
    ap.add_argument("--noise", help="noise preset (default: each table's own, or 'default')")
    add_seed(ap, 1)
    ap.add_argument("--out", type=Path, help="directory to write into (default: in place)")
    return ap


def tables_of(sources: list[Path]) -> list[tuple[Path, StrokeTable]]:
    """Each table of ``sources`` with the file it was read from."""
    found: list[tuple[Path, StrokeTable]] = []
    for src in sources:
        if src.is_dir():
            found += [(p, load(p)) for p in table_files(src)]
        else:
            found.append((src, load(src)))
    if not found:
        raise BatterError("no stroke tables (*.json) in " + ", ".join(map(str, sources)))
    return found


def check_tables_writable(directory: Path, files: list[str]) -> None:
    """Before any measuring: every table file this run writes into ``directory`` can be
    written."""
    check_output(directory, "--out", directory=True, inside={f: False for f in files})


def show(t: StrokeTable) -> str:
    g = t.crossings[-1]
    return (
        f"{t.name}: goal y {g.y:+.3f} ± {g.y_std:.3f} m, success {t.success_rate:.2f}, "
        f"{t.ball_speed:.2f} m/s, setup {t.setup_time:.2f} s"
    )


def body(argv: list[str] | None) -> int:
    a = parser().parse_args(argv)
    if a.hand_tuned:
        if a.sources:
            raise BatterError("--hand-tuned measures the report's strokes: give no tables with it")
        noise = get_preset(a.noise or "default").name
        specs = hand_specs()
        check_tables_writable(a.out or HAND_DIR, [f"{s.name}.json" for s in specs])
        source: dict[str, object] = {"source": "hand-tuned strokes of the report, re-measured"}
        tables, _ = measure(hand_engine(noise), specs, noise, a.rollouts, a.seed, source)
        for t in tables:
            save(t, (a.out or HAND_DIR) / f"{t.name}.json")
            print(show(t))
        return 0
    if not a.sources:
        raise BatterError("give stroke tables or directories to re-measure, or --hand-tuned")
    if a.rest not in RESTS:
        raise BatterError(f"unknown rest pose {a.rest!r}; choose one of: {', '.join(RESTS)}")
    rest = RESTS[a.rest]
    found = tables_of(a.sources)
    into: dict[Path, list[str]] = {}
    dest: dict[Path, Path] = {}
    for src, _ in found:
        # A table is written back under its own file's name (in place, over it): written under
        # its table name beside it, the folder would hold two tables of one name.
        target = a.out / src.name if a.out else src
        if target in dest:
            # Each would overwrite the other: the run would keep one of two measurements.
            raise BatterError(
                f"tables {dest[target]} and {src} would both be written to {target}; "
                "re-measure them separately"
            )
        dest[target] = src
        into.setdefault(target.parent, []).append(target.name)
    for d, names in into.items():
        check_tables_writable(d, names)

    def noise_of(t: StrokeTable) -> str:
        if a.noise:
            return get_preset(a.noise).name
        if t.noise not in PRESETS:
            raise BatterError(
                f"stroke table {t.name!r} was measured under noise {t.noise[:40]!r}, no preset "
                "here: give --noise"
            )
        return t.noise

    # The set of noises is taken whole before any table is measured: an unknown one is
    # refused before anything is written.
    done: list[tuple[Path, StrokeTable]] = []
    for noise in sorted({noise_of(t) for _, t in found}):
        part = [(src, t) for src, t in found if noise_of(t) == noise]
        measured = remeasure([t for _, t in part], rest, noise, a.rollouts, a.seed)
        done += [(src, t) for (src, _), t in zip(part, measured, strict=True)]
    for src, t in done:
        save(t, a.out / src.name if a.out else src)
        print(show(t))
    return 0


def main(argv: list[str] | None = None) -> int:
    return run(PROG, lambda: body(argv))
