"""The search loop: ask Optuna for strokes in batches, roll them out, tell it their cost."""

from __future__ import annotations

import dataclasses
import math
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

import optuna
from optuna.exceptions import UpdateFinishedTrialError
from optuna.trial import TrialState

from batter.base.atomic import write_json
from batter.base.errors import BatterError
from batter.strokes.table import Stroke, StrokeTable, save
from batter.world.physics import WorldPhysics, read_physics
from stroke_search.engine.measure import measure, programs
from stroke_search.engine.noise import Perturbation, get_preset
from stroke_search.engine.outcomes import RolloutResult
from stroke_search.engine.rollout import RULES, RolloutEngine
from stroke_search.engine.world_noise import world_perturbations
from stroke_search.loop import journal, sampler_state, workers
from stroke_search.loop.candidates import Candidate, CandidateBuilder, StrokeParams
from stroke_search.loop.config import PLAY_REST, RESTS, SearchConfig
from stroke_search.loop.cost import CostTerms, CostWeights, rollout_costs, stroke_cost
from stroke_search.loop.interrupt import GentleStop
from stroke_search.loop.pruning import make_pruner, stages
from stroke_search.loop.remeasure import moved
from stroke_search.loop.run_folder import RunFolder, RunSummary
from stroke_search.loop.study import (
    WARM_START,
    check_rules,
    checked_params,
    distributions,
    make_sampler,
    open_storage,
    open_study,
)
from stroke_search.loop.targets import parse_target
from stroke_search.loop.verdict import Verdict, own_problems, standing_of

__all__ = [
    "SearchConfig",
    "SearchResult",
    "parse_target",
    "rank_candidates",
    "run_search",
    "warm_start_params",
    "with_verdict",
]


@dataclass
class SearchResult:
    """What a search produced."""

    study: optuna.Study
    winner: StrokeTable | None
    top: list[StrokeTable]
    top_results: list[RolloutResult]
    top_params: list[StrokeParams]
    seconds: float
    """Wall time of the trials (s)."""
    eval_seconds: float
    """Wall time of the final measurement (s)."""
    interrupted: bool = False
    stats: dict[str, float] = field(default_factory=dict)
    engine: RolloutEngine = field(default_factory=RolloutEngine)
    """The engine the trials ran in (from the search's rest pose)."""
    play_engine: RolloutEngine = field(default_factory=RolloutEngine)
    """The engine the top candidates were measured in (from PLAY_REST)."""
    unplayable: int = 0
    """Top candidates left out because no rollout of theirs reached the goal or scored."""
    counted_before: int = 0
    """Trials complete or pruned in the study when this run began (trials): a resume's."""
    world: WorldPhysics | None = None
    """The calibrated world searched in (``--physics``), as read when the search began."""


def warm_start_params(table: StrokeTable) -> dict[str, float]:
    """The search parameters a table's stroke was found with, to start another search from."""
    return checked_params(table.provenance.get("params"), f"stroke table {table.name!r}")


def params_of(trial: optuna.trial.FrozenTrial | optuna.Trial) -> StrokeParams:
    p = dict(trial.params)
    p["frames"] = int(p["frames"])
    return StrokeParams(**p)


def search_world(cfg: SearchConfig) -> WorldPhysics | None:
    """The calibrated world a search runs in (``--physics``), as it was when the search began:
    a physics file changed since then is refused (its hash defines the study)."""
    if cfg.physics is None:
        return None
    f = read_physics(Path(cfg.physics))
    if f.sha256 != cfg.physics_sha256:
        raise BatterError(
            f"physics file {cfg.physics} changed since this search began (its SHA-256 was "
            f"{cfg.physics_sha256}); start a new search with another --out"
        )
    return f.world


def run_search(
    cfg: SearchConfig,
    progress: Callable[[int, int, float], None] | None = None,
    engine: RolloutEngine | None = None,
    weights: CostWeights | None = None,
) -> SearchResult:
    """Run (or continue) the study to ``cfg.trials`` trials, then measure its best strokes."""
    preset = get_preset(cfg.noise)
    storage = open_storage(cfg.storage, cfg.out)
    sampler = make_sampler(cfg.sampler, cfg.seed, cfg.trials)
    study = open_study(cfg.study_name, storage, sampler, cfg.resume, make_pruner(cfg.pruner))
    check_rules(study, RULES)
    rest = RESTS[cfg.rest]
    world = search_world(cfg)
    contacts = world.contacts if world is not None else None
    engine = engine or RolloutEngine(contacts=contacts, rest=rest, ground=preset.has_ground)
    play_rest = RESTS[PLAY_REST]
    builder = CandidateBuilder(rest, () if cfg.rest == PLAY_REST else (play_rest,))
    perts = (
        world_perturbations(cfg.rollouts, preset, cfg.seed, world)
        if world is not None
        else engine.perturbations(cfg.rollouts, preset, cfg.seed)
    )
    plan = stages(cfg.rollouts, cfg.pruner)
    rollout_pruned = 0
    dists = distributions()
    if cfg.warm_start and not study.trials:
        for params in cfg.warm_start:
            study.enqueue_trial(dict(params), skip_if_exists=True)
    ik_time, ik_solves, feasible = 0.0, 0, 0
    t0 = time.perf_counter()
    interrupted = False
    pending: list[optuna.Trial] = []
    failures = 0
    stop = GentleStop()
    clean = False  # whether the loop ended without an error on its way out
    budget = workers.BudgetReached(study, cfg.trials)
    me = workers.this_worker()
    counted_before = workers.counted(study)
    try:
        stop.install()
        workers.reclaim_stale(study)
        if cfg.resume:
            sampler_state.restore(study)
        while not budget.reached and workers.counted(study) < cfg.trials:
            if stop.requested:
                raise KeyboardInterrupt  # at a safe point: nothing is being written
            pending = []
            batch: list[tuple[optuna.Trial, Candidate]] = []
            room = cfg.trials - workers.used(study)
            if room <= 0:
                # The rest is in flight, in other workers or in stale trials: wait for them.
                time.sleep(workers.WAIT_POLL)
                workers.reclaim_stale(study)
                continue
            for _ in range(min(cfg.batch, room)):
                trial = study.ask(dists)
                pending.append(trial)
                try:
                    trial.set_user_attr(workers.WORKER, me)
                    if workers.over_budget(study, trial, cfg.trials):
                        # Another worker asked at the same moment and the budget is full.
                        trial.set_user_attr(workers.REASON, "over budget")
                        study.tell(trial, state=TrialState.FAIL)
                        pending.remove(trial)
                        break
                    cand = builder.build(params_of(trial), f"trial{trial.number}", cfg.target_y)
                    ik_time += cand.ik_seconds
                    ik_solves += cand.ik_solves
                    if cand.spec is None:
                        # An IK failure prunes the trial; it never stops the search.
                        trial.set_user_attr(workers.REASON, cand.reason)
                        frozen = study.tell(trial, state=TrialState.PRUNED)
                        pending.remove(trial)
                        budget.check(frozen)
                    else:
                        batch.append((trial, cand))
                except UpdateFinishedTrialError:
                    # Optuna's RDB storages can hand one enqueued trial (a warm start) to two
                    # workers at once; the first to tell it has it, the other drops it here.
                    if trial in pending:
                        pending.remove(trial)
            if batch:
                for trial, spec, r, stopped in _evaluate(
                    engine, study, batch, perts, plan, cfg.target_y, weights
                ):
                    pending.remove(trial)
                    try:
                        if r.diverged.any():
                            # Its figures mean nothing; it fails, and another trial replaces it.
                            trial.set_user_attr(workers.REASON, "diverged")
                            trial.set_user_attr("diverged_rollouts", int(r.diverged.sum()))
                            study.tell(trial, state=TrialState.FAIL)
                            failures += 1
                            continue
                        terms = stroke_cost(r, cfg.target_y, weights)
                        trial.set_user_attr("terms", _finite(terms.as_dict()))
                        trial.set_user_attr("rollouts", r.n)
                        if stopped:
                            trial.set_user_attr(workers.REASON, f"pruned after {r.n} rollouts")
                            trial.set_user_attr("partial_cost", terms.total)
                            budget.check(study.tell(trial, state=TrialState.PRUNED))
                            rollout_pruned += 1
                            continue
                        trial.set_user_attr("waypoints", spec.waypoints)
                        trial.set_user_attr("frames", spec.frames)
                        budget.check(study.tell(trial, terms.total))
                        feasible += 1
                    except UpdateFinishedTrialError:
                        continue  # another worker told it first (see above)
            if failures > workers.MAX_FAILURES:
                raise BatterError(
                    f"{failures} trials diverged in simulation; the model or the noise preset "
                    "is unstable (see the trials' 'diverged_rollouts')"
                )
            workers.reclaim_stale(study)
            sampler_state.save(study)
            journal.sync(storage)
            if progress is not None:
                progress(workers.counted(study), cfg.trials, _best(study))
        if stop.requested:
            # A stop asked for during the last batch: the budget is done, the rest is not.
            raise KeyboardInterrupt
        clean = True
    except KeyboardInterrupt:
        interrupted = True
        for trial in pending:
            trial.set_user_attr(workers.REASON, "interrupted")
            study.tell(trial, state=TrialState.FAIL)
        clean = True
    finally:
        stop.restore()
        try:
            journal.sync(storage)
        except OSError:
            if clean:  # otherwise the error already on its way says more
                raise
    seconds = time.perf_counter() - t0
    stats = {
        "ik_seconds_per_solve": ik_time / max(ik_solves, 1),
        "ik_solves": float(ik_solves),
        "feasible_trials": float(feasible),
        "rollout_pruned_trials": float(rollout_pruned),
        "physics_steps": float(engine.steps),
        "ball_only_steps": float(engine.ball_steps),
    }
    t1 = time.perf_counter()
    # After a Ctrl-C the final measurement is kept short: what is done is kept, quickly.
    play_engine = (
        engine
        if cfg.rest == PLAY_REST
        else RolloutEngine(contacts=contacts, rest=RESTS[PLAY_REST], ground=preset.has_ground)
    )
    top, results, top_params, unplayable = _measure_top(
        cfg, study, play_engine, weights, quick=interrupted, world=world
    )
    eval_seconds = time.perf_counter() - t1
    winner = top[0] if top else None
    return SearchResult(
        study,
        winner,
        top,
        results,
        top_params,
        seconds,
        eval_seconds,
        interrupted,
        stats,
        engine,
        play_engine,
        unplayable,
        counted_before,
        world,
    )


def _evaluate(
    engine: RolloutEngine,
    study: optuna.Study,
    batch: list[tuple[optuna.Trial, Candidate]],
    perts: list[Perturbation],
    plan: list[int],
    target_y: float,
    weights: CostWeights | None,
) -> list[tuple[optuna.Trial, Stroke, RolloutResult, bool]]:
    """Roll a batch out stage by stage (``plan``: cumulative rollout counts); after every stage
    but the last, report each trial's figures to the study's pruner, which may stop it. Each
    entry: the trial, its stroke, the rollouts it ran, and whether the pruner stopped it."""
    live = [(t, c.spec) for t, c in batch if c.spec is not None]
    parts: dict[int, list[RolloutResult]] = {t.number: [] for t, _ in live}
    # A warm start is never pruned: it is a stroke known to play, measured again at the end
    # with the best, and a few unlucky first rollouts must not drop it.
    warm = (
        set()
        if isinstance(study.pruner, optuna.pruners.NopPruner)
        else {
            t.number
            for t in study.get_trials(deepcopy=False, states=(TrialState.RUNNING,))
            if WARM_START in t.system_attrs
        }
    )
    out: list[tuple[optuna.Trial, Stroke, RolloutResult, bool]] = []
    lo = 0
    for k, hi in enumerate(plan):
        specs = [s for _, s in live]
        results = engine.run(programs(specs), perts[lo:hi], [s.swing_start for s in specs])
        last = k == len(plan) - 1
        going = []
        for (trial, spec), r in zip(live, results, strict=True):
            parts[trial.number].append(r)
            whole = RolloutResult.concat(parts[trial.number]) if k else r
            if whole.diverged.any():
                out.append((trial, spec, whole, False))
                continue
            report(trial, whole, lo, target_y, weights)
            if last:
                out.append((trial, spec, whole, False))
            elif trial.number not in warm and trial.should_prune():
                out.append((trial, spec, whole, True))
            else:
                going.append((trial, spec))
        live, lo = going, hi
        if not live:
            break
    return out


def report(
    trial: optuna.Trial, r: RolloutResult, done: int, target_y: float, w: CostWeights | None
) -> None:
    """Tell the pruner what the rollouts from index ``done`` on add: each rollout's own cost at
    the step of its index (Wilcoxon), or, for other pruners, the cost so far at the step of the
    rollouts' count."""
    if isinstance(trial.study.pruner, optuna.pruners.WilcoxonPruner):
        for k, c in enumerate(rollout_costs(r, target_y, w)[done:], start=done):
            trial.report(float(c), k)
    elif not isinstance(trial.study.pruner, optuna.pruners.NopPruner):
        trial.report(stroke_cost(r, target_y, w).total, r.n)


def _best(study: optuna.Study) -> float:
    done = [
        t.value
        for t in study.get_trials(deepcopy=False, states=(TrialState.COMPLETE,))
        if t.value is not None
    ]
    return min(done) if done else math.inf


def _finite(d: dict[str, float]) -> dict[str, float | None]:
    return {k: (v if math.isfinite(v) else None) for k, v in d.items()}


def _measure_top(
    cfg: SearchConfig,
    study: optuna.Study,
    engine: RolloutEngine,
    weights: CostWeights | None,
    quick: bool = False,
    world: WorldPhysics | None = None,
) -> tuple[list[StrokeTable], list[RolloutResult], list[StrokeParams], int]:
    """Measure the best trials again under fresh noise draws, from the pose the robot waits
    in (``engine.rest``), and rank them by that (``rank_candidates``: those that pass the
    verdict's own tests first, then by cost): what is ranked is what will be played.
    The trials the search started from (``--warm-start``) are measured with them, whatever
    their cost in the search, so the winner is never worse, measured the same way, than a
    stroke the search was given. Candidates none of whose rollouts reached the goal line or
    scored are left out."""
    complete = [t for t in study.trials if t.state == TrialState.COMPLETE and t.value is not None]
    done = sorted(complete, key=lambda t: t.value)[: cfg.top_k]  # type: ignore[arg-type, return-value]
    # A few lucky rollouts can push a warm start out of the top by the search's own cost.
    kept = {t.number for t in done}
    seen = [t.params for t in done]
    for t in complete:
        # Two workers that began at once may both have enqueued the same warm start.
        if WARM_START in t.system_attrs and t.number not in kept and t.params not in seen:
            done.append(t)
            seen.append(t.params)
    if not done:
        return [], [], [], 0
    searched = [
        Stroke(
            f"search_{cfg.target}_t{t.number}",
            t.user_attrs["waypoints"],
            {k: int(v) for k, v in t.user_attrs["frames"].items()},
            "searched",
            cfg.target_y,
        )
        for t in done
    ]
    specs = [moved(s, engine.rest) for s in searched]
    rollouts = cfg.rollouts if quick else max(cfg.eval_rollouts, cfg.rollouts)
    provenance = {
        "search": cfg.to_json(),
        "study": cfg.study_name,
        "measured_with_seed": cfg.seed + 1,
        "measured_from": PLAY_REST,
        **(
            {"physics": {"path": cfg.physics, "sha256": cfg.physics_sha256}}
            if cfg.physics is not None
            else {}
        ),
    }
    tables, results = measure(
        engine, specs, cfg.noise, rollouts, cfg.seed + 1, provenance, world=world
    )
    costs = [stroke_cost(r, cfg.target_y, weights) for r in results]
    order = rank_candidates(costs, [bool(r.diverged.any()) for r in results], cfg.target_y)
    playable = [i for i in order if _playable(tables[i])]
    ranked: list[StrokeTable] = []
    for place, i in enumerate(playable):
        table = tables[i]
        name = f"search_{cfg.target}" if place == 0 else f"search_{cfg.target}_{place + 1}"
        extra = {"trial": done[i].number, "params": params_of(done[i]).as_dict()}
        provenance = {**table.provenance, **extra}
        ranked.append(
            dataclasses.replace(table, name=name, cost=_clean(costs[i]), provenance=provenance)
        )
    return (
        ranked,
        [results[i] for i in playable],
        [params_of(done[i]) for i in playable],
        len(order) - len(playable),
    )


def rank_candidates(costs: list[CostTerms], diverged: list[bool], target_y: float) -> list[int]:
    """Indices of the candidates best first, leaving out those whose simulation diverged.

    A candidate that fails the verdict's own tests (``own_problems``: off its target, or
    scoring too rarely) ranks after every one that passes, then by cost: under a cost that
    weighs misses heavily, a stroke that lands 11 cm inside its target can cost less than the
    shipped stroke a search began from, and must not displace it."""

    fails = [bool(own_problems(standing_of("", c), target_y)) for c in costs]
    kept = [i for i in range(len(costs)) if not diverged[i]]
    return sorted(kept, key=lambda i: (fails[i], costs[i].total, i))


def _playable(t: StrokeTable) -> bool:
    """A table the robot can aim with: its balls reach the goal line, and some score."""
    goal = t.crossings[-1]
    return t.success_rate > 0 and goal.reached > 0 and math.isfinite(goal.y)


def _clean(terms: CostTerms) -> dict[str, float]:
    return {k: v for k, v in terms.as_dict().items() if math.isfinite(v)}


def with_verdict(table: StrokeTable, verdict: Verdict) -> StrokeTable:
    """``table`` recording its search's verdict (``provenance.verdict``), so that whoever plays
    it is told what its search thought of it."""
    said = {"playable": verdict.playable, "problems": [str(p) for p in verdict.problems]}
    return dataclasses.replace(table, provenance={**table.provenance, "verdict": said})


def write_outputs(
    cfg: SearchConfig,
    result: SearchResult,
    verdict: Verdict | None = None,
    folder: RunFolder | None = None,
) -> list[Path]:
    """The winner's table, the top candidates' tables and a summary, each written atomically,
    into ``folder`` (default the run folder ``cfg.out``; a search stages them elsewhere)."""
    folder = folder or RunFolder(cfg.out)
    written = []
    if result.winner is not None:
        p = folder.strokes / f"{result.winner.name}.json"  # a stroke directory of its own
        save(result.winner, p)
        written.append(p)
        for t in result.top[1:]:
            q = folder.top / f"{t.name}.json"
            save(t, q)
            written.append(q)
    trials = result.study.get_trials(deepcopy=False)
    best = _best(result.study)
    summary = RunSummary(
        config=cfg,
        study=cfg.study_name,
        trials=len(trials),
        complete=sum(t.state == TrialState.COMPLETE for t in trials),
        pruned=sum(t.state == TrialState.PRUNED for t in trials),
        failed=sum(t.state == TrialState.FAIL for t in trials),
        seconds=result.seconds,
        eval_seconds=result.eval_seconds,
        interrupted=result.interrupted,
        best_trial_cost=best if math.isfinite(best) else None,
        winner=result.winner.name if result.winner else None,
        winner_cost=dict(result.winner.cost) if result.winner else None,
        unplayable_top=result.unplayable,
        measured_from=PLAY_REST,
        stats=dict(result.stats),
        verdict=verdict,
    )
    write_json(folder.summary, summary.to_json())
    written.append(folder.summary)
    return written
