"""Offscreen pictures of the world with MuJoCo's renderer (EGL or OSMesa, no GPU needed).

Shadows and reflections are off in the scene, and the geometry is boxes, capsules and one
sphere, so a frame costs milliseconds on a CPU.

Cameras: the scene's own (``overview``, ``top``, ``blob_camera``, the robot's camera) and views
defined here (``closeup``: the ball's start and the paddle at contact, from in front).
"""

from __future__ import annotations

import copy
import os
import re
import shutil
import subprocess
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from batter.base.atomic import VIDEO_WRITERS, replacing
from batter.base.errors import BatterError, choose

os.environ.setdefault("MUJOCO_GL", "egl")

import mujoco

FRAME_SIZE = (240, 320)
"""Rendered frame height and width (px)."""
MAX_SIDE = 1920
"""Largest frame width or height (px)."""
MIN_SIDE = 32
"""Smallest frame width or height (px)."""
SCENE_CAMERAS = ("overview", "top", "blob_camera")
"""The cameras scene.xml declares (a test checks)."""


@dataclass(frozen=True)
class View:
    """A free camera: where it looks, from how far, and from which side (MuJoCo's angles)."""

    lookat: tuple[float, float, float]
    """The point looked at (m)."""
    distance: float
    """From this far (m)."""
    azimuth: float
    """Direction of view in the floor plane (deg from +x)."""
    elevation: float
    """Up or down (deg; negative looks down)."""


VIEWS = {"closeup": View((-0.95, -0.2, 0.3), 1.8, 160.0, -20.0)}
"""Views defined here: ``closeup`` looks at the ball's start and the paddle from in front of
the ball, so the contact fills the frame."""
CAMERAS = (*SCENE_CAMERAS, *VIEWS)


def check_camera(name: str) -> str:
    """``name`` if it is a camera frames can be rendered from, else a one-line error."""
    return choose("camera", name, CAMERAS)


def parse_size(text: str) -> tuple[int, int]:
    """``WxH`` (px) as (height, width), each MIN_SIDE..MAX_SIDE."""
    m = re.fullmatch(r"\s*(\d{1,9})\s*[xX]\s*(\d{1,9})\s*", text)
    if not m:
        raise BatterError(f"frame size {text!r} must be WIDTHxHEIGHT in pixels, e.g. 640x480")
    w, h = int(m.group(1)), int(m.group(2))
    if not (MIN_SIDE <= w <= MAX_SIDE and MIN_SIDE <= h <= MAX_SIDE):
        raise BatterError(
            f"frame size {text!r}: width and height must be within {MIN_SIDE}..{MAX_SIDE} px"
        )
    return h, w


class FrameRenderer:
    """Renders states of one model from a named camera or view.

    It renders with its own copy of the model (whose offscreen buffer it may enlarge) and its
    own MjData, so rendering never writes into what a game steps."""

    def __init__(
        self, model: mujoco.MjModel, camera: str = "overview", size: tuple[int, int] = FRAME_SIZE
    ):
        check_camera(camera)
        self.model = copy.copy(model)
        self.camera = camera
        self.size = size
        g = self.model.vis.global_
        g.offheight, g.offwidth = max(g.offheight, size[0]), max(g.offwidth, size[1])
        try:
            self._renderer = mujoco.Renderer(self.model, size[0], size[1])
        except Exception as e:  # no EGL/OSMesa on this machine
            raise BatterError(
                f"offscreen rendering is unavailable (MUJOCO_GL={os.environ.get('MUJOCO_GL')}): {e}"
            ) from None
        self._data = mujoco.MjData(self.model)
        self._camera: str | mujoco.MjvCamera = camera
        view = VIEWS.get(camera)
        if view is not None:
            cam = mujoco.MjvCamera()
            cam.type = mujoco.mjtCamera.mjCAMERA_FREE
            cam.lookat[:] = view.lookat
            cam.distance, cam.azimuth, cam.elevation = view.distance, view.azimuth, view.elevation
            self._camera = cam

    def render_data(self, data: mujoco.MjData) -> np.ndarray:
        """A frame of ``data``, which is only read: the scene is built from a private copy.

        ``mjv_updateScene`` takes a mutable mjData (it allocates scratch on the data's stack),
        and a game filmed mid-play must step exactly as one that is not; copying (about 5 us)
        makes that hold whatever the visualiser does, on any MuJoCo version."""
        mujoco.mj_copyData(self._data, self.model, data)
        return self._render(self._data)

    def render_qpos(self, qpos: np.ndarray, mocap_pos: np.ndarray | None = None) -> np.ndarray:
        d = self._data
        d.qpos[:] = qpos
        if mocap_pos is not None:
            d.mocap_pos[:] = mocap_pos
        mujoco.mj_forward(self.model, d)
        return self._render(d)

    def _render(self, d: mujoco.MjData) -> np.ndarray:
        self._renderer.update_scene(d, camera=self._camera)
        return self._renderer.render().copy()

    def close(self) -> None:
        self._renderer.close()


def caption(frame: np.ndarray, lines: list[str]) -> np.ndarray:
    """``frame`` with ``lines`` of text on a dark band across its top (a new array)."""
    from PIL import Image, ImageDraw, ImageFont

    w = frame.shape[1]
    size = max(10, min(18, w // 28))
    font = ImageFont.load_default(size=size)
    im = Image.fromarray(frame)
    draw = ImageDraw.Draw(im, "RGBA")
    band = (size + 4) * len(lines) + 4
    draw.rectangle((0, 0, w, band), fill=(0, 0, 0, 150))
    for k, line in enumerate(lines):
        draw.text((5, 3 + k * (size + 4)), line, fill=(255, 255, 255), font=font)
    return np.asarray(im).copy()


def write_animation(frames: list[np.ndarray], path: Path, fps: float) -> Path:
    """Write frames as a GIF (Pillow) or an MP4 (ffmpeg), whole or not at all (batter.base.atomic)."""
    from PIL import Image

    path = Path(path)
    suffix = path.suffix.lower()
    if suffix not in VIDEO_WRITERS:
        raise BatterError(f"video {path} must end in {' or '.join(VIDEO_WRITERS)}")
    if not frames:
        raise BatterError("no frames to write")
    ffmpeg = shutil.which("ffmpeg") or ""
    if suffix == ".mp4" and not ffmpeg:
        raise BatterError("an .mp4 video needs ffmpeg on the PATH; ask for a .gif instead")
    with replacing(path) as tmp:
        # Formats named, not guessed from the name: a link's target or a device has no suffix.
        if suffix == ".gif":
            images = [Image.fromarray(f) for f in frames]
            images[0].save(
                tmp,
                format="GIF",
                save_all=True,
                append_images=images[1:],
                duration=int(1000 / fps),
                loop=0,
            )
        else:
            h, w, _ = frames[0].shape
            proc = subprocess.run(
                [
                    ffmpeg,
                    "-y",
                    "-loglevel",
                    "error",
                    "-f",
                    "rawvideo",
                    "-pix_fmt",
                    "rgb24",
                    "-s",
                    f"{w}x{h}",
                    "-r",
                    str(fps),
                    "-i",
                    "-",
                    "-pix_fmt",
                    "yuv420p",
                    "-f",
                    "mp4",
                    str(tmp),
                ],
                input=b"".join(f.tobytes() for f in frames),
                check=False,
            )
            if proc.returncode != 0:
                raise BatterError(f"ffmpeg failed to write {path}")
    return path
