"""Many games at once: ``batter-play --seeds A:B`` plays each seed on all cores and tabulates.

Each game is exactly the one ``batter-play --seed S`` with the same other options plays: the
same construction (``new_game``) in a worker process, and a game replays bit for bit.
"""

from __future__ import annotations

import math
import os
import statistics
from concurrent.futures import ProcessPoolExecutor
from dataclasses import dataclass
from pathlib import Path

from batter.base.errors import BatterError
from batter.base.numbers import decimal_int
from batter.robot.fsm import Robot
from batter.strokes.mix import load_set
from batter.world.challenges import Challenge
from batter.world.game import Game, GameResult
from batter.world.levels import get_level
from batter.world.physics import WorldPhysics
from batter.world.referee import MAX_BALLS, Outcome

MAX_GAMES = 10_000
"""Most games one ``--seeds`` range may ask for."""


@dataclass(frozen=True)
class GameSpec:
    """Everything that defines one game (picklable, for a worker process)."""

    level: str
    rules: str
    seed: int
    strokes: tuple[str, ...]
    """Stroke sources, mixed in order."""
    challenge: Challenge
    omniscient: bool = False
    physics: WorldPhysics | None = None
    """The world's physics (a calibrated world's, ``--physics``); None is ours."""


def new_game(spec: GameSpec) -> tuple[Game, Robot]:
    level = get_level(spec.level, spec.rules)
    robot = Robot(load_set([Path(s) for s in spec.strokes]).tables, level)
    world = spec.physics or WorldPhysics()
    game = Game(
        level,
        robot,
        seed=spec.seed,
        omniscient=spec.omniscient,
        challenge=spec.challenge,
        contacts=world.contacts,
        servo_gain=world.servo_gain,
    )
    return game, robot


@dataclass(frozen=True)
class GameRow:
    """How one game went."""

    seed: int
    score: float
    """Points out of 100."""
    goals: int
    blocked: int
    wide: int
    """Balls wide of the goal or off the field."""
    unplayed: int
    """Balls that ran out of time, struck or not, and balls never reached."""
    penalties: float
    """Points lost to penalties."""
    first_shot: float
    """Game time of the first swing (s); NaN if the robot never swung."""


def summarize(seed: int, result: GameResult, robot: Robot) -> GameRow:
    count = {o: sum(b.outcome is o for b in result.balls) for o in Outcome}
    wide = count[Outcome.WIDE] + count[Outcome.FELL_OFF]
    decided = count[Outcome.SCORED] + count[Outcome.BLOCKED] + wide
    swung = [s.t for s in robot.shots if s.swung]
    return GameRow(
        seed,
        result.score,
        result.goals,
        count[Outcome.BLOCKED],
        wide,
        MAX_BALLS - decided,
        result.penalties.total,
        swung[0] if swung else math.nan,
    )


def play_one(spec: GameSpec) -> GameRow:
    game, robot = new_game(spec)
    return summarize(spec.seed, game.run(), robot)


def parse_seeds(text: str) -> range:
    """``A:B`` (seeds A to B-1) or ``N`` (seeds 0 to N-1)."""
    from batter.base.cli import MAX_SEED

    try:
        lo, hi = (
            (decimal_int(v) for v in text.split(":")) if ":" in text else (0, decimal_int(text))
        )
    except ValueError:
        raise BatterError(f"--seeds {text!r} must be A:B (seeds A to B-1) or N") from None
    if not 0 <= lo < hi or hi - 1 > MAX_SEED:
        raise BatterError(f"--seeds {text!r} must name seeds within 0..{MAX_SEED}, A < B")
    if hi - lo > MAX_GAMES:
        raise BatterError(f"--seeds {text!r} asks for {hi - lo} games; at most {MAX_GAMES}")
    return range(lo, hi)


def play_many(specs: list[GameSpec], jobs: int | None = None) -> list[GameRow]:
    """Every game, on ``jobs`` processes (default: all cores), in the order given."""
    if not specs:
        return []
    load_set([Path(s) for s in specs[0].strokes])  # bad strokes: one error, before any work
    n = max(1, min(jobs or os.cpu_count() or 1, len(specs)))
    if n == 1:
        return [play_one(s) for s in specs]
    with ProcessPoolExecutor(n, initializer=_die_with_parent) as pool:
        return list(pool.map(play_one, specs))


def _die_with_parent() -> None:
    """In a game worker: end when the command that started it does, even by ``kill -9``
    (Linux's parent-death signal); a worker would otherwise play on, orphaned, to its end."""
    import ctypes
    import signal

    try:
        libc = ctypes.CDLL(None, use_errno=True)
        pr_set_pdeathsig = 1
        libc.prctl(pr_set_pdeathsig, signal.SIGTERM)
    except (OSError, AttributeError):  # not Linux: no such call, and nothing is lost
        pass


def format_score(score: float) -> str:
    """Points as the command line prints them: 100, 97.5, never 100.00."""
    return f"{score:.2f}".rstrip("0").rstrip(".")


def table_lines(rows: list[GameRow]) -> list[str]:
    head = f"{'seed':>6} {'score':>6} {'goals':>5} {'blocked':>7} {'wide':>4} {'unplayed':>8} {'penalties':>9} {'first shot':>10}"
    out = [head]
    for r in rows:
        first = f"{r.first_shot:.2f} s" if math.isfinite(r.first_shot) else "never"
        out.append(
            f"{r.seed:>6} {format_score(r.score):>6} {r.goals:>5} {r.blocked:>7} {r.wide:>4} "
            f"{r.unplayed:>8} {r.penalties:>9.2f} {first:>10}"
        )
    scores = [r.score for r in rows]
    firsts = sorted(r.first_shot for r in rows if math.isfinite(r.first_shot))
    median = statistics.median(firsts) if firsts else math.nan
    out.append(
        f"{len(rows)} games: mean {format_score(sum(scores) / len(scores))}, min "
        f"{format_score(min(scores))}, max {format_score(max(scores))}; goals "
        f"{sum(r.goals for r in rows)}, blocked {sum(r.blocked for r in rows)}, wide "
        f"{sum(r.wide for r in rows)}, unplayed {sum(r.unplayed for r in rows)}, penalties "
        f"{sum(r.penalties for r in rows):.2f}; first shot median {median:.2f} s, worst "
        f"{(firsts[-1] if firsts else math.nan):.2f} s"
    )
    return out
