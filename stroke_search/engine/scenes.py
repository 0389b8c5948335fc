"""The models a rollout runs in: the arm's scene without goalies, and the ball alone.

The arm's part of a rollout needs the arm, the ball, the floor and the goal; goalies are moved
off the field (the search scores strokes, not games). Once the ball is out of the arm's reach
(``REACH`` from ``SHOULDER``), a model of the ball, the floor and the goal carries it on.
"""

from __future__ import annotations

import copy

import mujoco
import mujoco.rollout
import numpy as np

from batter.world import terrain as ground
from batter.world import tx90l
from batter.world.contacts import ContactParams
from batter.world.interface import Setpoint
from batter.world.model import (
    SCENE_XML,
    SceneIndex,
    compile_spec,
    scene_spec,
    servo_ctrl,
)

SHOULDER = tx90l.BASE_POSITION + tx90l.LINK_TRANSLATIONS[0] + np.array([0, 0, 0.23])
"""On joint 1's axis at joint 2's height (m): the centre of the arm's reach."""
REACH = 1.6
"""No point of the arm or paddle is farther than this from SHOULDER (m). The paddle's far
corners reach 1.50 m at most (tests sample the joint space); the rest covers the links' radii."""
ARM_SENSORS = ("ball_robot", "robot_floor")
"""The contact sensors the arm's part of a rollout keeps, in sensordata order, one value each."""
ARM_GEOMS = ("link1", "link2", "link3", "link4", "link5", "bat")
"""The arm's geoms: after the contact sensors, sensordata holds each one's centre (m), in this
order, so that a rollout knows how far its arm reaches (``arm_reach``)."""


def setpoints_to_ctrl(setpoints: list[Setpoint], n_substeps: int, index: SceneIndex) -> np.ndarray:
    """Actuator controls per physics step, (len * n_substeps, nu), held over each control step."""
    q = np.array([s.q for s in setpoints])
    qd = np.array([s.qd for s in setpoints])
    ctrl = servo_ctrl(index, q, qd)
    return np.repeat(ctrl, n_substeps, axis=0)


def arm_model(contacts: ContactParams, physics_dt: float, bumps: bool = False) -> mujoco.MjModel:
    """The scene for the arm's part of a rollout: arm, ball and floor only.

    While the ball is within the arm's reach (1.6 m of the shoulder, so x < 0.7 m) neither goal
    nor goalies can touch it, so they, their pairs and their sensors go, and the floor block is
    its top face. What remains steps as the whole scene does, to rounding (a test), about a
    third faster. Its sensors are the
    contact sensors ``ARM_SENSORS`` and the centres of ``ARM_GEOMS``.
    """
    spec = scene_spec()
    keep_pairs = {"ball_floor", "ball_bat", *(f"ball_link{i}" for i in range(1, 6))}
    for p in list(spec.pairs):
        if p.name not in keep_pairs:
            spec.delete(p)
    for s in list(spec.sensors):
        if s.name not in ARM_SENSORS:
            spec.delete(s)
    for i in (1, 2, 3):
        spec.delete(spec.body(f"goalie{i}"))
    for g in ("post_left", "post_right", "crossbar"):
        spec.delete(spec.geom(g))
    # The floor block's top as a plane: a fifth less work a step than box-box and capsule-box
    # collisions, and the same contacts within its edges (to 1e-9 m over a stroke, a test).
    # A ball whose centre passes an edge counts as fallen off (``ball_referee``).
    floor = spec.geom("floor")
    floor.type = mujoco.mjtGeom.mjGEOM_PLANE
    floor.pos = (0.0, 0.0, 0.0)
    for g in ARM_GEOMS:
        spec.add_sensor(
            name=f"at_{g}",
            type=mujoco.mjtSensor.mjSENS_FRAMEPOS,
            objtype=mujoco.mjtObj.mjOBJ_GEOM,
            objname=g,
        )
    if bumps:
        ground.add_bumps(spec)
    return compile_spec(spec, contacts, physics_dt)


def ball_only_model(
    contacts: ContactParams, physics_dt: float, bumps: bool = False
) -> mujoco.MjModel:
    """The scene for the rest of a rollout: the ball, the floor and the goal."""
    spec = mujoco.MjSpec.from_file(str(SCENE_XML))
    for a in list(spec.actuators):
        spec.delete(a)
    for s in list(spec.sensors):
        spec.delete(s)
    keep = {"floor", "post_left", "post_right", "crossbar"}
    for p in list(spec.pairs):
        if p.geomname2 not in keep:
            spec.delete(p)
    spec.delete(spec.body("link0"))
    for i in (1, 2, 3):
        spec.delete(spec.body(f"goalie{i}"))
    if bumps:
        ground.add_bumps(spec)
    return compile_spec(spec, contacts, physics_dt)


def copy_model(model: mujoco.MjModel) -> mujoco.MjModel:
    """An independent copy of a compiled model (MjModel's copy duplicates its arrays)."""
    return copy.copy(model)
