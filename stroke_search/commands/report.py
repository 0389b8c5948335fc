"""``batter-report``: rebuild a search, set or play report from its folder, running nothing;
or build the shipped strokes' report.

    batter-report RUN_DIR
    batter-report --shipped [--out reports/strokes] [--noise default]

Which report a folder holds is read from the file that marks it; each builder is imported by
name, so this command knows neither the optimizer nor the robot until a folder asks for one.
"""

from __future__ import annotations

import warnings
import zipfile
from importlib import import_module
from pathlib import Path

from batter.base.atomic import check_output, staged_folder
from batter.base.cli import ArgumentParser, run
from batter.base.errors import BatterError

PROG = "batter-report"
BUILDERS = (
    ("set.json", "stroke_search.reports.set_report", "rebuild_set_report"),
    ("config.json", "stroke_search.reports.search_report", "build_search_report"),
    ("play.json", "batter.play.play_report", "build_play_report"),
    ("games.json", "batter.play.games_report", "rebuild_games_report"),
)
"""The file that marks a kind of run folder, and the function that builds its report."""
STAGED = ("set.json", "config.json")
"""The markers whose report is a folder of its own, rebuilt all or none."""
DAMAGE = (
    ValueError,
    KeyError,
    TypeError,
    IndexError,
    AttributeError,
    EOFError,
    zipfile.BadZipFile,
    RuntimeWarning,
)
"""What reading a damaged file raises (truncated JSON or NPZ, fields missing or of the wrong
kind: a list where a mapping was) and the warnings NumPy gives on what no run writes (no games,
a time of 1e308 s), made errors: the builders read only files on disk, so these mean a damaged
folder."""


def report(argv: list[str] | None) -> int:
    ap = ArgumentParser(prog=PROG, description="Rebuild a report from a run folder.")
    ap.add_argument("run_dir", type=Path, nargs="?")
    ap.add_argument("--shipped", action="store_true", help="the shipped strokes' report")
    ap.add_argument(
        "--out", type=Path, default=None, help="for --shipped (default reports/strokes)"
    )
    ap.add_argument("--noise", default=None, help="for --shipped (default default)")
    a = ap.parse_args(argv)
    if a.shipped:
        if a.run_dir is not None:
            raise BatterError("give a run folder or --shipped, not both")
        from stroke_search.reports.set_report import build_shipped_report

        out = a.out if a.out is not None else Path("reports/strokes")
        check_output(out, "--out", directory=True)
        print(f"wrote {build_shipped_report(out, a.noise or 'default')}")
        return 0
    d: Path | None = a.run_dir
    if d is None:
        raise BatterError("give a run folder, or --shipped")
    if a.out is not None or a.noise is not None:
        raise BatterError(
            "--out and --noise are for --shipped: a run folder's report is rebuilt in the folder"
        )
    if not d.is_dir():
        raise BatterError(f"{d} is not a directory")
    if (d / "index.html").is_file() and (d / "summary.json").is_file():
        raise BatterError(
            f"{d} is a report, not a run folder; the shipped strokes' report is rebuilt with "
            "batter-report --shipped"
        )
    for marker, module, name in BUILDERS:
        if (d / marker).is_file():
            if marker == "config.json" and not (d / "summary.json").is_file():
                raise BatterError(f"{d} holds a search that wrote no summary.json yet")
            out = d / "report" if marker != "play.json" else d
            check_output(out, "the report", directory=True)
            build = getattr(import_module(module), name)
            try:
                with warnings.catch_warnings():
                    warnings.simplefilter("error", RuntimeWarning)
                    if marker in STAGED:
                        # The search's and the set's pages sit in report/ apart from what
                        # they read: the whole report is staged, and replaces the old one or
                        # nothing.
                        with staged_folder(out) as stage:
                            page = out / build(d, report=stage).relative_to(stage)
                    else:
                        page = build(d)
            except DAMAGE as e:
                first = str(e).splitlines()[0] if str(e) else ""
                raise BatterError(
                    f"{d} is damaged ({type(e).__name__}: {first}); run what made it again"
                ) from None
            print(f"wrote {page}")
            return 0
    raise BatterError(f"{d} holds no run: none of {', '.join(m for m, _, _ in BUILDERS)} is in it")


def main(argv: list[str] | None = None) -> int:
    return run(PROG, lambda: report(argv))
