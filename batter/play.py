"""``batter-play``: play one whole game of Event C headless, and print how each ball went.

batter-play --level hard [--seed N] [--rules final|report] [--trace FILE.csv]
            [--omniscient] [--strokes DIR] [--viewer] [--report DIR] [--video FILE]
            [--challenge none|camera|encoders|ground|all] [--camera-bias PX[,PY]]
            [--camera-tails PX] [--encoder-offset RAD] [--ground-tilt DEG] [--ground-bumps M]
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Callable
from pathlib import Path

import numpy as np

from batter.cli import ArgumentParser, finite_float, non_negative_int, pixel_pair, run
from batter.errors import BatterError
from batter.fsm import Robot
from batter.strokes import default_dir, load_dir
from batter.trace import TraceWriter, check_writable
from batter.world.challenges import CHALLENGES, Challenge, get_challenge
from batter.world.game import Game, GameResult, StepRecord
from batter.world.levels import LEVEL_NAMES, RULES, get_level

PROG = "batter-play"
VIDEO_EVERY = 2
"""Render one video frame every this many control steps (25 fps)."""


def parser() -> ArgumentParser:
    ap = ArgumentParser(prog=PROG, description="Play one game of Event C: Robot Batter.")
    ap.add_argument("--level", required=True, help=f"one of {', '.join(LEVEL_NAMES)}")
    ap.add_argument(
        "--seed", type=non_negative_int, default=0, help="game seed (goalie phases, camera noise)"
    )
    ap.add_argument("--rules", default="final", help=f"one of {', '.join(RULES)} (default final)")
    ap.add_argument("--trace", type=Path, help="write one CSV row per control step here")
    ap.add_argument(
        "--omniscient", action="store_true", help="also give the controller the true state"
    )
    ap.add_argument(
        "--strokes",
        type=Path,
        help="directory of stroke tables (default strokes/, or strokes/<challenge> if it exists)",
    )
    ap.add_argument(
        "--viewer", action="store_true", help="watch in MuJoCo's viewer; 'u' toggles user mode"
    )
    ap.add_argument("--report", type=Path, help="write a play report (HTML + PNG) into this folder")
    ap.add_argument("--video", type=Path, help="render the game offscreen into this .gif or .mp4")
    ap.add_argument("--quiet", action="store_true", help="print only the final score line")
    g = ap.add_argument_group(
        "challenges", "the report's real-world challenges; the options override --challenge"
    )
    g.add_argument(
        "--challenge", default="none", help=f"one of {', '.join(CHALLENGES)} (default none)"
    )
    g.add_argument("--camera-bias", type=pixel_pair, metavar="PX[,PY]", help="camera bias (px)")
    g.add_argument(
        "--camera-tails", type=finite_float, metavar="PX", help="heavy-tailed edge noise scale (px)"
    )
    g.add_argument(
        "--encoder-offset", type=finite_float, metavar="RAD", help="encoder offsets up to (rad)"
    )
    g.add_argument("--ground-tilt", type=finite_float, metavar="DEG", help="ground slope (deg)")
    g.add_argument("--ground-bumps", type=finite_float, metavar="M", help="bump height up to (m)")
    return ap


def challenge_of(a: argparse.Namespace) -> Challenge:
    """The named challenge with the command line's overrides."""
    return get_challenge(a.challenge).with_overrides(
        camera_bias_px=a.camera_bias,
        camera_tail_px=a.camera_tails,
        encoder_offset=a.encoder_offset,
        ground_tilt_deg=a.ground_tilt,
        ground_bump_height=a.ground_bumps,
    )


def format_score(score: float) -> str:
    return f"{score:.2f}".rstrip("0").rstrip(".")


def play(argv: list[str] | None = None) -> int:
    a = parser().parse_args(argv)
    level = get_level(a.level, a.rules)
    challenge = challenge_of(a)
    if a.trace is not None:
        check_writable(a.trace)
    if a.video is not None:
        check_writable(a.video)
        if a.video.suffix.lower() not in (".gif", ".mp4"):
            raise BatterError(f"--video {a.video} must end in .gif or .mp4")
    if a.report is not None and a.report.exists() and not a.report.is_dir():
        raise BatterError(f"--report {a.report} exists and is not a directory")
    tables = load_dir(a.strokes if a.strokes is not None else default_dir(a.challenge))
    robot = Robot(tables, level)
    game = Game(level, robot, seed=a.seed, omniscient=a.omniscient, challenge=challenge)
    hooks: list[Callable[[StepRecord], None]] = []
    recorder = None
    if a.report is not None:
        from batter.play_report import PlayRecorder

        recorder = PlayRecorder(game, robot)
        hooks.append(recorder)
    frames: list[np.ndarray] = []
    if a.video is not None:
        from batter.render import FrameRenderer

        renderer = FrameRenderer(game.model, "overview")

        def film(r: StepRecord) -> None:
            if round(r.t / 0.02) % VIDEO_EVERY == 0:
                frames.append(renderer.render_data(game.data))

        hooks.append(film)
    printed = 0
    tty = sys.stderr.isatty() and not a.quiet

    def report(record: StepRecord) -> None:
        nonlocal printed
        results = game.referee.results
        while printed < len(results):
            if not a.quiet:
                print(results[printed].describe(), flush=True)
            printed += 1
        if tty and round(record.t * 50) % 50 == 0:
            print(
                f"\r  t = {record.t:5.1f} / {level.time_limit:.0f} s",
                end="",
                file=sys.stderr,
                flush=True,
            )

    if not a.quiet:
        print(
            f"level {level.name}, rules {level.rules}, seed {a.seed}, "
            f"challenge {challenge.name}, strokes: " + ", ".join(t.name for t in tables)
        )

    def every(r: StepRecord) -> None:
        for h in hooks:
            h(r)
        report(r)

    if a.trace is not None:
        with TraceWriter(a.trace) as writer:
            hooks.insert(0, writer)
            result = _run(game, robot, every, a.viewer)
    else:
        result = _run(game, robot, every, a.viewer)
    if tty:
        print("\r", end="", file=sys.stderr)
    report_tail(result, a.quiet)
    if recorder is not None and a.report is not None:
        from batter.play_report import build_play_report

        recorder.save(a.report, result)
        print(f"wrote {build_play_report(a.report)}")
    if a.video is not None:
        from batter.render import write_animation

        print(f"wrote {write_animation(frames, a.video, fps=50 / VIDEO_EVERY)}")
    return 0


def _run(game: Game, robot: Robot, every: Callable[[StepRecord], None], viewer: bool) -> GameResult:
    if viewer:
        from batter.viewer import watch

        return watch(game, robot, every)
    return game.run(every)


def report_tail(result: GameResult, quiet: bool) -> None:
    if not quiet:
        for b in result.balls[len(result.balls) - 1 :]:
            if b.outcome.value == "timed_out" and b.t_end >= result.sim_time - 1e-9:
                print(b.describe())
        p = result.penalties
        if p.total > 0:
            print(
                f"penalties: joint limits {p.joint_limit:.2f}, speed {p.speed:.2f}, torque {p.torque:.2f}, "
                f"contact {p.contact:.2f}, compute {p.compute:.2f}"
            )
        if result.forfeited:
            print("forfeited: the controller computed for more than 5 s in one simulated second")
        print(
            f"goals: {result.goals}, simulated {result.sim_time:.1f} s in {result.wall_time:.2f} s wall "
            f"({result.sim_time / max(result.wall_time, 1e-9):.0f}x real time)"
        )
    print(f"score: {format_score(result.score)}/100")


def main(argv: list[str] | None = None) -> int:
    return run(PROG, lambda: play(argv))


if __name__ == "__main__":
    raise SystemExit(main())
