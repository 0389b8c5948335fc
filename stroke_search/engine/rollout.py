"""Noisy batched rollouts of candidate strokes, in C, across all cores.

A rollout starts from one snapshot: the arm at rest in its home pose and the ball settled at
its start, simulated once. The stroke's setpoints come from the same motion queue and servo
formula that play uses; each rollout then gets its own perturbed model (noise presets).

Two phases keep it fast without changing the physics that matters:

1. The full scene (goalies moved off the field) runs until the ball is out of the arm's reach
   for good, or the ball falls, or the time is up.
2. From then on only the ball can move the ball, so a ball-only model with the same contact
   parameters and gravity carries it on until it passes the goal line, stops or falls off.
   As soon as it rolls on flat floor without rolling resistance, the rest of its path is
   known in closed form (``rolling``), and the referee writes it at once: on the default
   search that leaves about a tenth of the ball-only steps, with the same outcomes and
   crossings within a tenth of a millimetre (tests).

Both phases run in chunks through ``mujoco.rollout``, dropping the rollouts that have
finished. The batch's rows are dealt into one lane per core, each lane a Python thread with its
own MjData: MuJoCo releases the GIL while it simulates, so one lane's referee (numpy, between
chunks) runs while the other lanes simulate, and no core waits for it. A row's figures do not
depend on its lane (a test compares three lanes with one call across three threads, bit for
bit). A stop ends every lane at its next chunk before it goes on (a test).

Uneven ground (an engine built with ``ground=True``): every rollout's models carry its
terrain's bumps, and a ball off the level pad around its start feels the slope as rotated
gravity. In the first phase each rollout switches between a level and a tilted copy of its
model at chunk boundaries, so chunks are kept short there (``GROUND_CHUNK``).
"""

from __future__ import annotations

import os
import threading
from concurrent.futures import Future, ThreadPoolExecutor, wait

import mujoco
import mujoco.rollout
import numpy as np

from batter.base.errors import BatterError
from batter.world import terrain as ground
from batter.world import tx90l
from batter.world.contacts import ContactParams, apply_contacts
from batter.world.interface import Setpoint
from batter.world.model import (
    BALL_RADIUS,
    BALL_START,
    PHYSICS_DT,
    SceneIndex,
    n_substeps,
)
from stroke_search.engine import arm_reach, rolling
from stroke_search.engine.ball_referee import BallReferee
from stroke_search.engine.noise import NoisePreset, Perturbation, apply, draw
from stroke_search.engine.outcomes import RolloutResult
from stroke_search.engine.scenes import (
    ARM_SENSORS,
    REACH,
    SHOULDER,
    arm_model,
    ball_only_model,
    copy_model,
    setpoints_to_ctrl,
)

HORIZON = 4.0
"""Longest rollout from the start of its swing (s): a ball that has not reached the goal line
by then is too slow to beat chasing goalies, and counts as short."""
MODEL_CACHE = 2048
"""Most perturbed model sets an engine keeps (each a few hundred kB)."""
RULES = 3
"""Version of what a rollout measures, raised by any change that alters a rollout's figures (a
change that leaves them the same bit for bit keeps it). A study's trials compare only under one
version: a search refuses to resume a study begun under another (``study.check_rules``).
1: studies from before the version was recorded; 2: the time limit counts from each rollout's
swing, a rollout's first event ends it, and a rolling ball's path is written in closed form;
3: the ball also leaves the arm's part once it is ahead of all that is left of the program along
its own direction (``arm_reach.behind``)."""
GROUND_CHUNK = 10
"""Physics steps per chunk of the first phase on uneven ground: the slope then starts at most
20 ms after the ball leaves its pad (about 1 mm of drift at the goal per degree)."""


class RolloutEngine:
    """Evaluates strokes under noise. Build once, call ``run`` many times."""

    def __init__(
        self,
        contacts: ContactParams | None = None,
        physics_dt: float = PHYSICS_DT,
        threads: int | None = None,
        chunk_steps: int = 50,
        rest: np.ndarray = tx90l.READY,
        ground: bool = False,
        close_rolling: bool = True,
        program_reach: bool = True,
        lanes: bool = True,
        directional: bool = True,
    ) -> None:
        self.directional = directional
        """Whether the ball also leaves the arm's part once it is ahead of all that is left of
        the program, along its own direction (``arm_reach.behind``)."""
        self.lanes = lanes
        """Whether a batch's rows are dealt into one lane (Python thread) per core, rather than
        simulated by one call across all cores with the referee between calls (the same
        figures either way; the lanes keep the cores busy while the referee works)."""
        self.close_rolling = close_rolling
        """Whether a rolling ball's path is closed in closed form (``rolling``) rather than
        simulated to its end."""
        self.program_reach = program_reach
        """Whether the ball leaves the arm's part of a rollout once it is out of the reach of
        the rest of its program (``arm_reach``), not only out of the whole arm's."""
        self.rest = np.array(rest, dtype=float)
        """The arm's pose at the decision: every program must start here (rad)."""
        self.contacts = contacts or ContactParams()
        self.ground = ground
        """Whether rollouts may carry uneven ground (bump geoms, tilt switching)."""
        self.model = arm_model(self.contacts, physics_dt, ground)
        self.index = SceneIndex(self.model)
        self._arm_geoms = arm_reach.arm_geoms(self.model)
        self.ball_model = ball_only_model(self.contacts, physics_dt, ground)
        self.n_substeps = n_substeps(physics_dt)
        self.threads = threads or os.cpu_count() or 1
        self.chunk = min(chunk_steps, GROUND_CHUNK) if ground else chunk_steps
        self._datas = [mujoco.MjData(self.model) for _ in range(self.threads)]
        self._ball_datas = [mujoco.MjData(self.ball_model) for _ in range(self.threads)]
        self.snapshot, self.warmstart = self._settle()
        self.steps = 0
        """Physics steps simulated so far, all phases (for throughput figures)."""
        self.ball_steps = 0
        """Of those, steps of the ball-only model."""
        self._model_cache: dict[
            int, tuple[Perturbation, tuple[mujoco.MjModel, mujoco.MjModel], mujoco.MjModel]
        ] = {}
        """Perturbed models by perturbation (kept with it, so its id stays its own): a search
        rolls every batch out under the same draws, whole or in stages."""

    def _settle(self) -> tuple[np.ndarray, np.ndarray]:
        m, d = self.model, mujoco.MjData(self.model)
        d.qpos[: tx90l.N_JOINTS] = self.rest
        d.ctrl[: tx90l.N_JOINTS] = self.rest
        a = self.index.ball_qpos
        d.qpos[a : a + 3] = BALL_START
        d.qpos[a + 3 : a + 7] = (1, 0, 0, 0)
        for _ in range(round(2.0 / m.opt.timestep)):
            mujoco.mj_step(m, d)
        d.time = 0.0
        spec = mujoco.mjtState.mjSTATE_FULLPHYSICS
        state = np.zeros(mujoco.mj_stateSize(m, spec))
        mujoco.mj_getState(m, d, state, spec)
        return state, d.qacc_warmstart.copy()

    def perturbations(self, n: int, preset: NoisePreset, seed: int) -> list[Perturbation]:
        rng = np.random.default_rng(seed)
        return [draw(preset, rng, self.contacts) for _ in range(n)]

    def run(
        self,
        programs: list[list[Setpoint]],
        perturbations: list[Perturbation],
        swing_start: list[int],
    ) -> list[RolloutResult]:
        """Roll out every program under every perturbation.

        ``swing_start[i]`` is the control step at which program i's swing begins. The setup
        before it (the move to the prestroke pose and the hold there) runs once per program,
        in the nominal world, and a touch during it is an early contact. Each noisy rollout
        starts from that program's snapshot at its swing. Rollout j of every program uses
        perturbation j, so candidates are compared under the same draws.
        """
        n_r = len(perturbations)
        n_p = len(programs)
        b = n_p * n_r
        sub = self.n_substeps
        start = np.array(swing_start) * sub
        # Each rollout runs for HORIZON from its own swing, whatever its setup took: a stroke
        # searched from one rest pose is judged the same measured from another.
        length = round(HORIZON / self.model.opt.timestep)
        horizon = int(start.max()) + length
        nu = self.model.nu
        full = []
        for prog in programs:
            c = setpoints_to_ctrl(prog, sub, self.index)[:horizon]
            block = np.empty((horizon, nu))
            block[: len(c)] = c
            block[len(c) :] = c[-1]
            full.append(block)
        setup, early, bad_setup = self._phase_zero(np.array(full), start)

        if not self.ground and any(not p.terrain.flat for p in perturbations):
            raise BatterError("uneven ground needs a RolloutEngine built with ground=True")
        models, ball_models = self._models_for(perturbations)

        ctrl = np.zeros((b, length, nu))
        state0 = np.repeat(setup, n_r, axis=0)
        qa = 1 + self.index.ball_qpos
        for i in range(n_p):
            padded = full[i][start[i] : start[i] + length]
            for j, p in enumerate(perturbations):
                row = i * n_r + j
                # The servo sees q + offset, so it drives the true joint to setpoint - offset.
                ctrl[row] = padded - p.encoder_offset
                state0[row, qa : qa + 2] += p.ball_offset
                state0[row, 1 : 1 + tx90l.N_JOINTS] -= p.encoder_offset
        row_start = np.repeat(start, n_r)
        tracker = BallReferee(b, self.model.opt.timestep, row_start, row_start + length)
        tracker.early[:] = np.repeat(early, n_r)
        # A setup that diverged diverges every rollout that would start from it.
        tracker.diverge(np.arange(b), np.repeat(bad_setup, n_r))
        # Per perturbation, the gravity the ball feels once alone (a slope's, off the pad).
        gravity = np.array([bm.opt.gravity for bm in ball_models])
        reach = [
            arm_reach.setpoint_reach(self.model, prog, sub, horizon, SHOULDER) for prog in programs
        ]
        # Each program's setpoints' geom centres, the last held to the longest program's end.
        k_max = max(len(r[2]) for r in reach)
        centres = np.array(
            [np.concatenate([r[2], np.repeat(r[2][-1:], k_max - len(r[2]), 0)]) for r in reach]
        )
        reaches = (np.array([r[0] for r in reach]), np.array([r[1] for r in reach]), centres)
        last = np.array([len(r[2]) - 1 for r in reach])
        margins = np.array(
            [p.contacts.ball_margin + p.contacts.robot_margin for p in perturbations]
        )
        closable = _closable(perturbations)

        halt = threading.Event()

        def lane(
            rows: np.ndarray, datas: list[mujoco.MjData], ball_datas: list[mujoco.MjData]
        ) -> tuple[int, int]:
            arm = self._phase_one(
                models,
                ctrl,
                state0,
                tracker,
                n_r,
                row_start,
                reaches,
                last,
                margins,
                gravity[:, :2],
                rows,
                datas,
                halt,
            )
            ball = self._phase_two(
                ball_models, tracker, n_r, gravity, closable, rows, ball_datas, halt
            )
            return arm + ball, ball

        # One lane of rows per core, each in its own thread with its own MjData: while one
        # lane's chunk is simulated (MuJoCo releases the GIL), another's referee runs, so the
        # referee's arithmetic no longer leaves the cores idle between chunks. Rows are
        # independent, so a row's figures do not depend on its lane.
        if not self.lanes:
            counts = [lane(np.arange(b), self._datas, self._ball_datas)]
        else:
            n_lanes = min(self.threads, b)
            pool = ThreadPoolExecutor(n_lanes)
            lanes = [
                pool.submit(
                    lane,
                    np.arange(k, b, n_lanes),
                    self._datas[k : k + 1],
                    self._ball_datas[k : k + 1],
                )
                for k in range(n_lanes)
            ]
            try:
                counts = [f.result() for f in lanes]
                # Joined, not left to end on their own: a report forks its figure drawers
                # only in a process with no other thread (``Drawings``).
                pool.shutdown(wait=True)
            except BaseException:
                # A stop (Ctrl-C, SIGTERM) or a lane's error: every lane ends at its next
                # chunk, and none is left running on this engine's MjData when the error
                # goes on, however often the stop is repeated meanwhile.
                halt.set()
                _join(lanes)
                raise
            finally:
                pool.shutdown(wait=False)
        self.steps += sum(c[0] for c in counts)
        self.ball_steps += sum(c[1] for c in counts)
        return [tracker.result(slice(i * n_r, (i + 1) * n_r)) for i in range(n_p)]

    def _models_for(
        self, perturbations: list[Perturbation]
    ) -> tuple[list[tuple[mujoco.MjModel, mujoco.MjModel]], list[mujoco.MjModel]]:
        """Perturbed copies of both models, cached: a search rolls every batch out under the
        same draws. Per perturbation: (arm model on the pad, arm model off it) and the
        ball-only model; the two arm models are one object unless the ground is tilted."""
        models, ball_models = [], []
        for p in perturbations:
            hit = self._model_cache.get(id(p))
            if hit is not None and hit[0] is p:
                models.append(hit[1])
                ball_models.append(hit[2])
                continue
            mm = copy_model(self.model)
            apply(mm, p, self.model)
            ground.write(mm, p.terrain)
            off = mm
            if p.terrain.tilt_deg > 0:
                off = copy_model(mm)
                off.opt.gravity[:] = p.terrain.gravity
            models.append((mm, off))
            bm = copy_model(self.ball_model)
            bm.opt.gravity[:] = p.terrain.gravity if p.terrain.tilt_deg > 0 else p.gravity
            apply_contacts(bm, p.contacts)
            ground.write(bm, p.terrain)
            ball_models.append(bm)
            if len(self._model_cache) >= MODEL_CACHE:
                self._model_cache.clear()
            self._model_cache[id(p)] = (p, (mm, off), bm)
        return models, ball_models

    def _phase_zero(
        self, ctrl: np.ndarray, start: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Each program's setup in the nominal world: (state at its swing, touched early,
        diverged)."""
        n = int(start.max())
        if n == 0:
            none = np.zeros(len(ctrl), dtype=bool)
            return np.tile(self.snapshot, (len(ctrl), 1)), none, none.copy()
        out, sens = mujoco.rollout.rollout(
            self.model,
            self._datas,
            np.tile(self.snapshot, (len(ctrl), 1)),
            ctrl[:, :n],
            initial_warmstart=np.tile(self.warmstart, (len(ctrl), 1)),
        )
        self.steps += out.shape[0] * n
        rows = np.arange(len(ctrl))
        state = out[rows, start - 1]
        touched = sens[:, :, ARM_SENSORS.index("ball_robot")] > 0
        early = np.array([touched[i, : start[i]].any() for i in rows])
        dt = self.model.opt.timestep
        bad = np.array(
            [_diverged(self.snapshot[None], out[i : i + 1, : start[i]], dt)[0] for i in rows]
        )
        return state, early, bad

    def _phase_one(
        self,
        models: list[tuple[mujoco.MjModel, mujoco.MjModel]],
        ctrl: np.ndarray,
        state0: np.ndarray,
        tr: BallReferee,
        n_r: int,
        start: np.ndarray,
        reach: tuple[np.ndarray, np.ndarray, np.ndarray],
        last: np.ndarray,
        margins: np.ndarray,
        slope: np.ndarray,
        rows: np.ndarray,
        datas: list[mujoco.MjData],
        halt: threading.Event,
    ) -> int:
        """The arm and the ball together, until the arm can no longer touch the ball, for
        ``rows`` of the batch, simulated with ``datas``; returns the physics steps taken. Once
        ``halt`` is set it stops at the next chunk, its rows unfinished.

        ``reach`` is each program's setpoints' reach per step and the most they will reach
        from then on (``arm_reach``), each (programs, horizon), and its setpoints' geom centres
        in the floor's plane, (programs, setpoints, geoms, 2), the last held to the longest
        program's end; ``last`` each program's last setpoint; ``margins`` each
        perturbation's two contact margins (m) and ``slope`` the horizontal part of its
        ball-only model's gravity (m/s^2)."""
        m = self.model
        now_reach, future_reach, centres = reach
        lag = round(arm_reach.LAG / (m.opt.timestep * self.n_substeps))
        rbound = m.geom_rbound[self._arm_geoms]
        gap = np.zeros(len(state0))
        """Per row, the largest gap seen between its arm's reach and its setpoints' (m)."""
        nq = m.nq
        qa = 1 + self.index.ball_qpos
        va = 1 + nq + self.index.ball_qvel
        active = rows[~tr.done[rows]]
        state = state0[active]
        steps = 0
        t0 = 0  # steps since each row's own swing start
        warm = np.zeros((len(active), m.nv))
        while active.size and t0 < ctrl.shape[1]:
            if halt.is_set():
                return steps
            n = min(self.chunk, ctrl.shape[1] - t0)
            pad = ground.on_pad(state[:, qa : qa + 2]) if self.ground else None
            out, sens = mujoco.rollout.rollout(
                [models[k % n_r][0 if pad is None or pad[i] else 1] for i, k in enumerate(active)],
                datas,
                state,
                ctrl[active, t0 : t0 + n],
                initial_warmstart=warm,
            )
            steps += out.shape[0] * n
            tr.diverge(active, _diverged(state, out, m.opt.timestep))
            ball = out[:, :, qa : qa + 3]
            vel = out[:, :, va : va + 3]
            q = out[:, :, 1 : 1 + tx90l.N_JOINTS]
            qd = out[:, :, 1 + nq : 1 + nq + tx90l.N_JOINTS]
            steps0 = start[active] + t0
            tr.observe_arm(active, steps0, q, qd, sens)
            tr.observe_ball_steps(active, steps0, ball, vel)
            # Out of the arm's reach the ball can only be moved by the ball-only world.
            prog = active // n_r
            at = np.minimum(steps0[:, None] + 1 + np.arange(n)[None, :], now_reach.shape[1] - 1)
            arm = arm_reach.reach_of(
                sens[:, :, len(ARM_SENSORS) :].reshape(len(active), n, -1, 3), rbound, SHOULDER
            )
            gap[active] = np.maximum(
                gap[active], np.abs(arm - now_reach[prog[:, None], at]).max(axis=1)
            )
            end = out[:, -1]
            ended = steps0 + n
            ball_end = np.concatenate([end[:, qa : qa + 7], end[:, va : va + 6]], axis=1)
            margin, tilt = margins[active % n_r], slope[active % n_r]
            time_left = (tr.horizon[active] - ended) * m.opt.timestep
            beyond = np.linalg.norm(ball[:, -1] - SHOULDER, axis=-1) > REACH + BALL_RADIUS
            beyond |= self.program_reach & arm_reach.out_of_reach(
                ball_end,
                future_reach[prog, at[:, -1]],
                gap[active],
                SHOULDER,
                margin,
                tilt,
                time_left,
            )
            if self.directional:
                beyond |= arm_reach.behind(
                    ball_end,
                    centres,
                    prog,
                    # The arm holds its program's last setpoint once the program has ended.
                    np.clip(ended // self.n_substeps - lag, 0, last[prog]),
                    rbound,
                    arm_reach.ALLOWANCE + 2.0 * gap[active] + BALL_RADIUS + margin,
                    tilt,
                    time_left,
                )
            if self.ground:  # the ball-only model's gravity is the slope's: off the pad only
                beyond &= ~ground.on_pad(ball[:, -1, :2])
            late = ended >= tr.horizon[active]
            leave = beyond | tr.done[active] | late
            hand = leave & ~tr.done[active] & ~late
            tr.handoff(active[hand], out[hand, -1], qa, va)
            tr.finish_timeouts(active[late & ~tr.done[active]])
            keep = ~leave
            active = active[keep]
            state = out[keep, -1]
            warm = np.zeros((len(active), m.nv))
            t0 += n
        tr.finish_timeouts(active)
        return steps

    def _phase_two(
        self,
        models: list[mujoco.MjModel],
        tr: BallReferee,
        n_r: int,
        gravity: np.ndarray,
        closable: np.ndarray,
        rows: np.ndarray,
        datas: list[mujoco.MjData],
        halt: threading.Event,
    ) -> int:
        """The ball alone, from its handoff to its end, for ``rows`` of the batch, simulated
        with ``datas``; returns the physics steps taken (stopping like ``_phase_one``). Per
        perturbation j, ``gravity[j]`` is its ball-only model's gravity (m/s^2) and
        ``closable[j]`` its ball's contact margin (m) if a rolling ball's path may be closed in
        it (``rolling``), else NaN."""
        active = rows[tr.handed[rows] & ~tr.done[rows]]
        steps = 0
        if not active.size:
            return steps
        bm = self.ball_model
        body = bm.body("ball").id
        mass, inertia = float(bm.body_mass[body]), float(bm.body_inertia[body][0])
        spec = mujoco.mjtState.mjSTATE_FULLPHYSICS
        state = np.zeros((len(active), mujoco.mj_stateSize(bm, spec)))
        state[:, 0] = tr.hand_t[active]
        state[:, 1:8] = tr.hand_q[active]
        state[:, 8:14] = tr.hand_v[active]
        t_step = tr.hand_step[active].copy()
        nu = max(bm.nu, 0)
        # A first chunk just long enough to see whether a ball rolls; the same chunks whether
        # or not paths are closed, so that a rollout left to simulate steps the same either way.
        chunk = rolling.WINDOW
        while active.size:
            if halt.is_set():
                return steps
            out, _ = mujoco.rollout.rollout(
                [models[k % n_r] for k in active],
                datas,
                state,
                np.zeros((len(active), chunk, nu)),
                nstep=chunk,
            )
            steps += out.shape[0] * chunk
            tr.diverge(active, _diverged(state, out, bm.opt.timestep))
            tr.observe_ball_steps(active, t_step, out[:, :, 1:4], out[:, :, 8:11])
            t_step = t_step + chunk
            if self.close_rolling:
                self._close(
                    tr,
                    gravity[active % n_r],
                    closable[active % n_r],
                    active,
                    t_step,
                    out,
                    (mass, inertia),
                )
            chunk = self.chunk
            over = t_step >= tr.horizon[active]
            tr.finish_timeouts(active[over & ~tr.done[active]])
            keep = ~tr.done[active] & ~over
            active, state, t_step = active[keep], out[keep, -1], t_step[keep]
        return steps

    def _close(
        self,
        tr: BallReferee,
        gravity: np.ndarray,
        margin: np.ndarray,
        active: np.ndarray,
        t_step: np.ndarray,
        out: np.ndarray,
        ball: tuple[float, float],
    ) -> None:
        """End the rows of a ball-only chunk whose balls roll, in closed form; ``gravity`` and
        ``margin`` are each row's (``_phase_two``)."""
        live = np.flatnonzero(~tr.done[active] & np.isfinite(margin))
        if not live.size:
            return
        found = rolling.rolls(out[live, :, 1:14], gravity[live], *ball, margin[live])
        rows = live[found.rows]
        tr.finish_rolling(
            active[rows], t_step[rows], out[rows, -1], found.acceleration, margin[rows]
        )


def _join(lanes: list[Future[tuple[int, int]]]) -> None:
    """Wait until every lane has ended, whatever interrupts the wait."""
    while True:
        try:
            wait(lanes)
            return
        except BaseException:  # a repeated Ctrl-C: the lanes still hold the MjData
            continue


def _closable(perturbations: list[Perturbation]) -> np.ndarray:
    """Per perturbation, the ball's contact margin (m) if a rolling ball's path can be closed
    under it (flat ground, no rolling resistance), else NaN."""
    return np.array(
        [
            p.contacts.ball_margin if p.terrain.flat and p.contacts.rolling == 0 else np.nan
            for p in perturbations
        ]
    )


def _diverged(state0: np.ndarray, out: np.ndarray, dt: float) -> np.ndarray:
    """Rows of a chunk whose simulation went unstable: a non-finite state, or a clock that
    did not advance one step per step (MuJoCo resets an unstable simulation to time 0)."""
    n = out.shape[1]
    expected = state0[:, :1] + dt * np.arange(1, n + 1)[None, :]
    clock = np.abs(out[:, :, 0] - expected) > 0.5 * dt
    return np.asarray(clock.any(axis=1) | ~np.isfinite(out).all(axis=(1, 2)))
