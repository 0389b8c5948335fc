"""Inverse kinematics of the paddle with Pinocchio, on the very arm MJCF that MuJoCo simulates.

Damped least squares on the 6-D pose error of the link 6 frame (log map in the local frame),
with a null-space pull toward a preferred posture (the rest pose: second joint up, elbow up),
joint limits enforced by clamping every iterate. Several starts; the first to converge wins.
"""

from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from batter.world import tx90l
from batter.world.model import ARM_XML, BALL_RADIUS

BAT_HALF = np.array([0.0153, 0.0595, 0.12195])
"""Half extents of the paddle box in link 6 (m); it spans z from 0 to 0.2439."""
FLOOR_CLEARANCE = 0.01
"""Least height above the floor of any joint origin or paddle corner in an accepted pose (m)."""
BALL_CLEARANCE = 0.01
"""Least gap between the paddle and the resting ball's surface on the way to a stroke (m)."""
PATH_SAMPLES = 24
"""Poses checked along a move: the longest moves (0.6 s) are then checked every 25 ms."""


@dataclass(frozen=True)
class IKResult:
    """One IK solve."""

    q: np.ndarray
    """Joint angles (rad)."""
    ok: bool
    """Converged within tolerance, inside the limits, elbow up and clear of the floor."""
    position_error: float
    """Remaining position error of the frame (m)."""
    rotation_error: float
    """Remaining rotation error (rad)."""
    iterations: int
    seconds: float
    """Wall time of the solve (s)."""
    reason: str = ""


class PaddleIK:
    """IK for the link 6 (paddle) frame."""

    def __init__(self, max_iter: int = 100, damping: float = 1e-6, tol: float = 1e-5) -> None:
        self.model = pin.buildModelFromMJCF(str(ARM_XML))
        self.data = self.model.createData()
        self.frame = self.model.getFrameId("link6")
        # Pinocchio puts the root body at the origin; the scene puts it at the base position.
        self.base = pin.SE3(np.eye(3), tx90l.BASE_POSITION.copy())
        self.max_iter = max_iter
        self.damping = damping
        self.tol = tol
        self.lower = tx90l.JOINT_LOWER.copy()
        self.upper = tx90l.JOINT_UPPER.copy()
        corners = np.array([[sx, sy, sz] for sx in (-1, 1) for sy in (-1, 1) for sz in (0, 2)])
        self._bat_corners = corners * BAT_HALF

    def pose(self, q: np.ndarray) -> pin.SE3:
        """World pose of the link 6 frame at ``q``."""
        pin.framesForwardKinematics(self.model, self.data, q)
        return self.base * self.data.oMf[self.frame]

    def jacobian(self, q: np.ndarray) -> np.ndarray:
        """6 x 6 frame Jacobian in the local frame (linear first, then angular)."""
        pin.computeJointJacobians(self.model, self.data, q)
        pin.framesForwardKinematics(self.model, self.data, q)
        return pin.getFrameJacobian(self.model, self.data, self.frame, pin.ReferenceFrame.LOCAL)

    def lowest_point(self, q: np.ndarray) -> float:
        """Lowest z of the joint origins and paddle corners (m)."""
        pin.framesForwardKinematics(self.model, self.data, q)
        zs = [self.data.oMi[j].translation[2] for j in range(2, self.model.njoints)]
        m6 = self.data.oMf[self.frame]
        zs.extend((m6.rotation @ self._bat_corners.T + m6.translation[:, None])[2])
        return float(min(zs)) + float(tx90l.BASE_POSITION[2])

    def paddle_gap(self, q: np.ndarray, point: np.ndarray) -> float:
        """Distance from ``point`` (world, m) to the paddle box at ``q`` (m); 0 inside it."""
        m6 = self.pose(q)
        local = m6.rotation.T @ (np.asarray(point) - m6.translation)
        centre = np.array([0.0, 0.0, BAT_HALF[2]])
        outside = np.maximum(np.abs(local - centre) - BAT_HALF, 0.0)
        return float(np.linalg.norm(outside))

    def path_fault(
        self, a: np.ndarray, b: np.ndarray, ball: np.ndarray | None, samples: int = PATH_SAMPLES
    ) -> str:
        """Why the straight joint-space move from ``a`` to ``b`` (what the motion queue plays)
        cannot be played: a joint or paddle corner below FLOOR_CLEARANCE, or the paddle within
        BALL_CLEARANCE of the ball's surface at ``ball`` (m); "" if it can."""
        for s in np.linspace(0.0, 1.0, samples)[1:-1]:
            q = a + s * (b - a)
            low = self.lowest_point(q)
            if low < FLOOR_CLEARANCE:
                return f"the move passes {low * 100:.1f} cm above the floor"
            if ball is not None and self.paddle_gap(q, ball) < BALL_RADIUS + BALL_CLEARANCE:
                return "the move sweeps the paddle through the ball"
        return ""

    def solve(
        self,
        target: pin.SE3,
        starts: list[np.ndarray] | None = None,
        posture: np.ndarray | None = None,
    ) -> IKResult:
        """Joint angles putting the link 6 frame at ``target`` (world)."""
        t0 = time.perf_counter()
        posture = tx90l.HOME if posture is None else posture
        starts = starts or [tx90l.HOME]
        local_target = self.base.inverse() * target
        best: IKResult | None = None
        for q0 in starts:
            r = self._solve_from(np.array(q0, dtype=float), local_target, posture)
            if (
                best is None
                or (r.ok and not best.ok)
                or (r.ok == best.ok and r.position_error < best.position_error)
            ):
                best = r
            if r.ok:
                break
        assert best is not None
        return IKResult(
            best.q,
            best.ok,
            best.position_error,
            best.rotation_error,
            best.iterations,
            time.perf_counter() - t0,
            best.reason,
        )

    def _solve_from(self, q: np.ndarray, target: pin.SE3, posture: np.ndarray) -> IKResult:
        m, d = self.model, self.data
        err = np.zeros(6)
        it = 0
        last = np.inf
        for it in range(1, self.max_iter + 1):
            pin.framesForwardKinematics(m, d, q)
            current = d.oMf[self.frame]
            err = pin.log6(current.actInv(target)).vector
            size = float(np.linalg.norm(err))
            if np.linalg.norm(err[:3]) < self.tol and np.linalg.norm(err[3:]) < 10 * self.tol:
                break
            if it % 20 == 0:  # stalled against a limit or a singularity: give up this start
                if size > 0.9 * last:
                    break
                last = size
            pin.computeJointJacobians(m, d, q)
            J = pin.getFrameJacobian(m, d, self.frame, pin.ReferenceFrame.LOCAL)
            JJt = J @ J.T + self.damping * np.eye(6)
            dq = J.T @ np.linalg.solve(JJt, err)
            # Null-space pull toward the preferred posture keeps the arm's shape familiar.
            null = np.eye(6) - J.T @ np.linalg.solve(JJt, J)
            dq += null @ (0.05 * (posture - q))
            step = np.linalg.norm(dq)
            if step > 0.5:
                dq *= 0.5 / step
            q = np.clip(q + dq, self.lower, self.upper)
        pe, re = float(np.linalg.norm(err[:3])), float(np.linalg.norm(err[3:]))
        ok, reason = pe < 1e-4 and re < 1e-3, ""
        if not ok:
            reason = f"did not converge ({pe * 1000:.1f} mm, {re:.3f} rad)"
        elif q[2] <= 0.0 or q[1] > 0.2:
            ok, reason = False, "elbow or shoulder down"
        elif self.lowest_point(q) < FLOOR_CLEARANCE:
            ok, reason = False, "touches the floor"
        return IKResult(q, ok, pe, re, it, 0.0, reason)


def paddle_frame(normal: np.ndarray, roll: float) -> np.ndarray:
    """Rotation of link 6 whose paddle face (its -x side) looks along ``normal``.

    The paddle's length axis (link 6 z) is the downward direction made perpendicular to the
    normal, turned by ``roll`` (rad) about the normal.
    """
    n = normal / np.linalg.norm(normal)
    x6 = -n
    down = np.array([0.0, 0.0, -1.0])
    z6 = down - np.dot(down, n) * n
    if np.linalg.norm(z6) < 1e-6:
        z6 = np.array([1.0, 0.0, 0.0]) - n[0] * n
    z6 /= np.linalg.norm(z6)
    c, s = np.cos(roll), np.sin(roll)
    z6 = c * z6 + s * np.cross(n, z6)
    y6 = np.cross(z6, x6)
    return np.column_stack([x6, y6, z6])
