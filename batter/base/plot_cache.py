"""Matplotlib's cache folder where the user's home cannot hold it.

Matplotlib keeps its font cache in ``~/.config/matplotlib``; when that cannot be written (a
read-only home, another user's ``HOME`` under ``sudo -u``), it makes a temporary folder itself
but says so in two lines on stderr, before a command's own output. Here the temporary folder is
made first, quietly, and removed at exit, as matplotlib does with its own."""

from __future__ import annotations

import atexit
import os
import shutil
import tempfile
from pathlib import Path


def _writable(folder: Path) -> bool:
    """Whether ``folder`` can be written, or made where it does not exist yet."""
    try:
        for p in (folder, *folder.parents):
            if p.exists():
                return p.is_dir() and os.access(p, os.W_OK | os.X_OK)
    except OSError:  # a home that may not even be looked into (another user's)
        return False
    return False


def ensure_writable() -> None:
    """Point ``MPLCONFIGDIR`` at a temporary folder if matplotlib's own is not writable."""
    if "MPLCONFIGDIR" in os.environ:
        return
    try:
        base = os.environ.get("XDG_CONFIG_HOME") or str(Path("~/.config").expanduser())
    except RuntimeError:  # no home directory at all
        base = ""
    if base and _writable(Path(base) / "matplotlib"):
        return
    try:
        tmp = tempfile.mkdtemp(prefix="matplotlib-")
    except OSError:
        return  # matplotlib will say what it can do
    atexit.register(shutil.rmtree, tmp, ignore_errors=True)
    os.environ["MPLCONFIGDIR"] = tmp
