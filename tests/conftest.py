import os
from pathlib import Path

import pytest

os.environ.setdefault("MUJOCO_GL", "egl")

ROOT = Path(__file__).resolve().parent.parent
"""The checkout: tests name its files by absolute path, never by the working directory."""


@pytest.fixture(autouse=True)
def _work_in_tmp(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    """Every test runs in its own temporary directory: what MuJoCo writes to the working
    directory (MUJOCO_LOG.TXT, after an unstable simulation) and any default output folder
    (runs/...) land there, not in the checkout."""
    monkeypatch.chdir(tmp_path)
