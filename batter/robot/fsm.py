"""The robot: a finite state machine over the estimator, predictors, chooser and motion queue.

States, as in the report, each with integer substates:

* ``precycle``: move to the rest pose; then ``waiting``.
* ``waiting``: estimate, predict; when the ball is ready and the chooser finds an open shot,
  queue that stroke's setup and go to ``pre_stroke``.
* ``pre_stroke``: moving to the prestroke pose (0), then settling there (1); when settled,
  check the shot again and swing (``stroke``), or give it up (back to ``waiting``).
* ``stroke``: the swing itself.
* ``pre_recover``, ``recover``: poststroke -> prerecovery -> rest pose; then ``waiting``.
* ``user``: under user control (a key in the viewer, or ``enter_user``); ``leave_user``
  resumes through ``precycle``.

A transition out of a moving state happens only once the queue is done and the sensed
configuration is within ``q_tol`` of the target and every joint is slower than ``qd_tol``.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np

from batter.robot.ball_watch import BallWatch
from batter.robot.chooser import Chooser, Shot, playable
from batter.robot.estimator import Estimate, StateEstimator
from batter.robot.goalie_feed import GoalieFeed
from batter.robot.learner import StrokeLearner
from batter.robot.predictor import SineFit, SinePredictor
from batter.robot.urgency import caution, shot_cycle, shot_threshold
from batter.strokes.motion import MotionQueue, Segment
from batter.strokes.table import StrokeTable
from batter.world.interface import Observation, Setpoint
from batter.world.levels import Level
from batter.world.model import CONTROL_DT
from batter.world.referee import MAX_BALLS

STATES = ("precycle", "waiting", "pre_stroke", "stroke", "pre_recover", "recover", "user")


@dataclass(frozen=True)
class RobotConfig:
    """Tunables of the robot."""

    q_tol: float = 0.02
    """Largest joint error at a transition (rad)."""
    qd_tol: float = 0.15
    """Largest joint speed at a transition (rad/s)."""
    threshold: float = 0.03
    """Least clearance worth a shot (m)."""
    sigma_k: float = 1.25
    """Spreads of a clearance counted against it (1). Chosen on tuning seeds 20000 to 20499
    (``all`` on hard, balls blocked + unplayed): 37 + 3 at 1.0, 28 + 11 at 1.25, 17 + 24 at
    1.5 with the nine strokes of that set; 22 + 4 at 1.25 with its thirteen. Blocks fall one
    by one, where time runs out in a long wait for a hole several balls go at once."""
    pred_k: float = 2.0
    """Standard errors of a goalie fit's prediction counted into a clearance's spread, with
    the path's and the timing's (1): the fits' errors 1.4 s ahead run to about 3 standard
    errors in 1 %."""
    settle_limit: int = 15
    """Control steps to wait for the prestroke pose to settle before giving up the shot."""
    offset_floor: float = 0.03
    """A median residual from a goalie's fit above this means it still carries a chase
    offset (m); below it, the residual is blob noise (up to a pixel, 1.7 to 2.8 cm)."""
    chase_zone_x: float = 0.3
    """While the ball is beyond this x (m) a goalie may chase, so goalie samples are kept out of
    the sine fits: the first goalie line is 2.0 m, and chasing starts 1.5 m short of it."""
    trust_fraction: float = 0.35
    """A sine fit is trusted for shooting once its history spans this fraction of its period.
    The chooser counts the fit's own standard error into every shot (``pred_k``); this only
    keeps the first, least-sampled fits out. Half a period held the first shot to about 3.4 s
    in every game; 0.35 (chosen on tuning seeds 300 to 339) brings the median first shot from
    about 5.0 to 3.3 s there, and 0.25 let a blocked shot through in the plain game."""
    precycle_frames: int = 25
    learn_strokes: bool = True
    """Learn each stroke's bias in this game from the camera's view of its balls."""
    relaxed_slack: float = 2.0
    """Urgency: with at least this many shot cycles of time left per ball not yet played, every
    shot is judged with full caution (``sigma_k`` spreads); with one cycle or less, on its mean
    path alone; linearly in between (cycles)."""
    urgent_threshold: float = 0.03
    """Least clearance worth a shot when caution is 0 (m), the threshold moving from
    ``threshold`` to it as caution falls: a ball never shot is lost for sure. Kept at
    ``threshold``: -0.02 gained on tuning seeds 300 to 399 on hard (``all`` 98.7 / 80 -> 99.2 /
    90, ``all2x`` 91.8 -> 93.2), but not on the report seeds 1000 to 1039 (``all`` 99.0 ->
    98.75, ``encoders`` 99.75 -> 99.5, ``all2x`` 89.25 -> 88.75), and the hand-tuned strokes lost
    on medium (95.0 -> 91.5, seeds 0 to 19)."""


@dataclass
class ShotLog:
    """What the robot decided, for reports."""

    t: float
    shot: Shot
    swung: bool = True


@dataclass
class Robot:
    """The Event C robot. Implements the game's Controller protocol."""

    strokes: Sequence[StrokeTable]
    level: Level
    config: RobotConfig = field(default_factory=RobotConfig)

    def __post_init__(self) -> None:
        self.estimator = StateEstimator()
        self.predictor = SinePredictor()
        self.chooser = Chooser(
            self.strokes,
            self.level.chase_speed,
            self.level.chase_anchor,
            self.config.threshold,
            self.config.sigma_k,
            self.config.pred_k,
        )
        self._by_name = {s.name: s for s in self.strokes}
        self.rest = np.array(self.strokes[0].pose("postrecovery"))
        self.queue = MotionQueue(self.rest)
        self._state = "precycle"
        self.substate = 0
        self._started = False
        self._shot: Shot | None = None
        self._pending: list[Segment] = []
        self._settle = 0
        self.feed = GoalieFeed(self.config.chase_zone_x, self.config.offset_floor)
        self.shots: list[ShotLog] = []
        self.last_estimate: Estimate | None = None
        self.transitions: list[tuple[float, str]] = []
        """(time (s), state entered), in order."""
        self._t = 0.0
        self.cycle = shot_cycle(self.strokes)
        """Time one shot takes from decision until the next ball can be ready (s)."""
        self.learner = StrokeLearner(self.chooser.strokes)
        self.watch = BallWatch(self.learner, self.config.learn_strokes)
        self.waited = {"ball not ready": 0, "fits not trusted yet": 0, "no clear hole": 0}
        """Control steps spent waiting, by what the robot waited for (steps)."""

    # --- the Controller protocol -----------------------------------------------------------

    @property
    def state(self) -> str:
        return self._state

    def step(self, obs: Observation) -> Setpoint:
        self._t = obs.t
        self.predictor.start_cycle()
        est = self.estimator.update(obs.t, obs.blobs)
        self.last_estimate = est
        self.feed.feed(est, self.predictor)
        if self.watch.see(est):
            self._use_learned()
        if not self._started:
            self._started = True
            self.queue.push(Segment(obs.q, self.rest, self.config.precycle_frames, "precycle"))
        handler = getattr(self, f"_on_{self._state}")
        handler(obs, est)
        return self.queue.next()

    # --- user control ----------------------------------------------------------------------

    def enter_user(self) -> None:
        """Stop the game logic and hold the current target until ``leave_user``."""
        if self._state != "user":
            self.queue.clear()
            self._goto("user")

    def leave_user(self) -> None:
        if self._state == "user":
            self._started = False  # re-enter precycle from wherever the arm is
            self._goto("precycle")

    def user_move(self, q: np.ndarray, frames: int = 25) -> None:
        """In the user state, move to ``q`` over ``frames`` steps."""
        if self._state == "user":
            self.queue.push(Segment(self.queue.target, np.asarray(q, dtype=float), frames, "user"))

    # --- states ----------------------------------------------------------------------------

    def _on_precycle(self, obs: Observation, est: Estimate) -> None:
        if self._arrived(obs):
            self._goto("waiting")

    def _on_waiting(self, obs: Observation, est: Estimate) -> None:
        if not est.ball_ready:
            self.substate = 0
            self.waited["ball not ready"] += 1
            return
        self.substate = 1
        if not self._fits_trusted():
            self.waited["fits not trusted yet"] += 1
            return
        care = self.caution(obs.t)
        least = shot_threshold(care, self.config.threshold, self.config.urgent_threshold)
        shot = self.chooser.choose(
            obs.t, self.sine_model, self.feed.offsets(), care, self.sine_std, least
        )
        if shot is None:
            self.waited["no clear hole"] += 1
            return
        table = self._by_name[shot.stroke]
        segments = table.segments(self.queue.target)
        self.queue.push(segments[0])
        self.queue.push(segments[1])
        self._pending = segments[2:]
        self._shot = shot
        self._settle = 0
        self.shots.append(ShotLog(obs.t, shot))
        self._goto("pre_stroke")

    def _on_pre_stroke(self, obs: Observation, est: Estimate) -> None:
        if not self.queue.empty:
            return
        self.substate = 1
        if not self._arrived(obs):
            self._settle += 1
            if self._settle <= self.config.settle_limit:
                return
        if self._settle > 0:
            # Late: the table's timing no longer holds. Swing only if still clear, else give up.
            assert self._shot is not None
            table = self._by_name[self._shot.stroke]
            # Swinging now is a decision taken setup_time ago, as far as the table's times go.
            equivalent = obs.t - table.setup_time
            again = next(
                s
                for s in self.chooser.evaluate(
                    equivalent, self.sine_model, self.feed.offsets(), sine_std=self.sine_std
                )
                if s.stroke == table.name
            )
            if again.clearance <= self.config.threshold or self._settle > self.config.settle_limit:
                self.shots[-1].swung = False
                self.queue.push(
                    Segment(self.queue.target, self.rest, self.config.precycle_frames, "precycle")
                )
                self._pending = []
                self._goto("precycle")
                return
        self.queue.push(self._pending[0])
        assert self._shot is not None
        # The swing starts now: as far as the table's crossing times go, decided setup ago.
        t0 = obs.t - self._by_name[self._shot.stroke].setup_time
        if self.watch.start(self._shot.stroke, t0):
            self._use_learned()
        self._goto("stroke")

    def _on_stroke(self, obs: Observation, est: Estimate) -> None:
        if self.queue.empty:
            self.queue.push(self._pending[1])
            self._goto("pre_recover")

    def _on_pre_recover(self, obs: Observation, est: Estimate) -> None:
        if self.queue.empty and self._arrived(obs, loose=True):
            self.queue.push(self._pending[2])
            self._goto("recover")

    def _on_recover(self, obs: Observation, est: Estimate) -> None:
        if self._arrived(obs):
            self._pending = []
            self._goto("waiting")

    def _on_user(self, obs: Observation, est: Estimate) -> None:
        self.substate = 0 if self.queue.empty else 1

    # --- helpers ---------------------------------------------------------------------------

    def _use_learned(self) -> None:
        learner = self.learner
        self.chooser.learned(
            *learner.corrections(), *learner.goal_corrections(), *learner.timing_corrections()
        )

    def _goto(self, state: str) -> None:
        self._state = state
        self.substate = 0
        self.transitions.append((self._t, state))

    def _arrived(self, obs: Observation, loose: bool = False) -> bool:
        if not self.queue.empty:
            return False
        tol = self.config.q_tol * (5 if loose else 1)
        qd_tol = self.config.qd_tol * (10 if loose else 1)
        err = np.abs(obs.q - self.queue.target)
        return bool(np.all(err < tol) and np.all(np.abs(obs.qd) < qd_tol))

    def sine_model(self, i: int, times: np.ndarray) -> np.ndarray:
        """Goalie i's predicted corner y (m) at ``times`` (s), without chase; NaN before a fit.

        For the robot's own decisions: it refits when a fit is due. Observers use
        ``peek_model``."""
        return _evaluate(self.predictor.fit(f"goalie{i + 1}"), times)

    def sine_std(self, i: int, times: np.ndarray) -> np.ndarray:
        """Standard error (m) of ``sine_model``'s prediction at ``times``, from the last fit's
        covariance; inf before a fit."""
        fit = self.predictor.peek(f"goalie{i + 1}")
        return np.full(len(times), np.inf) if fit is None else fit.std(times)

    def peek_model(self, i: int, times: np.ndarray) -> np.ndarray:
        """``sine_model`` from the last fit as it stands, for observers (reports, viewers): it
        never fits, so watching the robot cannot change what it does next."""
        return _evaluate(self.predictor.peek(f"goalie{i + 1}"), times)

    def _fits_trusted(self) -> bool:
        """Every goalie has a fit whose history spans enough of its period to extrapolate
        seconds ahead."""
        for i in range(3):
            fit = self.predictor.fit(f"goalie{i + 1}")
            if fit is None:
                return False
            if self.predictor.span(f"goalie{i + 1}") < self.config.trust_fraction * fit.period:
                return False
        return True

    def caution(self, t: float) -> float:
        """How much of a stroke's spread counts against a shot now (0..1): see ``urgency``."""
        left = MAX_BALLS - sum(s.swung for s in self.shots)
        return caution(self.level.time_limit - t, left, self.cycle, self.config.relaxed_slack)

    def why_no_shot(self) -> str:
        """Why no swing has happened yet, from what the robot waited for."""
        if not any(playable(t) for t in self.strokes):
            return (
                f"none of the {len(self.strokes)} stroke tables says where its ball crosses "
                "every goalie line, so the chooser has nothing to aim with"
            )
        if self.shots:
            return (
                f"the robot set up {len(self.shots)} shots and gave each up when its hole "
                "closed before the swing; the strokes' setup may be too slow for this level"
            )
        total = sum(self.waited.values())
        if not total:
            return "the robot never reached its waiting pose"
        parts = ", ".join(f"{what} {n * CONTROL_DT:.1f} s" for what, n in self.waited.items() if n)
        hint = {
            "ball not ready": "the estimator never saw the ball at rest at its start",
            "fits not trusted yet": "the goalie fits never covered enough of a period",
            "no clear hole": (
                f"no stroke cleared a goalie by {self.config.threshold:.2f} m with its spread; "
                "the strokes' spreads may be too wide for this level"
            ),
        }[max(self.waited, key=lambda k: self.waited[k])]
        return f"it waited for: {parts}; mostly {hint}"


def _evaluate(fit: SineFit | None, times: np.ndarray) -> np.ndarray:
    if fit is None:
        return np.full(len(times), np.nan)
    return np.asarray(fit(times))
