"""Measure strokes by noisy rollouts and turn what they did into stroke tables."""

from __future__ import annotations

import platform

import mujoco
import numpy as np

from batter import __version__
from batter.base.errors import BatterError
from batter.strokes.motion import program_setpoints
from batter.strokes.table import LINES_X, Crossing, Stroke, StrokeTable
from batter.world.interface import Setpoint
from batter.world.physics import WorldPhysics
from stroke_search.engine.noise import get_preset
from stroke_search.engine.outcomes import SCORED, RolloutResult
from stroke_search.engine.rollout import RolloutEngine
from stroke_search.engine.world_noise import world_perturbations


def programs(specs: list[Stroke]) -> list[list[Setpoint]]:
    """Each stroke's setpoints, from its own rest pose (postrecovery) round to it again."""
    out = []
    for s in specs:
        out.append(program_setpoints(s.segments(s.pose("postrecovery"))))
    return out


def check_rest(engine: RolloutEngine, specs: list[Stroke]) -> None:
    """Rollouts start with the arm at the engine's rest pose; a stroke must start there too."""
    for s in specs:
        if not np.allclose(s.waypoints["postrecovery"], engine.rest, atol=1e-9):
            raise BatterError(
                f"stroke {s.name!r} rests at {np.round(s.waypoints['postrecovery'], 3).tolist()}, "
                f"but the rollouts start at {np.round(engine.rest, 3).tolist()}"
            )


def crossings_of(r: RolloutResult) -> tuple[Crossing, ...]:
    out = []
    for i, x in enumerate(LINES_X):
        t, y = r.cross_t[:, i], r.cross_y[:, i]
        ok = np.isfinite(t)
        if ok.any():
            out.append(
                Crossing(
                    x,
                    float(t[ok].mean()),
                    float(t[ok].std()),
                    float(y[ok].mean()),
                    float(y[ok].std()),
                    float(ok.mean()),
                )
            )
        else:
            out.append(Crossing(x, float("nan"), float("nan"), float("nan"), float("nan"), 0.0))
    return tuple(out)


def versions() -> dict[str, str]:
    import optuna
    import pinocchio

    return {
        "robot_batter": __version__,
        "mujoco": mujoco.__version__,
        "pinocchio": pinocchio.__version__,
        "optuna": optuna.__version__,
        "numpy": np.__version__,
        "python": platform.python_version(),
    }


def measure(
    engine: RolloutEngine,
    specs: list[Stroke],
    noise: str,
    rollouts: int,
    seed: int,
    provenance: dict[str, object] | None = None,
    costs: list[dict[str, float]] | None = None,
    world: WorldPhysics | None = None,
) -> tuple[list[StrokeTable], list[RolloutResult]]:
    """Roll every spec out ``rollouts`` times under ``noise`` and build its table; in a
    calibrated ``world``, the preset spreads about it (``world_noise``)."""
    check_rest(engine, specs)
    perts = (
        world_perturbations(rollouts, get_preset(noise), seed, world)
        if world is not None
        else engine.perturbations(rollouts, get_preset(noise), seed)
    )
    results = engine.run(programs(specs), perts, [s.swing_start for s in specs])
    tables = []
    for k, (s, r) in enumerate(zip(specs, results, strict=True)):
        speed = r.speed[np.isfinite(r.speed)]
        contact = r.contact_t[np.isfinite(r.contact_t)]
        tables.append(
            s.measured(
                crossings=crossings_of(r),
                success_rate=float(np.mean(r.outcome == SCORED)),
                rollouts=rollouts,
                noise=noise,
                ball_speed=float(speed.mean()) if speed.size else 0.0,
                contact_time=float(contact.mean()) if contact.size else float("nan"),
                cost=dict(costs[k]) if costs else {},
                provenance={"seed": seed, "versions": versions(), **(provenance or {})},
            )
        )
    return tables, results
