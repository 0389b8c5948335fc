"""``batter-report RUN_DIR``: rebuild a search or play report from its folder, running nothing."""

from __future__ import annotations

from pathlib import Path

from batter.cli import ArgumentParser, run
from batter.errors import BatterError

PROG = "batter-report"


def report(argv: list[str] | None) -> int:
    ap = ArgumentParser(prog=PROG, description="Rebuild a report from a run folder.")
    ap.add_argument("run_dir", type=Path)
    a = ap.parse_args(argv)
    d: Path = a.run_dir
    if not d.is_dir():
        raise BatterError(f"{d} is not a directory")
    if (d / "summary.json").is_file():
        from stroke_search.report import build_search_report

        page = build_search_report(d)
    elif (d / "play.json").is_file():
        from batter.play_report import build_play_report

        page = build_play_report(d)
    else:
        raise BatterError(f"{d} holds neither a search run (summary.json) nor a game (play.json)")
    print(f"wrote {page}")
    return 0


def main(argv: list[str] | None = None) -> int:
    return run(PROG, lambda: report(argv))


if __name__ == "__main__":
    raise SystemExit(main())
