"""The wheel plays: the shipped strokes are package data, and an installed (not editable)
batter-play scores from any folder as the checkout does."""

import shutil
import subprocess
import sys
import sysconfig
import tomllib
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent


def test_every_package_is_listed_for_the_wheel():
    listed = set(
        tomllib.loads((ROOT / "pyproject.toml").read_text())["tool"]["setuptools"]["packages"]
    )
    found = {
        ".".join(p.parent.relative_to(ROOT).parts)
        for top in ("batter", "stroke_search")
        for p in (ROOT / top).rglob("__init__.py")
    }
    assert found | {"batter.strokes.shipped"} == listed


@pytest.mark.slow
def test_an_installed_wheel_plays_from_another_folder(tmp_path):
    # Built from a copy: a build writes build/ and *.egg-info beside its sources.
    src = tmp_path / "src"
    shutil.copytree(
        ROOT,
        src,
        ignore=shutil.ignore_patterns(
            ".venv",
            ".git",
            "build",
            "*.egg-info",
            "__pycache__",
            "runs",
            # Caches other tests write while this one copies (tests run in parallel).
            ".mypy_cache",
            ".ruff_cache",
            ".pytest_cache",
            ".hypothesis",
        ),
    )
    wheels = tmp_path / "wheels"
    subprocess.run(
        [
            sys.executable,
            "-m",
            "pip",
            "wheel",
            "-q",
            "--no-deps",
            str(src),
            "-w",
            str(wheels),
        ],
        check=True,
        capture_output=True,
        timeout=600,
    )
    (wheel,) = wheels.glob("robot_batter-*.whl")
    venv = tmp_path / "venv"
    subprocess.run([sys.executable, "-m", "venv", str(venv)], check=True, timeout=300)
    py = venv / "bin" / "python"
    # The dependencies come from this interpreter's site-packages (a path, not its .pth files:
    # the checkout's editable finder stays out); the project itself only from the wheel.
    site = subprocess.run(
        [str(py), "-c", "import sysconfig; print(sysconfig.get_paths()['purelib'])"],
        check=True,
        capture_output=True,
        text=True,
    ).stdout.strip()
    Path(site, "deps.pth").write_text(sysconfig.get_paths()["purelib"] + "\n")
    subprocess.run(
        [str(py), "-m", "pip", "install", "-q", "--no-deps", "--no-index", str(wheel)],
        check=True,
        capture_output=True,
        timeout=600,
    )
    elsewhere = tmp_path / "elsewhere"
    elsewhere.mkdir()
    where = subprocess.run(
        [
            str(py),
            "-c",
            "import batter, batter.strokes.table as t; print(batter.__file__); print(t.DEFAULT_DIR)",
        ],
        cwd=elsewhere,
        check=True,
        capture_output=True,
        text=True,
    ).stdout.split()
    assert all(str(venv) in w for w in where), where  # the wheel's own files, not the checkout's
    assert len(list(Path(where[1]).glob("*.json"))) >= 7
    installed = subprocess.run(
        [str(venv / "bin" / "batter-play"), "--level", "hard", "--quiet"],
        cwd=elsewhere,
        capture_output=True,
        text=True,
        timeout=600,
    )
    editable = subprocess.run(
        [sys.executable, "-m", "batter.play", "--level", "hard", "--quiet"],
        capture_output=True,
        text=True,
        timeout=600,
    )
    assert installed.returncode == 0, installed.stderr
    assert installed.stdout == editable.stdout and installed.stdout.startswith("score: ")


def test_the_results_stack_is_pinned_and_made_the_shipped_strokes():
    """The packages that compute results are pinned, installed at their pins, and are the ones
    every shipped table was measured with: a stroke or digest made with others is not the one
    this checkout reproduces."""
    from importlib.metadata import version

    from batter.strokes.table import DEFAULT_DIR, load_dir

    deps = tomllib.loads((ROOT / "pyproject.toml").read_text())["project"]["dependencies"]
    pins = dict(d.split("==") for d in deps if "==" in d)
    assert {"mujoco", "numpy", "pin", "optuna"} <= set(pins)
    for name, pinned in pins.items():
        assert version(name) == pinned, f"{name} {version(name)} installed, {pinned} pinned"
    made_with = {"mujoco": "mujoco", "pinocchio": "pin", "optuna": "optuna", "numpy": "numpy"}
    dirs = [DEFAULT_DIR, *(d for d in DEFAULT_DIR.iterdir() if d.is_dir() and d.name[0] != "_")]
    tables = [t for d in dirs for t in load_dir(d)]
    assert len(tables) > 7
    for t in tables:
        recorded = t.provenance["versions"]
        for key, dist in made_with.items():
            assert recorded[key] == pins[dist], (t.name, key, recorded[key])


def test_the_pytest_script_imports_the_packages_not_the_test_folders():
    """Started as ``pytest`` (not ``python -m pytest``, which puts the checkout first on the
    path), the tests must still import ``batter`` itself: ``tests/batter`` mirrors it without an
    ``__init__.py`` and, found first, would shadow an editable install."""
    script = Path(sys.executable).parent / "pytest"
    if not script.exists():
        pytest.skip("no pytest script beside this interpreter")
    r = subprocess.run(
        [str(script), "--collect-only", "-q", "-p", "no:cacheprovider", "tests/test_reports.py"],
        cwd=ROOT,
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert r.returncode == 0, r.stdout[-2000:] + r.stderr[-2000:]
