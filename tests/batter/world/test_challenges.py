"""The report's real-world challenges: camera bias and tails, encoder offsets, uneven ground."""

import math
import subprocess
import sys

import mujoco
import numpy as np
import pytest

from batter.robot.estimator import StateEstimator, goalie_y
from batter.world import terrain as ground
from batter.world import tx90l
from batter.world.camera import BALL_COLOUR, GOALIE_COLOURS, CameraNoise, detect
from batter.world.challenges import CHALLENGES, Challenge
from batter.world.game import _EXTENTS, Game
from batter.world.interface import HoldPose
from batter.world.levels import get_level
from batter.world.model import BALL_START, GOALIE_X, SceneIndex, compile_spec, scene_spec

REST = np.array([BALL_START[0], BALL_START[1], 0.0775])


def rest_blobs(n, noise, seed=0):
    """n frames of a ball resting at its start and a goalie at y = 0.1, through the camera."""
    rng, tails = np.random.default_rng(seed), np.random.default_rng(seed + 1)
    origins = np.array([REST, [GOALIE_X[1], 0.1, 0.03]])
    ext = _EXTENTS[:2]
    return [
        detect(origins, ext, (BALL_COLOUR, GOALIE_COLOURS[1]), rng, noise, tails) for _ in range(n)
    ]


@pytest.mark.parametrize("bias", [(0.0, 0.0), (2.0, 1.5), (-3.0, 1.0)])
def test_estimator_calibrates_camera_bias_from_the_resting_ball(bias):
    est = StateEstimator()
    frames = rest_blobs(600, CameraNoise(bias, tail_px=0.5))
    ys = []
    for k, blobs in enumerate(frames):
        e = est.update(0.02 * k, blobs)
        ys.append(e.goalie_y[1])
    # 500 frames of edge noise with sd about 0.4 px: the trimmed mean is good to ~0.03 px.
    assert est.bias == pytest.approx(bias, abs=0.1)
    assert e.ball_ready
    # Calibrated, a goalie at 4 m is found within 0.1 px of truncation-corrected truth (~3 mm).
    assert np.nanmean(ys[-100:]) == pytest.approx(0.1, abs=0.01)


def test_uncalibrated_bias_would_move_a_goalie_by_centimetres():
    b = rest_blobs(1, CameraNoise((2.0, 0.0)))[0]
    goalie = next(x for x in b if x.colour != BALL_COLOUR)
    # 2 px at 4 m depth is 2 * 4 / 160 = 5 cm.
    assert abs(goalie_y(goalie, GOALIE_X[1]) - 0.1) > 0.03


def test_heavy_tails_are_heavy():
    frames = rest_blobs(2000, CameraNoise((0.0, 0.0), tail_px=0.5))
    xs = np.array([f[0].x for f in frames])
    dev = np.abs(xs - np.median(xs))
    # Student-t with 2 dof: P(|t| > 6) = 2.7 %; half-sum of two edges: beyond 2 px is common.
    assert (dev > 2.0).mean() > 0.005


def test_encoder_offsets_shift_the_true_pose_not_the_sensed_one():
    level = get_level("easy")
    ch = Challenge("enc", encoder_offset=0.02)
    game = Game(level, HoldPose(tx90l.HOME), seed=3, challenge=ch)
    for _ in range(100):
        game.step()
    off = game.draw.encoder_offsets
    assert np.all(np.abs(off) <= 0.02) and np.any(np.abs(off) > 0.005)
    sensed = game.observe().q
    true = game.data.qpos[:6]
    # The servo holds the sensed joint at the setpoint (gravity compensated, no steady error).
    assert np.allclose(sensed, tx90l.HOME, atol=2e-3)
    assert np.allclose(true, tx90l.HOME - off, atol=2e-3)


def test_challenge_draws_leave_the_rest_of_a_seed_alone():
    level = get_level("hard")
    a = Game(level, HoldPose(tx90l.HOME), seed=5)
    b = Game(level, HoldPose(tx90l.HOME), seed=5, challenge=CHALLENGES["all"])
    t = np.linspace(0, 30, 50)
    assert np.array_equal(a.goalies.corner_y_at(t), b.goalies.corner_y_at(t))
    c = Game(level, HoldPose(tx90l.HOME), seed=5, challenge=CHALLENGES["all"])
    assert np.array_equal(b.draw.encoder_offsets, c.draw.encoder_offsets)
    assert b.draw.terrain == c.draw.terrain


def _roll(terrain, start, v, seconds, bumps=True):
    spec = scene_spec()
    if bumps:
        ground.add_bumps(spec)
    m = compile_spec(spec)
    ground.write(m, terrain)
    d = mujoco.MjData(m)
    idx = SceneIndex(m)
    a, va = idx.ball_qpos, idx.ball_qvel
    d.qpos[:6] = tx90l.HOME
    d.ctrl[:6] = tx90l.HOME
    d.qpos[a : a + 3] = start
    for _ in range(1500):  # dropped from 15 cm, it settles
        mujoco.mj_step(m, d)
    d.qvel[va : va + 3] = v
    # A rolling ball (no slip) so the slope's effect is 5/7 g sin(a) from the start.
    d.qvel[va + 3 : va + 6] = np.cross([0, 0, 1], v) / 0.075 * -1 if np.any(v) else 0
    path = []
    for _ in range(round(seconds / m.opt.timestep)):
        if terrain.tilt_deg > 0:
            on = ground.on_pad(d.qpos[a : a + 2])
            m.opt.gravity[:] = ground.LEVEL_GRAVITY if on else terrain.gravity
        mujoco.mj_step(m, d)
        path.append(d.qpos[a : a + 3].copy())
    return np.array(path)


def test_parked_bumps_change_nothing():
    start, v = [0.5, 1.2, 0.15], np.array([1.2, 0.1, 0.0])
    with_geoms = _roll(ground.Terrain(), start, v, 2.0)
    plain = _roll(ground.Terrain(), start, v, 2.0, bumps=False)
    assert np.array_equal(with_geoms, plain)


def test_a_bump_deflects_a_ball_away_from_its_centre():
    start, v = [0.5, 1.0, 0.15], np.array([1.2, 0.0, 0.0])
    bump = ground.Bump(1.5, 0.9, 0.02, 0.25)  # centre 10 cm to the ball's right (-y)
    path = _roll(ground.Terrain(bumps=(bump,)), start, v, 2.0)
    flat = _roll(ground.Terrain(), start, v, 2.0)
    assert path[-1, 1] - flat[-1, 1] > 0.01  # pushed toward +y
    over = (path[:, 0] > 1.3) & (path[:, 0] < 1.7)
    assert path[over, 2].max() > 0.0775 + 0.005  # it rode up the bump


def test_slope_accelerates_a_rolling_ball_at_five_sevenths_g_sin_a():
    tilt = 1.0
    t = ground.Terrain(tilt_deg=tilt, azimuth=math.pi / 2)  # falls toward +y
    start, v = [0.5, 0.0, 0.15], np.array([1.0, 0.0, 0.0])
    path = _roll(t, start, v, 1.0)
    flat = _roll(ground.Terrain(), start, v, 1.0)
    a = 5 / 7 * 9.81 * math.sin(math.radians(tilt))
    drift = path[-1, 1] - flat[-1, 1]
    # Soft contacts and rolling friction zero: within 5 % of the rigid-body figure.
    assert drift == pytest.approx(0.5 * a * 1.0**2, rel=0.05)


def test_ball_rests_on_its_pad_whatever_the_slope():
    t = ground.Terrain(tilt_deg=3.0, azimuth=0.3)
    path = _roll(t, BALL_START, np.zeros(3), 2.0)
    assert np.abs(path[-1, :2] - BALL_START[:2]).max() < 1e-4


def test_drawn_bumps_keep_off_the_pad():
    for seed in range(20):
        t = ground.Terrain.draw(1.0, 0.02, np.random.default_rng(seed))
        for b in t.bumps:
            assert (
                math.hypot(b.x - BALL_START[0], b.y - BALL_START[1]) > ground.PAD_RADIUS + b.radius
            )


@pytest.mark.parametrize(
    "args",
    [
        ["--challenge", "weather"],
        ["--ground-tilt", "10"],
        ["--ground-bumps", "-0.01"],
        ["--camera-bias", "x"],
        ["--camera-bias", "1,2,3"],
        ["--encoder-offset", "nan"],
    ],
)
def test_bad_challenge_input_is_one_line(args):
    r = subprocess.run(
        [sys.executable, "-m", "batter.play", "--level", "hard", *args],
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert r.returncode == 2 and len(r.stderr.strip().splitlines()) == 1, r.stderr
    assert "Traceback" not in r.stderr


@pytest.mark.slow
def test_a_game_under_every_challenge_replays_bit_for_bit():
    from batter.robot.fsm import Robot
    from batter.strokes.table import default_dir, load_dir

    level = get_level("hard")
    ch = CHALLENGES["all"]
    results = []
    for _ in range(2):
        tables = load_dir(default_dir("all"))
        g = Game(level, Robot(tables, level), seed=11, challenge=ch)
        r = g.run()
        results.append((r.score, [(b.outcome, b.t_end) for b in r.balls], g.data.qpos.copy()))
    assert results[0][0] == results[1][0] and results[0][1] == results[1][1]
    assert np.array_equal(results[0][2], results[1][2])


def test_a_search_on_uneven_ground_replays_with_its_seed(tmp_path):
    """Terrains are drawn from the search's seed: the same seed, the same trials and costs."""
    from stroke_search.loop.search import SearchConfig, run_search

    runs = []
    for k in range(2):
        cfg = SearchConfig(
            "center",
            0.0,
            trials=6,
            rollouts=3,
            noise="ground",
            batch=3,
            out=tmp_path / f"r{k}",
            top_k=1,
            eval_rollouts=3,
        )
        r = run_search(cfg)
        runs.append([(t.params, t.value) for t in r.study.trials])
    assert runs[0] == runs[1]
    assert any(v is not None for _, v in runs[0])
