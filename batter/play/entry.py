"""The installed ``batter-play`` (pyproject's ``[project.scripts]``): the program is imported
inside ``batter.base.cli.run``, so a Ctrl-C or SIGTERM while NumPy and MuJoCo load ends in one
line, as it does later, not in a traceback from the middle of an import."""

from __future__ import annotations

from batter.base import early

early.hold()  # before the rest loads

from batter.base.cli import launch  # noqa: E402


def main() -> int:
    return early.hold_to_the_end(launch("batter-play", "batter.play.cli"))
