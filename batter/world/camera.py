"""The blob-detector camera of the original game, and an omniscient sensor for debugging.

The camera sits at (-1.5, -0.5, 0.25) looking along +x: image x to the right is world -y,
image y down is world -z; 320 x 240 px, 90 degree horizontal field of view (focal 160 px).

Each object gets one blob: its bounding box (in camera axes) centred on the projection of
the object's *origin*, at the origin's depth. Each of the four edges gets uniform(-0.5, 0.5)
px of noise and is truncated to an integer; boxes are clipped to the image and dropped when
empty. The blob centre is the midpoint of the integer edges, so for a goalie, whose origin
is its -y corner, the centre is that corner's projection, not the box centre.

Occlusion: the original ignored it and so do we. Its robot, and ours, were designed against
that sensor; an occluding camera would be a different game.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np

CAMERA_POS = np.array([-1.5, -0.5, 0.25])
"""Camera focal point in the world (m)."""
WIDTH, HEIGHT = 320, 240
"""Image size (px)."""
FOV_DEG = 90.0
"""Horizontal field of view (deg)."""
FOCAL = math.tan(math.radians(FOV_DEG / 2)) * WIDTH / 2
"""Focal length (px): 160."""
DEPTH_RANGE = (0.01, 5.0)
"""Depths (m) at which objects are seen."""
PIXEL_ERROR = 0.5
"""Half-width of each edge's uniform noise (px)."""

BALL_COLOUR = (1.0, 0.0, 0.0)
GOALIE_COLOURS = ((1.0, 0.5, 0.0), (1.0, 1.0, 0.0), (0.5, 1.0, 0.0))


@dataclass(frozen=True)
class CameraNoise:
    """What the camera adds to each blob edge beyond the original uniform +-0.5 px."""

    bias_px: tuple[float, float] = (0.0, 0.0)
    """Constant offset of image x and y (px)."""
    tail_px: float = 0.0
    """Scale of the Student-t noise on each edge (px); 0 for none."""
    tail_df: float = 2.0
    """Degrees of freedom of that noise: 2 has a finite mean and an infinite variance."""

    @property
    def active(self) -> bool:
        return self.bias_px != (0.0, 0.0) or self.tail_px > 0


class Blob(NamedTuple):
    """One detected object, in pixels."""

    colour: tuple[float, float, float]
    x: float
    """Centre column (px)."""
    y: float
    """Centre row (px)."""
    w: int
    """Width (px)."""
    h: int
    """Height (px)."""


class Omniscient(NamedTuple):
    """True state of the ball and goalies (debugging sensor)."""

    ball_pos: np.ndarray
    """Ball centre (m)."""
    ball_vel: np.ndarray
    """Ball linear velocity (m/s)."""
    goalie_corner_y: np.ndarray
    """Goalie origin-corner y (m), 3 values."""


def to_camera(p: np.ndarray) -> np.ndarray:
    """World point -> camera axes (x right, y down, z forward), in metres."""
    d = p - CAMERA_POS
    return np.array([-d[1], -d[2], d[0]])


def detect(
    origins: np.ndarray,
    extents: np.ndarray,
    colours: tuple[tuple[float, float, float], ...],
    rng: np.random.Generator,
    extra: CameraNoise | None = None,
    extra_rng: np.random.Generator | None = None,
) -> tuple[Blob, ...]:
    """Blobs of objects with world ``origins`` (n x 3) and camera-axis ``extents`` (n x 2).

    ``extents`` are the objects' bounding-box sizes along camera x and y (m). Noise comes
    from ``rng``, four draws per object in view, in object order. ``extra`` adds a challenge's
    bias and heavy tails on top, the tails drawn from ``extra_rng`` (four per object in view).
    """
    cam = origins - CAMERA_POS
    x, y, z = -cam[:, 1], -cam[:, 2], cam[:, 0]
    seen = np.flatnonzero((z >= DEPTH_RANGE[0]) & (z <= DEPTH_RANGE[1]))
    if seen.size == 0:
        return ()
    scale = FOCAL / z[seen]
    xim = scale * x[seen] + WIDTH / 2
    yim = scale * y[seen] + HEIGHT / 2
    hw = scale * extents[seen, 0] * 0.5
    hh = scale * extents[seen, 1] * 0.5
    noise = rng.uniform(-PIXEL_ERROR, PIXEL_ERROR, size=(seen.size, 4))
    if extra is not None and extra.active:
        bx, by = extra.bias_px
        noise = noise + np.array([bx, by, bx, by])
        if extra.tail_px > 0:
            if extra_rng is None:
                raise ValueError("heavy-tailed camera noise needs its own generator")
            noise = noise + extra.tail_px * extra_rng.standard_t(extra.tail_df, size=noise.shape)
    # int() truncates toward zero, as the original's int() does.
    xmin = np.maximum(np.trunc(xim - hw + noise[:, 0]), 0)
    ymin = np.maximum(np.trunc(yim - hh + noise[:, 1]), 0)
    xmax = np.minimum(np.trunc(xim + hw + noise[:, 2]), WIDTH - 1)
    ymax = np.minimum(np.trunc(yim + hh + noise[:, 3]), HEIGHT - 1)
    blobs = []
    for j, i in enumerate(seen):
        if ymax[j] <= ymin[j] or xmax[j] <= xmin[j]:
            continue
        blobs.append(
            Blob(
                colours[i],
                0.5 * float(xmin[j] + xmax[j]),
                0.5 * float(ymin[j] + ymax[j]),
                int(xmax[j] - xmin[j]),
                int(ymax[j] - ymin[j]),
            )
        )
    return tuple(blobs)


def goalie_y_from_blob(x_c: float, x_g: float) -> float:
    """The report's eq. (3): a goalie's origin y (m) from its blob centre column x_c (px)."""
    return -0.5 + ((x_g + 1.5) / FOCAL) * (FOCAL - x_c)
