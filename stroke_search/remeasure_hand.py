"""Re-measure the report's hand-tuned strokes in our world and write their stroke tables.

    python -m stroke_search.remeasure_hand [--out strokes/hand] [--rollouts 64] [--noise default]

Travel times and crossings are measured here, by rollouts of our MuJoCo world, not copied
from the original's figures.
"""

from __future__ import annotations

from pathlib import Path

from batter.cli import ArgumentParser, non_negative_int, positive_int, run
from batter.strokes import DEFAULT_DIR, save
from batter.world import tx90l
from stroke_search.hand_tuned import FRAMES, HAND_TUNED, hand_waypoints
from stroke_search.measure import StrokeSpec, measure
from stroke_search.noise import get_preset
from stroke_search.rollout import RolloutEngine

HAND_DIR = DEFAULT_DIR / "hand"


def hand_engine(noise: str = "default") -> RolloutEngine:
    """Rollouts from the report's rest pose, where its strokes start, able to roll them out
    under the noise preset ``noise``."""
    return RolloutEngine(rest=tx90l.HOME, ground=get_preset(noise).has_ground)


def hand_specs() -> list[StrokeSpec]:
    return [
        StrokeSpec(f"hand_{n}", hand_waypoints(n), dict(FRAMES), kind="hand-tuned")
        for n in HAND_TUNED
    ]


def main(argv: list[str] | None = None) -> int:
    def body() -> int:
        ap = ArgumentParser(prog="remeasure_hand", description=__doc__.splitlines()[0])
        ap.add_argument("--out", type=Path, default=HAND_DIR)
        ap.add_argument("--rollouts", type=positive_int, default=64)
        ap.add_argument("--noise", default="default")
        ap.add_argument("--seed", type=non_negative_int, default=0)
        a = ap.parse_args(argv)
        source: dict[str, object] = {"source": "hand-tuned strokes of the report, re-measured"}
        tables, _ = measure(hand_engine(a.noise), hand_specs(), a.noise, a.rollouts, a.seed, source)
        for t in tables:
            save(t, a.out / f"{t.name}.json")
            c = t.crossings
            print(
                f"{t.name}: y at x=2.0/2.5/3.0/3.25 = "
                + " ".join(f"{x.y:+.3f}±{x.y_std:.3f}" for x in c)
                + f"; t = {' '.join(f'{x.t:.3f}' for x in c)} s; success {t.success_rate:.2f}"
            )
        return 0

    return run("remeasure_hand", body)


if __name__ == "__main__":
    raise SystemExit(main())
