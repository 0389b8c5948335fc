"""One game of Event C: the world, goalies, sensor and referee around a controller.

Timing: the controller is called every ``CONTROL_DT`` = 0.02 s; the world then advances that
long in ``n_substeps`` physics steps. Goalies move at every physics step, and contacts (robot,
goalies, goal, floor) are read at every physics step from the scene's contact sensors; joint
limits, speeds and torques are sampled at the control rate, as the game's referee did.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass

import mujoco
import numpy as np

from batter.world import terrain as ground
from batter.world import tx90l
from batter.world.camera import BALL_COLOUR, GOALIE_COLOURS, Omniscient, detect
from batter.world.challenges import Challenge
from batter.world.contacts import ContactParams
from batter.world.goalies import GoalieMotion
from batter.world.interface import Controller, Observation
from batter.world.levels import Level
from batter.world.model import (
    BALL_RADIUS,
    BALL_START,
    CONTROL_DT,
    GOALIE_SIZE,
    GOALIE_Z,
    PHYSICS_DT,
    SceneIndex,
    compile_spec,
    n_substeps,
    scene_spec,
    servo_ctrl,
)
from batter.world.physics import scale_servo
from batter.world.referee import BallResult, Penalties, Referee

# Camera-axis extents of the objects' bounding boxes: (image x = world y, image y = world z).
_BALL_EXTENT = (2 * BALL_RADIUS, 2 * BALL_RADIUS)
_GOALIE_EXTENT = (GOALIE_SIZE[1], GOALIE_SIZE[2])
_EXTENTS = np.array([_BALL_EXTENT, _GOALIE_EXTENT, _GOALIE_EXTENT, _GOALIE_EXTENT])
_COLOURS = (BALL_COLOUR, *GOALIE_COLOURS)
_PARKED = np.array([0.0, -10.0, -10.0])  # where the ball waits once all ten are used
# Rows of sensordata: the contact flags of scene.xml's <sensor> block, in order.
_S_BALL_ROBOT = 0
_S_BALL_GOALIE = slice(1, 4)
_S_BALL_GOAL = slice(4, 7)
_S_ROBOT_ENV = slice(7, 11)


@dataclass(frozen=True)
class StepRecord:
    """The true state after one control step, for traces and reports."""

    t: float
    """Game time at the end of the step (s)."""
    ball: np.ndarray
    """True ball centre (m)."""
    goalie_centre_y: np.ndarray
    """True goalie box-centre y (m), 3 values."""
    q: np.ndarray
    """Joint angles (rad)."""
    state: str
    """The controller's state."""
    score: float
    """Score so far (points)."""


@dataclass(frozen=True)
class GameResult:
    """The end of a game."""

    level: Level
    seed: int
    score: float
    """Final score (points), goals x 10 minus penalties; 0 if forfeited."""
    goals: int
    balls: tuple[BallResult, ...]
    penalties: Penalties
    forfeited: bool
    sim_time: float
    """Simulated time (s)."""
    wall_time: float
    """Wall-clock time of the whole game (s)."""
    compute_times: np.ndarray
    """CPU time of this process during each controller call (s): what the compute rule counts."""


class Game:
    """A whole game at one level, seeded. The same level, seed and controller replay bit for bit,
    on any machine and under any load, as long as the compute rule charges nothing: that rule
    alone reads the clock (see ``step``)."""

    def __init__(
        self,
        level: Level,
        controller: Controller,
        seed: int = 0,
        omniscient: bool = False,
        contacts: ContactParams | None = None,
        physics_dt: float = PHYSICS_DT,
        challenge: Challenge | None = None,
        servo_gain: float = 1.0,
    ) -> None:
        """``contacts`` and ``servo_gain`` (a factor on every servo gain) are the world's
        physics; a calibrated world's come from its physics file (``batter.world.physics``)."""
        self.level = level
        self.controller = controller
        self.seed = seed
        self.omniscient = omniscient
        self.challenge = challenge or Challenge()
        self.draw = self.challenge.draw(seed)
        spec = scene_spec()
        if self.draw.terrain.bumps:
            ground.add_bumps(spec)
        self.model = compile_spec(spec, contacts, physics_dt)
        if servo_gain != 1.0:
            scale_servo(self.model, servo_gain)
        ground.write(self.model, self.draw.terrain)
        self._tilted = self.draw.terrain.tilt_deg > 0
        self._offpad_gravity = self.draw.terrain.gravity
        self._level_gravity = self.model.opt.gravity.copy()
        self._on_pad = True  # gravity is level until the ball leaves its pad
        self.data = mujoco.MjData(self.model)
        self.index = SceneIndex(self.model)
        self.n_substeps = n_substeps(physics_dt)
        self.rng = np.random.default_rng(seed)
        self.goalies = GoalieMotion(level, self.rng)
        self.referee = Referee(level)
        self.t = 0.0
        self._ball_adr = self.index.ball_qpos
        self._ball_vadr = self.index.ball_qvel
        self._mocap = list(self.index.goalie_mocap)
        if self._mocap != [0, 1, 2]:
            raise RuntimeError(
                "scene.xml must declare goalie1..3 as its only mocap bodies, in order"
            )
        self._compute: list[float] = []
        self._origins = np.zeros((4, 3))
        self._origins[1:, 0] = self.goalies.x
        self._origins[1:, 2] = GOALIE_Z
        self._reset_robot(tx90l.HOME)
        self._spawn_ball()
        self._place_goalies(0.0)
        mujoco.mj_forward(self.model, self.data)

    # --- state -----------------------------------------------------------------------------

    def _reset_robot(self, q: np.ndarray) -> None:
        self.data.qpos[: tx90l.N_JOINTS] = q
        self.data.qvel[: tx90l.N_JOINTS] = 0.0
        self.data.ctrl[: tx90l.N_JOINTS] = q
        # (The true pose; the servo that starts from the sensed one drives it there too.)

    def _spawn_ball(self, where: np.ndarray = BALL_START) -> None:
        a, v = self._ball_adr, self._ball_vadr
        self.data.qpos[a : a + 3] = where
        self.data.qpos[a + 3 : a + 7] = (1.0, 0.0, 0.0, 0.0)
        self.data.qvel[v : v + 6] = 0.0

    def _place_goalies(self, t: float) -> None:
        y = self.goalies.corner_y(t)
        for i, mid in enumerate(self._mocap):
            self.data.mocap_pos[mid] = (self.goalies.x[i], y[i], GOALIE_Z)
        # Physics steps change only y; the chase offset is updated once per control step.

    @property
    def ball_pos(self) -> np.ndarray:
        return self.data.qpos[self._ball_adr : self._ball_adr + 3].copy()

    @property
    def ball_vel(self) -> np.ndarray:
        return self.data.qvel[self._ball_vadr : self._ball_vadr + 3].copy()

    def observe(self) -> Observation:
        """The controller's view now: joints, blobs (noisy, from the game's generator).

        Each call draws camera noise, so only ``step`` calls it: an observer that looked
        through it would change every later frame of the game."""
        d = self.data
        ball = self.ball_pos
        corners = self.goalies.corner_y(self.t)
        origins = self._origins
        origins[0] = ball
        origins[1:, 1] = corners
        first = 0 if self.referee.ball_in_play else 1
        blobs = detect(
            origins[first:],
            _EXTENTS[first:],
            _COLOURS[first:],
            self.rng,
            self.draw.camera,
            self.draw.camera_rng,
        )
        omni = Omniscient(ball, self.ball_vel, corners) if self.omniscient else None
        n = tx90l.N_JOINTS
        q = d.qpos[:n] + self.draw.encoder_offsets  # what the encoders report
        return Observation(self.t, q, d.qvel[:n].copy(), blobs, omni)

    # --- the loop --------------------------------------------------------------------------

    def step(self) -> StepRecord:
        """One control step: observe, ask the controller, advance the world 0.02 s."""
        m, d, ref = self.model, self.data, self.referee
        obs = self.observe()
        # The compute rule is the game's: a controller that thinks too long loses points, on
        # whatever machine plays. Thinking is the CPU time it spends (this process's, so a
        # controller's own threads count), not the wall clock: on a shared machine the wall
        # clock also counts the time the process waits for a core, and a robot that scored 100
        # alone lost a point in a batch of games run beside other work. It is the one thing
        # here that may make a replay differ. Nothing the world or the robot decides may read
        # a clock (the robot bounds its fits by counted evaluations).
        t0 = time.process_time()
        setpoint = self.controller.step(obs)
        spent = time.process_time() - t0
        self._compute.append(spent)
        ref.compute_time(self.t, spent)
        # The servo drives the sensed joint to the setpoint, so the true one ends offset.
        d.ctrl[: tx90l.N_JOINTS] = (
            servo_ctrl(self.index, setpoint.q, setpoint.qd) - self.draw.encoder_offsets
        )

        h = m.opt.timestep
        n = tx90l.N_JOINTS
        ns = self.n_substeps
        goalie_y = self.goalies.corner_y_at(self.t + h * np.arange(1, ns + 1))
        env_steps = 0
        t_touch: float | None = None
        goalie_touch = 0
        goal_touch = False
        mocap_y = d.mocap_pos[:, 1]  # a view; goalie i is mocap body i - 1 (checked at load)
        a = self._ball_adr
        for k in range(ns):
            mocap_y[:] = goalie_y[k]
            if self._tilted:
                pad = ground.on_pad_at(float(d.qpos[a]), float(d.qpos[a + 1]))
                if pad != self._on_pad:
                    m.opt.gravity[:] = self._level_gravity if pad else self._offpad_gravity
                    self._on_pad = pad
            mujoco.mj_step(m, d)
            sd = d.sensordata
            if sd.any():  # rare: only while something touches the ball, or the robot errs
                if sd[_S_BALL_ROBOT] > 0:
                    t_touch = self.t + (k + 1) * h
                hits = np.flatnonzero(sd[_S_BALL_GOALIE])
                if hits.size and not goalie_touch:
                    goalie_touch = int(hits[0]) + 1
                goal_touch = goal_touch or bool(sd[_S_BALL_GOAL].any())
                env_steps += bool(sd[_S_ROBOT_ENV].any())
        self.t = round(self.t + ns * h, 9)
        # The ball's place is judged once per control step: the scoring box is 0.5 m deep and
        # the 3 s rule counts from the touch's own physics step, so nothing is missed.
        if ref.ball_in_play:
            x, y, z = d.qpos[self._ball_adr : self._ball_adr + 3]
            if ref.ball_step(self.t, x, y, z, t_touch, goalie_touch, goal_touch):
                self._spawn_ball(BALL_START if ref.ball_in_play else _PARKED)
        if not ref.ball_in_play:
            self._spawn_ball(_PARKED)
        self.goalies.update_chase(self.t, CONTROL_DT, self.ball_pos, self.ball_vel)
        q, qd = d.qpos[:n], d.qvel[:n]
        over_limit, over_speed = ref.joint_violations(q[None], qd[None])
        ref.control_step(
            CONTROL_DT,
            d.qfrc_actuator[:n],
            env_steps * h,
            over_limit * CONTROL_DT,
            over_speed * CONTROL_DT,
        )
        return StepRecord(
            self.t,
            self.ball_pos,
            self.goalies.centre_y(self.t),
            d.qpos[:n].copy(),
            self.controller.state,
            ref.score,
        )

    def run(self, on_step: Callable[[StepRecord], None] | None = None) -> GameResult:
        """Play to the level's time limit (or a forfeit)."""
        start = time.perf_counter()
        n_steps = round(self.level.time_limit / CONTROL_DT)
        for _ in range(n_steps):
            record = self.step()
            if on_step is not None:
                on_step(record)
            if self.referee.forfeited:
                break
        self.referee.finish(self.t)
        ref = self.referee
        return GameResult(
            level=self.level,
            seed=self.seed,
            score=ref.score,
            goals=ref.goals,
            balls=tuple(ref.results),
            penalties=ref.penalties,
            forfeited=ref.forfeited,
            sim_time=self.t,
            wall_time=time.perf_counter() - start,
            compute_times=np.array(self._compute),
        )
