"""Named noise presets: how much each rollout's world differs from the nominal one.

Each magnitude is the half-width of a uniform draw (or a relative factor), per rollout:

| preset  | ball rest xy | encoder offset | servo gains | joint friction | restitution | friction | floor tilt |
|---------|--------------|----------------|-------------|----------------|-------------|----------|------------|
| none    | 0            | 0              | 0           | 0              | 0           | 0        | 0          |
| low     | 2 mm         | 1 mrad         | 2 %         | 10 %           | 0.02        | 5 %      | 0.05 deg   |
| default | 5 mm         | 2 mrad         | 5 %         | 20 %           | 0.05        | 10 %     | 0.1 deg    |
| high    | 10 mm        | 5 mrad         | 10 %        | 40 %           | 0.1         | 20 %     | 0.25 deg   |

The floor tilt is a rotation of gravity by that angle in a random direction, which is what a
tilted floor does to a ball.

The challenge presets (``batter-play --challenge``) are ``default`` plus that challenge, with the
magnitudes of ``batter.world.challenges``:

| preset   | added to default                                                                  |
|----------|-----------------------------------------------------------------------------------|
| camera   | nothing: a stroke is open loop, the camera changes no stroke's physics; the robot |
|          | meets a biased, heavy-tailed camera in its estimator (self-calibration, trimming) |
| encoders | encoder offsets up to 10 mrad per joint instead of 2                              |
| ground   | a terrain per rollout: 0.5 degree of slope off the ball's pad, bumps up to 1.5 cm |
| all      | encoders and ground together                                                      |
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass

import mujoco
import numpy as np

from batter.base.errors import choose
from batter.world.challenges import ENCODERS, GROUND
from batter.world.contacts import ContactParams, Surface, apply_contacts
from batter.world.terrain import Terrain


@dataclass(frozen=True)
class NoisePreset:
    """Half-widths of the uniform perturbations of one rollout."""

    name: str
    ball_xy: float
    """Ball rest position offset in x and y (m)."""
    encoder: float
    """Joint encoder offset (rad)."""
    gains: float
    """Relative change of each servo gain (1)."""
    joint_friction: float
    """Relative change of joint damping and dry friction (1)."""
    restitution: float
    """Absolute change of each ball contact's restitution (1)."""
    friction: float
    """Relative change of each ball contact's friction (1)."""
    tilt_deg: float
    """Floor tilt (deg)."""
    ground_tilt_deg: float = 0.0
    """Slope of the ground off the ball's pad, a terrain's (deg)."""
    bump_height: float = 0.0
    """Largest bump of a terrain (m)."""

    @property
    def has_ground(self) -> bool:
        return self.ground_tilt_deg > 0 or self.bump_height > 0


_DEFAULT = NoisePreset("default", 0.005, 0.002, 0.05, 0.20, 0.05, 0.10, 0.10)
_ENC = ENCODERS["encoder_offset"]
_TILT, _BUMP = GROUND["ground_tilt_deg"], GROUND["ground_bump_height"]
PRESETS = {
    p.name: p
    for p in (
        NoisePreset("none", 0, 0, 0, 0, 0, 0, 0),
        NoisePreset("low", 0.002, 0.001, 0.02, 0.10, 0.02, 0.05, 0.05),
        _DEFAULT,
        NoisePreset("high", 0.010, 0.005, 0.10, 0.40, 0.10, 0.20, 0.25),
        dataclasses.replace(_DEFAULT, name="camera"),
        dataclasses.replace(_DEFAULT, name="encoders", encoder=_ENC),
        dataclasses.replace(_DEFAULT, name="ground", ground_tilt_deg=_TILT, bump_height=_BUMP),
        dataclasses.replace(
            _DEFAULT, name="all", encoder=_ENC, ground_tilt_deg=_TILT, bump_height=_BUMP
        ),
    )
}


def get_preset(name: str) -> NoisePreset:
    return PRESETS[choose("noise preset", name, PRESETS)]


@dataclass(frozen=True)
class Perturbation:
    """One rollout's draw."""

    ball_offset: np.ndarray
    """Ball rest xy offset (m)."""
    encoder_offset: np.ndarray
    """Joint encoder offsets (rad): the servo sees q + offset."""
    gain_scale: np.ndarray
    """Per-joint servo gain factor (1)."""
    friction_scale: np.ndarray
    """Per-joint friction factor (1)."""
    contacts: ContactParams
    gravity: np.ndarray
    """Gravity vector (m/s^2)."""
    terrain: Terrain = Terrain()
    """The ground of this rollout (flat unless the preset has ground)."""


def draw(preset: NoisePreset, rng: np.random.Generator, base: ContactParams) -> Perturbation:
    """One perturbation; the number and order of draws are fixed, so seeds reproduce."""
    u = rng.uniform(-1.0, 1.0, size=2 + 6 + 6 + 6 + 4 * 2 + 2)
    ball = preset.ball_xy * u[0:2]
    enc = preset.encoder * u[2:8]
    gains = 1.0 + preset.gains * u[8:14]
    fric = 1.0 + preset.joint_friction * u[14:20]

    def vary(s: Surface, a: float, b: float) -> Surface:
        return Surface(
            restitution=float(np.clip(s.restitution + preset.restitution * a, 0.05, 0.95)),
            friction=max(s.friction * (1.0 + preset.friction * b), 0.0),
        )

    contacts = dataclasses.replace(
        base,
        bat=vary(base.bat, u[20], u[21]),
        floor=vary(base.floor, u[22], u[23]),
        goal=vary(base.goal, u[24], u[25]),
        goalie=vary(base.goalie, u[24], u[25]),
    )
    tilt = math.radians(preset.tilt_deg) * abs(u[26])
    azimuth = math.pi * u[27]
    g = 9.81
    gravity = np.array(
        [
            g * math.sin(tilt) * math.cos(azimuth),
            g * math.sin(tilt) * math.sin(azimuth),
            -g * math.cos(tilt),
        ]
    )
    # Drawn last and only for ground presets, so the other presets' draws stay as they were.
    terrain = (
        Terrain.draw(preset.ground_tilt_deg, preset.bump_height, rng)
        if preset.has_ground
        else Terrain()
    )
    return Perturbation(ball, enc, gains, fric, contacts, gravity, terrain)


def apply(model: mujoco.MjModel, p: Perturbation, nominal: mujoco.MjModel) -> None:
    """Write a perturbation into ``model`` (a copy of ``nominal``), in place."""
    n = len(p.gain_scale)
    model.actuator_gainprm[:n, 0] = nominal.actuator_gainprm[:n, 0] * p.gain_scale
    model.actuator_biasprm[:n, 1] = nominal.actuator_biasprm[:n, 1] * p.gain_scale
    model.actuator_biasprm[:n, 2] = nominal.actuator_biasprm[:n, 2] * p.gain_scale
    model.dof_damping[:n] = nominal.dof_damping[:n] * p.friction_scale
    model.dof_frictionloss[:n] = nominal.dof_frictionloss[:n] * p.friction_scale
    model.opt.gravity[:] = p.gravity
    apply_contacts(model, p.contacts)
