"""How far the arm will still reach: when a ball is out of it for good.

A rollout simulates the arm only as long as the arm could still touch the ball. ``REACH`` bounds
every pose the arm can take; a stroke's program takes only a few of them. From the moment the
ball leaves the bat, the arm follows the rest of its program (the follow-through, then the way
back to rest), and that part of the program reaches far less: about 1.15 to 1.3 m from the
shoulder, against 1.6 m for the arm as a whole. A ball outside that, and moving away, cannot be
touched again, so the ball-only model may carry it on from there.

The bound is taken on the setpoints, by forward kinematics, and widened by what the arm can
differ from them:

* ``ALLOWANCE``, a fixed widening: on random strokes of the search's space the simulated arm's
  future reach exceeded its setpoints' by at most 2.2 cm, servo lag and all (docs);
* twice the largest gap between this rollout's own arm and its setpoints seen so far, which
  covers what the rollout's own perturbation does (encoder offsets, gains, a fitted servo).

"Moving away" is asked of the ball's speed away from the shoulder in the floor's plane: more
than the change a slip left in it could still make (friction turns at most 2/7 of the slip
into a change of speed), plus what a tilted floor could take back of it before the time limit,
with ``AWAY_SPEED`` to spare. Distance is measured in the floor's plane too, so a ball moving
away on a straight path only gets farther, however it bounces.

Every point of a geom lies within its bounding radius (MuJoCo's ``geom_rbound``) of its
centre, so the arm's reach at an instant is the largest centre distance plus that radius.

That bound is round: a follow-through that swings wide to one side keeps a ball on the other
side in "reach" long after the ball has left the paddle behind. ``behind`` asks the same
question along the ball's own direction u instead: if the ball's speed along u can never fall
to zero (the test above, along u), the ball only moves forward in u, and once every geom of the
rest of the program (its setpoints from ``LAG`` before now on, each geom's centre plus its
bounding radius, widened as above) lies behind the ball's line across u, nothing of the arm
can reach it again. On the shipped strokes this hands the ball over about a quarter of the
arm's steps sooner, with the same rollouts (tests compare both with simulating everything).
"""

from __future__ import annotations

import mujoco
import numpy as np

from batter.world import tx90l
from batter.world.interface import Setpoint
from batter.world.model import BALL_RADIUS, SceneIndex
from stroke_search.engine.rolling import slip
from stroke_search.engine.scenes import ARM_GEOMS

ALLOWANCE = 0.10
"""Fixed widening of the setpoints' reach for the simulated arm's (m)."""
AWAY_SPEED = 0.10
"""Least speed away from the shoulder, beyond what a slip could undo (m/s)."""
LAG = 0.1
"""How long before an instant the setpoints are that the simulated arm can still be at (s)."""


def arm_geoms(model: mujoco.MjModel) -> np.ndarray:
    """Ids of ``ARM_GEOMS``, in that order; they must be all of the robot's geoms."""
    ids = np.array([model.geom(g).id for g in ARM_GEOMS])
    robot = np.flatnonzero(SceneIndex(model).geom_role == 1)
    if sorted(ids.tolist()) != robot.tolist():
        raise ValueError("ARM_GEOMS must name every geom of the robot")
    return ids


def reach_of(positions: np.ndarray, rbound: np.ndarray, shoulder: np.ndarray) -> np.ndarray:
    """The arm's reach (m), (...,), from its geoms' centres (..., n_geoms, 3)."""
    return (np.linalg.norm(positions - shoulder, axis=-1) + rbound).max(axis=-1)


def setpoint_reach(
    model: mujoco.MjModel,
    program: list[Setpoint],
    n_substeps: int,
    horizon: int,
    shoulder: np.ndarray,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Per physics step up to ``horizon``: the program's setpoints' reach then, and the most
    it will reach from then on (m), each (horizon,); and per setpoint its geoms' centres in
    the floor's plane (m), (setpoints, geoms, 2). The last setpoint holds after the end."""
    d = mujoco.MjData(model)
    geoms = arm_geoms(model)
    rbound = model.geom_rbound[geoms]
    at = np.empty((len(program), len(geoms), 3))
    for k, s in enumerate(program):
        d.qpos[: tx90l.N_JOINTS] = s.q
        mujoco.mj_kinematics(model, d)
        at[k] = d.geom_xpos[geoms]
    now = reach_of(at, rbound, shoulder)
    steps = np.repeat(now, n_substeps)[:horizon]
    if len(steps) < horizon:
        steps = np.concatenate([steps, np.full(horizon - len(steps), now[-1])])
    future = np.maximum.accumulate(steps[::-1])[::-1]
    return steps, future, at[:, :, :2].copy()


def behind(
    ball: np.ndarray,
    centres: np.ndarray,
    prog: np.ndarray,
    first: np.ndarray,
    rbound: np.ndarray,
    pad: np.ndarray,
    slope: np.ndarray,
    time_left: np.ndarray,
) -> np.ndarray:
    """Which balls are ahead of all that is left of their arm's program, for good.

    ``ball`` is (rows, 13) as for ``out_of_reach``; ``centres`` each program's setpoints' geom
    centres in the floor's plane (programs, setpoints, geoms, 2), ``prog`` each row's program,
    of whose setpoints those from ``first`` (rows,) on are left (counted from ``LAG`` before
    now: the arm trails its setpoints); ``rbound`` the geoms' bounding radii (m); ``pad`` how
    far (m), per row, the arm may be from its setpoints' geoms beyond that, contact margins and
    the ball's radius included.

    Seen along the ball's direction in the floor's plane u, a ball whose speed along u can
    never fall to zero (the test of ``out_of_reach``, along u) only moves forward in u; if the
    whole of the arm's remaining program, padded, is behind the ball's line across u, nothing
    of the arm can reach it again, however far the ball is from the shoulder. Only the rows
    that keep going are measured against the program, from the first setpoint any has left:
    it runs once a chunk of the rollouts, and most rows are a ball at rest or on the paddle.
    """
    v = ball[:, 7:9]
    speed = np.maximum(np.linalg.norm(v, axis=1), 1e-9)
    out = keeps_going(speed, ball, slope, time_left)
    rows = np.flatnonzero(out)
    if rows.size:
        k0 = int(first[rows].min())
        u = v[rows] / speed[rows, None]
        c = centres[prog[rows], k0:]
        ahead = np.einsum("akgd,ad->akg", c - ball[rows, None, None, :2], u) + rbound
        left = np.arange(k0, centres.shape[1])[None, :] >= first[rows, None]
        front = np.where(left[:, :, None], ahead, -np.inf).max(axis=(1, 2))
        out[rows] = front + pad[rows] < 0.0
    return out


def out_of_reach(
    ball: np.ndarray,
    future_reach: np.ndarray,
    gap: np.ndarray,
    shoulder: np.ndarray,
    margin: np.ndarray | float,
    slope: np.ndarray,
    time_left: np.ndarray,
) -> np.ndarray:
    """Which balls the arm can no longer touch.

    ``ball`` is (rows, 13): the ball's free-joint qpos and qvel (angular velocity in its own
    frame); ``future_reach`` each row's program's reach from now on (m); ``gap`` the largest
    gap seen between each row's arm and its setpoints (m); ``margin`` the two contact margins
    (m), one or per row; ``slope`` the horizontal part of each row's gravity (m/s^2) and
    ``time_left`` each row's time to its limit (s): a slope could take back that much of the
    ball's speed away from the arm.

    Distance is taken in the floor's plane: never more than the distance in space, and, unlike
    it, it only grows while the ball moves away horizontally, whatever the ball's bounces do.
    """
    rel = ball[:, :3] - shoulder
    flat = np.maximum(np.linalg.norm(rel[:, :2], axis=1), 1e-9)
    away = (rel[:, :2] * ball[:, 7:9]).sum(axis=1) / flat
    far = flat > future_reach + ALLOWANCE + 2.0 * gap + BALL_RADIUS + margin
    return far & keeps_going(away, ball, slope, time_left)


def keeps_going(
    speed: np.ndarray, ball: np.ndarray, slope: np.ndarray, time_left: np.ndarray
) -> np.ndarray:
    """Whether each ball's ``speed`` (m/s) along a direction can never fall to zero before its
    limit: more than what friction could still take from it and a slope take back in
    ``time_left`` (s), with ``AWAY_SPEED`` to spare. ``ball`` and ``slope`` as for
    ``out_of_reach``."""
    # The slip that friction can still turn into speed is the one the ball lands with, about
    # one radius below its centre.
    slipping = slip(ball, BALL_RADIUS)
    reversal = np.linalg.norm(slope, axis=1) * time_left
    return np.asarray(speed > 2.0 / 7.0 * slipping + reversal + AWAY_SPEED)
