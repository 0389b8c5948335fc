"""One exception root for every error a user can cause, and a kind for each class of them,
so that callers can tell them apart without reading messages.

Every message is one line a user can act on; command-line tools print it on stderr and exit
with code 2. Library code names settings and fields, not command-line flags: a command that
wants its flags in a message maps them itself.
"""

from collections.abc import Collection


class BatterError(Exception):
    """Bad input or an impossible request."""


class UnknownChoice(BatterError):
    """A name that is not one of a fixed set (a level, a preset, a sampler, ...)."""

    def __init__(self, kind: str, name: str, choices: Collection[str]) -> None:
        self.kind, self.name, self.choices = kind, name, tuple(sorted(choices))
        super().__init__(f"unknown {kind} {name!r}; choose one of: {', '.join(self.choices)}")


class OutOfRange(BatterError):
    """A number outside the range a setting allows."""


class TableError(BatterError):
    """A stroke table that cannot be read, or is not a valid table."""


class StrokeSetError(BatterError):
    """Stroke tables that cannot be played together (names clash, rest poses differ)."""


class OutputError(BatterError):
    """An output that cannot be written where it was asked for."""


class StorageError(BatterError):
    """A study storage, journal or run folder that cannot be used."""


class SearchFailed(BatterError):
    """A search that found nothing to play, or whose simulation would not run."""


def choose(kind: str, name: str, choices: Collection[str]) -> str:
    """Return ``name`` if it is one of ``choices``, else raise UnknownChoice listing them."""
    if name not in choices:
        raise UnknownChoice(kind, name, choices)
    return name
