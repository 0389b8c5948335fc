"""Calibration against worlds of our own with their physics changed in known ways, and the whole
loop: calibrate, search in the fitted world, play the winner in the changed one.

Three shipped strokes are fitted (search_center, search_right, search_y+0.35), three are held
out (search_y+0.80, search_y-0.35, search_y-0.80), three shots each, seen by a camera with 1 cm
of noise on every coordinate, each shot's ball placed within 1 mm (a field's own scatter). The
fits predict with the command's 4 rollouts per stroke and world: the fit weighs each sample by
the rollouts' scatter there, and two rollouts' scatter is one number's worth of it.
They fit the command's default parameters (``DEFAULT_PARAMS``). What is asserted is what the
calibrated world predicts and which way each changed parameter moved.
"""

import dataclasses
import math
from pathlib import Path

import pytest

from batter.strokes.table import load_dir
from batter.world.physics import DEFAULT_PARAMS, PARAMETERS, read_physics
from stroke_search.engine.world_paths import WorldRollouts
from stroke_search.loop.calib_file import physics_json, write_physics
from stroke_search.loop.calib_fit import FitSettings
from stroke_search.loop.calib_run import CalibrationRun, run_calibration, split_holdout
from stroke_search.loop.synthetic import Camera, changed_world, launch_ratio, synthetic_shots

FIT = ("search_center", "search_right", "search_y+0.35")
HELD = ("search_y+0.80", "search_y-0.35", "search_y-0.80")
SETTINGS = FitSettings(trials=320, seed=0)
SLOW = {"bat_restitution": 0.15, "servo_gain": 0.2}
"""The ball leaves the bat at 0.6 of our speed: a dead bat and a servo that lags (see
``launch_ratio``). Restitution alone cannot: at its floor, 0.14, it gives 0.72."""
FAST = {"bat_restitution": 0.95}
"""1.25 times our speed off the bat, the most restitution gives: off a paddle that does not
slow, (1 + 0.95) / (1 + 0.5) = 1.3; these strokes' balls also roll and spin off it."""
FLOOR = {"floor_friction": PARAMETERS["floor_friction"].nominal / 2}

pytestmark = pytest.mark.slow


STROKES = Path(__file__).resolve().parents[2] / "data" / "calibration_strokes"
"""The strokes these fits shoot: a set shipped once, kept here so that the calibration is
tested on the same shots while the shipped set is searched again release after release."""


@pytest.fixture(scope="module")
def tables():
    return {t.name: t for t in load_dir(STROKES)}


def _strokes(tables):
    return [tables[n] for n in FIT + HELD]


def calibrated(changes: dict[str, float], rate: float, tables, draws: int = 4) -> CalibrationRun:
    world = changed_world(changes)
    shots = synthetic_shots(world, [tables[n] for n in FIT + HELD], 3, Camera(rate, 0.01), seed=7)
    held = split_holdout(shots, ",".join(HELD))
    return run_calibration(shots, tables, DEFAULT_PARAMS, held, SETTINGS, draws=draws)


@pytest.fixture(scope="module")
def slow(tables):
    return calibrated(SLOW, 50.0, tables)


def _moved_toward(run: CalibrationRun, changes: dict[str, float]) -> None:
    """Each changed parameter ends nearer the truth than half of where it started."""
    for name, truth in changes.items():
        p = run.calibration.parameter(name)
        assert abs(p.estimate - truth) < 0.5 * abs(p.nominal - truth), (name, p.estimate, truth)


def test_slow_world(slow, tables):
    """The fit finds the slow world's dead bat and lagging servo; what it predicts for strokes
    it has not seen is a draw. Nine fits of all seven parameters (fit seeds 0 to 2, each with
    three versions of the rollouts or the shipped strokes) predicted the held-out strokes' time at the goal line
    within 0.05 to 0.28 s (0.97 s before) and their goal-line y within 0.9 to 8.4 cm (8 to
    11 cm before): the goal of 0.05 s and 5 cm holds for some fits only (docs/calibration.md).
    What every one did is asserted: the timing error cut at least threefold, no held-out stroke
    worse than before, and y no worse than before by more than the camera's 1 cm. The default
    four parameters do the same here."""
    assert launch_ratio(changed_world(SLOW), _strokes(tables)) == pytest.approx(0.6, abs=0.05)
    c, s = slow.calibration, slow.summary
    assert c.fitted.rms_m < c.nominal.rms_m / 10  # 96 cm off in our world
    _moved_toward(slow, SLOW)
    assert s.read >= 6
    assert s.t_before > 0.5  # our world's balls arrive most of a second early
    assert s.t_after < s.t_before / 3 and s.t_worst_after < s.t_before
    assert s.y_after < s.y_before + 0.01


def test_fast_world_at_10_hz(tables):
    assert launch_ratio(changed_world(FAST), _strokes(tables)) == pytest.approx(1.25, abs=0.04)
    run = calibrated(FAST, 10.0, tables)
    c, s = run.calibration, run.summary
    assert c.fitted.rms_m < c.nominal.rms_m / 2
    _moved_toward(run, FAST)
    assert s.t_after < s.t_before / 1.5
    assert s.y_after < 0.05


def test_floor_friction_halved(tables):
    run = calibrated(FLOOR, 50.0, tables)
    c, s = run.calibration, run.summary
    assert c.fitted.rms_m < c.nominal.rms_m / 3
    _moved_toward(run, FLOOR)
    assert s.t_after < s.t_before
    assert s.y_after < 0.05


def test_the_loop(slow, tables, tmp_path):
    """Search in the world fitted to the slow world (from the shipped stroke for the target, as
    ``--warm-start strokes`` does: the slow world's balls are slow, and a short search from
    nothing finds only setups too long to score), then play the winner in the slow world: it
    lands within 10 cm of its target, nearer than the shipped stroke, searched in ours. The
    fitted world is known to its sigmas (the profile intervals), and the search spreads its
    noise over them: 300 trials, as in the benchmark's loop, to find a stroke that holds over
    that spread (96 found one as often as not that the spread had fooled)."""
    from stroke_search.loop.config import SearchConfig
    from stroke_search.loop.search import run_search, warm_start_params

    shipped = tables["search_y+0.35"]
    path = tmp_path / "physics.json"
    write_physics(path, physics_json(slow.calibration, list(slow.errors), slow.summary, {}))
    f = read_physics(path)
    assert f.world.contacts == slow.calibration.world.contacts
    cfg = SearchConfig(
        "y+0.35",
        0.35,
        trials=300,
        rollouts=8,
        eval_rollouts=16,
        top_k=3,
        out=Path(tmp_path / "run"),
        physics=str(path),
        physics_sha256=f.sha256,
        warm_start=(warm_start_params(shipped),),
    )
    result = run_search(cfg)
    assert result.winner is not None
    assert result.winner.provenance["physics"] == {"path": str(path), "sha256": f.sha256}
    truth = changed_world(SLOW)
    winner = dataclasses.replace(result.winner, name="winner")  # the shipped one's name
    wr = WorldRollouts([winner, shipped], draws=8, jitter=0.001, seed=11)
    there = wr.predict([truth])[0]
    ours = abs(there["winner"].cross_y[-1] - 0.35)
    theirs = abs(there[shipped.name].cross_y[-1] - 0.35)
    assert math.isfinite(ours) and ours < 0.10
    assert ours < theirs
