"""Matplotlib's cache where the home folder cannot hold it: quietly in a temporary folder."""

import os
import subprocess
import sys

from batter.base import plot_cache


def test_an_unwritable_config_folder_gets_a_temporary_one(tmp_path, monkeypatch):
    blocked = tmp_path / "a_file"
    blocked.write_text("")
    monkeypatch.setenv("MPLCONFIGDIR", "")  # recorded, so that the end of the test restores it
    monkeypatch.delenv("MPLCONFIGDIR")
    monkeypatch.setenv("XDG_CONFIG_HOME", str(blocked))
    plot_cache.ensure_writable()
    made = os.environ["MPLCONFIGDIR"]
    assert os.path.isdir(made) and os.access(made, os.W_OK)


def test_a_writable_config_folder_is_left_alone(tmp_path, monkeypatch):
    monkeypatch.setenv("MPLCONFIGDIR", "")  # recorded, so that the end of the test restores it
    monkeypatch.delenv("MPLCONFIGDIR")
    monkeypatch.setenv("XDG_CONFIG_HOME", str(tmp_path / "not_yet"))
    plot_cache.ensure_writable()
    assert "MPLCONFIGDIR" not in os.environ


def test_matplotlib_says_nothing_of_it(tmp_path):
    """Without it, matplotlib's import printed two lines of its own on stderr."""
    blocked = tmp_path / "a_file"
    blocked.write_text("")
    env = {k: v for k, v in os.environ.items() if k != "MPLCONFIGDIR"}
    env.update(XDG_CONFIG_HOME=str(blocked), XDG_CACHE_HOME=str(blocked))
    code = (
        "from batter.base import plot_cache; plot_cache.ensure_writable(); import matplotlib.pyplot"
    )
    r = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True)
    assert r.returncode == 0 and r.stderr == "", r.stderr
    bare = subprocess.run(
        [sys.executable, "-c", "import matplotlib.pyplot"], env=env, capture_output=True, text=True
    )
    assert "temporary" in bare.stderr  # what the first run was spared


def test_a_home_that_may_not_be_looked_into_gets_a_temporary_one(tmp_path, monkeypatch):
    """Another user's HOME: looking into it raised PermissionError before any command ran."""
    from pathlib import Path

    home = tmp_path / "root"
    monkeypatch.setenv("MPLCONFIGDIR", "")  # recorded, so that the end of the test restores it
    monkeypatch.delenv("MPLCONFIGDIR")
    monkeypatch.setenv("XDG_CONFIG_HOME", str(home / ".config"))
    real = Path.exists

    def exists(self, *args, **kwargs):
        if home in (self, *self.parents):
            raise PermissionError(13, "Permission denied", str(self))
        return real(self, *args, **kwargs)

    monkeypatch.setattr(Path, "exists", exists)
    plot_cache.ensure_writable()
    assert os.path.isdir(os.environ["MPLCONFIGDIR"])
