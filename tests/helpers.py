"""Builders shared by tests."""

from pathlib import Path

import numpy as np

from batter.strokes.table import LINES_X, Crossing, StrokeTable
from batter.world import tx90l
from batter.world.physics import FORMAT, PARAMETERS, VERSION, WorldPhysics, contacts_to_json
from stroke_search.engine.outcomes import SCORED, RolloutResult

ROOT = Path(__file__).resolve().parent.parent
"""The checkout."""


def table(name, ys, t0=1.0, speed=4.0, y_std=0.01, t_std=0.01, pre=tx90l.HOME, post=None):
    """A stroke table whose ball crosses x = 2.0, 2.5, 3.0, 3.25 at ys (a line), at ``speed``."""
    post = tx90l.HOME + np.array([1.0, 0, 0, 0, 0, 0]) if post is None else post
    crossings = tuple(
        Crossing(x, t0 + (x - 2.0) / speed, t_std, float(y), y_std, 1.0)
        for x, y in zip(LINES_X, ys, strict=True)
    )
    return StrokeTable(
        name=name,
        waypoints={
            "prestroke": list(pre),
            "poststroke": list(post),
            "prerecovery": list(tx90l.PRE_RECOVERY),
            "postrecovery": list(tx90l.HOME),
        },
        frames={"pre_stroke": 3, "stroke": 22, "pre_recover": 10, "recover": 25},
        crossings=crossings,
        success_rate=1.0,
        rollouts=8,
        noise="none",
    )


def flat(y):
    return table(f"y{y:+.1f}", [y] * 4)


def run_workers(args, n, out_root, timeout=600):
    """Run ``n`` copies of a command at once, each with its own ``--out``; all must exit 0."""
    import subprocess

    procs = [
        subprocess.Popen(
            [*args, "--out", str(out_root / f"w{k}")],
            stdout=subprocess.PIPE,
            stderr=subprocess.PIPE,
            text=True,
        )
        for k in range(n)
    ]
    for p in procs:
        _, err = p.communicate(timeout=timeout)
        assert p.returncode == 0, err
    return procs


def result(ys, outcomes=None, speed=4.0, early=None, floor=None):
    n = len(ys)
    cy = np.tile(np.array(ys, dtype=float)[:, None], (1, 4))
    return RolloutResult(
        cross_t=np.where(np.isfinite(cy), 1.0, np.nan),
        cross_y=cy,
        speed=np.full(n, speed),
        contact_t=np.full(n, 0.5),
        early_contact=np.zeros(n, bool) if early is None else np.array(early),
        outcome=np.full(n, SCORED) if outcomes is None else np.array(outcomes),
        floor_contact=np.zeros(n) if floor is None else np.array(floor, dtype=float),
        limit_time=np.zeros(n),
        speed_time=np.zeros(n),
        paths=tuple(np.zeros((0, 3)) for _ in range(n)),
    )


TINY_SEARCH = ["--trials", "8", "--rollouts", "4", "--batch", "4", "--quiet"]
"""``batter-search`` arguments of a search that takes seconds (it rarely finds a good stroke)."""


def physics_data(world: WorldPhysics, **extra: object) -> dict:
    """A physics file's content for ``world``, every parameter fitted and determined."""
    params = {
        n: {"value": p.get(world), "sigma": 0.01, "fitted": True, "determined": True}
        for n, p in PARAMETERS.items()
    }
    return {
        "format": FORMAT,
        "version": VERSION,
        "world": {"contacts": contacts_to_json(world.contacts), "servo_gain": world.servo_gain},
        "parameters": params,
        **extra,
    }


def trial_params(out, name):
    """(number, state, params) of every trial of study ``name`` in run folder ``out``'s journal."""
    import optuna

    storage = optuna.storages.JournalStorage(
        optuna.storages.journal.JournalFileBackend(str(out / "study.journal"))
    )
    study = optuna.load_study(study_name=name, storage=storage)
    return [(t.number, t.state.name, t.params) for t in study.trials]
