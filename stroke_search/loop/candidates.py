"""Stroke parameters in task terms, and their waypoints by IK.

A stroke is described by where and how the paddle meets the resting ball:

* ``direction``: the swing's direction in the floor plane (rad from +x, toward +y);
* ``pitch``: tilt of the paddle face's normal out of the floor plane (rad; negative looks
  down, onto the top half of the ball);
* ``roll``: turn of the paddle's length axis about the face normal (rad; 0 hangs it straight
  down);
* ``along`` and ``across``: the point of the face that meets the ball, along the paddle from
  the flange and across its width (m);
* ``before`` and ``after``: swing length before and after contact (m);
* ``frames``: the swing's duration in control steps.

IK turns the contact pose swept back by ``before`` into the prestroke pose and swept on by
``after`` into the poststroke pose; the prerecovery pose lifts the poststroke paddle clear;
the postrecovery pose is the common rest pose. A stroke whose poses IK cannot reach, or that
would swing a joint faster than its limit, is infeasible.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass

import numpy as np
import pinocchio as pin

from batter.strokes.motion import frames_for_move
from batter.strokes.table import Stroke
from batter.world import tx90l
from batter.world.model import BALL_RADIUS, BALL_REST_Z, BALL_START, CONTROL_DT
from stroke_search.loop.ik import BAT_HALF, PaddleIK, paddle_frame

BALL_REST = np.array([BALL_START[0], BALL_START[1], BALL_REST_Z])
"""Centre of the settled ball (m): radius plus the contact margin above the floor."""
CONTACT_GAP = 0.005
"""Ball and paddle margins together (m): the distance at which they touch."""
LIFT = 0.25
"""How far the prerecovery pose lifts the paddle above the poststroke pose (m)."""
SWING_SPEED_FRACTION = 0.9
"""A swing may drive each joint up to this fraction of its speed limit."""

# Search ranges of each parameter: (low, high). Outside them IK mostly fails (scanned: a
# paddle rolled the other way, or met too near the flange, puts the wrist out of reach).
RANGES: dict[str, tuple[float, float]] = {
    "direction": (-0.6, 0.6),
    "pitch": (-0.45, 0.1),
    "roll": (-1.6, -0.2),
    "along": (0.14, 0.24),
    "across": (-0.05, 0.05),
    "before": (0.08, 0.4),
    "after": (0.05, 0.4),
}
FRAMES_RANGE = (8, 30)


def random_strokes(n: int, seed: int, builder: CandidateBuilder | None = None) -> list[Stroke]:
    """``n`` feasible strokes drawn uniformly from the search's whole space: good, bad, slow,
    wide and bouncing ones alike (for tests and benchmarks of what rolls them out)."""
    b = builder or CandidateBuilder()
    rng = np.random.default_rng(seed)
    out: list[Stroke] = []
    while len(out) < n:
        p = StrokeParams(
            **{k: float(rng.uniform(*v)) for k, v in RANGES.items()},
            frames=int(rng.integers(*FRAMES_RANGE)),
        )
        c = b.build(p, f"random{len(out)}")
        if c.spec is not None:
            out.append(c.spec)
    return out


@dataclass(frozen=True)
class StrokeParams:
    """A stroke in task terms (see the module's docstring for units)."""

    direction: float
    pitch: float
    roll: float
    along: float
    across: float
    before: float
    after: float
    frames: int

    def normal(self) -> np.ndarray:
        c = math.cos(self.pitch)
        return np.array(
            [c * math.cos(self.direction), c * math.sin(self.direction), math.sin(self.pitch)]
        )

    def swing(self) -> np.ndarray:
        return np.array([math.cos(self.direction), math.sin(self.direction), 0.0])

    def as_dict(self) -> dict[str, float]:
        return {k: float(v) for k, v in asdict(self).items()}


@dataclass(frozen=True)
class Candidate:
    """The outcome of turning parameters into a stroke."""

    params: StrokeParams
    spec: Stroke | None
    """None when infeasible."""
    reason: str = ""
    ik_seconds: float = 0.0
    """Total IK time for this candidate (s)."""
    ik_solves: int = 0


class CandidateBuilder:
    """Parameters -> waypoints, with one IK solver reused across candidates.

    Every stroke starts from and returns to ``rest``, which the rollouts also start from. A
    stroke will also be played from each pose of ``also_from`` (the pose the robot waits in,
    when the search starts strokes elsewhere): the moves from there to the prestroke pose and
    back must keep clear of the floor and, on the way in, of the ball.
    """

    def __init__(
        self, rest: np.ndarray = tx90l.READY, also_from: tuple[np.ndarray, ...] = ()
    ) -> None:
        self.ik = PaddleIK()
        self.rest = np.array(rest, dtype=float)
        self.also_from = tuple(np.array(q, dtype=float) for q in also_from)
        self.starts = [
            tx90l.HOME,
            np.array([1.0, -0.98, 1.40, 1.67, 0.0, 1.6]),
            np.r_[tx90l.HOME[:3], -math.pi / 2, 0.0, 0.0],
            np.array([1.5, -1.2, 1.0, 0.0, 1.0, 0.0]),
        ]

    def contact_target(self, p: StrokeParams) -> pin.SE3:
        """Link 6 pose at which the face point (along, across) touches the resting ball."""
        n = p.normal()
        rot = paddle_frame(n, p.roll)
        face_point = np.array([-BAT_HALF[0], p.across, p.along])
        touch = BALL_REST - (BALL_RADIUS + CONTACT_GAP) * n
        return pin.SE3(rot, touch - rot @ face_point)

    def build(self, p: StrokeParams, name: str, target_y: float | None = None) -> Candidate:
        contact = self.contact_target(p)
        swing = p.swing()
        solves, seconds = 0, 0.0

        def solve(target: pin.SE3, seeds: list[np.ndarray]) -> np.ndarray | str:
            nonlocal solves, seconds
            r = self.ik.solve(target, seeds)
            solves += 1
            seconds += r.seconds
            return r.q if r.ok else r.reason

        q_contact = solve(contact, self.starts)
        if isinstance(q_contact, str):
            return Candidate(p, None, f"contact pose: {q_contact}", seconds, solves)
        seeds = [q_contact, *self.starts]
        pre = solve(pin.SE3(contact.rotation, contact.translation - p.before * swing), seeds)
        if isinstance(pre, str):
            return Candidate(p, None, f"prestroke: {pre}", seconds, solves)
        post = solve(pin.SE3(contact.rotation, contact.translation + p.after * swing), seeds)
        if isinstance(post, str):
            return Candidate(p, None, f"poststroke: {post}", seconds, solves)
        lifted = pin.SE3(
            contact.rotation, contact.translation + p.after * swing + np.array([0, 0, LIFT])
        )
        prerec = solve(lifted, [post, *self.starts])
        if isinstance(prerec, str):
            return Candidate(p, None, f"prerecovery: {prerec}", seconds, solves)
        speed = np.abs(post - pre) / (p.frames * CONTROL_DT)
        if np.any(speed > SWING_SPEED_FRACTION * tx90l.MAX_SPEED):
            j = int(np.argmax(speed / tx90l.MAX_SPEED))
            return Candidate(
                p,
                None,
                f"swing drives joint {j + 1} at {math.degrees(speed[j]):.0f} deg/s",
                seconds,
                solves,
            )
        for other in self.also_from:
            fault = self.ik.path_fault(other, pre, BALL_REST) or self.ik.path_fault(
                prerec, other, None
            )
            if fault:
                return Candidate(p, None, f"from the waiting pose: {fault}", seconds, solves)
        rest = self.rest
        frames = {
            "pre_stroke": frames_for_move(rest, pre),
            "stroke": int(p.frames),
            "pre_recover": frames_for_move(post, prerec),
            "recover": frames_for_move(prerec, rest),
        }
        waypoints = {
            "prestroke": [float(v) for v in pre],
            "poststroke": [float(v) for v in post],
            "prerecovery": [float(v) for v in prerec],
            "postrecovery": [float(v) for v in rest],
        }
        spec = Stroke(name, waypoints, frames, kind="searched", target_y=target_y)
        return Candidate(p, spec, "", seconds, solves)
