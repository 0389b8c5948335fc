"""Noise presets about a calibrated world: a search's rollouts in a world we have fitted.

A preset spreads physics about a centre; our nominal world is the usual centre. Given a fitted
world (``batter.world.physics``), each rollout's draw is the preset's own draw about the fitted
values (the same uniforms, so the same seed gives the same draws), except that a fitted
parameter whose uncertainty is larger than the preset's spread for it is drawn uniformly over
+-sqrt(3) sigma about its fitted value instead (the uniform spread of standard deviation sigma),
from a generator of its own:

| parameter | the preset's spread | widened to |
| --- | --- | --- |
| ``bat_restitution``, ``floor_restitution`` | +- ``restitution`` (absolute) | +- sqrt(3) sigma |
| ``bat_friction``, ``floor_friction`` | +- ``friction`` x value (relative) | +- sqrt(3) sigma |
| ``servo_gain`` | +- ``gains`` x value per joint (relative) | +- sqrt(3) sigma per joint |
| ``rolling``, ``stiffness`` | none | +- sqrt(3) sigma |

Every draw stays within the parameter's bounds (``PARAMETERS``).
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np

from batter.world.contacts import Surface
from batter.world.physics import PARAMETERS, WorldPhysics
from stroke_search.engine.noise import NoisePreset, Perturbation, draw

SQRT3 = math.sqrt(3.0)
WIDE_STREAM = 0x57494445
"""Second word of the widened draws' seed: their generator is the seed's, apart."""


def _clip(name: str, v: float) -> float:
    p = PARAMETERS[name]
    return float(min(max(v, p.lo), p.hi))


def widths(preset: NoisePreset, world: WorldPhysics) -> dict[str, tuple[float, float]]:
    """Per parameter, (the preset's half-width, the widened one) in the parameter's unit."""
    c = world.contacts
    own = {
        "bat_restitution": preset.restitution,
        "floor_restitution": preset.restitution,
        "bat_friction": preset.friction * c.bat.friction,
        "floor_friction": preset.friction * c.floor.friction,
        "servo_gain": preset.gains * world.servo_gain,
        "rolling": 0.0,
        "stiffness": 0.0,
    }
    return {n: (w, max(w, SQRT3 * world.uncertainty(n))) for n, w in own.items()}


def world_perturbations(
    n: int, preset: NoisePreset, seed: int, world: WorldPhysics
) -> list[Perturbation]:
    """``n`` rollouts' draws of ``preset`` about ``world`` (see the module's documentation)."""
    rng = np.random.default_rng(seed)
    wide = np.random.default_rng([seed, WIDE_STREAM])
    w = widths(preset, world)
    out = []
    for _ in range(n):
        p = draw(preset, rng, world.contacts)
        u = wide.uniform(-1.0, 1.0, size=6 + 6)  # always drawn: the stream stays aligned
        c = p.contacts
        bat, floor = c.bat, c.floor
        if w["bat_restitution"][1] > w["bat_restitution"][0]:
            v = world.contacts.bat.restitution + w["bat_restitution"][1] * u[0]
            bat = Surface(_clip("bat_restitution", v), bat.friction)
        if w["bat_friction"][1] > w["bat_friction"][0]:
            v = world.contacts.bat.friction + w["bat_friction"][1] * u[1]
            bat = Surface(bat.restitution, _clip("bat_friction", v))
        if w["floor_restitution"][1] > w["floor_restitution"][0]:
            v = world.contacts.floor.restitution + w["floor_restitution"][1] * u[2]
            floor = Surface(_clip("floor_restitution", v), floor.friction)
        if w["floor_friction"][1] > w["floor_friction"][0]:
            v = world.contacts.floor.friction + w["floor_friction"][1] * u[3]
            floor = Surface(floor.restitution, _clip("floor_friction", v))
        rolling = _clip("rolling", world.contacts.rolling + w["rolling"][1] * u[4])
        stiffness = world.contacts.stiffness
        if w["stiffness"][1] > 0:
            stiffness = _clip("stiffness", stiffness + w["stiffness"][1] * u[5])
        contacts = c.replace(bat=bat, floor=floor, rolling=rolling, stiffness=stiffness)
        gains = world.servo_gain * p.gain_scale
        if w["servo_gain"][1] > w["servo_gain"][0]:
            gains = np.clip(
                world.servo_gain + w["servo_gain"][1] * u[6:],
                PARAMETERS["servo_gain"].lo,
                PARAMETERS["servo_gain"].hi,
            )
        out.append(dataclasses.replace(p, contacts=contacts, gain_scale=gains))
    return out
