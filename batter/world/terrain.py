"""Uneven ground: a tilted floor with bumps, in analytic geometry.

**Bumps** are spherical caps: spheres of large radius sunk into the floor so that ``height``
of them shows over a disc of ``radius``. A ball meets them through sphere-sphere contacts,
which MuJoCo computes exactly. (A height field was tried first: on a flat field the ball lost
10 % of its rolling speed in 4 s and drifted sideways, more the finer the grid, because every
prism near the ball adds a contact of its own. Caps have no such artefact.)

**Tilt** is a uniform slope of the ground. To a ball rolling on a plane, a slope of angle a is
exactly gravity rotated by a, so that is how it is modelled. The ball's start is a level pad
(``PAD_RADIUS``): a ball set down on a slope with no rolling resistance would never come to
rest, and the game needs it at rest before each shot. So the rotated gravity acts only while
the ball is off the pad; the arm, compensated for whatever gravity is, does not notice.

A scene gets ``N_BUMPS`` bump geoms (``add_bumps``) once; ``write`` then shapes a compiled
model in place, so perturbed copies of one model can each carry their own ground.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import mujoco
import numpy as np

from batter.base.errors import BatterError
from batter.world.model import BALL_RADIUS, BALL_START

PAD_RADIUS = 0.3
"""Level, bump-free disc around the ball's start (m): wider than the strokes' reach into it."""
BUMP_AREA = ((-0.5, 3.2), (-1.3, 1.3))
"""Where bump centres are drawn, x and y (m): the balls' way to the goal."""
N_BUMPS = 16
"""Bump geoms a terrain scene carries; unused ones are parked under the floor."""
MAX_TILT_DEG = 3.0
"""Steeper ground would make it a different game (m)."""
MAX_BUMP_HEIGHT = 0.03
"""Bumps higher than this are obstacles, not uneven ground (m)."""
MIN_BUMP_HEIGHT = 1e-5
"""Bumps lower than this are none (m): a cap of radius 0.3 m and this height is a sphere
4.5 km in radius, whose contact distances still resolve to 1e-12 m; at 1e-200 m MuJoCo cannot
make a contact frame at all."""


def check_bump_height(h: float) -> None:
    """A BatterError unless ``h`` (m) is 0 or within MIN_BUMP_HEIGHT..MAX_BUMP_HEIGHT."""
    if not (math.isfinite(h) and (h == 0 or MIN_BUMP_HEIGHT <= h <= MAX_BUMP_HEIGHT)):
        raise BatterError(
            f"bump height {h} m must be 0 or within {MIN_BUMP_HEIGHT}..{MAX_BUMP_HEIGHT} m"
        )


GRAVITY = 9.81
"""Magnitude of gravity (m/s^2), as in scene.xml."""
_PARKED_Z = -50.0


@dataclass(frozen=True)
class Bump:
    """A spherical cap on the floor."""

    x: float
    """Centre x (m)."""
    y: float
    """Centre y (m)."""
    height: float
    """Height of the cap's top over the floor (m)."""
    radius: float
    """Radius of the disc it covers on the floor (m)."""

    @property
    def sphere_radius(self) -> float:
        """Radius of the sphere the cap is cut from (m)."""
        return (self.radius**2 + self.height**2) / (2 * self.height)


@dataclass(frozen=True)
class Terrain:
    """A ground shape: tilt plus bumps. ``Terrain()`` is the original flat floor."""

    tilt_deg: float = 0.0
    """Slope of the ground off the pad (deg)."""
    azimuth: float = 0.0
    """Direction in which the ground falls, from +x toward +y (rad)."""
    bumps: tuple[Bump, ...] = ()

    def __post_init__(self) -> None:
        if not (math.isfinite(self.tilt_deg) and 0 <= self.tilt_deg <= MAX_TILT_DEG):
            raise BatterError(f"ground tilt {self.tilt_deg} deg must be within 0..{MAX_TILT_DEG}")
        if len(self.bumps) > N_BUMPS:
            raise BatterError(f"{len(self.bumps)} bumps; a scene holds {N_BUMPS}")
        for b in self.bumps:
            ok = all(math.isfinite(v) for v in (b.x, b.y, b.height, b.radius))
            if not ok or not 0 < b.height <= MAX_BUMP_HEIGHT or b.radius <= 2 * b.height:
                raise BatterError(
                    f"bump {b} must be 0..{MAX_BUMP_HEIGHT} m high and wider than high"
                )

    @property
    def flat(self) -> bool:
        return self.tilt_deg == 0 and not self.bumps

    @staticmethod
    def draw(tilt_deg: float, bump_height: float, rng: np.random.Generator) -> Terrain:
        """A random terrain: ``tilt_deg`` falling in a random direction, and ``N_BUMPS`` bumps
        up to ``bump_height`` (m) high, 0.1 to 0.3 m in radius, off the pad. The number of
        draws is fixed, so one seed gives one terrain whatever the magnitudes."""
        check_bump_height(bump_height)
        azimuth = float(rng.uniform(-math.pi, math.pi))
        u = rng.uniform(0.0, 1.0, size=(N_BUMPS, 4))
        (x0, x1), (y0, y1) = BUMP_AREA
        bumps = []
        for a, b, c, d in u:
            bump = Bump(
                float(x0 + (x1 - x0) * a),
                float(y0 + (y1 - y0) * b),
                float(bump_height * (0.25 + 0.75 * c)),
                float(0.1 + 0.2 * d),
            )
            clear = math.hypot(bump.x - BALL_START[0], bump.y - BALL_START[1])
            if bump_height > 0 and clear > PAD_RADIUS + bump.radius + BALL_RADIUS:
                bumps.append(bump)
        return Terrain(tilt_deg, azimuth, tuple(bumps))

    @property
    def gravity(self) -> np.ndarray:
        """Gravity a ball off the pad feels (m/s^2)."""
        a = math.radians(self.tilt_deg)
        s = GRAVITY * math.sin(a)
        return np.array(
            [s * math.cos(self.azimuth), s * math.sin(self.azimuth), -GRAVITY * math.cos(a)]
        )

    def height(self, x: float, y: float) -> float:
        """Height of the bumps over the floor plane at (x, y) (m)."""
        h = 0.0
        for b in self.bumps:
            r2 = (x - b.x) ** 2 + (y - b.y) ** 2
            if r2 < b.radius**2:
                rs = b.sphere_radius
                h = max(h, math.sqrt(rs * rs - r2) - (rs - b.height))
        return h


LEVEL_GRAVITY = np.array([0.0, 0.0, -GRAVITY])


def on_pad(ball_xy: np.ndarray) -> np.ndarray:
    """Whether ball centres (..., 2) are over the level pad (a boolean array of shape ...)."""
    d = np.asarray(ball_xy)[..., :2] - BALL_START[:2]
    return np.asarray(np.hypot(d[..., 0], d[..., 1]) <= PAD_RADIUS)


def on_pad_at(x: float, y: float) -> bool:
    """``on_pad`` for one ball, in plain floats: the game asks at every physics step."""
    return math.hypot(x - BALL_START[0], y - BALL_START[1]) <= PAD_RADIUS


def add_bumps(spec: mujoco.MjSpec) -> None:
    """Give a scene spec ``N_BUMPS`` bump geoms, each with a ball pair named like the floor's."""
    world = spec.worldbody
    floor = spec.geom("floor")
    for i in range(N_BUMPS):
        world.add_geom(
            name=f"bump{i}",
            type=mujoco.mjtGeom.mjGEOM_SPHERE,
            size=[1.0, 0, 0],
            pos=[0.0, 0.0, _PARKED_Z],
            material=floor.material,
            contype=0,
            conaffinity=0,
        )
        spec.add_pair(name=f"ball_bump{i}", geomname1="ball", geomname2=f"bump{i}")


def has_bumps(model: mujoco.MjModel) -> bool:
    return mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_GEOM, "bump0") >= 0


def write(model: mujoco.MjModel, terrain: Terrain) -> None:
    """Place ``terrain``'s bumps in ``model``, in place; the tilt is the caller's (see
    ``Terrain.gravity`` and ``on_pad``)."""
    if not has_bumps(model):
        if terrain.bumps:
            raise BatterError("this model has no bump geoms; build it with add_bumps")
        return
    first = model.geom("bump0").id
    for i in range(N_BUMPS):
        g = first + i
        if i < len(terrain.bumps):
            b = terrain.bumps[i]
            rs = b.sphere_radius
            model.geom_size[g, 0] = rs
            model.geom_rbound[g] = rs
            model.geom_pos[g] = (b.x, b.y, b.height - rs)
        else:
            model.geom_size[g, 0] = 1.0
            model.geom_rbound[g] = 1.0
            model.geom_pos[g] = (0.0, 0.0, _PARKED_Z)
