"""The installed commands (pyproject's ``[project.scripts]``).

Each imports its program only inside ``batter.cli.run``: numpy, MuJoCo and Optuna take most of
a second to load, and a Ctrl-C or SIGTERM then must end in one line as it does later, not in
a traceback from the middle of an import.
"""

from __future__ import annotations

from importlib import import_module

from batter.cli import run


def _launch(prog: str, module: str) -> int:
    return run(prog, lambda: int(import_module(module).main()))


def play() -> int:
    return _launch("batter-play", "batter.play")


def search() -> int:
    return _launch("batter-search", "stroke_search.cli")


def report() -> int:
    return _launch("batter-report", "stroke_search.report_cli")


def remeasure() -> int:
    return _launch("batter-remeasure", "stroke_search.remeasure")
