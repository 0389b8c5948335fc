"""Re-measure the report's hand-tuned strokes in our world and write their stroke tables.

    python -m stroke_search.loop.hand [--out strokes/hand] [--rollouts 64] [--noise default]

Travel times and crossings are measured here, by rollouts of our MuJoCo world, not copied
from the original's figures.
"""

from __future__ import annotations

from batter.strokes.table import DEFAULT_DIR, Stroke
from batter.world import tx90l
from batter.world.contacts import ContactParams
from stroke_search.engine.noise import get_preset
from stroke_search.engine.rollout import RolloutEngine
from stroke_search.loop.hand_tuned import FRAMES, HAND_TUNED, hand_waypoints

HAND_DIR = DEFAULT_DIR / "hand"


def hand_engine(noise: str = "default", contacts: ContactParams | None = None) -> RolloutEngine:
    """Rollouts from the report's rest pose, where its strokes start, able to roll them out
    under the noise preset ``noise``, with ``contacts`` (a calibrated world's; ours if None)."""
    return RolloutEngine(contacts=contacts, rest=tx90l.HOME, ground=get_preset(noise).has_ground)


def hand_specs() -> list[Stroke]:
    return [
        Stroke(f"hand_{n}", hand_waypoints(n), dict(FRAMES), kind="hand-tuned") for n in HAND_TUNED
    ]
