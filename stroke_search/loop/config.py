"""A search's configuration: what defines its study, and the bounds of what it may ask for."""

from __future__ import annotations

from dataclasses import asdict, dataclass, fields
from pathlib import Path
from typing import Any

from batter.base.cli import MAX_ROLLOUTS, MAX_SEED
from batter.base.errors import BatterError, OutOfRange, choose
from batter.base.reading import read_json
from batter.world import tx90l
from stroke_search.engine.noise import PRESETS
from stroke_search.loop.pruning import PRUNERS
from stroke_search.loop.study import SAMPLERS, checked_params, public_url
from stroke_search.loop.targets import is_target

RESTS = {"home": tx90l.HOME, "ready": tx90l.READY}
"""Rest poses a search can start strokes from. From 'home' (the report's rest pose) the
approach to each prestroke pose is long, and the search finds faster, tighter strokes than from
'ready', where many fast approaches sweep through the ball. Whichever it starts from, a search
measures its winners from PLAY_REST, where the robot waits."""
PLAY_REST = "ready"
"""The rest pose the robot waits in between shots, and so the one every table a search writes
is measured from: its setup time and crossing times count from there."""

MAX_TRIALS = 100_000
"""Most trials one study may ask for: a study's history lives in memory (trials)."""
MAX_BATCH = 256
"""Most trials rolled out in one batched call (trials)."""

STUDY_FIELDS = (
    "target",
    "target_y",
    "rollouts",
    "noise",
    "sampler",
    "seed",
    "rest",
    "storage",
    "top_k",
    "eval_rollouts",
    "warm_start",
    "pruner",
    "physics_sha256",
)
"""Fields that define a study: a resumed run must agree with its first run on each of them.
The trial budget and the batch size may change on resume."""


@dataclass(frozen=True)
class SearchConfig:
    target: str
    target_y: float
    """Goal-line y the strokes are searched for (m)."""
    trials: int
    rollouts: int = 32
    """Noisy rollouts per trial."""
    noise: str = "default"
    sampler: str = "tpe"
    seed: int = 0
    storage: str | None = None
    resume: bool = False
    out: Path = Path("runs/search")
    batch: int = 8
    """Trials asked per batched rollout call."""
    top_k: int = 5
    eval_rollouts: int = 64
    """Rollouts of the final, independent measurement of the top candidates."""
    rest: str = "home"
    """Rest pose the search starts strokes from and returns them to: 'home' or 'ready'."""
    warm_start: tuple[dict[str, float], ...] = ()
    """Stroke parameters tried first in a new study (from earlier winners' tables)."""
    pruner: str = "none"
    """How trials are stopped early on their first rollouts (stroke_search.loop.pruning)."""
    physics: str | None = None
    """The physics file of the world searched in (``batter-calibrate``), as given; None is
    ours. Its content, not its path, defines the study (``physics_sha256``)."""
    physics_sha256: str | None = None
    """SHA-256 of that file when the search began."""

    def __post_init__(self) -> None:
        for name, value, hi in (
            ("trials", self.trials, MAX_TRIALS),
            ("rollouts", self.rollouts, MAX_ROLLOUTS),
            ("batch", self.batch, MAX_BATCH),
            ("eval_rollouts", self.eval_rollouts, MAX_ROLLOUTS),
            ("top_k", self.top_k, 100),
        ):
            if isinstance(value, bool) or not isinstance(value, int) or not 1 <= value <= hi:
                raise OutOfRange(f"{name} {value!r} must be within 1..{hi}")
        if isinstance(self.seed, bool) or not isinstance(self.seed, int):
            raise OutOfRange(f"seed {self.seed!r} must be an integer")
        if not 0 <= self.seed <= MAX_SEED:
            raise OutOfRange(f"seed {self.seed} must be within 0..{MAX_SEED}")
        if not is_target(self.target, self.target_y):
            raise BatterError(
                f"target {self.target!r} at y {self.target_y!r} is not one batter-search makes"
            )
        if self.storage is not None and not isinstance(self.storage, str):
            raise BatterError(f"storage {self.storage!r} is not a URL")
        choose("noise preset", self.noise, PRESETS)
        choose("sampler", self.sampler, SAMPLERS)
        choose("rest pose", self.rest, RESTS)
        choose("pruner", self.pruner, PRUNERS)
        if (self.physics is None) != (self.physics_sha256 is None):
            raise BatterError("a search's physics file and its SHA-256 go together")

    @property
    def study_name(self) -> str:
        """Unique per study-defining setting: the target's exact y, not its rounded name."""
        return (
            f"{self.target}-{self.sampler}-{self.noise}-r{self.rollouts}-s{self.seed}"
            f"-{self.rest}-y{self.target_y!r}"
            + ("" if self.pruner == "none" else f"-{self.pruner}")
            + ("" if self.physics_sha256 is None else f"-w{self.physics_sha256[:12]}")
        )

    def to_json(self) -> dict[str, Any]:
        """What is written down (a run's config, a table's provenance): the storage without
        its password (``public_url``)."""
        d = asdict(self)
        d["out"] = str(self.out)
        d["storage"] = None if self.storage is None else public_url(self.storage)
        d["warm_start"] = [dict(w) for w in self.warm_start]
        return d

    @classmethod
    def from_json(cls, data: Any, source: str) -> SearchConfig:
        """A config read back from a run folder's ``config.json``."""
        if not isinstance(data, dict):
            raise BatterError(f"{source} is not a search config (not a JSON object)")
        known = {f.name for f in fields(cls)}
        unknown = sorted(set(data) - known)
        if unknown:  # another version's, or a hand's: what it means here is unknown
            raise BatterError(f"{source}: unknown field {unknown[0][:40]!r}")
        try:
            kw = dict(data)
            kw["out"] = Path(kw["out"])
            warm = kw.get("warm_start", ())
            if not isinstance(warm, list):
                raise TypeError("warm_start is not a list")
            kw["warm_start"] = tuple(
                checked_params(w, f"{source}: warm start {i + 1}") for i, w in enumerate(warm)
            )
            return cls(**kw)
        except (KeyError, TypeError, ValueError, AttributeError) as e:
            raise BatterError(f"{source} is not a readable search config: {e}") from None

    def conflicts(self, other: SearchConfig) -> list[tuple[str, str, str]]:
        """The study-defining settings in which ``other`` differs from this config:
        (setting, other's value, this one's), shown as text."""
        out = []
        for name in STUDY_FIELDS:
            a, b = getattr(self, name), getattr(other, name)
            if name == "storage":  # one written down has no password; the given one may
                a, b = (None if v is None else public_url(v) for v in (a, b))
            if a == b or (name == "target_y" and self.target != other.target):
                continue  # a target's y differs with its name, said once
            out.append((name, _show(b), _show(a)))
        return out


def _show(v: object) -> str:
    if isinstance(v, tuple):
        return f"{len(v)} warm-start strokes" if v else "no warm start"
    return "none" if v is None else str(v)


def read_config(path: Path) -> SearchConfig:
    data = read_json(path, "search config")
    return SearchConfig.from_json(data, str(path))
