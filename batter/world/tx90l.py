"""The TX90L's figures from the original game's table (joints 1..6, SI units)."""

from __future__ import annotations

import math

import numpy as np

N_JOINTS = 6

# Each link's frame relative to its parent: rotation R (rows) and translation t (m).
LINK_ROTATIONS = np.array(
    [
        [[0, 1, 0], [-1, 0, 0], [0, 0, 1]],
        [[0, 0, -1], [1, 0, 0], [0, -1, 0]],
        [[1, 0, 0], [0, -1, 0], [0, 0, -1]],
        [[1, 0, 0], [0, 0, 1], [0, -1, 0]],
        [[1, 0, 0], [0, 0, -1], [0, 1, 0]],
        [[1, 0, 0], [0, 0, 1], [0, -1, 0]],
    ],
    dtype=float,
)
LINK_TRANSLATIONS = np.array(
    [
        [-0.0248, 0, 0.242],
        [-0.16, 0.05, 0.23],
        [-0.0001, -0.5, 0],
        [-0.0002, 0.156, 0.11],
        [0.0008, 0.0305, 0.3952],
        [0, 0.145, 0.0305],
    ]
)
BASE_POSITION = np.array([-1.0, 0.5, 0.0])
"""World position of the fixed base link 0 (m)."""

JOINT_LOWER = np.radians([-179, -147.5, -145, -179, -140, -179])
"""Lower joint limits (rad)."""
JOINT_UPPER = np.radians([179, 130, 145, 179, 115, 179])
"""Upper joint limits (rad)."""
MAX_SPEED = np.radians([200, 200, 215, 270, 235, 380])
"""Joint speed limits (rad/s)."""
MAX_TORQUE = np.array([800, 600, 400, 100, 50, 10], dtype=float)
"""Joint torque limits (N m)."""
MAX_ACCEL = math.radians(400)
"""Joint acceleration limit (rad/s^2), the same for every joint."""
KP = np.array([40000, 50000, 20000, 10000, 2000, 200], dtype=float)
"""Servo proportional gains (N m / rad)."""
KD = np.array([1000, 2000, 700, 400, 50, 10], dtype=float)
"""Servo derivative gains (N m s / rad)."""
VISCOUS_FRICTION = np.array([100, 100, 70, 40, 5, 2], dtype=float)
"""Joint viscous friction (N m s / rad), the MJCF's joint damping."""
DRY_FRICTION = np.array([5, 5, 3, 1, 0.1, 0.05])
"""Joint dry friction (N m), the MJCF's frictionloss."""

HOME = np.array([1.0, -0.98, 1.32, math.pi / 2, 0.0, 0.0])
"""The report's rest pose (postrecovery), which is also the centre prestroke (rad)."""
PRE_RECOVERY = np.array([2.0, -0.98, 0.8, math.pi / 2, 0.0, 0.0])
"""The report's prerecovery pose (rad)."""
READY = np.array([1.0, -1.1, 1.0, 2.8, -0.8, -1.6])
"""Rest pose of the searched strokes (rad): the paddle 0.59 m from the resting ball and 4 cm
above the floor at its lowest, with the wrist already turned (joint 4 at 2.8 rad) the way the
searched prestroke poses hold it. From HOME, joint 4's 1.2 rad turn alone takes half a second
(its viscous friction caps it at 2.5 rad/s); from here every prestroke pose is a short move."""


def forward_kinematics(q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Link 6 pose in the world, straight from the table: (position (m), rotation matrix).

    Independent of any MJCF, so tests can check the model against it.
    """
    rot = np.eye(3)
    pos = BASE_POSITION.copy()
    for i in range(N_JOINTS):
        pos = pos + rot @ LINK_TRANSLATIONS[i]
        c, s = math.cos(q[i]), math.sin(q[i])
        rz = np.array([[c, -s, 0], [s, c, 0], [0, 0, 1]])
        rot = rot @ LINK_ROTATIONS[i] @ rz
    return pos, rot
