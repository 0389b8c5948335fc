"""One exception root for every error a user can cause."""

from collections.abc import Collection


class BatterError(Exception):
    """Bad input or an impossible request. Its message is one line a user can act on.

    Command-line tools print it on stderr and exit with code 2.
    """


def choose(kind: str, name: str, choices: Collection[str]) -> str:
    """Return ``name`` if it is one of ``choices``, else raise a BatterError listing them."""
    if name not in choices:
        valid = ", ".join(sorted(choices))
        raise BatterError(f"unknown {kind} {name!r}; choose one of: {valid}")
    return name
