"""Robot Batter runtime: the Event C game world and the robot that plays it."""

import os

# Offscreen rendering needs its GL backend chosen before mujoco is first imported; EGL runs on
# a CPU-only machine with Mesa. A user's own MUJOCO_GL (e.g. osmesa) wins.
os.environ.setdefault("MUJOCO_GL", "egl")

__version__ = "0.1.0"
