"""``batter-search``: search stroke space for one target or a whole set, and write the winners'
stroke tables, measured from the pose the robot waits in, ready for ``batter-play --strokes``.

batter-search (--target T | --targets T,T,... | --set) [--trials 500] [--rollouts N]
              [--noise PRESET] [--sampler S] [--seed N] [--storage URL] [--resume]
              [--out DIR] [--rest home|ready] [--warm-start TABLE|DIR ...]
              [--physics FILE] [--quiet]
"""

from __future__ import annotations

import argparse
import os
import shutil
import sys
import time
from collections import Counter
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import optuna

from batter.base.atomic import check_apart, staged_folder, write_json
from batter.base.cli import ArgumentParser, positive_int, run, seed_int
from batter.base.drawings import Drawings
from batter.base.errors import BatterError
from batter.base.reading import read_json
from batter.strokes.table import StrokeTable, load, save
from batter.world.challenges import CHALLENGES
from batter.world.physics import WorldPhysics, read_physics
from stroke_search.engine.rollout import RULES
from stroke_search.loop import workers
from stroke_search.loop.baselines import Baselines, measure_baselines, shipped_dir
from stroke_search.loop.config import MAX_SEED, PLAY_REST, SearchConfig, read_config
from stroke_search.loop.interrupt import GentleStop
from stroke_search.loop.pruning import PRUNERS
from stroke_search.loop.run_folder import RUN_ENTRIES, ResumeConflict, RunFolder
from stroke_search.loop.search import (
    SearchResult,
    run_search,
    warm_start_params,
    with_verdict,
    write_outputs,
)
from stroke_search.loop.study import JOURNAL_NAME, open_storage, peek_study, sqlite_file
from stroke_search.loop.targets import SET_TARGETS, parse_target, parse_targets
from stroke_search.loop.verdict import Verdict, judge, standing
from stroke_search.loop.warm_start import warm_tables
from stroke_search.reports.artifacts import replay_qpos, save_film, save_results
from stroke_search.reports.figures import draw_fan, fan_data
from stroke_search.reports.search_report import build_search_report

PROG = "batter-search"
DEFAULTS: dict[str, Any] = {
    "trials": 500,
    "rollouts": 32,
    "noise": "default",
    "sampler": "tpe",
    "seed": 0,
    "batch": 8,
    "rest": "home",
    "pruner": "none",
}
"""Defaults of the settings a resume may leave out (they are then the first run's)."""


FLAGS = {
    "target": "--target",
    "target_y": "--target",
    "rollouts": "--rollouts",
    "noise": "--noise",
    "sampler": "--sampler",
    "seed": "--seed",
    "rest": "--rest",
    "storage": "--storage",
    "warm_start": "--warm-start",
    "pruner": "--pruner",
    "top_k": "top_k",
    "eval_rollouts": "eval_rollouts",
    "physics_sha256": "--physics",
}
"""The flag of each search setting, for messages."""


def parser() -> ArgumentParser:
    ap = ArgumentParser(
        prog=PROG,
        description="Search stroke space with Optuna and noisy MuJoCo rollouts. The tables "
        f"written are measured from the {PLAY_REST.upper()} pose the robot waits in.",
    )
    which = ap.add_mutually_exclusive_group()
    which.add_argument("--target", help="left, center, right, or a goal-line y in metres")
    which.add_argument("--targets", help="several targets, comma-separated: one study each")
    which.add_argument(
        "--set", action="store_true", help=f"the shipped set's targets ({','.join(SET_TARGETS)})"
    )
    ap.add_argument("--trials", type=positive_int, help="trials per target (default 500)")
    ap.add_argument("--rollouts", type=positive_int, help="noisy rollouts per trial (default 32)")
    ap.add_argument("--noise", help="noise preset (default 'default'); see docs")
    ap.add_argument("--sampler", help="tpe (default), cmaes or random")
    ap.add_argument("--seed", type=seed_int, help=f"0..{MAX_SEED} (default 0)")
    ap.add_argument(
        "--storage",
        help="RDB URL (sqlite:///f.db, postgresql://...); default a journal file in --out",
    )
    ap.add_argument(
        "--resume",
        action="store_true",
        help="continue the run in --out; settings left out are the first run's",
    )
    ap.add_argument(
        "--out", type=Path, help="run folder (default runs/<target>-<seed>, runs/set-<seed>)"
    )
    ap.add_argument(
        "--batch", type=positive_int, help="trials per batched rollout call (default 8)"
    )
    ap.add_argument(
        "--rest",
        help="rest pose the search starts strokes from: home (default; faster, tighter strokes) "
        f"or ready; either way the tables are measured from {PLAY_REST}",
    )
    ap.add_argument(
        "--warm-start",
        type=Path,
        action="append",
        metavar="TABLE|DIR",
        help="a stroke table whose parameters a new study tries first, or a stroke directory: "
        "its table for each target (search_<target>.json, or one aimed at that y), else its "
        "searched tables aimed nearest the target on either side; repeatable (default: the "
        "shipped set the search compares with; 'none' starts cold)",
    )
    ap.add_argument(
        "--pruner",
        help=f"stop hopeless trials on their first rollouts: {', '.join(PRUNERS)} "
        f"(default {DEFAULTS['pruner']})",
    )
    ap.add_argument(
        "--physics",
        type=Path,
        metavar="FILE",
        help="search in a calibrated world: a batter-calibrate physics file (its content, by "
        "SHA-256, defines the study; the noise preset spreads about it)",
    )
    ap.add_argument("--quiet", action="store_true", help="print only the verdicts")
    return ap


def given_settings(a: argparse.Namespace) -> set[str]:
    keys = [*DEFAULTS, "storage"]
    out = {k for k in keys if getattr(a, k) is not None}
    if a.warm_start:
        out.add("warm_start")
    if a.physics is not None:
        out.update(("physics", "physics_sha256"))
    if a.target is not None or a.targets is not None or a.set:
        out.add("target")
    return out


def warm_sources(a: argparse.Namespace, noise: str) -> tuple[list[Path], bool]:
    """Where a new study's first trials come from, and whether the user named them. By default
    the shipped set the search compares with: a search then starts from the best strokes known
    for its target, and its winner is measured against them (a search from scratch is a draw:
    500 trials of seeds 0 to 2 for ``left`` cost 0.61 to 1.69)."""
    if a.warm_start is None:
        return [Path(shipped_dir(noise))], False
    if any(str(p) == "none" for p in a.warm_start):
        if len(a.warm_start) > 1:
            raise BatterError("--warm-start none starts cold: give it no other sources")
        return [], True
    return list(a.warm_start), True


@dataclass(frozen=True)
class Job:
    """One target's search: its config and its run folder."""

    cfg: SearchConfig
    folder: RunFolder


def plan(a: argparse.Namespace) -> tuple[list[Job], RunFolder, bool]:
    """Every target's config, checked against its run folder, before anything is written."""
    given = given_settings(a)
    is_set = a.set or a.targets is not None
    out: Path | None = a.out
    first: SearchConfig | None = None
    if a.target is None and not is_set:
        if not (a.resume and out is not None):
            raise BatterError("give --target, --targets or --set (or --resume with --out)")
        folder = RunFolder(out)
        if not folder.config.is_file():
            is_set = (out / "set.json").is_file()
            if not is_set:
                raise BatterError(f"--resume: {out} holds no search to continue (no config.json)")
        else:
            first = read_config(folder.config)
    if is_set and a.target is None and a.targets is None and not a.set:
        targets = _set_targets(RunFolder(out))  # type: ignore[arg-type]
    elif is_set:
        targets = (
            parse_targets(a.targets)
            if a.targets is not None
            else [parse_target(t) for t in SET_TARGETS]
        )
    elif first is not None:
        targets = [(first.target, first.target_y)]
    else:
        targets = [parse_target(a.target)]
    settings: dict[str, Any] = {
        k: (getattr(a, k) if getattr(a, k) is not None else v) for k, v in DEFAULTS.items()
    }
    if out is None:
        out = Path("runs") / (
            f"set-{settings['seed']}" if is_set else f"{targets[0][0]}-{settings['seed']}"
        )
    root = RunFolder(out)
    root.check_usable()
    sources, named = warm_sources(a, settings["noise"])
    # What the run writes in --out must not be what it reads: a warm start, the physics file,
    # or an SQLite storage's database (a summary.json written over it ends the study).
    read = [
        *(("--warm-start", p) for p in sources),
        ("--physics", a.physics),
        ("--storage", sqlite_file(a.storage)),
    ]
    writes = (
        ("set.json", "strokes", "report", *(root.sub(name).root.name for name, _ in targets))
        if is_set
        else RUN_ENTRIES
    )
    check_apart(out, "--out", read, writes=writes)
    _check_kind(root, is_set, targets if a.resume and (a.set or a.targets is not None) else None)
    jobs: list[Job] = []
    notes: list[str] = []
    physics = read_physics(a.physics) if a.physics is not None else None
    for name, y in targets:
        folder = root.sub(name) if is_set else root
        asked = SearchConfig(
            name,
            y,
            trials=settings["trials"],
            rollouts=settings["rollouts"],
            noise=settings["noise"],
            sampler=settings["sampler"],
            seed=settings["seed"],
            storage=a.storage,
            resume=a.resume,
            out=folder.root,
            batch=settings["batch"],
            rest=settings["rest"],
            pruner=settings["pruner"],
            warm_start=tuple(
                warm_start_params(t) for t in warm_tables(name, y, sources, notes, named)
            ),
            physics=str(a.physics) if physics is not None else None,
            physics_sha256=physics.sha256 if physics is not None else None,
        )
        try:
            jobs.append(Job(folder.resolve(asked, given), folder))
        except ResumeConflict as e:
            raise BatterError(e.describe(FLAGS) + " (--out)") from None
        folder.check_writable([name], jobs[-1].cfg.top_k)
        cfg = jobs[-1].cfg
        db = sqlite_file(cfg.storage)
        if cfg.resume and folder.config.is_file() and db is not None and not db.is_file():
            # SQLite would make an empty database there, and the resume would start again.
            raise BatterError(
                f"--resume: this run's storage {cfg.storage} names no database file from here "
                f"({db.absolute()}): run it from the folder it was started in"
            )
        journal = folder.root / JOURNAL_NAME
        resumed = cfg.resume and folder.config.is_file() and cfg.storage is None
        if resumed and not os.path.lexists(journal):
            # A new study there would pass for the old one continued.
            raise BatterError(
                f"--resume: {folder.root} holds a search's config.json but no {JOURNAL_NAME}: "
                "its study is gone, so there is nothing to continue"
            )
        # A study that cannot be continued or begun is refused before any target runs.
        peek_study(cfg.storage, folder.root, cfg.study_name, RULES, cfg.resume)
        if cfg.physics is not None:  # given now, or a resume's own (its config's)
            said = (physics or read_physics(Path(cfg.physics))).caveat()
            if said and said not in notes:
                notes.append(said)
    if is_set:  # the set's own folder gathers every target's winner
        root.check_writable([name for name, _ in targets])
    if is_set and not a.resume and (root.root / "set.json").exists():
        raise BatterError(
            f"{root.root} holds a set already; pass --resume to continue it, or choose another --out"
        )
    for n in notes:
        print(f"{PROG}: note: {n}", file=sys.stderr)
    return jobs, root, is_set


def _check_kind(root: RunFolder, is_set: bool, resumed: list[tuple[str, float]] | None) -> None:
    """A folder holds one search (config.json) or one set (set.json), never both: a run of
    the other kind there is refused, new or resumed, and a set is resumed with its own
    targets (``resumed``: those given on a resume, if any)."""
    if is_set and root.config.is_file():
        raise BatterError(
            f"{root.root} holds a search of one target (config.json), not a set: a set needs "
            "a folder of its own; choose another --out"
        )
    holds_set = (root.root / "set.json").is_file()
    if not is_set and holds_set:
        raise BatterError(
            f"{root.root} holds a set (set.json): continue it with --resume and no target, or "
            "choose another --out"
        )
    if resumed is not None and holds_set:
        stored = _set_targets(root)
        if sorted(resumed) != sorted(stored):
            names = ", ".join(n for n, _ in stored)
            raise BatterError(
                f"--resume: {root.root} is a set of {names}; resume it with --resume and no target"
            )


def _set_targets(root: RunFolder) -> list[tuple[str, float]]:
    path = root.root / "set.json"
    data = read_json(path, "set file")
    try:
        targets = [(str(n), float(y)) for n, y in data["targets"]]
    except (ValueError, KeyError, TypeError) as e:
        raise BatterError(f"{path} is damaged: {e}") from None
    if not targets:
        raise BatterError(f"{path} is damaged: it names no target")
    # Each target is checked, as every config's is, when its SearchConfig is made: before its
    # folder is looked into or written.
    return targets


def no_stroke_message(study: optuna.Study, name: str, y: float, unplayable: int) -> str:
    """Why a search has no winner, in one line: what became of its trials."""
    trials = study.get_trials(deepcopy=False)
    reasons = Counter(
        str(t.user_attrs.get("reason", t.state.name.lower()))
        for t in trials
        if t.state != optuna.trial.TrialState.COMPLETE
    )
    common = ", ".join(f"{k} ({v})" for k, v in reasons.most_common(3))
    if unplayable:
        return (
            f"no playable stroke for target {name} (y = {y:+.2f} m): the best {unplayable} of "
            f"{len(trials)} trials never scored when measured again; try more trials"
        )
    return (
        f"no stroke reaches target {name} (y = {y:+.2f} m): none of {len(trials)} trials "
        f"gave a feasible stroke; {common or 'no trials ran'}"
    )


@dataclass(frozen=True)
class Outcome:
    """What one target's search left behind."""

    winner: StrokeTable | None
    verdict_lines: tuple[str, ...]
    interrupted: bool
    world: WorldPhysics | None = None
    """The calibrated world it searched in, as read when it began."""


def search_one(job: Job, quiet: bool, label: str) -> Outcome:
    cfg = job.cfg
    if cfg.resume and job.folder.config.is_file() and not quiet:
        print(f"{label}resuming study {cfg.study_name} in {job.folder.root}", file=sys.stderr)
    write_json(job.folder.config, cfg.to_json())
    if cfg.physics is not None and not quiet:
        sha = cfg.physics_sha256[:12] if cfg.physics_sha256 else "?"
        print(f"{label}physics: {cfg.physics} (sha256 {sha})", file=sys.stderr)
    start = time.perf_counter()
    tty = sys.stderr.isatty()

    def progress(done: int, total: int, best: float) -> None:
        if quiet:
            return
        width = 30
        filled = int(width * done / max(total, 1))
        bar = "#" * filled + "-" * (width - filled)
        line = f"{label}[{bar}] {done}/{total} trials  best cost {best:.4f}  {time.perf_counter() - start:.0f} s"
        print(
            ("\r\033[K" if tty else "") + line, end="" if tty else "\n", file=sys.stderr, flush=True
        )

    try:
        result = run_search(cfg, progress)
    except (OSError, optuna.exceptions.StorageInternalError) as e:
        # A full disk or a storage gone mid-run: what the study holds is kept; its trials
        # left running are reclaimed by the next run on it.
        why = e.strerror if isinstance(e, OSError) and e.strerror else str(e).splitlines()[0]
        where = f" ({e.filename})" if isinstance(e, OSError) and e.filename else ""
        raise BatterError(
            f"{label}the search's storage failed: {why}{where}; the trials it holds are kept, "
            "and --resume continues once it works again"
        ) from None
    if tty and not quiet:
        print(file=sys.stderr)
    counted = workers.counted(result.study)
    if cfg.resume and result.counted_before >= cfg.trials:
        # Said even under --quiet: nothing was searched, whatever --trials asked for.
        print(
            f"{PROG}: note: {label}study {cfg.study_name} already holds {result.counted_before} "
            f"trials, --trials {cfg.trials}: none run; give a larger --trials to search on",
            file=sys.stderr,
        )
    elif cfg.resume and not quiet:
        print(
            f"{label}study {cfg.study_name}: {counted} trials done "
            f"({counted - result.counted_before} by this run)",
            file=sys.stderr,
        )
    if result.winner is None and not result.interrupted:
        write_outputs(cfg, result)
        raise BatterError(
            no_stroke_message(result.study, cfg.target, cfg.target_y, result.unplayable)
        )
    verdict, baselines = judge_winner(cfg, result) if result.winner is not None else (None, None)
    if result.winner is not None and verdict is not None:
        # Once, here: the run's table and the set's copy of it are this one.
        result.winner = with_verdict(result.winner, verdict)
    # A Ctrl-C (or SIGTERM) now waits for the outputs: a run folder holds all of them or, if
    # the stop came before, none of this run's.
    writing = GentleStop(insists=False)
    with writing:
        written = write_run(job, result, verdict, baselines)
    stopped = result.interrupted or writing.requested
    done = counted - result.counted_before
    if not quiet:
        print(
            f"{label}{done} trials in {result.seconds:.1f} s (+{result.eval_seconds:.1f} s to measure "
            f"the top {len(result.top)} from {PLAY_REST})"
            f"{' - interrupted, kept what was done' if stopped else ''}"
        )
    if result.winner is None:
        return Outcome(None, (), True, result.world)
    lines = tuple(verdict.lines()) if verdict else ()
    for line in lines:
        print(f"{label}{line}")
    if not quiet:
        for p in written:
            print(f"{label}wrote {p}")
    return Outcome(result.winner, lines, stopped, result.world)


def write_run(
    job: Job, result: SearchResult, verdict: Verdict | None, baselines: Baselines | None
) -> list[Path]:
    """Every output of a run: tables, summary, figures, artifacts and its report, all or none.

    They are written into a staging folder inside the run folder and moved into place when all
    are written, the report's page last; the study and config.json stay where they are, read
    there by the report. A stop or a full disk midway leaves the outputs of the run before."""
    cfg = job.cfg
    with staged_folder(job.folder.root) as stage:
        staged = RunFolder(stage)
        written = write_outputs(cfg, result, verdict, staged)
        if result.winner is not None:
            drawings = Drawings()
            drawings.add(
                draw_fan,
                fan_data(
                    [result.winner.name], result.top_results[:1], targets=[cfg.target_y], winner=0
                ),
                staged.winner_paths,
                f"{result.winner.name}: {result.winner.rollouts} noisy rollouts ({cfg.noise}) "
                f"from {PLAY_REST.upper()}",
            )
            written.append(staged.winner_paths)
            assert baselines is not None
            written.extend(save_artifacts(cfg, result, baselines, staged))
            written.append(build_search_report(stage, live=job.folder.root, drawings=drawings))
    return [job.folder.root / p.relative_to(stage) for p in written]


def judge_winner(cfg: SearchConfig, result: SearchResult) -> tuple[Verdict, Baselines]:
    """The verdict on the winner, and the baselines' rollouts it was judged against."""
    assert result.winner is not None
    w = result.winner
    b = measure_baselines(
        cfg.target,
        cfg.target_y,
        cfg.noise,
        w.rollouts,
        cfg.seed + 1,
        result.play_engine,
        # As read when the search began: a file changed since must not cost the run its outputs.
        result.world,
    )
    hand = next(standing(n, r, cfg.target_y) for n, r in b.hand if n == b.hand_nearest)
    shipped = standing(*b.shipped, cfg.target_y) if b.shipped else None
    hint: str | None = "TABLE"
    if b.shipped:
        path = Path(shipped_dir(cfg.noise)) / f"{b.shipped[0]}.json"
        # A search that began from the shipped stroke is not told to begin from it.
        try:
            began = any(p == warm_start_params(load(path)) for p in cfg.warm_start)
        except BatterError:  # a table that records no search parameters began nothing
            began = False
        hint = None if began else str(path)
    verdict = judge(
        cfg.target,
        cfg.target_y,
        standing(w.name, result.top_results[0], cfg.target_y),
        hand,
        shipped,
        cfg.trials,
        hint,
    )
    return verdict, b


def save_artifacts(
    cfg: SearchConfig, result: SearchResult, b: Baselines, folder: RunFolder
) -> list[Path]:
    """Rollouts of the top candidates and of the baselines (same noise, same draws), and the
    winner's nominal replay, so that reports rebuild without running anything; into
    ``folder``."""
    assert result.winner is not None
    groups = {
        "top": [(t.name, r) for t, r in zip(result.top, result.top_results, strict=True)],
        "baseline": [*b.hand, *([b.shipped] if b.shipped else [])],
    }
    save_results(folder.rollouts, groups)
    w = result.winner
    spec = w.stroke()
    save_film(folder.film, replay_qpos(result.play_engine, spec))
    return [folder.rollouts, folder.film]


def search(argv: list[str] | None) -> int:
    a = parser().parse_args(argv)
    optuna.logging.set_verbosity(optuna.logging.WARNING)
    jobs, root, is_set = plan(a)
    if jobs[0].cfg.storage is not None:
        open_storage(jobs[0].cfg.storage, root.root)  # unreachable: refused before writing
    if is_set:
        write_json(
            root.root / "set.json",
            {"targets": [[j.cfg.target, j.cfg.target_y] for j in jobs]},
        )
    outcomes = []
    failed = []
    for k, job in enumerate(jobs):
        label = f"[{job.cfg.target} {k + 1}/{len(jobs)}] " if is_set else ""
        try:
            o = search_one(job, a.quiet, label)
        except BatterError as e:
            if not is_set:
                raise
            print(f"{PROG}: {label}{e}", file=sys.stderr)
            failed.append(job.cfg.target)
            continue
        outcomes.append((job, o))
        if o.interrupted:
            break
    interrupted = any(o.interrupted for _, o in outcomes)
    if is_set:
        finish_set(root, outcomes, a.quiet, len(jobs))
        if failed:
            print(f"{PROG}: no stroke for {', '.join(failed)}; the set lacks them", file=sys.stderr)
            return 1
    elif outcomes and outcomes[0][1].winner is not None and not (a.quiet or interrupted):
        job = outcomes[0][0]
        challenge = f" --challenge {job.cfg.noise}" if job.cfg.noise in CHALLENGES else ""
        print(
            f"play it in the shipped set: batter-play --level hard{challenge} --strokes "
            f"{shipped_dir(job.cfg.noise)} {job.folder.strokes}"
        )
    return 130 if interrupted else 0


def finish_set(
    root: RunFolder, outcomes: list[tuple[Job, Outcome]], quiet: bool, targets: int
) -> None:
    """Gather the winners into one stroke directory, and report on the set of ``targets``."""
    winners = [o.winner for _, o in outcomes if o.winner is not None]
    if not winners:
        return
    from stroke_search.reports.set_report import build_set_report

    noise = outcomes[0][0].cfg.noise
    # The set's tables and its report, all or none: the report compares the whole set, so the
    # tables of targets searched before (a resumed set) are staged beside the new winners.
    with staged_folder(root.root) as stage:
        staged = RunFolder(stage)
        new = {f"{w.name}.json" for w in winners}
        staged.strokes.mkdir()
        if root.strokes.is_dir():
            for old in sorted(root.strokes.glob("*.json")):
                if old.name not in new and old.is_file():
                    shutil.copyfile(old, staged.strokes / old.name)
        for w in winners:
            save(w, staged.strokes / f"{w.name}.json")
        staged_page = build_set_report(
            root.root,
            staged.strokes,
            noise,
            report=staged.report,
            shown=root.strokes,
            world=outcomes[0][1].world,
        )
        page = root.root / staged_page.relative_to(stage)
    if not quiet:
        print(f"wrote {root.strokes}/ ({len(winners)} tables)")
        print(f"wrote {page}")
        stopped = any(o.interrupted for _, o in outcomes)
        if stopped or len(winners) < targets:
            # A set cut short is not the set asked for: say how to finish it, not to play it.
            why = "interrupted" if stopped else "incomplete"
            print(
                f"the set is {why}: {len(winners)} of {targets} targets; finish it with "
                f"batter-search --out {root.root} --resume"
            )
        else:
            print(f"play it: batter-play --level hard --strokes {root.strokes}")


def main(argv: list[str] | None = None) -> int:
    return run(PROG, lambda: search(argv))


if __name__ == "__main__":
    raise SystemExit(main())
