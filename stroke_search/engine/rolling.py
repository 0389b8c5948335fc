"""The rest of a rolling ball's path, in closed form.

On a flat floor with no rolling resistance, a ball that rolls without slipping and stays in
contact feels one force along the floor: the friction that keeps it rolling against the floor's
tilt. Its centre then moves with the constant acceleration

    a = g_xy / (1 + I / (m rho^2)),

where g_xy is gravity's component along the floor (the tilt of a noise preset), I the ball's
moment of inertia and rho the lever from its centre to the contact point (one radius plus half
the contact's distance, where MuJoCo puts the point). That is 5/7 g_xy for a solid ball. Nothing
else can change its path until it reaches the goal's posts, the floor's edge or the time limit,
so once a ball rolls, the search's referee can write its crossings and its end at once instead
of simulating hundreds more steps.

"Rolls" is judged on a window of simulated steps: the ball on the floor throughout (within
``HOP`` of its contact) and the contact point's speed (the slip) small throughout. A slip s
left in the ball would be turned into rolling by friction, changing its speed by at most
2/7 s; at ``SLIP_TOLERANCE`` over the longest remaining roll (``HORIZON``, 4 s) that moves the
ball by under 3 mm. Tests compare the closed form with simulation over many rollouts: the
same outcomes, crossings within that bound (measured: within a tenth of a millimetre).

Uneven ground (bumps, slopes off the pad) and rolling resistance are not in the closed form:
such rollouts are simulated to their end.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from batter.world.model import BALL_RADIUS, FLOOR_HALF, GOAL_LINE_X

SLIP_TOLERANCE = 0.002
"""Largest slip of a rolling ball: the contact point's speed over the floor (m/s)."""
WINDOW = 20
"""Simulated steps over which a ball must have rolled before its path is closed (40 ms at
2 ms: two and a half times the contact's natural period, so a bounce cannot hide in it)."""
HOP = 0.001
"""How far above its contact a rolling ball may rise in the window (m). A resting ball sits a
few microns beyond its margin; a hop this small carries 10 mJ/kg, and without slip its
landing cannot change how the ball rolls."""
POST_BANDS = ((-1.1, -1.05), (1.1, 1.15))
"""The goal posts' extent in y (m), as in scene.xml."""
POST_X = (GOAL_LINE_X, GOAL_LINE_X + 0.05)
"""The goal posts' extent in x (m), as in scene.xml."""
CLEARANCE = 0.01
"""A closed-form path must pass this far outside anything its ball could touch (m), beyond the
ball's radius and contact margin."""


@dataclass(frozen=True)
class Rolling:
    """Which rows of a chunk roll, and how each will move on."""

    rows: np.ndarray
    """Indices into the chunk's rows of the balls that roll."""
    acceleration: np.ndarray
    """(len(rows), 2) horizontal acceleration of each (m/s^2)."""


def rolls(
    samples: np.ndarray,
    gravity: np.ndarray,
    mass: float,
    inertia: float,
    margin: np.ndarray | float,
) -> Rolling:
    """The rows of a chunk of ball-only states that roll on the floor.

    ``samples`` is (rows, steps, 13): the ball's free-joint qpos (position, quaternion) and qvel
    (linear velocity, then angular velocity in the ball's own frame, as MuJoCo keeps it).
    ``gravity`` is (rows, 3), each row's model's gravity; ``margin`` the ball's contact margin
    (m), one or per row; ``mass`` (kg) and ``inertia`` (kg m^2) the ball's.
    """
    if samples.shape[1] < WINDOW:  # too short a chunk to tell
        return Rolling(np.zeros(0, dtype=int), np.zeros((0, 2)))
    w = samples[:, -WINDOW:]
    z = w[:, :, 2]
    dist = z - BALL_RADIUS
    touching = (dist < np.reshape(margin, (-1, 1)) + HOP).all(axis=1) & (dist > 0).all(axis=1)
    rho = BALL_RADIUS + 0.5 * dist
    ok = touching & (slip(w, rho).max(axis=1) < SLIP_TOLERANCE)
    rows = np.flatnonzero(ok)
    rho_end = rho[rows, -1]
    factor = 1.0 / (1.0 + inertia / (mass * rho_end**2))
    return Rolling(rows, gravity[rows, :2] * factor[:, None])


def slip(ball: np.ndarray, lever: np.ndarray | float) -> np.ndarray:
    """The speed over the floor of the ball's lowest point (m/s), (...,), from its free-joint
    qpos and qvel (..., 13), with the contact point ``lever`` below its centre (m)."""
    omega = to_world(ball[..., 3:7], ball[..., 10:13])
    return np.hypot(ball[..., 7] - lever * omega[..., 1], ball[..., 8] + lever * omega[..., 0])


def to_world(quat: np.ndarray, v: np.ndarray) -> np.ndarray:
    """Vectors ``v`` (..., 3) in the frames of unit quaternions ``quat`` (..., 4; w, x, y, z),
    expressed in the world frame."""
    w = quat[..., :1]
    u = quat[..., 1:]
    t = 2.0 * np.cross(u, v)
    return v + w * t + np.cross(u, t)


@dataclass(frozen=True)
class ClosedPaths:
    """Rolling balls' paths from one state on: per ball, its centre at ``t`` seconds on is
    ``p0 + v0 t + a t^2 / 2`` in x and y, at constant height."""

    p0: np.ndarray
    """Positions of the balls' centres (m), (n, 3)."""
    v0: np.ndarray
    """Horizontal velocities (m/s), (n, 2)."""
    a: np.ndarray
    """Horizontal accelerations (m/s^2), (n, 2)."""

    def xy(self, t: np.ndarray) -> np.ndarray:
        """Horizontal positions (m), (n, 2), of each ball at its own time ``t`` (s), (n,)."""
        t = np.asarray(t, dtype=float)[:, None]
        return self.p0[:, :2] + self.v0 * t + 0.5 * self.a * t * t

    def speed(self, t: np.ndarray) -> np.ndarray:
        """Horizontal speeds (m/s), (n,), at times ``t`` (s), (n,)."""
        return np.hypot(*(self.v0 + self.a * np.asarray(t, dtype=float)[:, None]).T)

    def reach(self, x: float | np.ndarray) -> np.ndarray:
        """First time each centre reaches ``x`` from behind it, moving forward (s), (n,); inf
        where it never does."""
        c = self.p0[:, 0] - x
        v, a = self.v0[:, 0], self.a[:, 0]
        disc = v * v - 2.0 * a * c
        root = np.sqrt(np.maximum(disc, 0.0))
        # -2c / (v + root) is the smaller positive root of a t^2 / 2 + v t + c written so that
        # it stays exact as a goes to zero.
        with np.errstate(divide="ignore", invalid="ignore"):
            t = -2.0 * c / (v + root)
        ok = (c < 0) & (disc >= 0) & (v + root > 0)
        return np.where(ok, t, np.inf)

    def min_speed(self, until: np.ndarray) -> np.ndarray:
        """Slowest horizontal speed of each over [0, until] (m/s), (n,)."""
        aa = (self.a * self.a).sum(axis=1)
        with np.errstate(divide="ignore", invalid="ignore"):
            t_star = np.where(aa > 0, -(self.v0 * self.a).sum(axis=1) / aa, 0.0)
        t_star = np.clip(t_star, 0.0, until)
        zero = np.zeros(len(until))
        return np.minimum.reduce([self.speed(zero), self.speed(until), self.speed(t_star)])

    def y_range(self, t0: np.ndarray, t1: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Lowest and highest y of each centre over [t0, t1] (m), each (n,)."""
        vy, ay = self.v0[:, 1], self.a[:, 1]
        with np.errstate(divide="ignore", invalid="ignore"):
            t_star = np.where(ay != 0, -vy / ay, t0)
        t_star = np.clip(t_star, t0, t1)
        ys = np.stack([self.xy(t)[:, 1] for t in (t0, t1, t_star)])
        return ys.min(axis=0), ys.max(axis=0)

    def clear(self, until: np.ndarray, margin: np.ndarray | float) -> np.ndarray:
        """Which balls, over [0, until], keep moving toward the goal, off the posts and inside
        the floor's edges. Their x then only grows, so the floor's far end (x = 4 m, beyond
        the goal) needs no check."""
        vx = self.v0[:, 0]
        forward = (vx > 0) & (vx + self.a[:, 0] * until > 0)
        gap = BALL_RADIUS + margin + CLEARANCE
        lo, hi = self.y_range(np.zeros(len(until)), until)
        on_floor = (lo > -FLOOR_HALF[1] + gap) & (hi < FLOOR_HALF[1] - gap)
        # Over the stretch where it could touch a post, its y must stay outside both bands.
        enter = np.minimum(self.reach(POST_X[0] - gap), until)
        leave = np.minimum(self.reach(POST_X[1] + gap), until)
        enter[self.p0[:, 0] >= POST_X[0] - gap] = 0.0
        leave[self.p0[:, 0] >= POST_X[1] + gap] = 0.0
        near = enter < until
        lo, hi = self.y_range(enter, leave)
        off_posts = np.ones(len(until), dtype=bool)
        for b0, b1 in POST_BANDS:
            off_posts &= (hi < b0 - gap) | (lo > b1 + gap)
        return forward & on_floor & (off_posts | ~near)
