"""The control interface between the game and a controller, and the hold-pose controller."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Protocol

import numpy as np

from batter.world.camera import Blob, Omniscient


@dataclass(frozen=True)
class Observation:
    """What the controller gets every 0.02 s."""

    t: float
    """Game time (s)."""
    q: np.ndarray
    """Sensed joint positions, joints 1..6 (rad)."""
    qd: np.ndarray
    """Sensed joint velocities (rad/s)."""
    blobs: tuple[Blob, ...]
    """Blob detector output."""
    omniscient: Omniscient | None = None
    """True ball and goalie state, only when the game runs with the omniscient sensor."""


@dataclass(frozen=True)
class Setpoint:
    """What the controller returns: the servo's target."""

    q: np.ndarray
    """Desired joint positions (rad)."""
    qd: np.ndarray
    """Desired joint velocities (rad/s)."""


class Controller(Protocol):
    """Anything the game can call once per control step."""

    @property
    def state(self) -> str:
        """A short name of what the controller is doing, for traces."""
        ...

    def step(self, obs: Observation) -> Setpoint: ...


class HoldPose:
    """Holds one pose for the whole game. Not the robot: a baseline for the world's tests."""

    def __init__(self, q: np.ndarray) -> None:
        self._setpoint = Setpoint(np.array(q, dtype=float), np.zeros(len(q)))

    @property
    def state(self) -> str:
        return "hold"

    def step(self, obs: Observation) -> Setpoint:
        return self._setpoint
