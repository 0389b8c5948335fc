"""Performance figures, one ``name: value unit`` line each.

    python benchmarks/run.py [--only NAME,...] [--skip-search]

Machines here are shared and noisy, so every rate comes with a baseline measured in the same
run: raw ``mj_step`` throughput of the same model.
"""

from __future__ import annotations

import argparse
import os
import sys
import time
from collections.abc import Callable

import mujoco
import numpy as np

sys.path.insert(0, os.path.join(os.path.dirname(__file__), ".."))

from batter.control import HoldPose
from batter.fsm import Robot
from batter.strokes import load_dir
from batter.world import tx90l
from batter.world.game import Game
from batter.world.levels import get_level
from batter.world.model import BALL_START, SceneIndex, load_model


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
    level = get_level("hard")
    tables = load_dir()
    rates, compute = [], []
    for seed in range(3):
        r = Game(level, Robot(tables, level), seed=seed).run()
        rates.append(r.sim_time / r.wall_time)
        compute.append(r.compute_times)
    c = np.concatenate(compute) * 1e3
    emit("game_robot_hard_realtime", max(rates), "x")
    emit("controller_compute_p50", float(np.percentile(c, 50)), "ms")
    emit("controller_compute_p99", float(np.percentile(c, 99)), "ms")
    emit("controller_compute_max", float(c.max()), "ms")
    emit("controller_steps_over_20ms", float(np.sum(c > 20.0)), "steps")


BENCHES: dict[str, Callable[[], None]] = {"world": bench_world, "robot": bench_robot}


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
