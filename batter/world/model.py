"""Compile the Event C scene into a MuJoCo model, with its contacts and servo set from data."""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property
from pathlib import Path

import mujoco
import numpy as np

from batter.base.errors import BatterError
from batter.world import tx90l
from batter.world.contacts import BALL_MARGIN, ContactParams, apply_contacts

WORLD_DIR = Path(__file__).resolve().parent
SCENE_XML = WORLD_DIR / "scene.xml"
ARM_XML = WORLD_DIR / "arm.xml"

CONTROL_DT = 0.02
"""Control period of the game (s): the controller is called once, then the world advances."""
PHYSICS_DT = 0.002
"""Default physics timestep (s)."""

BALL_START = np.array([-1.0, -0.5, 0.15])
"""Where a ball (re)spawns, at rest (m)."""
BALL_RADIUS = 0.075
"""Ball radius (m)."""
GOALIE_X = (2.0, 2.5, 3.0)
"""x of each goalie's front face, i.e. its goalie line (m)."""
GOALIE_START_Y = (-0.5, -0.25, 0.5)
"""y of each goalie box's origin corner (its -y edge) at rest (m)."""
GOALIE_Z = 0.03
"""z of the goalies' bottom face (m)."""
GOALIE_SIZE = (0.05, 0.5, 0.4)
"""Goalie box size x, y, z (m)."""
GOAL_LINE_X = 3.25
"""Front face of the goal posts (m)."""
LINES_X = (*GOALIE_X, GOAL_LINE_X)
"""The goalie lines and the goal line (m): where a stroke table records its ball's crossings."""
BALL_REST_Z = BALL_RADIUS + BALL_MARGIN
"""Height of a resting ball's centre (m): one radius plus the margin its contact keeps."""
SCORING_BOX = ((3.25, 3.75), (-1.0, 1.0), (0.0, 1.0))
"""Scoring box bounds in x, y, z (m)."""
FLOOR_HALF = (4.0, 2.0)
"""Floor block half extents in x and y (m)."""


def scene_spec() -> mujoco.MjSpec:
    """The scene as an editable spec, with the servo's gravity compensation set.

    Gravity compensation runs through the actuators, so it counts against the torque limits.
    It is set here, not in arm.xml, because Pinocchio's MJCF reader knows no gravcomp; and it
    must be set before compiling, or MuJoCo skips the gravcomp pass altogether.
    """
    spec = mujoco.MjSpec.from_file(str(SCENE_XML))
    for j in range(tx90l.N_JOINTS):
        spec.body(f"link{j + 1}").gravcomp = 1.0
        joint = spec.joint(f"j{j + 1}")
        joint.actgravcomp = True
        joint.actfrclimited = mujoco.mjtLimited.mjLIMITED_TRUE
        joint.actfrcrange = [-tx90l.MAX_TORQUE[j], tx90l.MAX_TORQUE[j]]
    return spec


def n_substeps(physics_dt: float) -> int:
    """Physics steps per control step."""
    return round(CONTROL_DT / physics_dt)


def compile_spec(
    spec: mujoco.MjSpec, contacts: ContactParams | None = None, physics_dt: float = PHYSICS_DT
) -> mujoco.MjModel:
    """Compile ``spec`` with ``contacts`` written into its ball pairs and the given timestep.

    ``physics_dt`` must divide the 0.02 s control period into a whole number of steps.
    """
    n = CONTROL_DT / physics_dt
    if physics_dt <= 0 or abs(n - round(n)) > 1e-9:
        raise BatterError(
            f"physics_dt {physics_dt} s must divide the {CONTROL_DT} s control period"
        )
    model = spec.compile()
    model.opt.timestep = physics_dt
    apply_contacts(model, contacts or ContactParams())
    return model


def load_model(
    contacts: ContactParams | None = None, physics_dt: float = PHYSICS_DT
) -> mujoco.MjModel:
    """The whole scene, compiled."""
    return compile_spec(scene_spec(), contacts, physics_dt)


@dataclass(frozen=True)
class SceneIndex:
    """Addresses of the named things in a compiled scene."""

    model: mujoco.MjModel

    @cached_property
    def ball_qpos(self) -> int:
        return int(self.model.jnt_qposadr[self.model.joint("ball").id])

    @cached_property
    def ball_qvel(self) -> int:
        return int(self.model.jnt_dofadr[self.model.joint("ball").id])

    @cached_property
    def ball_body(self) -> int:
        return int(self.model.body("ball").id)

    @cached_property
    def goalie_mocap(self) -> tuple[int, int, int]:
        m = self.model
        ids = [int(m.body_mocapid[m.body(f"goalie{i}").id]) for i in (1, 2, 3)]
        return (ids[0], ids[1], ids[2])

    @cached_property
    def kp(self) -> np.ndarray:
        return self.model.actuator_gainprm[: tx90l.N_JOINTS, 0].copy()

    @cached_property
    def kv(self) -> np.ndarray:
        return -self.model.actuator_biasprm[: tx90l.N_JOINTS, 2].copy()

    @cached_property
    def geom_role(self) -> np.ndarray:
        """Per geom: 0 other, 1 robot, 2 floor, 3 goal frame, 4 ball, 5-7 goalie 1-3."""
        m = self.model
        role = np.zeros(m.ngeom, dtype=np.int8)
        arm_bodies = {m.body(f"link{i}").id for i in range(1, 7)}
        for g in range(m.ngeom):
            name = mujoco.mj_id2name(m, mujoco.mjtObj.mjOBJ_GEOM, g) or ""
            if m.geom_bodyid[g] in arm_bodies:
                role[g] = 1
            elif name == "floor" or name.startswith("bump"):
                role[g] = 2
            elif name.startswith("post") or name == "crossbar":
                role[g] = 3
            elif name == "ball":
                role[g] = 4
            elif name.startswith("goalie"):
                role[g] = 4 + int(name[-1])
        return role


def servo_ctrl(index: SceneIndex, q_des: np.ndarray, qd_des: np.ndarray) -> np.ndarray:
    """Actuator controls realising kp (q_des - q) + kv (qd_des - qd) with position actuators."""
    return q_des + index.kv / index.kp * qd_des
