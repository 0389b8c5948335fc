"""Ball contact parameters as data, mixed the way the original simulator mixes them.

Klamp't on ODE gives each surface a restitution and a friction. A contact takes the mean of the
two restitutions and the harmonic mean of the two frictions times 0.707 (ODE's pyramid cone
correction). MuJoCo gets those effective values per explicit ``<pair>``:

* restitution e becomes a direct-form ``solref = (-k, -b)``. A contact is then a
  spring-damper in constraint space with natural frequency sqrt(k) and damping ratio
  zeta = b / (2 sqrt(k)); one bounce keeps e = exp(-zeta pi / sqrt(1 - zeta^2)) of the
  normal speed.
* friction gets ``solreffriction`` of its own: a direct ``solref`` would otherwise be inherited
  by the friction rows too, where only its damping acts and friction turns weak and viscous.

Rolling resistance: the original had none, and we keep none by default (``rolling = 0``), so
that a ball's travel times and its straight-line path mean what they meant there. The 3 s
respawn rule, not friction, ends a ball that rolls on. Presets may set it above zero.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass

import mujoco
import numpy as np

ODE_CONE_FACTOR = 0.707


BALL_MARGIN = 0.0025
"""Collision margin of the ball (m): the original gives rigid objects 2.5 mm."""


@dataclass(frozen=True)
class Surface:
    """One surface of the original simulator."""

    restitution: float
    """Coefficient of restitution (1)."""
    friction: float
    """Coulomb friction coefficient (1)."""


BALL = Surface(restitution=0.9, friction=0.5)
ROBOT = Surface(restitution=0.1, friction=1.0)
ENVIRONMENT = Surface(restitution=0.1, friction=0.3)
GOALIE = Surface(restitution=0.1, friction=0.5)  # a rigid object: default friction 0.5


def mix(a: Surface, b: Surface) -> Surface:
    """The effective surface of a contact between a and b, as the original computes it."""
    restitution = 0.5 * (a.restitution + b.restitution)
    friction = ODE_CONE_FACTOR * 2.0 * a.friction * b.friction / (a.friction + b.friction)
    return Surface(restitution, friction)


@dataclass(frozen=True)
class ContactParams:
    """Effective ball contact parameters. Noise presets vary these."""

    bat: Surface = mix(BALL, ROBOT)
    """Ball against the bat and the arm's links."""
    floor: Surface = mix(BALL, ENVIRONMENT)
    """Ball against the floor block."""
    goal: Surface = mix(BALL, ENVIRONMENT)
    """Ball against posts and crossbar."""
    goalie: Surface = mix(BALL, GOALIE)
    """Ball against a goalie."""
    rolling: float = 0.0
    """Rolling resistance (m): resisting torque per unit normal force. 0 as in the original."""
    ball_margin: float = BALL_MARGIN
    """Collision margin of the ball (m); the original gives rigid objects 2.5 mm."""
    robot_margin: float = 0.0025
    """Collision margin of robot links (m); the environment carries none."""
    stiffness: float = 40000.0
    """Direct-form contact stiffness k (1/s^2); sqrt(k) = 200 rad/s spans ~8 steps at 2 ms."""
    friction_timeconst: float = 0.004
    """Time constant of the friction rows' own solref (s)."""

    def replace(self, **changes: object) -> ContactParams:
        return dataclasses.replace(self, **changes)  # type: ignore[arg-type]


SOLIMP = (0.99, 0.99, 0.001, 0.5, 2.0)
"""Near-constant impedance d = 0.99, so that the contact is the spring-damper solref says."""


def restitution_of_damping_ratio(zeta: float) -> float:
    """Restitution of a unilateral spring-damper contact with damping ratio ``zeta``.

    The ball leaves when the contact force k p + b p' falls to zero, which is before the
    penetration p returns to zero: the textbook exp(-zeta pi / sqrt(1 - zeta^2)) would
    understate the bounce (0.5 asked comes out near 0.56), so we integrate the closed form.
    """
    if zeta <= 0:
        return 1.0
    wd = math.sqrt(1.0 - zeta * zeta)  # with omega_n = 1 and entry speed 1
    # p(t) = e^{-zeta t} sin(wd t) / wd; the force k p + b p' is proportional to
    # p + 2 zeta p' = e^{-zeta t} sin(wd t + phi) / wd, phi = atan2(2 zeta wd, 1 - 2 zeta^2):
    # its first zero after the impact is at wd t = pi - phi.
    phi = math.atan2(2.0 * zeta * wd, 1.0 - 2.0 * zeta * zeta)
    t_release = (math.pi - phi) / wd
    velocity = math.exp(-zeta * t_release) * (
        math.cos(wd * t_release) - zeta / wd * math.sin(wd * t_release)
    )
    return -velocity


def damping_for_restitution(restitution: float, stiffness: float) -> float:
    """Direct-form damping b (1/s) that gives ``restitution`` at ``stiffness`` (1/s^2)."""
    e = min(max(restitution, 1e-6), 1.0)
    if e >= 1.0:
        return 0.0
    lo, hi = 0.0, 0.999
    for _ in range(60):  # bisection: restitution falls monotonically with zeta
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if restitution_of_damping_ratio(mid) > e else (lo, mid)
    zeta = 0.5 * (lo + hi)
    d = SOLIMP[0]
    # The solver scales stiffness and damping by the impedance d, so zeta_eff = sqrt(d) zeta.
    return 2.0 * zeta * math.sqrt(stiffness) / math.sqrt(d)


def _pair_surface(name: str, params: ContactParams) -> tuple[Surface, float]:
    """Which surface and margin a ball pair gets, by the name of its other geom."""
    other = name.removeprefix("ball_")
    if other == "floor" or other.startswith("bump"):
        return params.floor, params.ball_margin
    if other.startswith("goalie"):
        return params.goalie, 2 * params.ball_margin
    if other.startswith("post") or other == "crossbar":
        return params.goal, params.ball_margin
    return params.bat, params.ball_margin + params.robot_margin


def apply_contacts(model: mujoco.MjModel, params: ContactParams) -> None:
    """Write ``params`` into every ball ``<pair>`` of a compiled model, in place."""
    for i in range(model.npair):
        name = mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_PAIR, i)
        if not name or not name.startswith("ball_"):
            continue
        surface, margin = _pair_surface(name, params)
        b = damping_for_restitution(surface.restitution, params.stiffness)
        model.pair_solref[i] = (-params.stiffness, -b)
        model.pair_solreffriction[i] = (params.friction_timeconst, 1.0)
        model.pair_solimp[i] = SOLIMP
        model.pair_dim[i] = 6 if params.rolling > 0 else 3
        model.pair_friction[i] = np.array(
            [surface.friction, surface.friction, 0.0, params.rolling, params.rolling]
        )
        model.pair_margin[i] = margin
        model.pair_gap[i] = 0.0
