"""``batter-search``: search stroke space for a target, and write the winners' stroke tables.

batter-search --target left --trials 500 [--rollouts N] [--noise PRESET] [--sampler S]
              [--seed N] [--storage URL] [--resume] [--out DIR]
"""

from __future__ import annotations

import sys
import time
from collections import Counter
from pathlib import Path

import optuna

from batter.cli import ArgumentParser, non_negative_int, positive_int, run
from batter.errors import BatterError, choose
from batter.strokes import load
from stroke_search.artifacts import FILM, RESULTS, replay_qpos, save_film, save_results
from stroke_search.figures import draw_fan, fan_data
from stroke_search.measure import StrokeSpec, measure
from stroke_search.noise import PRESETS
from stroke_search.report import build_search_report
from stroke_search.search import (
    RESTS,
    SearchConfig,
    SearchResult,
    parse_target,
    run_search,
    warm_start_params,
    write_json,
    write_outputs,
)
from stroke_search.study import SAMPLERS

PROG = "batter-search"


def parser() -> ArgumentParser:
    ap = ArgumentParser(
        prog=PROG, description="Search stroke space with Optuna and noisy MuJoCo rollouts."
    )
    ap.add_argument(
        "--target", required=True, help="left, center, right, or a goal-line y in metres"
    )
    ap.add_argument("--trials", type=positive_int, default=500)
    ap.add_argument("--rollouts", type=positive_int, default=32, help="noisy rollouts per trial")
    ap.add_argument("--noise", default="default", help=f"one of {', '.join(PRESETS)}")
    ap.add_argument("--sampler", default="tpe", help=f"one of {', '.join(SAMPLERS)}")
    ap.add_argument("--seed", type=non_negative_int, default=0)
    ap.add_argument(
        "--storage",
        help="RDB URL (sqlite:///f.db, postgresql://...); default a journal file in --out",
    )
    ap.add_argument("--resume", action="store_true", help="continue the study in the storage")
    ap.add_argument("--out", type=Path, help="run folder (default runs/<target>-<seed>)")
    ap.add_argument("--batch", type=positive_int, default=8, help="trials per batched rollout call")
    ap.add_argument(
        "--rest", default="home", help="rest pose of the strokes: home (default) or ready"
    )
    ap.add_argument(
        "--warm-start",
        type=Path,
        action="append",
        default=[],
        metavar="TABLE",
        help="a stroke table whose search parameters a new study tries first (repeatable)",
    )
    ap.add_argument("--quiet", action="store_true")
    return ap


def no_stroke_message(study: optuna.Study, name: str, y: float) -> str:
    """Why a search has no winner, in one line: what became of its trials."""
    trials = study.get_trials(deepcopy=False)
    reasons = Counter(
        str(t.user_attrs.get("reason", t.state.name.lower()))
        for t in trials
        if t.state != optuna.trial.TrialState.COMPLETE
    )
    common = ", ".join(f"{k} ({v})" for k, v in reasons.most_common(3))
    return (
        f"no stroke reaches target {name} (y = {y:+.2f} m): none of {len(trials)} trials "
        f"gave a feasible stroke; {common or 'no trials ran'}"
    )


def search(argv: list[str] | None) -> int:
    a = parser().parse_args(argv)
    optuna.logging.set_verbosity(optuna.logging.WARNING)
    name, y = parse_target(a.target)
    # Checked before the run folder is made, with the same messages the library gives.
    choose("noise preset", a.noise, PRESETS)
    choose("sampler", a.sampler, SAMPLERS)
    choose("rest pose", a.rest, RESTS)
    out = a.out or Path("runs") / f"{name}-{a.seed}"
    if out.exists() and not out.is_dir():
        raise BatterError(f"--out {out} exists and is not a directory")
    cfg = SearchConfig(
        name,
        y,
        a.trials,
        a.rollouts,
        a.noise,
        a.sampler,
        a.seed,
        a.storage,
        a.resume,
        out,
        a.batch,
        rest=a.rest,
        warm_start=tuple(warm_start_params(load(p)) for p in a.warm_start),
    )
    out.mkdir(parents=True, exist_ok=True)
    write_json(out / "config.json", cfg.to_json())
    start = time.perf_counter()
    tty = sys.stderr.isatty()

    def progress(done: int, total: int, best: float) -> None:
        if a.quiet:
            return
        width = 30
        filled = int(width * done / max(total, 1))
        bar = "#" * filled + "-" * (width - filled)
        line = f"[{bar}] {done}/{total} trials  best cost {best:.4f}  {time.perf_counter() - start:.0f} s"
        print(("\r" if tty else "") + line, end="" if tty else "\n", file=sys.stderr, flush=True)

    result = run_search(cfg, progress)
    if tty and not a.quiet:
        print(file=sys.stderr)
    if result.winner is None and not result.interrupted:
        raise BatterError(no_stroke_message(result.study, name, y))
    written = write_outputs(cfg, result)
    if result.winner is not None and result.top_results:
        draw_fan(
            fan_data([result.winner.name], result.top_results[:1]),
            out / "winner_paths.png",
            f"{result.winner.name}: {result.winner.rollouts} noisy rollouts ({cfg.noise})",
        )
        written.append(out / "winner_paths.png")
        written.extend(save_artifacts(cfg, result))
        written.append(build_search_report(out))
    done = len(result.study.trials)
    print(
        f"{done} trials in {result.seconds:.1f} s (+{result.eval_seconds:.1f} s to measure the top "
        f"{len(result.top)}){' - interrupted, kept what was done' if result.interrupted else ''}"
    )
    if result.winner is None:
        print("interrupted before any stroke was measured", file=sys.stderr)
        return 130
    w = result.winner
    gl = w.crossings[-1]
    print(
        f"winner {w.name}: goal line y {gl.y:+.3f} ± {gl.y_std:.3f} m (target {y:+.2f}), "
        f"success {w.success_rate:.2f}, ball {w.ball_speed:.2f} m/s, cost {w.cost.get('total', float('nan')):.4f}"
    )
    for p in written:
        print(f"wrote {p}")
    return 130 if result.interrupted else 0


def save_artifacts(cfg: SearchConfig, result: SearchResult) -> list[Path]:
    """Rollouts of the top candidates and of the hand-tuned baseline (same noise, same draws),
    and the winner's nominal replay, so that reports rebuild without running anything."""
    from stroke_search.remeasure_hand import hand_engine, hand_specs

    assert result.winner is not None
    engine = result.engine
    rollouts = result.top[0].rollouts
    _, baseline = measure(hand_engine(cfg.noise), hand_specs(), cfg.noise, rollouts, cfg.seed + 1)
    groups = {
        "top": [(t.name, r) for t, r in zip(result.top, result.top_results, strict=True)],
        "baseline": [(s.name, r) for s, r in zip(hand_specs(), baseline, strict=True)],
    }
    save_results(cfg.out / RESULTS, groups)
    w = result.winner
    spec = StrokeSpec(w.name, w.waypoints, w.frames, w.kind, w.target_y)
    save_film(cfg.out / FILM, replay_qpos(engine, spec))
    return [cfg.out / RESULTS, cfg.out / FILM]


def main(argv: list[str] | None = None) -> int:
    return run(PROG, lambda: search(argv))


if __name__ == "__main__":
    raise SystemExit(main())
