"""Performance figures, one ``name: value unit`` line each.

    python benchmarks/run.py [--only world,robot,rollout,engine,ik,report,search,challenges,pruning,budget]

Machines here are shared and noisy, so every rate comes with a baseline measured in the same
run: raw ``mj_step`` throughput of the same model.
"""

from __future__ import annotations

import argparse
import os
import sys
import time
from collections.abc import Callable

os.environ.setdefault("MUJOCO_GL", "egl")  # before mujoco is imported: offscreen figures

import mujoco
import numpy as np

sys.path.insert(0, os.path.join(os.path.dirname(__file__), ".."))

from batter.robot.fsm import Robot
from batter.strokes.table import load_dir
from batter.world import tx90l
from batter.world.game import Game
from batter.world.interface import HoldPose
from batter.world.levels import get_level
from batter.world.model import BALL_START, GOAL_LINE_X, SceneIndex, load_model


def emit(name: str, value: float, unit: str) -> None:
    print(f"{name}: {value:.4g} {unit}", flush=True)


def best_of(n: int, fn: Callable[[], float]) -> float:
    return max(fn() for _ in range(n))


def mj_step_rate(steps: int = 20000) -> float:
    """Raw physics steps per second of the whole scene, arm holding, ball at rest."""
    m = load_model()
    d = mujoco.MjData(m)
    ix = SceneIndex(m)
    d.qpos[:6] = d.ctrl[:6] = tx90l.HOME
    d.qpos[ix.ball_qpos : ix.ball_qpos + 3] = BALL_START
    for _ in range(1000):
        mujoco.mj_step(m, d)
    t = time.perf_counter()
    for _ in range(steps):
        mujoco.mj_step(m, d)
    return steps / (time.perf_counter() - t)


def bench_world() -> None:
    base = best_of(3, mj_step_rate)
    emit("mj_step_rate", base, "steps/s")
    level = get_level("hard")

    def hold() -> float:
        r = Game(level, HoldPose(tx90l.HOME), seed=0).run()
        return r.sim_time / r.wall_time

    rt = best_of(3, hold)
    emit("game_hold_hard_realtime", rt, "x")
    # Physics alone would run 40 s of game at base / 500 steps per simulated second.
    emit("game_hold_vs_physics_only", rt / (base / 500), "ratio")


def bench_robot() -> None:
    from batter.strokes.mix import load_set
    from batter.strokes.table import default_dir
    from batter.world.challenges import CHALLENGES

    level = get_level("hard")
    # The plain game with the default set, and every challenge at once with its set, the
    # largest the robot plays (its chooser's work grows with the strokes).
    for suffix, name in (("", "none"), ("_all", "all")):
        tables = load_set([default_dir(name)]).tables
        rates, compute = [], []
        for seed in range(3):
            robot = Robot(tables, level)
            r = Game(level, robot, seed=seed, challenge=CHALLENGES[name]).run()
            rates.append(r.sim_time / r.wall_time)
            compute.append(r.compute_times)
        c = np.concatenate(compute) * 1e3
        emit(f"game_robot_hard_realtime{suffix}", max(rates), "x")
        emit(f"controller_compute_p50{suffix}", float(np.percentile(c, 50)), "ms")
        emit(f"controller_compute_p99{suffix}", float(np.percentile(c, 99)), "ms")
        emit(f"controller_compute_max{suffix}", float(c.max()), "ms")
        emit(f"controller_steps_over_20ms{suffix}", float(np.sum(c > 20.0)), "steps")
        emit(f"strokes_loaded{suffix}", float(len(tables)), "strokes")


def _rollout_rate(threads: int, nbatch: int = 64, nstep: int = 500) -> tuple[float, float]:
    """(rollout steps/s, raw mj_step steps/s) of the full scene from the search's snapshot."""
    import mujoco.rollout

    from stroke_search.engine.rollout import RolloutEngine

    eng = RolloutEngine(threads=threads)
    m = eng.model
    ctrl = np.tile(tx90l.HOME, (nbatch, nstep, 1))
    state = np.tile(eng.snapshot, (nbatch, 1))
    datas = [mujoco.MjData(m) for _ in range(threads)]

    def roll() -> float:
        t = time.perf_counter()
        mujoco.rollout.rollout(m, datas, state, ctrl)
        return nbatch * nstep / (time.perf_counter() - t)

    def raw() -> float:
        d = mujoco.MjData(m)
        mujoco.mj_setState(m, d, eng.snapshot, mujoco.mjtState.mjSTATE_FULLPHYSICS)
        d.ctrl[:] = tx90l.HOME
        t = time.perf_counter()
        for _ in range(nstep * 8):
            mujoco.mj_step(m, d)
        return nstep * 8 / (time.perf_counter() - t)

    return best_of(3, roll), best_of(3, raw)


def bench_rollout() -> None:
    one, raw1 = _rollout_rate(1)
    two, _ = _rollout_rate(2)
    emit("rollout_1thread", one, "steps/s")
    emit("rollout_1thread_vs_mj_step", one / raw1, "ratio")
    emit("rollout_2threads", two, "steps/s")
    emit("rollout_2threads_vs_1thread", two / one, "ratio")


def bench_ik() -> None:
    from stroke_search.loop.candidates import FRAMES_RANGE, RANGES, CandidateBuilder, StrokeParams

    b = CandidateBuilder()
    rng = np.random.default_rng(0)
    seconds, solves, ok_s, ok_n = 0.0, 0, 0.0, 0
    for _ in range(300):
        p = StrokeParams(
            **{k: float(rng.uniform(*v)) for k, v in RANGES.items()},
            frames=int(rng.integers(*FRAMES_RANGE)),
        )
        c = b.build(p, "bench")
        seconds += c.ik_seconds
        solves += c.ik_solves
        if c.spec is not None:
            ok_s += c.ik_seconds
            ok_n += c.ik_solves
    emit("ik_per_solve", seconds / solves * 1e3, "ms")
    emit("ik_per_solve_feasible_candidates", ok_s / max(ok_n, 1) * 1e3, "ms")


def _search(
    trials: int,
    rollouts: int,
    sampler: str = "tpe",
    seed: int = 0,
    noise: str = "default",
    pruner: str = "none",
) -> tuple[float, float, float, float]:
    """(seconds, best trial cost, winner's cost re-measured with 64 rollouts, physics steps)
    of a search in a temporary folder."""
    import tempfile
    from pathlib import Path

    import optuna

    from stroke_search.loop.search import SearchConfig, run_search

    optuna.logging.set_verbosity(optuna.logging.WARNING)
    with tempfile.TemporaryDirectory() as tmp:
        cfg = SearchConfig(
            "left",
            0.6,
            trials,
            rollouts,
            noise=noise,
            sampler=sampler,
            seed=seed,
            out=Path(tmp),
            pruner=pruner,
        )
        r = run_search(cfg)
        best = min(t.value for t in r.study.trials if t.value is not None)
        winner = r.winner.cost.get("total", float("nan")) if r.winner else float("nan")
        return r.seconds, best, winner, r.stats["physics_steps"]


def bench_engine() -> None:
    """The rollout engine's shortcuts (a rolling ball's path in closed form, the ball leaving
    the arm's part once its program cannot reach it) against simulating every rollout to its
    end, on one batch: 24 random strokes of the search's space, 32 rollouts each; the batch's
    rows in one lane per core against one call across the cores at a time; and the hand-over
    once the ball is ahead of the program against once it is out of its round reach."""
    from stroke_search.engine.measure import programs
    from stroke_search.engine.noise import get_preset
    from stroke_search.engine.rollout import RolloutEngine
    from stroke_search.loop.candidates import random_strokes

    specs = random_strokes(24, 0)
    figures = {}
    runs = ((False, True, False), (True, False, True), (True, True, True), (True, True, False))
    for shortcuts, lanes, ahead in runs:
        eng = RolloutEngine(
            rest=specs[0].waypoints["postrecovery"],
            close_rolling=shortcuts,
            program_reach=shortcuts,
            directional=ahead,
            lanes=lanes,
        )
        perts = eng.perturbations(32, get_preset("default"), 0)

        def batch(e: RolloutEngine = eng, p: list = perts) -> float:
            t = time.perf_counter()
            e.run(programs(specs), p, [s.swing_start for s in specs])
            return 1.0 / (time.perf_counter() - t)

        rate = best_of(3, batch)
        figures[shortcuts, lanes, ahead] = (1.0 / rate, eng.steps / 3, eng.ball_steps / 3)
    (t0, s0, b0), (t1, s1, b1) = figures[False, True, False], figures[True, True, True]
    t_one = figures[True, False, True][0]
    t_round, s_round, b_round = figures[True, True, False]
    emit("engine_batch_simulated_to_the_end", t0, "s")
    emit("engine_batch_steps_simulated_to_the_end", s0, "steps")
    emit("engine_batch_ball_only_steps_simulated_to_the_end", b0, "steps")
    emit("engine_batch", t1, "s")
    emit("engine_batch_steps", s1, "steps")
    emit("engine_batch_ball_only_steps", b1, "steps")
    emit("engine_batch_vs_simulated_to_the_end", t1 / t0, "ratio")
    emit("engine_batch_steps_vs_simulated_to_the_end", s1 / s0, "ratio")
    emit("engine_batch_one_call_across_cores", t_one, "s")
    emit("engine_batch_lanes_vs_one_call", t1 / t_one, "ratio")
    # The ball handed over once it is ahead of the rest of the program, against only once it
    # is out of the program's round reach: the arm's steps, and the batch's time.
    emit("engine_arm_steps_ahead_vs_round_reach", (s1 - b1) / (s_round - b_round), "ratio")
    emit("engine_batch_ahead_vs_round_reach", t1 / t_round, "ratio")


def bench_ball_step() -> None:
    """What a larger step in the ball-only model does to the crossings: the hand-over states of
    24 random strokes of the search's space x 16 rollouts (``default``), each ball carried on
    alone to the goal line at 0.5, 1, 2 and 4 ms; the goal-line y and time against 0.5 ms."""
    from stroke_search.engine import ball_referee
    from stroke_search.engine.measure import programs
    from stroke_search.engine.noise import get_preset
    from stroke_search.engine.rollout import RolloutEngine
    from stroke_search.engine.scenes import ball_only_model
    from stroke_search.loop.candidates import random_strokes

    specs = random_strokes(24, 0)
    states: list[tuple[np.ndarray, np.ndarray]] = []
    handoff = ball_referee.BallReferee.handoff

    def grab(
        self: ball_referee.BallReferee, rows: np.ndarray, last: np.ndarray, qa: int, va: int
    ) -> None:
        states.extend((row[qa : qa + 7].copy(), row[va : va + 6].copy()) for row in last)
        handoff(self, rows, last, qa, va)

    eng = RolloutEngine(rest=specs[0].waypoints["postrecovery"], lanes=False)
    ball_referee.BallReferee.handoff = grab  # type: ignore[method-assign]
    try:
        eng.run(
            programs(specs),
            eng.perturbations(16, get_preset("default"), 0),
            [s.swing_start for s in specs],
        )
    finally:
        ball_referee.BallReferee.handoff = handoff  # type: ignore[method-assign]

    def carry(dt: float) -> np.ndarray:
        m = ball_only_model(eng.contacts, dt, False)
        d = mujoco.MjData(m)
        out = np.full((len(states), 2), np.nan)
        for k, (q, v) in enumerate(states):
            mujoco.mj_resetData(m, d)
            d.qpos[:7], d.qvel[:6] = q, v
            prev = d.qpos[:3].copy()
            for step in range(round(3.0 / dt)):
                mujoco.mj_step(m, d)
                x = d.qpos[:3]
                if prev[0] < GOAL_LINE_X <= x[0]:
                    f = (GOAL_LINE_X - prev[0]) / (x[0] - prev[0])
                    out[k] = ((step + f) * dt, prev[1] + f * (x[1] - prev[1]))
                    break
                prev = x.copy()
        return out

    ref = carry(0.0005)
    emit("ball_step_balls_reaching_the_goal_line", float(np.isfinite(ref[:, 0]).sum()), "balls")
    for dt in (0.001, 0.002, 0.004):
        got = carry(dt)
        ok = np.isfinite(got[:, 0]) & np.isfinite(ref[:, 0])
        dy = np.abs(got[ok, 1] - ref[ok, 1])
        dtt = np.abs(got[ok, 0] - ref[ok, 0])
        tag = f"ball_step_{dt * 1000:g}ms_vs_0.5ms"
        emit(f"{tag}_goal_y_p95", float(np.percentile(dy, 95)) * 1000, "mm")
        emit(f"{tag}_goal_y_max", float(dy.max()) * 1000, "mm")
        emit(f"{tag}_goal_time_max", float(dtt.max()) * 1000, "ms")


def bench_search() -> None:
    emit("mj_step_rate", mj_step_rate(), "steps/s")
    seconds, _, _, steps = _search(500, 32)
    emit("search_left_500x32", seconds, "s")
    emit("search_left_500x32_steps_per_trial", steps / 500, "steps")
    for trials in (100, 200):
        emit(f"search_left_{trials}x32", _search(trials, 32)[0], "s")
    for rollouts in (8, 16):
        emit(f"search_left_200x{rollouts}", _search(200, rollouts)[0], "s")
    for sampler in ("tpe", "random"):
        costs = [_search(200, 16, sampler, seed)[1] for seed in (0, 1)]
        emit(f"best_cost_200x16_{sampler}", float(np.mean(costs)), "cost")


def bench_pruning() -> None:
    """Pruned and unpruned searches side by side: time, steps simulated and the winner's cost
    re-measured with 64 rollouts, and how each grows with trials and rollouts."""
    emit("mj_step_rate", mj_step_rate(), "steps/s")
    for pruner in ("none", "halving"):
        for trials, rollouts in ((500, 32), (200, 32), (200, 16)):
            sec, _, winner, steps = _search(trials, rollouts, pruner=pruner)
            tag = f"search_left_{trials}x{rollouts}_{pruner}"
            emit(f"{tag}_seconds", sec, "s")
            emit(f"{tag}_steps_per_trial", steps / trials, "steps")
            emit(f"{tag}_winner_cost", winner, "cost")


def bench_challenges() -> None:
    """What each challenge costs in speed, against the plain game in the same run."""
    from batter.strokes.table import default_dir
    from batter.world.challenges import CHALLENGES

    level = get_level("hard")

    def rate(name: str) -> float:
        tables = load_dir(default_dir(name))
        r = Game(level, Robot(tables, level), seed=0, challenge=CHALLENGES[name]).run()
        return r.sim_time / r.wall_time

    plain = best_of(2, lambda: rate("none"))
    emit("game_robot_hard_realtime_plain", plain, "x")
    for name in ("camera", "encoders", "ground", "all"):
        emit(
            f"game_robot_hard_realtime_{name}_vs_plain",
            best_of(2, lambda n=name: rate(n)) / plain,
            "ratio",
        )
    flat_s = _search(100, 32)[0]
    ground_s = _search(100, 32, noise="ground")[0]
    emit("search_left_100x32_default", flat_s, "s")
    emit("search_left_100x32_ground_vs_default", ground_s / flat_s, "ratio")


def bench_report() -> None:
    import tempfile
    from pathlib import Path

    import optuna

    from stroke_search.commands.search import main as search_main
    from stroke_search.reports.search_report import build_search_report

    optuna.logging.set_verbosity(optuna.logging.WARNING)
    with tempfile.TemporaryDirectory() as tmp:
        out = Path(tmp) / "run"
        import contextlib
        import io

        with contextlib.redirect_stdout(io.StringIO()):
            search_main(
                [
                    "--target",
                    "center",
                    "--trials",
                    "24",
                    "--rollouts",
                    "8",
                    "--out",
                    str(out),
                    "--quiet",
                ]
            )
        t = time.perf_counter()
        build_search_report(out)
        emit("search_report_build", time.perf_counter() - t, "s")


def bench_budget() -> None:
    """Where the CPU of the default search goes: `batter-search --target left --trials 500`
    as a user runs it, its wall and CPU time, and the CPU its physics needs at the per-step
    costs of its two models measured in the same run. CPU over two cores bounds its wall
    time from below, however well its work were spread."""
    import json
    import resource
    import subprocess
    import tempfile
    from pathlib import Path

    from stroke_search.engine.rollout import RolloutEngine

    def per_step(m: mujoco.MjModel, d: mujoco.MjData, n: int = 20000) -> float:
        t = time.perf_counter()
        for _ in range(n):
            mujoco.mj_step(m, d)
        return (time.perf_counter() - t) / n

    emit("mj_step_rate", best_of(3, mj_step_rate), "steps/s")
    eng = RolloutEngine()
    d = mujoco.MjData(eng.model)
    mujoco.mj_setState(eng.model, d, eng.snapshot, mujoco.mjtState.mjSTATE_FULLPHYSICS)
    bd = mujoco.MjData(eng.ball_model)
    bd.qpos[:3] = (0.5, 0.0, 0.075)
    bd.qvel[0] = 2.0
    arm = min(per_step(eng.model, d) for _ in range(3))
    ball = min(per_step(eng.ball_model, bd) for _ in range(3))
    emit("arm_model_step", arm * 1e6, "us")
    emit("ball_only_model_step", ball * 1e6, "us")
    with tempfile.TemporaryDirectory() as tmp:
        out = Path(tmp) / "left"
        before = resource.getrusage(resource.RUSAGE_CHILDREN)
        t = time.perf_counter()
        subprocess.run(
            [
                *(sys.executable, "-m", "stroke_search", "--target", "left"),
                *("--trials", "500", "--out", str(out), "--quiet"),
            ],
            check=True,
            capture_output=True,
        )
        wall = time.perf_counter() - t
        after = resource.getrusage(resource.RUSAGE_CHILDREN)
        summary = json.loads((out / "summary.json").read_text())
    cpu = after.ru_utime - before.ru_utime + after.ru_stime - before.ru_stime
    steps, ball_steps = summary["stats"]["physics_steps"], summary["stats"]["ball_only_steps"]
    physics = (steps - ball_steps) * arm + ball_steps * ball
    emit("search_cli_wall", wall, "s")
    emit("search_cli_cpu", cpu, "core-s")
    emit("search_cli_cpu_over_two_cores", cpu / 2, "s")
    emit("search_cli_physics_cpu_at_mj_step_cost", physics, "core-s")
    emit("search_cli_physics_share_of_cpu", physics / cpu, "ratio")
    emit("mj_step_rate", best_of(3, mj_step_rate), "steps/s")


BENCHES: dict[str, Callable[[], None]] = {
    "world": bench_world,
    "robot": bench_robot,
    "rollout": bench_rollout,
    "engine": bench_engine,
    "ik": bench_ik,
    "report": bench_report,
    "search": bench_search,
    "ballstep": bench_ball_step,
    "challenges": bench_challenges,
    "pruning": bench_pruning,
    "budget": bench_budget,
}


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--only", default="", help="comma-separated subset of: " + ", ".join(BENCHES))
    a = ap.parse_args()
    chosen = [x for x in a.only.split(",") if x] or list(BENCHES)
    for name in chosen:
        if name not in BENCHES:
            print(f"unknown benchmark {name!r}; choose from {', '.join(BENCHES)}", file=sys.stderr)
            return 2
        BENCHES[name]()
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
