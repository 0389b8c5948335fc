"""The real-world challenges the report names (its section 5), as parameters of a game.

* **camera**: blob noise that is not zero-mean (a bias in pixels, as from a camera whose
  principal point is off) and has heavier tails than the original's uniform +-0.5 px
  (Student-t noise added to every blob edge);
* **encoders**: joint encoders with constant offsets, so the sensed configuration is the true
  one plus an offset and the servo, driving the sensed joint to its setpoint, leaves the true
  joint off by as much;
* **ground**: a floor with a slope and bumps (``terrain``).

A ``Challenge`` holds magnitudes; a game draws its own offsets and terrain from its seed
(``draw``), from generators of their own, so switching a challenge on changes nothing else
about a seed's game (goalie phases, the original camera noise).
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass

import numpy as np

from batter.base.errors import BatterError, choose
from batter.world import tx90l
from batter.world.camera import CameraNoise
from batter.world.terrain import MAX_TILT_DEG, Terrain, check_bump_height

MAX_BIAS_PX = 20.0
MAX_TAIL_PX = 10.0
MAX_ENCODER_OFFSET = 0.1
"""Largest encoder offset (rad) a game accepts: 5.7 degrees is a broken robot, not a challenge."""


@dataclass(frozen=True)
class Challenge:
    """Magnitudes of the challenges; all zero is the original game."""

    name: str = "none"
    camera_bias_px: tuple[float, float] = (0.0, 0.0)
    """Camera bias in image x and y (px)."""
    camera_tail_px: float = 0.0
    """Scale of heavy-tailed (Student-t, 2 dof) edge noise (px)."""
    encoder_offset: float = 0.0
    """Half-width of each joint's uniform encoder offset (rad)."""
    ground_tilt_deg: float = 0.0
    """Slope of the ground off the ball's pad, in a random direction (deg)."""
    ground_bump_height: float = 0.0
    """Largest bump height (m)."""

    def __post_init__(self) -> None:
        def check(what: str, v: float, lo: float, hi: float, unit: str) -> None:
            if not (math.isfinite(v) and lo <= v <= hi):
                raise BatterError(f"{what} {v} {unit} must be within {lo}..{hi} {unit}")

        for b in self.camera_bias_px:
            check("camera bias", b, -MAX_BIAS_PX, MAX_BIAS_PX, "px")
        check("camera tail scale", self.camera_tail_px, 0.0, MAX_TAIL_PX, "px")
        check("encoder offset", self.encoder_offset, 0.0, MAX_ENCODER_OFFSET, "rad")
        check("ground tilt", self.ground_tilt_deg, 0.0, MAX_TILT_DEG, "deg")
        check_bump_height(self.ground_bump_height)

    @property
    def camera(self) -> CameraNoise:
        return CameraNoise(self.camera_bias_px, self.camera_tail_px)

    @property
    def has_ground(self) -> bool:
        return self.ground_tilt_deg > 0 or self.ground_bump_height > 0

    @property
    def strokes(self) -> str:
        """The named challenge whose searched strokes this one plays: a stress level plays its
        base's (``all2x`` the strokes of ``all``), any other its own name's."""
        return self.name.split("+", 1)[0].removesuffix(f"{STRESS:g}x")

    def scaled(self, factor: float, name: str | None = None) -> Challenge:
        """Every magnitude times ``factor``, as a challenge named ``name`` (by default this
        one's name with ``<factor>x`` after it)."""
        return dataclasses.replace(
            self,
            name=name or f"{self.name}{factor:g}x",
            camera_bias_px=(factor * self.camera_bias_px[0], factor * self.camera_bias_px[1]),
            camera_tail_px=factor * self.camera_tail_px,
            encoder_offset=factor * self.encoder_offset,
            ground_tilt_deg=factor * self.ground_tilt_deg,
            ground_bump_height=factor * self.ground_bump_height,
        )

    def with_overrides(self, **values: object) -> Challenge:
        """A copy with the given fields replaced (None leaves a field as it is)."""
        changes = {k: v for k, v in values.items() if v is not None}
        if not changes:
            return self
        return dataclasses.replace(self, name=f"{self.name}+custom", **changes)  # type: ignore[arg-type]

    def draw(self, seed: int) -> Draw:
        """This challenge's draws for the game with ``seed``."""
        enc_rng = np.random.default_rng([seed, 0xE4C])
        ground_rng = np.random.default_rng([seed, 0x6D])
        offsets = self.encoder_offset * enc_rng.uniform(-1.0, 1.0, tx90l.N_JOINTS)
        terrain = (
            Terrain.draw(self.ground_tilt_deg, self.ground_bump_height, ground_rng)
            if self.has_ground
            else Terrain()
        )
        return Draw(offsets, terrain, self.camera, np.random.default_rng([seed, 0xCA3]))


@dataclass(frozen=True)
class Draw:
    """One game's challenge: what it drew from its seed."""

    encoder_offsets: np.ndarray
    """Per joint: sensed minus true angle (rad)."""
    terrain: Terrain
    camera: CameraNoise
    camera_rng: np.random.Generator
    """Generator of the heavy-tailed camera noise (its own, so the original draws stay)."""


CAMERA = {"camera_bias_px": (2.0, 1.5), "camera_tail_px": 0.5}
ENCODERS = {"encoder_offset": 0.01}
GROUND = {"ground_tilt_deg": 0.5, "ground_bump_height": 0.015}

STRESS = 2.0
"""The stress level's factor on every named magnitude (1)."""

_NAMED = (
    Challenge("none"),
    Challenge("camera", **CAMERA),  # type: ignore[arg-type]
    Challenge("encoders", **ENCODERS),  # type: ignore[arg-type]
    Challenge("ground", **GROUND),  # type: ignore[arg-type]
    Challenge("all", **CAMERA, **ENCODERS, **GROUND),  # type: ignore[arg-type]
)
CHALLENGES = {c.name: c for c in (*_NAMED, _NAMED[-1].scaled(STRESS))}
"""Named challenges. What they do: a 2 px bias moves a goalie's estimate by 4 to 6 cm, and
the 2-dof tails put about one edge in twenty more than 2 px off; 10 mrad of encoder offset per
joint (five times the search's default noise) moves a stroke's goalie-line crossings by
several centimetres; a 0.5 degree slope drifts a ball about 10 cm sideways over its 2 s to the
goal, and 1.5 cm bumps deflect it by as much again. ``all2x``, the stress level, is ``all``
with every magnitude doubled: a (4, 3) px bias with 1 px tails, 20 mrad encoder offsets, a 1
degree slope and 3 cm bumps (the largest the terrain takes). The options of ``batter-play`` set
any magnitude; the README reports where the robot's limits are."""


def get_challenge(name: str) -> Challenge:
    return CHALLENGES[choose("challenge", name, CHALLENGES)]
