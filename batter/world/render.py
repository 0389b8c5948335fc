"""Offscreen pictures of the world with MuJoCo's renderer (EGL or OSMesa, no GPU needed).

Shadows and reflections are off in the scene, and the geometry is boxes, capsules and one
sphere, so a frame costs milliseconds on a CPU.
"""

from __future__ import annotations

import os
import shutil
import subprocess
from pathlib import Path

import numpy as np

from batter.base.atomic import VIDEO_WRITERS, replacing
from batter.base.errors import BatterError

os.environ.setdefault("MUJOCO_GL", "egl")

import mujoco

FRAME_SIZE = (240, 320)
"""Rendered frame height and width (px)."""


class FrameRenderer:
    """Renders states of one model from a named camera."""

    def __init__(
        self, model: mujoco.MjModel, camera: str = "overview", size: tuple[int, int] = FRAME_SIZE
    ):
        self.model = model
        self.camera = camera
        try:
            self._renderer = mujoco.Renderer(model, size[0], size[1])
        except Exception as e:  # no EGL/OSMesa on this machine
            raise BatterError(
                f"offscreen rendering is unavailable (MUJOCO_GL={os.environ.get('MUJOCO_GL')}): {e}"
            ) from None
        self._data = mujoco.MjData(model)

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
        self._renderer.update_scene(d, camera=self.camera)
        return self._renderer.render().copy()

    def close(self) -> None:
        self._renderer.close()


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
