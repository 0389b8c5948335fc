"""The strokes a search's winner is judged against: the report's hand-tuned stroke and the
shipped stroke nearest its target, rolled out under the winner's own noise draws."""

from __future__ import annotations

from dataclasses import dataclass

from batter.strokes.table import StrokeTable, default_dir, load_dir
from batter.world.challenges import CHALLENGES
from batter.world.physics import WorldPhysics
from stroke_search.engine.measure import measure
from stroke_search.engine.outcomes import RolloutResult
from stroke_search.engine.rollout import RolloutEngine
from stroke_search.loop.hand import HAND_DIR, hand_engine, hand_specs


@dataclass(frozen=True)
class Baselines:
    """Rollouts of the baselines, each under the same draws as the winner's."""

    hand: list[tuple[str, RolloutResult]]
    """Every hand-tuned stroke (from the report's rest pose, where they start)."""
    hand_nearest: str
    """The hand-tuned stroke whose goal-line y is nearest the target."""
    shipped: tuple[str, RolloutResult] | None
    """The shipped stroke for the target (same name), or the one nearest it."""


def shipped_dir(noise: str) -> str:
    """The shipped set a search under ``noise`` compares with: the set searched under that
    challenge's preset where there is one."""
    return str(default_dir(noise if noise in CHALLENGES else "none"))


def nearest(tables: list[StrokeTable], target_y: float, name: str | None = None) -> StrokeTable:
    for t in tables:
        if name is not None and t.name == name:
            return t
    return min(tables, key=lambda t: (abs(t.crossings[-1].y - target_y), t.name))


def measure_baselines(
    target: str,
    target_y: float,
    noise: str,
    rollouts: int,
    seed: int,
    engine: RolloutEngine,
    world: WorldPhysics | None = None,
) -> Baselines:
    """``engine`` rolls out from the pose the robot waits in (the shipped strokes' rest), in
    the calibrated ``world`` the winner was measured in, if any, and so does the hand-tuned
    strokes' engine: the same draws about the same physics."""
    hand_tables = load_dir(HAND_DIR)
    contacts = world.contacts if world is not None else None
    _, hand_results = measure(
        hand_engine(noise, contacts), hand_specs(), noise, rollouts, seed, world=world
    )
    hand = [(s.name, r) for s, r in zip(hand_specs(), hand_results, strict=True)]
    near = nearest(hand_tables, target_y).name
    shipped = None
    tables = [
        t for t in load_dir(shipped_dir(noise)) if t.kind == "searched" and t.target_y is not None
    ]
    tables = [t for t in tables if abs(t.pose("postrecovery") - engine.rest).max() < 1e-9]
    if tables:
        t = nearest(tables, target_y, f"search_{target}")
        spec = t.stroke()
        _, (r,) = measure(engine, [spec], noise, rollouts, seed, world=world)
        shipped = (t.name, r)
    return Baselines(hand, near, shipped)
