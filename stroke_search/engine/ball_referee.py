"""The search's referee: it follows every rollout of a batch as chunks of it come back, and
records where and when its ball crosses each line, its speed, the robot's touches and limit
breaks, and how it ended (``outcomes``)."""

from __future__ import annotations

import numpy as np

from batter.world import tx90l
from batter.world.levels import FINAL_SPEED_SLACK
from batter.world.model import (
    BALL_RADIUS,
    FLOOR_HALF,
    GOAL_LINE_X,
    SCORING_BOX,
)
from batter.world.model import LINES_X as WORLD_LINES_X
from stroke_search.engine.outcomes import (
    DIVERGED,
    FELL_OFF,
    NO_CONTACT,
    POST,
    SCORED,
    SHORT,
    WIDE,
    RolloutResult,
)
from stroke_search.engine.rolling import POST_BANDS, ClosedPaths
from stroke_search.engine.scenes import ARM_SENSORS

LINES_X = np.array(WORLD_LINES_X)

STOP_SPEED = 0.05
"""A ball slower than this after contact has stopped (m/s)."""
BOX_SIDE = 0.002
"""How near the scoring box's side a closed path may pass while it could still be scored (m):
wider than a sample's step (under 1 mm at 4 m/s a 2 ms step, sideways)."""
PATH_EVERY = 5
"""Keep one ball position in this many physics steps, at steps 1, 6, 11, ... from the start,
with none missing from the swing to the end: plots and calibrations time them by their index
(``world_paths.path_times``)."""


class BallReferee:
    """Accumulates per-rollout events as chunks come back."""

    def __init__(self, b: int, dt: float, swing: np.ndarray, horizon: np.ndarray) -> None:
        self.dt = dt
        self.swing = swing
        self.horizon = np.asarray(horizon)
        """Per rollout, the last physics step it may see (its time limit); samples beyond it,
        which a chunk may carry, count for nothing."""
        self.cross_t = np.full((b, len(LINES_X)), np.nan)
        self.cross_y = np.full((b, len(LINES_X)), np.nan)
        self.speed = np.full(b, np.nan)
        self.contact_t = np.full(b, np.nan)
        self.early = np.zeros(b, dtype=bool)
        self.outcome = np.full(b, -1)
        self.done = np.zeros(b, dtype=bool)
        self.floor = np.zeros(b)
        self.limit = np.zeros(b)
        self.fast = np.zeros(b)
        self.handed = np.zeros(b, dtype=bool)
        self.hand_t = np.zeros(b)
        self.hand_step = np.zeros(b, dtype=int)
        self.hand_q = np.zeros((b, 7))
        self.hand_v = np.zeros((b, 6))
        self.paths: list[list[np.ndarray]] = [[] for _ in range(b)]
        self._last_x = np.full(b, -np.inf)
        self._last_y = np.zeros(b)
        self._last_t = np.zeros(b)
        self._lo = tx90l.JOINT_LOWER
        self._hi = tx90l.JOINT_UPPER
        self._vmax = tx90l.MAX_SPEED * FINAL_SPEED_SLACK

    def observe_arm(
        self, rows: np.ndarray, t0: np.ndarray, q: np.ndarray, qd: np.ndarray, sens: np.ndarray
    ) -> None:
        """Arm samples of a chunk; row k's first sample is physics step t0[k] + 1."""
        touch = sens[:, :, ARM_SENSORS.index("ball_robot")] > 0
        for k, r in enumerate(rows):
            hits = np.flatnonzero(touch[k])
            if hits.size and np.isnan(self.contact_t[r]):
                self.contact_t[r] = (t0[k] + hits[0] + 1) * self.dt
        self.floor[rows] += (sens[:, :, ARM_SENSORS.index("robot_floor")] > 0).sum(axis=1) * self.dt
        outside = ((q < self._lo) | (q > self._hi)).any(axis=-1)
        self.limit[rows] += outside.sum(axis=1) * self.dt
        self.fast[rows] += (np.abs(qd) > self._vmax).any(axis=-1).sum(axis=1) * self.dt

    def observe_ball_steps(
        self, rows: np.ndarray, t0: np.ndarray, ball: np.ndarray, vel: np.ndarray
    ) -> None:
        """Ball samples of a chunk; row k's first sample is physics step t0[k] + 1.

        A rollout sees its samples up to its time limit and up to its first event (scored,
        fell off, past the goal, stopped), whichever comes first; what a chunk carries beyond
        that counts for nothing, so where chunks happen to end does not change a rollout.
        """
        live = ~self.done[rows] & (t0 < self.horizon[rows])
        rows, t0, ball, vel = rows[live], t0[live], ball[live], vel[live]
        if not rows.size:
            return
        n = ball.shape[1]
        times = (t0[:, None] + 1 + np.arange(n)[None, :]) * self.dt
        last = np.minimum(self.horizon[rows] - t0 - 1, n - 1)
        ends, at = self._first_events(rows, ball, vel, times, last)
        last = np.where(ends >= 0, np.minimum(last, at), last)
        take = np.minimum(np.arange(n)[None, :], last[:, None])
        ball = np.take_along_axis(ball, take[:, :, None], axis=1)
        vel = np.take_along_axis(vel, take[:, :, None], axis=1)
        times = np.take_along_axis(times, take, axis=1)
        for k, r in enumerate(rows):
            first = (-int(t0[k])) % PATH_EVERY
            self.paths[r].append(ball[k, first : last[k] + 1 : PATH_EVERY].copy())
        x, y = ball[:, :, 0], ball[:, :, 1]
        prev_x = np.concatenate([self._last_x[rows, None], x[:, :-1]], axis=1)
        prev_y = np.concatenate([self._last_y[rows, None], y[:, :-1]], axis=1)
        prev_t = np.concatenate([self._last_t[rows, None], times[:, :-1]], axis=1)
        idx = np.arange(len(rows))
        for li, lx in enumerate(LINES_X):
            hit = (prev_x < lx) & (x >= lx)
            first = np.argmax(hit, axis=1)
            new = hit[idx, first] & np.isnan(self.cross_t[rows, li])
            if not new.any():
                continue
            k, h = idx[new], first[new]
            a = (lx - prev_x[k, h]) / (x[k, h] - prev_x[k, h])
            self.cross_t[rows[k], li] = prev_t[k, h] + a * (times[k, h] - prev_t[k, h])
            self.cross_y[rows[k], li] = prev_y[k, h] + a * (y[k, h] - prev_y[k, h])
            if li == 0:
                self.speed[rows[k]] = np.hypot(vel[k, h, 0], vel[k, h, 1])
        self._last_x[rows], self._last_y[rows], self._last_t[rows] = (
            x[:, -1],
            y[:, -1],
            times[:, -1],
        )
        for k in np.flatnonzero(ends >= 0).tolist():
            self._end(int(rows[k]), int(ends[k]))

    def _first_events(
        self,
        rows: np.ndarray,
        ball: np.ndarray,
        vel: np.ndarray,
        times: np.ndarray,
        last: np.ndarray,
    ) -> tuple[np.ndarray, np.ndarray]:
        """Per row of a chunk: the code of its first event among samples 0..last (or -1), and
        the sample it happens at."""
        n = ball.shape[1]
        seen = np.arange(n)[None, :] <= last[:, None]
        x, y, z = ball[:, :, 0], ball[:, :, 1], ball[:, :, 2]
        (x0, x1), (y0, y1), (z0, z1) = SCORING_BOX
        inside = (x > x0) & (x < x1) & (y > y0) & (y < y1) & (z > z0) & (z < z1) & seen
        # A centre beyond the floor's edge has nothing under it: the ball falls. (The arm's
        # part of a rollout has a floor without edges, ``scenes.arm_model``.)
        off = (np.abs(x) > FLOOR_HALF[0]) | (np.abs(y) > FLOOR_HALF[1])
        fell = ((z < 0) | off) & seen
        past = (x >= GOAL_LINE_X + 0.05) & seen
        idx = np.arange(len(rows))
        v_end = vel[idx, last]
        touched = np.isfinite(self.contact_t[rows])
        settled = times[idx, last] > self.swing[rows] * self.dt + 1.0
        stopped = touched & settled & (np.hypot(v_end[:, 0], v_end[:, 1]) < STOP_SPEED)
        never = n + 1
        first = np.stack(
            [np.where(e.any(axis=1), np.argmax(e, axis=1), never) for e in (inside, fell, past)]
            + [np.where(stopped, last, never)]
        )
        codes = np.array([SCORED, FELL_OFF, WIDE, SHORT])
        at = first.min(axis=0)
        return np.where(at < never, codes[np.argmin(first, axis=0)], -1), at

    def finish_rolling(
        self,
        rows: np.ndarray,
        step: np.ndarray,
        state: np.ndarray,
        acceleration: np.ndarray,
        margin: np.ndarray | float,
    ) -> np.ndarray:
        """End the rows whose balls roll (``rolling``) from their path in closed form.

        ``step`` is each row's physics step at ``state`` (time, qpos, qvel of the ball-only
        model); ``acceleration`` its horizontal acceleration from then on (m/s^2); ``margin``
        its ball's contact margin (m), one or per row. A row ends
        as a simulation would, at the goal (scored or wide) or at its time limit (short),
        with the crossings and path samples it passes on the way. Rows whose closed path could
        touch a post, leave the floor, turn back or stop are left to simulate. Returns which
        rows ended.
        """
        live = ~self.done[rows]
        rows, step, state = rows[live], step[live], state[live]
        acceleration, margin = acceleration[live], np.broadcast_to(margin, live.shape)[live]
        path = ClosedPaths(state[:, 1:4], state[:, 8:10], acceleration)
        left = (self.horizon[rows] - step) * self.dt
        at_line, at_end = path.reach(GOAL_LINE_X), path.reach(GOAL_LINE_X + 0.05)
        y_line = path.xy(np.where(np.isfinite(at_line), at_line, 0.0))[:, 1]
        (_, _), (y0, y1), (_, _) = SCORING_BOX
        scored = (at_line <= left) & (y0 < y_line) & (y_line < y1)
        until = np.where(scored, at_line, np.minimum(at_end, left))
        ok = path.clear(until, margin) & (path.min_speed(until) >= 2 * STOP_SPEED)
        # Simulated, a ball scores if any sample between the goal line and 5 cm past it is in
        # the box, so a path that passes near the box's side there is left to simulate.
        t_in = np.where(at_line <= left, np.maximum(at_line - self.dt, 0.0), 0.0)
        t_out = np.where(at_line <= left, np.minimum(at_end, left) + self.dt, 0.0)
        y_lo, y_hi = path.y_range(t_in, np.maximum(t_out, t_in))
        for side in (y0, y1):
            ok &= ~((at_line <= left) & (y_lo < side + BOX_SIDE) & (y_hi > side - BOX_SIDE))
        t0 = step * self.dt
        for li, lx in enumerate(LINES_X):
            tau = path.reach(float(lx))
            new = ok & (tau <= until) & np.isnan(self.cross_t[rows, li])
            if not new.any():
                continue
            r = rows[new]
            self.cross_t[r, li] = t0[new] + tau[new]
            tau = np.where(new, tau, 0.0)
            self.cross_y[r, li] = path.xy(tau)[new, 1]
            if li == 0:
                self.speed[r] = path.speed(tau)[new]
        codes = np.where(scored, SCORED, np.where(at_end <= left, WIDE, SHORT))
        for k in np.flatnonzero(ok).tolist():
            r = int(rows[k])
            n = int(np.ceil(until[k] / self.dt - 1e-9))
            steps = int(step[k]) + 1 + np.arange(n)
            # Samples are kept at the steps the simulated ones are (see observe_ball_steps).
            tau = (steps[(steps - 1) % PATH_EVERY == 0] - int(step[k])) * self.dt
            xy = path.p0[k, :2] + path.v0[k] * tau[:, None] + 0.5 * path.a[k] * tau[:, None] ** 2
            self.paths[r].append(np.column_stack([xy, np.full(len(xy), path.p0[k, 2])]))
            self._end(r, int(codes[k]))
        ended = np.zeros(len(live), dtype=bool)
        ended[np.flatnonzero(live)[ok]] = True
        return ended

    def diverge(self, rows: np.ndarray, bad: np.ndarray) -> None:
        """End the rows of a chunk whose simulation diverged."""
        for r in rows[bad]:
            if not self.done[r]:
                self.outcome[r] = DIVERGED
                self.done[r] = True

    def handoff(self, rows: np.ndarray, last: np.ndarray, qa: int, va: int) -> None:
        self.handed[rows] = True
        self.hand_t[rows] = last[:, 0]
        self.hand_step[rows] = np.round(last[:, 0] / self.dt).astype(int)
        self.hand_q[rows] = last[:, qa : qa + 7]
        self.hand_v[rows] = last[:, va : va + 6]

    def finish_timeouts(self, rows: np.ndarray) -> None:
        for r in rows:
            if not self.done[r]:
                self._end(int(r), SHORT)

    def _end(self, r: int, code: int) -> None:
        if np.isnan(self.contact_t[r]):
            code = NO_CONTACT
        elif code == WIDE and not np.isnan(self.cross_y[r, 3]):
            y = self.cross_y[r, 3]
            if any(lo - BALL_RADIUS < y < hi + BALL_RADIUS for lo, hi in POST_BANDS):
                code = POST
        self.outcome[r] = code
        self.done[r] = True

    def result(self, rows: slice) -> RolloutResult:
        return RolloutResult(
            cross_t=self.cross_t[rows].copy(),
            cross_y=self.cross_y[rows].copy(),
            speed=self.speed[rows].copy(),
            contact_t=self.contact_t[rows].copy(),
            early_contact=self.early[rows].copy(),
            outcome=self.outcome[rows].copy(),
            floor_contact=self.floor[rows].copy(),
            limit_time=self.limit[rows].copy(),
            speed_time=self.fast[rows].copy(),
            paths=tuple(np.concatenate(p) if p else np.zeros((0, 3)) for p in self.paths[rows]),
        )
