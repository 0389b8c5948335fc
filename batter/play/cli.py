"""``batter-play``: play one whole game of Event C headless, and print how each ball went.

batter-play --level hard [--seed N | --seeds A:B [--jobs N]] [--rules final|report]
            [--trace FILE.csv] [--omniscient] [--strokes DIR|TABLE ...] [--viewer]
            [--report DIR] [--video FILE]
            [--challenge none|camera|encoders|ground|all] [--camera-bias PX[,PY]]
            [--camera-tails PX] [--encoder-offset RAD] [--ground-tilt DEG] [--ground-bumps M]
"""

from __future__ import annotations

import argparse
import dataclasses
import sys
from collections.abc import Callable
from pathlib import Path

import numpy as np

from batter.base.atomic import VIDEO_WRITERS, check_output
from batter.base.cli import ArgumentParser, finite_float, pixel_pair, positive_int, run, seed_int
from batter.base.errors import BatterError
from batter.play.evaluate import GameSpec, new_game, parse_seeds, play_many, table_lines
from batter.play.trace import TraceWriter
from batter.robot.fsm import Robot
from batter.strokes.mix import load_set
from batter.strokes.table import default_dir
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
        "--seed", type=seed_int, default=0, help="game seed (goalie phases, camera noise)"
    )
    ap.add_argument(
        "--seeds",
        help="play many games, seeds A to B-1 (A:B), on all cores, and print a table of them",
    )
    ap.add_argument("--jobs", type=positive_int, help="processes for --seeds (default: all cores)")
    ap.add_argument("--rules", default="final", help=f"one of {', '.join(RULES)} (default final)")
    ap.add_argument("--trace", type=Path, help="write one CSV row per control step here")
    ap.add_argument(
        "--omniscient", action="store_true", help="also give the controller the true state"
    )
    ap.add_argument(
        "--strokes",
        type=Path,
        nargs="+",
        metavar="DIR|TABLE",
        help="stroke directories or tables, mixed in order: a later table replaces an earlier "
        "one of the same name or target (default strokes/, or strokes/<challenge>)",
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
        check_output(a.trace, "--trace")
    if a.video is not None:
        check_output(a.video, "--video", formats=VIDEO_WRITERS)
    if a.report is not None:
        check_output(a.report, "--report", directory=True)
    sources = [str(p) for p in (a.strokes or [default_dir(a.challenge)])]
    stroke_set = load_set([Path(s) for s in sources])
    spec = GameSpec(level.name, level.rules, a.seed, tuple(sources), challenge, a.omniscient)
    if a.seeds is not None:
        return play_seeds(a, spec, stroke_set.replaced)
    game, robot = new_game(spec)
    tables = robot.strokes
    hooks: list[Callable[[StepRecord], None]] = []
    recorder = None
    if a.report is not None:
        from batter.play.play_report import PlayRecorder

        recorder = PlayRecorder(game, robot)
        hooks.append(recorder)
    frames: list[np.ndarray] = []
    if a.video is not None:
        from batter.world.render import FrameRenderer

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
        for line in stroke_set.replaced:
            print(f"strokes: {line}")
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
    if not a.quiet and not any(s.swung for s in robot.shots):
        print(f"no shot was taken: {robot.why_no_shot()}")
    if recorder is not None and a.report is not None:
        from batter.play.play_report import build_play_report

        recorder.save(a.report, result)
        print(f"wrote {build_play_report(a.report)}")
    if a.video is not None:
        from batter.world.render import write_animation

        print(f"wrote {write_animation(frames, a.video, fps=50 / VIDEO_EVERY)}")
    return 0


def play_seeds(a: argparse.Namespace, spec: GameSpec, replaced: tuple[str, ...]) -> int:
    """``--seeds``: every game of the range on all cores, a row each, then mean and minimum."""
    for flag, value in (("--trace", a.trace), ("--video", a.video), ("--viewer", a.viewer)):
        if value:
            raise BatterError(f"{flag} records one game; use --seed with it, not --seeds")
    seeds = parse_seeds(a.seeds)
    if not a.quiet:
        for line in replaced:
            print(f"strokes: {line}")
        print(
            f"level {spec.level}, rules {spec.rules}, seeds {seeds.start}:{seeds.stop}, "
            f"challenge {spec.challenge.name}, strokes {' '.join(spec.strokes)}"
        )
    specs = [dataclasses.replace(spec, seed=s) for s in seeds]
    rows = play_many(specs, a.jobs)
    lines = table_lines(rows)
    for line in lines if not a.quiet else lines[-1:]:
        print(line)
    if a.report is not None:
        from batter.play.games_report import build_games_report

        print(f"wrote {build_games_report(a.report, spec, rows)}")
    return 0


def _run(game: Game, robot: Robot, every: Callable[[StepRecord], None], viewer: bool) -> GameResult:
    if viewer:
        from batter.play.viewer import watch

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
