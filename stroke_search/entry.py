"""The installed search commands (pyproject's ``[project.scripts]``). Each imports its program
inside ``batter.base.cli.run``: NumPy, MuJoCo and Optuna take most of a second to load, and a
Ctrl-C or SIGTERM then must end in one line, as it does later."""

from __future__ import annotations

from batter.base import early

early.hold()  # before the rest loads

from batter.base.cli import launch  # noqa: E402


def search() -> int:
    return early.hold_to_the_end(launch("batter-search", "stroke_search.commands.search"))


def report() -> int:
    return early.hold_to_the_end(launch("batter-report", "stroke_search.commands.report"))


def remeasure() -> int:
    return early.hold_to_the_end(launch("batter-remeasure", "stroke_search.commands.remeasure"))


def calibrate() -> int:
    return early.hold_to_the_end(launch("batter-calibrate", "stroke_search.commands.calibrate"))
