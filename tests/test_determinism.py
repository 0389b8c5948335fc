"""Determinism: a game depends on its level, seed and challenge alone.

Watching it (trace, play report, video, viewer, progress lines) changes nothing, and neither
does how fast the machine runs: the robot's fitting work is counted, not timed.
"""

import multiprocessing
import time

import mujoco
import numpy as np
import pytest

import batter.robot.predictor as pred
from batter.play.cli import main as play_main
from batter.play.play_report import PlayRecorder
from batter.play.trace import TraceWriter
from batter.robot.fsm import Robot
from batter.strokes.table import default_dir, load_dir
from batter.world.challenges import CHALLENGES
from batter.world.game import Game
from batter.world.levels import get_level

SEEDS = range(4)
"""Seeds of every challenge played with and without a report: a third of the suite's time at
eight; the games that once differed are named in ``test_a_play_report_does_not_change_the_game``."""


def game(seed, challenge="none", level="hard"):
    lv = get_level(level)
    robot = Robot(load_dir(default_dir(challenge)), lv)
    return Game(lv, robot, seed=seed, challenge=CHALLENGES[challenge]), robot


def trace(path, seed, challenge="none", observers=()):
    """Play one game with a trace and ``observers`` (each made from the game and the robot);
    return the trace's bytes and the result."""
    g, robot = game(seed, challenge)
    hooks = [make(g, robot) for make in observers]
    with TraceWriter(path) as writer:

        def every(r):
            writer(r)
            for h in hooks:
                h(r)

        result = g.run(every)
    return path.read_bytes(), result


def report(g, robot):
    return PlayRecorder(g, robot)


# --- observers ---------------------------------------------------------------------------------


@pytest.mark.parametrize(("seed", "challenge"), [(18, "all"), (3, "none"), (11, "none")])
def test_a_play_report_does_not_change_the_game(tmp_path, seed, challenge):
    """These games once played differently with a report: its recorder refitted the goalies."""
    plain, a = trace(tmp_path / "plain.csv", seed, challenge)
    watched, b = trace(tmp_path / "watched.csv", seed, challenge, [report])
    assert plain == watched
    assert a.score == b.score


@pytest.mark.slow
@pytest.mark.parametrize("challenge", list(CHALLENGES))
def test_a_play_report_does_not_change_any_game(tmp_path, challenge):
    for seed in SEEDS:
        plain, _ = trace(tmp_path / "plain.csv", seed, challenge)
        watched, _ = trace(tmp_path / "watched.csv", seed, challenge, [report])
        assert plain == watched, f"seed {seed}"


def test_the_recorder_reads_the_robots_last_fits():
    watched, robot = game(3)
    plain, alone = game(3)
    rec = PlayRecorder(watched, robot)
    for _ in range(600):  # 12 s: every goalie has a fit
        rec(watched.step())
        plain.step()
    fits = robot.predictor.fits
    assert len(fits) == 3
    assert fits == alone.predictor.fits  # the recorder fitted nothing of its own
    assert robot.predictor.failures == alone.predictor.failures
    t = watched.t + rec.horizon
    assert np.array_equal(rec.pred_y[-1], [float(fits[f"goalie{i + 1}"](t)) for i in range(3)])


def film(g, robot):
    from batter.world.render import FrameRenderer

    renderer = FrameRenderer(g.model, "overview")
    frames = []

    def hook(r):
        if round(r.t / 0.02) % 25 == 0:
            frames.append(renderer.render_data(g.data))

    return hook


def test_filming_does_not_change_the_game(tmp_path):
    plain, _ = trace(tmp_path / "plain.csv", 18, "all")
    filmed, _ = trace(tmp_path / "filmed.csv", 18, "all", [film])
    assert plain == filmed


@pytest.mark.slow
def test_report_video_and_progress_do_not_change_the_game(tmp_path, capsys):
    """The command line's own wiring: a trace alone against a trace with every observer."""
    base = ["--level", "hard", "--challenge", "all", "--seed", "18"]
    assert play_main([*base, "--trace", str(tmp_path / "plain.csv"), "--quiet"]) == 0
    plain_out = capsys.readouterr().out.strip().splitlines()[-1]
    assert (
        play_main(
            [
                *base,
                "--trace",
                str(tmp_path / "watched.csv"),
                "--report",
                str(tmp_path / "report"),
                "--video",
                str(tmp_path / "game.gif"),
            ]
        )
        == 0
    )
    lines = capsys.readouterr().out.strip().splitlines()
    assert (tmp_path / "watched.csv").read_bytes() == (tmp_path / "plain.csv").read_bytes()
    assert plain_out in lines  # the same score line
    assert (tmp_path / "game.gif").stat().st_size > 10000


def _fields(d):
    out = {}
    for name in dir(d):
        if name.startswith("_"):
            continue
        try:
            v = getattr(d, name)
        except Exception:
            continue
        if isinstance(v, np.ndarray):
            out[name] = v.copy()
    return out


def test_rendering_a_frame_reads_the_game_only():
    from batter.world.render import FrameRenderer

    g, _ = game(3)
    r = FrameRenderer(g.model, "overview")
    for k in range(300):  # past the first stroke's contacts
        g.step()
        if k % 10:
            continue
        before = _fields(g.data)
        frame = r.render_data(g.data)
        after = _fields(g.data)
        assert frame.std() > 0
        for name, v in before.items():
            assert np.array_equal(v, after[name], equal_nan=True), name
    r.close()


class _MeddlingViewer:
    """Stands in for MuJoCo's passive viewer, and does what a user's mouse and panels can do
    to what it shows: pushes every body, moves the joints, changes gravity."""

    def __init__(self, model, data, key_callback):
        self.model, self.data, self.key = model, data, key_callback
        self.syncs = 0
        self.rng = np.random.default_rng(0)

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        return False

    def lock(self):
        import contextlib

        return contextlib.nullcontext()

    def sync(self):
        self.syncs += 1
        self.data.xfrc_applied[:] = self.rng.normal(0.0, 50.0, self.data.xfrc_applied.shape)
        self.data.qpos[:6] += 0.1
        self.model.opt.gravity[:] = (0.0, 0.0, 5.0)
        mujoco.mj_forward(self.model, self.data)

    def is_running(self):
        return True


def test_the_viewer_shows_a_mirror_it_cannot_change(tmp_path, monkeypatch):
    import mujoco.viewer

    from batter.play.viewer import watch

    viewers = []

    def launch(model, data, key_callback=None):
        viewers.append(_MeddlingViewer(model, data, key_callback))
        return viewers[-1]

    monkeypatch.setenv("DISPLAY", ":0")
    monkeypatch.setattr(mujoco.viewer, "launch_passive", launch)
    plain, _ = trace(tmp_path / "plain.csv", 3)
    g, robot = game(3)
    assert viewers == []
    with TraceWriter(tmp_path / "watched.csv") as writer:
        watch(g, robot, writer, realtime=False)
    assert viewers[0].syncs == 2000
    assert viewers[0].model is not g.model and viewers[0].data is not g.data
    assert (tmp_path / "watched.csv").read_bytes() == plain


def test_the_viewers_key_acts_between_control_steps(monkeypatch):
    import mujoco.viewer

    from batter.play.viewer import KEY_U, watch

    states = []

    class Presser(_MeddlingViewer):
        def sync(self):
            super().sync()
            if self.syncs == 100:
                self.key(KEY_U)

    monkeypatch.setenv("DISPLAY", ":0")
    monkeypatch.setattr(mujoco.viewer, "launch_passive", Presser)
    g, robot = game(3)
    watch(g, robot, lambda r: states.append(r.state), realtime=False)
    assert states[99] != "user" and states[100] == "user" and states[-1] == "user"


# --- the robot's work is counted, not timed ----------------------------------------------------


def test_slow_model_evaluations_play_the_same_game(tmp_path, monkeypatch):
    """A machine ten or more times slower at fitting plays the same game: under the 8 ms
    wall-clock deadline this game's fits ran out of time and its shots changed."""
    plain, _ = trace(tmp_path / "plain.csv", 3)
    sine = pred._sine

    def slow(*args):
        # About ten times an evaluation's own cost, in CPU time: the compute rule counts the
        # controller's CPU, so a sleep would not make it slower.
        end = time.process_time() + 2e-4
        while time.process_time() < end:
            pass
        return sine(*args)

    monkeypatch.setattr(pred, "_sine", slow)
    slowed, b = trace(tmp_path / "slow.csv", 3)
    assert b.compute_times.max() > 0.008  # slower than the old deadline allowed
    assert b.penalties.compute == 0
    assert slowed == plain


def _busy(stop):
    while not stop.is_set():
        pass


def test_a_game_under_heavy_cpu_load_replays_bit_for_bit(tmp_path):
    """Under the wall-clock deadline this game, loaded so, often diverged from 5.7 s on."""
    plain, a = trace(tmp_path / "plain.csv", 7)
    ctx = multiprocessing.get_context("fork")
    stop = ctx.Event()
    busy = [ctx.Process(target=_busy, args=(stop,), daemon=True) for _ in range(3)]
    for p in busy:
        p.start()
    try:
        loaded, b = trace(tmp_path / "loaded.csv", 7)
        assert all(p.is_alive() for p in busy)  # the load lasted the whole game
    finally:
        stop.set()
        for p in busy:
            p.join(5)
            if p.is_alive():
                p.terminate()
    # The compute rule reads the CPU clock; beside busy loops it must still charge nothing.
    assert a.penalties.compute == 0 and b.penalties.compute == 0
    assert loaded == plain
    assert b.score == a.score
