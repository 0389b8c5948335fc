"""Following the robot's own balls: after each swing the camera's view of the ball goes to
the stroke learner, which corrects the chooser's picture of that stroke."""

from __future__ import annotations

from batter.robot.estimator import Estimate
from batter.robot.learner import Observation as BallTrack
from batter.robot.learner import StrokeLearner
from batter.world.model import GOALIE_X

WATCH_FROM = 0.5
"""The ball's path is kept from this far short of the first goalie line (m)."""


class BallWatch:
    def __init__(self, learner: StrokeLearner, learn: bool) -> None:
        self.learner = learner
        self.learn = learn
        """Whether what is seen is learned (else only followed)."""
        self._track: BallTrack | None = None

    def start(self, stroke: str, t0: float = 0.0) -> bool:
        """A new swing of ``stroke``, timed as if decided at ``t0`` (s); whether the last one's
        ball taught something."""
        learned = self.finish()
        self._track = self.learner.observe(stroke, t0)
        return learned

    def see(self, est: Estimate) -> bool:
        """One frame; whether it ended a track that taught something."""
        if self._track is None:
            return False
        track = self._track
        if track.ended or (est.ball_ready and track.xs):
            return self.finish()  # blocked, turned back, or a new ball rests at the start
        if est.ball is None or est.ball_ready:
            return False  # not struck yet
        if track.timing is not None or est.ball[0] > GOALIE_X[0] - WATCH_FROM:
            # With the table's timing every frame counts (a bouncing ball's depth is no guide
            # to where it is); without, only those near the lines.
            track.add(float(est.ball[0]), float(est.ball[1]), est.t, est.goalie_y)
        return track.ended and self.finish()

    def finish(self) -> bool:
        """End the current track; whether the learner learned from it."""
        learned = self._track is not None and self.learn
        if learned:
            assert self._track is not None
            self.learner.learn(self._track)
        self._track = None
        return learned
