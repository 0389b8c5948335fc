"""What a search run keeps besides its tables, so that reports rebuild without re-running."""

from __future__ import annotations

from pathlib import Path

import mujoco
import numpy as np

from batter.base.atomic import save_npz
from batter.strokes.table import Stroke
from batter.world.model import CONTROL_DT
from stroke_search.engine.measure import programs
from stroke_search.engine.outcomes import ARRAY_FIELDS, RolloutResult
from stroke_search.engine.rollout import RolloutEngine
from stroke_search.engine.scenes import setpoints_to_ctrl
from stroke_search.loop.run_folder import FILM, ROLLOUTS

RESULTS = ROLLOUTS
"""File names in a run folder (RunFolder has their paths)."""
__all__ = [
    "FILM",
    "RESULTS",
    "load_film",
    "load_results",
    "replay_qpos",
    "save_film",
    "save_results",
]


def save_results(path: Path, groups: dict[str, list[tuple[str, RolloutResult]]]) -> None:
    """Rollout results by group ('top', 'baseline'), each a list of (stroke name, result)."""
    arrays: dict[str, np.ndarray] = {}
    for group, items in groups.items():
        arrays[f"{group}/names"] = np.array([n for n, _ in items])
        for k, (_, r) in enumerate(items):
            key = f"{group}/{k}"
            for field in ARRAY_FIELDS:
                arrays[f"{key}/{field}"] = getattr(r, field)
            lengths = np.array([len(p) for p in r.paths])
            arrays[f"{key}/path_lengths"] = lengths
            arrays[f"{key}/paths"] = np.concatenate(r.paths) if lengths.sum() else np.zeros((0, 3))
    save_npz(path, **arrays)


def load_results(path: Path) -> dict[str, list[tuple[str, RolloutResult]]]:
    z = np.load(path)
    groups: dict[str, list[tuple[str, RolloutResult]]] = {}
    for key in z.files:
        if not key.endswith("/names"):
            continue
        group = key.split("/")[0]
        items = []
        for k, name in enumerate(z[key]):
            p = f"{group}/{k}"
            lengths = z[f"{p}/path_lengths"]
            flat = z[f"{p}/paths"]
            cuts = np.cumsum(lengths)[:-1]
            paths = tuple(np.split(flat, cuts)) if len(lengths) else ()
            items.append(
                (
                    str(name),
                    RolloutResult(
                        cross_t=z[f"{p}/cross_t"],
                        cross_y=z[f"{p}/cross_y"],
                        speed=z[f"{p}/speed"],
                        contact_t=z[f"{p}/contact_t"],
                        early_contact=z[f"{p}/early_contact"],
                        outcome=z[f"{p}/outcome"],
                        floor_contact=z[f"{p}/floor_contact"],
                        limit_time=z[f"{p}/limit_time"],
                        speed_time=z[f"{p}/speed_time"],
                        paths=paths,
                    ),
                )
            )
        groups[group] = items
    return groups


def replay_qpos(engine: RolloutEngine, spec: Stroke, seconds: float = 2.5) -> np.ndarray:
    """The nominal world's qpos at every control step of a stroke played from the snapshot."""
    m = engine.model
    d = mujoco.MjData(m)
    mujoco.mj_setState(m, d, engine.snapshot, mujoco.mjtState.mjSTATE_FULLPHYSICS)
    ctrl = setpoints_to_ctrl(programs([spec])[0], engine.n_substeps, engine.index)
    n_steps = round(seconds / m.opt.timestep)
    out = []
    for k in range(n_steps):
        d.ctrl[:] = ctrl[min(k, len(ctrl) - 1)]
        mujoco.mj_step(m, d)
        if (k + 1) % engine.n_substeps == 0:
            out.append(d.qpos.copy())
    return np.array(out)


def save_film(path: Path, qpos: np.ndarray) -> None:
    save_npz(path, qpos=qpos, dt=np.array(CONTROL_DT))


def load_film(path: Path) -> np.ndarray:
    return np.load(path)["qpos"]
