"""``batter-play``: play one whole game of Event C headless, and print how each ball went.

batter-play --level hard [--seed N | --seeds A:B [--jobs N]] [--rules final|report]
            [--trace FILE.csv] [--omniscient] [--strokes DIR|TABLE ...] [--viewer]
            [--report DIR] [--physics FILE] [--video FILE [--video-size WxH] [--video-camera NAME]
            [--video-fps N]] [--quiet]
batter-play --replay TABLE.json --video FILE [--video-size WxH] [--video-camera NAME]
            [--challenge none|camera|encoders|ground|all] [--camera-bias PX[,PY]]
            [--camera-tails PX] [--encoder-offset RAD] [--ground-tilt DEG] [--ground-bumps M]
"""

from __future__ import annotations

import argparse
import dataclasses
import sys
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from batter.base.atomic import VIDEO_WRITERS, check_apart, check_output, staged_folder
from batter.base.cli import ArgumentParser, finite_float, pixel_pair, positive_int, run, seed_int
from batter.base.errors import BatterError
from batter.play.evaluate import (
    GameSpec,
    format_score,
    new_game,
    parse_seeds,
    play_many,
    table_lines,
)
from batter.play.trace import TraceWriter
from batter.robot.fsm import Robot
from batter.strokes.mix import load_set
from batter.strokes.table import default_dir
from batter.world.challenges import CHALLENGES, Challenge, get_challenge
from batter.world.game import Game, GameResult, StepRecord
from batter.world.levels import LEVEL_NAMES, RULES, get_level
from batter.world.model import CONTROL_DT
from batter.world.physics import read_physics
from batter.world.referee import MAX_BALLS

PROG = "batter-play"
VIDEO_FPS = 25
"""Default video frame rate: one frame every two control steps."""
STEPS_PER_SECOND = 50
"""Control steps a second: a video's frame rate must divide it."""
REPLAY_SIZE = "480x360"
"""Default frame size of a replayed stroke (px)."""


def parser() -> ArgumentParser:
    ap = ArgumentParser(prog=PROG, description="Play one game of Event C: Robot Batter.")
    ap.add_argument("--level", help=f"one of {', '.join(LEVEL_NAMES)} (needed but with --replay)")
    ap.add_argument(
        "--seed",
        type=seed_int,
        default=None,
        help="game seed (goalie phases, camera noise; default 0)",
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
    ap.add_argument(
        "--physics",
        type=Path,
        metavar="FILE",
        help="play in a calibrated world: a batter-calibrate physics file (contacts, servo)",
    )
    ap.add_argument("--video", type=Path, help="render the game offscreen into this .gif or .mp4")
    ap.add_argument(
        "--video-size",
        metavar="WxH",
        help="video frame size in pixels (default 320x240; 480x360 for --replay)",
    )
    ap.add_argument(
        "--video-camera",
        metavar="NAME",
        help="camera of the video: overview (default), top, blob_camera (the robot's), or "
        "closeup (the ball's start; the default for --replay)",
    )
    ap.add_argument(
        "--video-fps",
        type=positive_int,
        metavar="N",
        help=f"video frames a second (default {VIDEO_FPS}); one of 1, 2, 5, 10, 25, 50",
    )
    ap.add_argument(
        "--replay",
        type=Path,
        metavar="TABLE",
        help="film one stroke from its table, alone and without noise, into --video (no game)",
    )
    ap.add_argument(
        "--quiet", action="store_true", help="print only the final score line (and errors)"
    )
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


@dataclass(frozen=True)
class VideoOptions:
    size: tuple[int, int]
    """Frame height and width (px)."""
    camera: str
    every: int
    """Control steps a frame."""

    @property
    def fps(self) -> float:
        return STEPS_PER_SECOND / self.every

    def check_memory(self, seconds: float) -> None:
        """Refuse, before any work, a video of ``seconds`` (s) whose frames, all held until it
        is written, would not fit in ``MAX_VIDEO_BYTES``."""
        frames = int(seconds * self.fps) + 2
        need = frames * self.size[0] * self.size[1] * 3
        if need > MAX_VIDEO_BYTES:
            raise BatterError(
                f"this video would hold {frames} frames of {self.size[1]}x{self.size[0]} px, "
                f"{need / 2**30:.1f} GiB in memory (at most {MAX_VIDEO_BYTES / 2**30:.0f}): "
                "lower --video-size or --video-fps"
            )


MAX_VIDEO_BYTES = 4 * 2**30
"""Most memory the frames of one video may take (bytes): they are written at the end."""


def video_options(a: argparse.Namespace, replay: bool = False) -> VideoOptions | None:
    """The video's options, checked before anything is played; None without --video."""
    from batter.world.render import check_camera, parse_size

    given = [
        f
        for f, v in (
            ("--video-size", a.video_size),
            ("--video-camera", a.video_camera),
            ("--video-fps", a.video_fps),
        )
        if v is not None
    ]
    if a.video is None:
        if given:
            raise BatterError(f"{given[0]} needs --video FILE")
        return None
    fps = a.video_fps if a.video_fps is not None else (STEPS_PER_SECOND if replay else VIDEO_FPS)
    if STEPS_PER_SECOND % fps:
        raise BatterError(
            f"--video-fps {fps} must divide the game's {STEPS_PER_SECOND} control steps a second: "
            "1, 2, 5, 10, 25 or 50"
        )
    size = parse_size(a.video_size or (REPLAY_SIZE if replay else "320x240"))
    camera = check_camera(a.video_camera or ("closeup" if replay else "overview"))
    return VideoOptions(size, camera, STEPS_PER_SECOND // fps)


def play(argv: list[str] | None = None) -> int:
    a = parser().parse_args(argv)
    if a.seed is not None and a.seeds is not None:
        raise BatterError("--seed plays one game and --seeds many: give one of them")
    if a.seed is None:
        a.seed = 0
    if a.replay is not None:
        return play_replay(a)
    if a.level is None:
        raise BatterError("give --level (easy, medium or hard), or --replay TABLE")
    level = get_level(a.level, a.rules)
    challenge = challenge_of(a)
    if a.trace is not None:
        check_output(a.trace, "--trace")
    video = video_options(a)
    if video is not None:
        video.check_memory(level.time_limit)
    if a.video is not None:
        check_output(a.video, "--video", formats=VIDEO_WRITERS)
    files: tuple[str, ...] = ()
    if a.report is not None:
        from batter.play import games_report, play_report

        files = tuple(games_report.FILES if a.seeds is not None else play_report.FILES)
        check_output(a.report, "--report", directory=True, inside=dict.fromkeys(files, False))
    sources = [str(p) for p in (a.strokes or [default_dir(get_challenge(a.challenge).strokes)])]
    read = [*(("--strokes", s) for s in sources), ("--physics", a.physics)]
    # Each output apart from what the game reads and from the outputs before it: a trace
    # written where the video or the report's play.json then goes would be lost.
    before: list[tuple[str, Path | str | None]] = []
    for what, out in (("--trace", a.trace), ("--video", a.video), ("--report", a.report)):
        if out is not None:
            writes = files if what == "--report" else None
            check_apart(out, what, read, writes=writes, outputs=before)
            before.append((what, out))
    stroke_set = load_set([Path(s) for s in sources])
    physics = read_physics(a.physics) if a.physics is not None else None
    spec = GameSpec(
        level.name,
        level.rules,
        a.seed,
        tuple(sources),
        challenge,
        a.omniscient,
        physics.world if physics is not None else None,
    )
    if physics is not None and not a.quiet:
        print(f"physics: {physics.path} (sha256 {physics.sha256[:12]})")
    if physics is not None and physics.caveat():
        print(f"{PROG}: note: {physics.caveat()}", file=sys.stderr)
    for line in stroke_set.doubts:
        # A warning, not chatter: on stderr, and said under --quiet too.
        print(f"{PROG}: warning: {line}", file=sys.stderr)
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
    if video is not None:
        from batter.world.render import FrameRenderer, caption

        renderer = FrameRenderer(game.model, video.camera, video.size)
        ref = game.referee

        def film(r: StepRecord) -> None:
            if round(r.t / CONTROL_DT) % video.every == 0:
                ball = (
                    f"ball {ref.ball_index}/{MAX_BALLS}" if ref.ball_in_play else "all balls played"
                )
                frames.append(
                    caption(
                        renderer.render_data(game.data),
                        [
                            f"t = {r.t:5.2f} / {level.time_limit:.0f} s   score {format_score(r.score)}",
                            f"{ball}   {r.state}",
                        ],
                    )
                )

        hooks.append(film)
    printed = 0
    tty = sys.stderr.isatty() and not a.quiet
    progress_shown = False

    def clear_progress() -> None:
        nonlocal progress_shown
        if progress_shown:
            print("\r\033[K", end="", file=sys.stderr, flush=True)
            progress_shown = False

    def report(record: StepRecord) -> None:
        nonlocal printed, progress_shown
        results = game.referee.results
        while printed < len(results):
            if not a.quiet:
                clear_progress()
                print(results[printed].describe(), flush=True)
            printed += 1
        if tty and round(record.t * 50) % 50 == 0:
            print(
                f"\r\033[K  t = {record.t:5.1f} / {level.time_limit:.0f} s",
                end="",
                file=sys.stderr,
                flush=True,
            )
            progress_shown = True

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
        with TraceWriter(a.trace, game.referee) as writer:
            hooks.insert(0, writer)
            result = _run(game, robot, every, a.viewer)
    else:
        result = _run(game, robot, every, a.viewer)
    clear_progress()
    report_tail(result, a.quiet)
    if not a.quiet and not any(s.swung for s in robot.shots):
        print(f"no shot was taken: {robot.why_no_shot()}")
    if recorder is not None and a.report is not None:
        from batter.play.play_report import build_play_report

        with staged_folder(a.report) as stage:  # all of the report, or none of it
            recorder.save(stage, result)
            page = a.report / build_play_report(stage, shown=a.report).name
        if not a.quiet:
            print(f"wrote {page}")
    if video is not None and a.video is not None:
        from batter.world.render import write_animation

        written = write_animation(frames, a.video, fps=video.fps)
        if not a.quiet:
            print(f"wrote {written}")
    return 0


def play_replay(a: argparse.Namespace) -> int:
    """``--replay TABLE``: the stroke alone, filmed close up into --video."""
    from batter.play.replay import Replay, caption_lines
    from batter.strokes.table import load
    from batter.world.render import FrameRenderer, caption, write_animation

    for flag, value in (
        ("--seeds", a.seeds),
        ("--trace", a.trace),
        ("--report", a.report),
        ("--viewer", a.viewer),
        ("--strokes", a.strokes),
        ("--physics", a.physics),
    ):
        if value:
            raise BatterError(f"{flag} is for games; --replay films one stroke alone")
    if a.video is None:
        raise BatterError("--replay needs --video FILE.gif (or .mp4) to film the stroke into")
    video = video_options(a, replay=True)
    assert video is not None
    check_output(a.video, "--video", formats=VIDEO_WRITERS)
    table = load(a.replay)
    video.check_memory((sum(table.frames.values()) + table.hold_frames) * CONTROL_DT + 1.0)
    rep = Replay(table)
    renderer = FrameRenderer(rep.model, video.camera, video.size)
    frames: list[np.ndarray] = []
    k = 0

    def film(step: object, data: object) -> None:
        nonlocal k
        k += 1
        if k % video.every == 0:
            frames.append(caption(renderer.render_data(data), caption_lines(table, step)))  # type: ignore[arg-type]

    steps = rep.run(film)
    renderer.close()
    written = write_animation(frames, a.video, fps=video.fps)
    if not a.quiet:
        touched = next((s.t for s in steps if s.touched), None)
        print(
            f"{table.name}: setup {table.setup_time:.2f} s, "
            + (
                f"the ball is struck at {touched:.2f} s"
                if touched is not None
                else "the ball is never struck"
            )
            + f", {len(steps) * CONTROL_DT:.2f} s filmed"
        )
        print(f"wrote {written}")
    return 0


def play_seeds(a: argparse.Namespace, spec: GameSpec, notes: tuple[str, ...]) -> int:
    """``--seeds``: every game of the range on all cores, a row each, then mean and minimum."""
    for flag, value in (("--trace", a.trace), ("--video", a.video), ("--viewer", a.viewer)):
        if value:
            raise BatterError(f"{flag} records one game; use --seed with it, not --seeds")
    seeds = parse_seeds(a.seeds)
    if not a.quiet:
        for line in notes:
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

        with staged_folder(a.report) as stage:
            page = a.report / build_games_report(stage, spec, rows).name
        if not a.quiet:
            print(f"wrote {page}")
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
