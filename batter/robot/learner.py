"""Learning, during a game, where the robot's own strokes really send the ball.

A stroke table gives a ball path's mean and spread over many worlds. In one game some causes
of that spread hold still: encoder offsets, a slope of the ground. The robot's camera sees its
balls roll, so after each shot it knows where that stroke's ball crossed each goalie line and
the goal line (within about 1.5 cm), and, for a ball that scored, when it crossed the goal line
(the game sets the next ball down in that control step): it can learn the stroke's bias in
this game, in y and in time.

The model, per stroke and line: the table's spread s splits into a bias b that holds for the
game (prior N(0, s_b^2)) and a scatter from shot to shot, camera error included, of
``SHOT_SCATTER`` (s^2 = s_b^2 + SHOT_SCATTER^2; 1 to 1.6 cm measured under every challenge at
once). After n shots with mean residual r (seen minus table), b's posterior mean is
r n s_b^2 / (n s_b^2 + c^2) and its variance s_b^2 c^2 / (n s_b^2 + c^2), c the scatter;
the next shot's spread is that variance plus c^2. With no shots this is the table exactly; a
stroke whose table spread is already within the scatter learns nothing. The scatter itself is
the tables' times a factor the game teaches (``scatter_factor``): how far the balls of strokes
played more than once land from each stroke's mean. Time to the goal line
is learned the same way (c = ``TIME_SCATTER``), and a lateness there shared out along the way
in proportion to the time since contact, as a speed error would be.

Seeing a ball: the camera's view of it from the swing until it turns back, vanishes or is
reset. The estimator's ball position assumes it rests on the floor, but a struck ball bounces
(15 cm high and more, a metre past the paddle), and its depth comes from the blob's row, poor
far away anyway (one pixel of row is 0.36 m of x at the first goalie line, 0.73 m at the
last): an airborne ball at x = 0.6 reads as 1.7. Its bearing from the camera comes from the
column and is good everywhere (a pixel is 1/160 rad, and the ball's height does not enter):
the estimate lies on the right ray whatever its depth, so b = (y - y_c) / (x - x_c) is what the
samples measure well. Where the ball was along x comes from the stroke's table, which says
when its ball crosses each line (a 0.1 s spread), stretched to the ball's own time at the goal
line when it scored (under encoder offsets or a slope a ball can be 0.2 s off its table). A
straight path y = y0 + s x has
b = s + q / (x - x_c) exactly, with q = y0 - y_c + s x_c; a line in 1 / (x - x_c) through the
bearings gives s and q, and the crossing at a line g is s (g - x_c) + q + y_c. An error dx in
where the ball was moves that by q / (g - x_c) dx: every path starts half a metre in front of
the camera on its axis, so q is under 0.2 m, and even 0.4 m of x (0.1 s) moves a crossing by
under 2 cm, by under 5 mm for the usual |q| < 0.05 m. Samples from ``NEAR`` short of the
first goalie line to the goal line are used (a rolling ball's path is close to straight over
those 1.6 m). The path is fitted up to each goalie's line in turn, and where it meets that
goalie's box as the camera saw the box when the ball got there, the ball was stopped: what the
frames show after that is no stroke's path, and only the lines up to that goalie are learned.
Nor are the frames after the bearings leave the straight line of the earlier ones: a goalie
that turns a ball aside into the goal, or sends it back, bends its bearings within three
frames, wherever the table's timing says the ball then was.
A ball wide of the posts is learned like any other (the goal mouth then keeps the chooser off
its stroke). Without a table's timing (``crossings()`` of an ``Observation`` made without one)
the ball's x through time is a line fitted to the depths, weighted by how good each is: right
for a ball that rolls.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field
from itertools import pairwise

import numpy as np

from batter.strokes.table import StrokeTable
from batter.world.camera import CAMERA_POS, FOCAL
from batter.world.model import (
    BALL_RADIUS,
    BALL_REST_Z,
    CONTROL_DT,
    GOALIE_SIZE,
    GOALIE_X,
    LINES_X,
    SCORING_BOX,
)

SHOT_SCATTER = 0.02
"""Shot-to-shot scatter of a stroke's crossing in one game, camera error included (m)."""
SCATTER_PRIOR_SHOTS = 4.0
"""How many repeated shots' worth of belief the tables' shot-to-shot scatter gets (1)."""
MIN_SCATTER_FACTOR = 0.5
"""The scatter is never taken below half what the tables imply: a few shots that happened to
land close together prove little."""
TIME_SCATTER = 0.07
"""Shot-to-shot scatter of a stroke's time to the goal line in one game (s): 0.04 to 0.06 s at
the goalie lines in the plain game already, where nothing holds still."""
MOUTH_MARGIN = 0.05
"""A ball seen to cross the goal line this far inside the mouth (m), three times the error of
seen crossings, scored: the game set its successor down the moment it crossed."""
NEAR = 0.35
"""Samples from this far short of the first goalie line (m) on measure a ball's path."""
MIN_SAMPLES = 5
"""Fewest samples that measure a ball's crossings."""
MIN_SPEED = 0.5
"""A ball slower than this along x (m/s) over its samples is stopping, not rolling through."""
REACH_ON = 0.6
"""How far past the last sample (m) the fitted line is trusted."""
BACK_WITHIN = 0.6
"""A ball set down again this much later or earlier than its stroke's expected time at the goal
line (s), four spreads of that time, did not score: it was stopped and reset 3 s after its
last touch, or went wide and off the field."""
PAST_LINE = 0.1
"""Samples this far past a goalie's line (m) still show the ball's path up to that goalie:
one that was in the way sends the ball back from 0.1 m short of its line."""
BLOCK_MARGIN = 0.03
"""A path seen within this (m) of a goalie's box, beyond the ball's radius, ran into it: the
seen goalie and the seen path are each good to 1 to 2 cm."""
DEPART_PX = 5.0
"""How far (px of the camera's column, 1/``FOCAL`` rad each) a frame's bearing may stray from
the straight line through the ball's earlier ones. Measured over 1014 balls of hard games
(challenges all, all2x and ground, seeds 300-339): 2 of 970 balls that scored untouched were
taken for turned, and 22 of the 23 that a goalie stopped, 11 of 16 that went wide; the
crossings learned were then never more than 15 cm off the truth, against 72 cm (11 over
10 cm) when every frame was fitted."""
DEPART_RUN = 3
"""Frames in a row that must stray: one frame bent by a heavy-tailed camera turns no ball."""
DEPART_FROM = 0.0
"""Frames from this x on (m, by the table's timing) test a ball's path for a turn: 1.5 m
past the camera, where a bearing no longer hangs on exactly where along x the ball was."""
BACK_X = 0.0
"""A ball estimate behind this x (m) once the stroke's ball should be at the first goalie line
is a new ball: a struck one that a goalie sent back takes seconds to get there."""
BEHIND = 0.5
"""How far (m) a ball in flight may be behind where its table's timing puts it, beyond two
pixels of depth error (a bouncing ball only ever reads too far): 0.1 s of timing spread."""
TURN_BACK = 0.3
"""Without a table's timing: a ball whose x falls this far below its largest (m), beyond what
the camera's depth error allows there, was blocked or reset, and its path ends there."""
MOUTH = SCORING_BOX[1][1]
"""Half-width of the goal mouth (m)."""
_FH = FOCAL * (CAMERA_POS[2] - BALL_REST_Z)
"""A floor ball's depth d comes from its row r as d = F h / r (h the camera's height over the
ball's centre), so one pixel of row moves it by d^2 / (F h): 0.6 m at the last goalie line."""


@dataclass
class Observation:
    """One shot's ball, as the camera saw it."""

    stroke: str
    t0: float = 0.0
    """When the swing was decided, or would have been for its timing (s): the table's
    crossing times count from there."""
    timing: Sequence[tuple[float, float]] | None = None
    """The stroke table's (x (m), time after ``t0`` (s)) of its crossings, in x order; without
    it the ball's x through time comes from its depths (right for a ball that rolls)."""
    contact: float = 0.0
    """When the paddle meets the ball, after ``t0`` (s): a ball late or early at the goal line
    is so in proportion to its time since then."""
    xs: list[float] = field(default_factory=list)
    """Ball x estimates (m)."""
    ys: list[float] = field(default_factory=list)
    """Ball y estimates (m)."""
    ts: list[float] = field(default_factory=list)
    """Their times (s)."""
    goalies: list[np.ndarray] = field(default_factory=list)
    """The goalies' corner y seen in each of those frames (m)."""
    t_back: float | None = None
    """When the game set a ball down at the start again (s), if it did."""
    ended: bool = False

    def add(
        self, x: float, y: float, t: float | None = None, goalies: np.ndarray | None = None
    ) -> None:
        """One frame's estimate; ``t`` defaults to one control step after the last one;
        ``goalies``: the goalies' corner y seen in the same frame (m, NaN where unseen)."""
        if self.ended:
            return
        if t is None:
            t = self.ts[-1] + CONTROL_DT if self.ts else 0.0
        if self.timing is not None:
            if t - self.t0 > self.timing[0][1] and x < BACK_X:
                # No ball of a stroke is back behind the line by the time it should be at the
                # first goalie line: the game set a new one down.
                self.t_back, self.ended = t, True
                return
        elif self.xs and x < max(self.xs) - TURN_BACK - _x_per_px(max(self.xs)):
            self.ended = True  # turned back: blocked, bounced off a post, or reset
            return
        self.xs.append(x)
        self.ys.append(y)
        self.ts.append(t)
        self.goalies.append(np.full(len(GOALIE_X), np.nan) if goalies is None else goalies)

    def goal_late(self) -> float | None:
        """How late (s) against its table the ball crossed the goal line, if it scored: the
        game set the next ball down at the end of that control step, half a step later on
        average. (Whether it scored is the caller's to judge from the crossings.)"""
        if self.timing is None or self.t_back is None:
            return None
        return self.t_back - CONTROL_DT / 2 - self.t0 - self.timing[-1][1]

    def crossings(self, lines: Sequence[float] = GOALIE_X, late: float = 0.0) -> np.ndarray:
        """Seen y at each of ``lines`` (x, m), the goalie lines unless told, from the
        bearings of the samples from ``NEAR`` short of the first goalie line to the goal line
        (see the module's notes), the table's timing taken ``late`` (s) at the goal line; NaN
        at a line the samples end too far short of (more than ``REACH_ON``), with fewer than
        ``MIN_SAMPLES``, or beyond the goalie that stopped the ball (``blocked_at``)."""
        return self.seen(lines, late)[0]

    def blocked_at(self, late: float = 0.0) -> int | None:
        """The goalie (0..2) the ball was seen to run into, if any: the path seen up to its
        line crosses it where the camera saw that goalie's box when the ball got there."""
        return self.seen(GOALIE_X, late)[1]

    def seen(self, lines: Sequence[float], late: float) -> tuple[np.ndarray, int | None]:
        """``crossings`` and ``blocked_at`` together."""
        x, y, t = np.array(self.xs), np.array(self.ys), np.array(self.ts)
        out = np.full(len(lines), np.nan)
        if len(x) < MIN_SAMPLES:
            return out, None
        bearing = (y - CAMERA_POS[1]) / (x - CAMERA_POS[0])
        where: np.ndarray
        if self.timing is None:
            near = x >= GOALIE_X[0] - NEAR
            if near.sum() < MIN_SAMPLES:
                return out, None
            # x through time: a depth's error grows as its square (``_x_per_px``).
            dt = t - t[near].mean()
            along = _robust_line(dt[near], x[near], 1.0 / (x[near] - CAMERA_POS[0]) ** 4)
            if along is None or along[0] < MIN_SPEED:
                return out, None
            path = _fit_path(along[1] + along[0] * dt, bearing, np.inf)
            return (_at(path, lines) if path else out), None
        # Time on the table's clock: since contact, slowed by the lateness.
        flight = self.timing[-1][1] - self.contact
        scale = flight / (flight + late) if flight > 0 and flight + late > 0 else 1.0
        where = _x_along(self.timing, self.contact + (t - self.t0 - self.contact) * scale)
        # A frame that puts the ball well short of where it should be is not of this ball in
        # flight: it was stopped, or a new one is being set down.
        ok = x >= where - BEHIND - 2 * _x_per_px(where)
        ok &= _straight(where, bearing, ok)
        goalies = np.array(self.goalies)
        # Line by line: the path seen up to a goalie's line says whether that goalie was in
        # the way when the ball got there; past a goalie that was, the frames show a ball
        # stopped or turned back, not the stroke's path.
        for i, gx in enumerate(GOALIE_X):
            path = _fit_path(where[ok], bearing[ok], gx + PAST_LINE)
            if path is None:
                return out, None
            k = int(np.argmin(np.abs(where - gx)))
            corner = goalies[k, i]
            y_here = float(_at(path, (gx,))[0])
            if np.isfinite(corner) and np.isfinite(y_here):
                lo, hi = corner - BALL_RADIUS - BLOCK_MARGIN, corner + GOALIE_SIZE[1]
                if lo <= y_here <= hi + BALL_RADIUS + BLOCK_MARGIN:
                    seen = _at(path, lines)
                    return np.where(np.array(lines) <= gx, seen, np.nan), i
        path = _fit_path(where[ok], bearing[ok], LINES_X[-1])
        return (_at(path, lines) if path else out), None


def _straight(where: np.ndarray, bearing: np.ndarray, ok: np.ndarray) -> np.ndarray:
    """The frames (a mask) before the ball left the straight path of its earlier bearings:
    from the first ``DEPART_RUN`` frames in a row that each stray more than ``DEPART_PX`` from
    the line through every frame before them (from ``DEPART_FROM`` on, at least
    ``MIN_SAMPLES`` of them).

    Only a goalie, a post or a wall turns a rolling ball so fast; what the frames show after
    that is no stroke's path, and a line fitted through them can put a crossing metres off.
    The test is of bearings alone, the one thing the camera sees well: where the ball was
    along x comes from its table's timing, which may be half a metre off, so the turn can
    show well short of the goalie that made it. A single frame off its neighbours (a
    heavy-tailed camera's) is left out of the lines, not taken for a turn."""
    keep = np.ones(len(where), dtype=bool)
    idx = np.flatnonzero(ok & (where >= DEPART_FROM))
    if len(idx) < MIN_SAMPLES + DEPART_RUN:
        return keep
    b = bearing[idx]
    tol = DEPART_PX / FOCAL
    # A bearing's median with its two neighbours either side: a steady turn keeps its frames,
    # a lone spike does not.
    near = np.median(np.lib.stride_tricks.sliding_window_view(np.pad(b, 2, mode="edge"), 5), 1)
    clean = np.abs(b - near) <= tol
    idx, b = idx[clean], b[clean]
    if len(idx) < MIN_SAMPLES + DEPART_RUN:
        return keep
    u = 1.0 / (where[idx] - CAMERA_POS[0])
    # The least-squares line through frames [0, k) for every k, from running sums.
    n = np.arange(1, len(u) + 1, dtype=float)
    su, sb, suu, sub = (np.cumsum(v) for v in (u, b, u * u, u * b))
    with np.errstate(divide="ignore", invalid="ignore"):
        slope = (n * sub - su * sb) / (n * suu - su**2)
    icept = (sb - slope * su) / n
    # Frame k and the DEPART_RUN - 1 after it, against the line through the frames before k.
    ks = np.arange(MIN_SAMPLES, len(u) - DEPART_RUN + 1)
    ahead = ks[:, None] + np.arange(DEPART_RUN)
    stray = np.abs(b[ahead] - (slope[ks - 1, None] * u[ahead] + icept[ks - 1, None]))
    turned = np.isfinite(slope[ks - 1]) & (stray > tol).all(axis=1)
    if turned.any():
        keep[idx[ks[np.argmax(turned)]] :] = False
    return keep


def _fit_path(
    where: np.ndarray, bearing: np.ndarray, upto: float
) -> tuple[float, float, float, float] | None:
    """(s, q, first x, last x) of the straight path through the bearings of the samples from
    ``NEAR`` short of the first goalie line to x = ``upto`` (m): b = s + q / (x - x_c)."""
    keep = (where >= GOALIE_X[0] - NEAR) & (where <= upto)
    if keep.sum() < MIN_SAMPLES or np.ptp(where[keep]) < 0.2:
        return None
    xk = where[keep]
    inv = 1.0 / (xk - CAMERA_POS[0])
    across = _robust_line(inv, bearing[keep], np.ones_like(inv))
    if across is None:
        return None
    q, s = across
    return s, q, float(xk.min()), float(xk.max())


def _at(path: tuple[float, float, float, float], lines: Sequence[float]) -> np.ndarray:
    """The path's y at each of ``lines`` (m); NaN where the samples end too far short of it
    (more than ``REACH_ON``)."""
    s, q, first, last = path
    return np.array(
        [
            s * (gx - CAMERA_POS[0]) + q + CAMERA_POS[1]
            if first - NEAR <= gx <= last + REACH_ON
            else np.nan
            for gx in lines
        ]
    )


def _x_along(timing: Sequence[tuple[float, float]], dt: np.ndarray) -> np.ndarray:
    """The ball's x (m) ``dt`` (s) after its decision, by the table's crossing times: piecewise
    linear through them, at the end segments' speeds beyond."""
    xs = np.array([c[0] for c in timing])
    ts = np.array([c[1] for c in timing])
    v0 = (xs[1] - xs[0]) / (ts[1] - ts[0])
    v1 = (xs[-1] - xs[-2]) / (ts[-1] - ts[-2])
    before = xs[0] + v0 * (dt - ts[0])
    after = xs[-1] + v1 * (dt - ts[-1])
    return np.where(dt < ts[0], before, np.where(dt > ts[-1], after, np.interp(dt, ts, xs)))


def _robust_line(u: np.ndarray, v: np.ndarray, w: np.ndarray) -> tuple[float, float] | None:
    """(slope, intercept) of v on u, weighted least squares (weights ``w``, inverse
    variances) with one pass of trimming: a heavy-tailed camera's outliers would tilt it."""
    if np.ptp(u) <= 0:
        return None
    sw = np.sqrt(w)
    slope, icept = np.polyfit(u, v, 1, w=sw)
    r = (v - (slope * u + icept)) * sw
    mad = 1.4826 * float(np.median(np.abs(r))) + 1e-12
    ok = np.abs(r) <= 4 * mad
    if ok.sum() >= MIN_SAMPLES and not ok.all() and np.ptp(u[ok]) > 0:
        slope, icept = np.polyfit(u[ok], v[ok], 1, w=sw[ok])
    return float(slope), float(icept)


def _x_per_px(x: float | np.ndarray) -> float | np.ndarray:
    """How far one pixel of row error moves a floor ball's x estimate at x (m)."""
    return (x - CAMERA_POS[0]) ** 2 / _FH


class StrokeLearner:
    """Per stroke and line (the goalie lines, and the goal line apart), the bias learned in
    this game and the spread left."""

    def __init__(self, strokes: Sequence[StrokeTable], scatter: float = SHOT_SCATTER) -> None:
        self.names = [s.name for s in strokes]
        self.scatter = scatter
        self._base_y = np.array([[s.crossing(x).y for x in LINES_X] for s in strokes])
        self._base_std = np.array([[s.crossing(x).y_std for x in LINES_X] for s in strokes])
        self.timing = {s.name: _timing(s) for s in strokes}
        """Each stroke's (x (m), time after the decision (s)) of its crossings, or None."""
        self._scatter_var = np.minimum(self._base_std**2, scatter**2)
        """Each stroke's shot-to-shot variance at each line as the tables imply it (m^2)."""
        self._bias_var = self._base_std**2 - self._scatter_var
        """Prior variance of each stroke's bias at each line (m^2)."""
        self._n = np.zeros_like(self._base_y)
        self._residual_sum = np.zeros_like(self._base_y)
        self._seen: list[list[np.ndarray]] = [[] for _ in strokes]
        """Each stroke's residuals (seen minus table, m) of every ball seen, per line."""
        t_line = np.array([[s.crossing(x).t for x in GOALIE_X] for s in strokes])
        self._t_goal = np.array([s.crossing(LINES_X[-1]).t for s in strokes])
        self._t_std = np.array([[s.crossing(x).t_std for x in GOALIE_X] for s in strokes])
        self._t_std_goal = np.array([s.crossing(LINES_X[-1]).t_std for s in strokes])
        contact = np.array([s.contact_time for s in strokes])
        self._contact = np.where(np.isfinite(contact), contact, 0.0)
        flight = self._t_goal - contact
        # A stroke's ball that is late at the goal line is late in proportion along its way:
        # a speed error (encoder offsets, a slope along x) grows with the time since contact.
        with np.errstate(divide="ignore", invalid="ignore"):
            share = (t_line - contact[:, None]) / flight[:, None]
        self._t_share = np.where((flight[:, None] > 0) & np.isfinite(share), share, 1.0)
        self._t_bias_var = np.maximum(self._t_std_goal**2 - TIME_SCATTER**2, 0.0)
        self._t_bias_var = np.where(np.isfinite(self._t_bias_var), self._t_bias_var, 0.0)
        self._t_n = np.zeros(len(strokes))
        self._t_sum = np.zeros(len(strokes))

    # The goalie lines' figures, as reports show them; the goal line's are ``goal_corrections``.
    @property
    def base_y(self) -> np.ndarray:
        return self._base_y[:, : len(GOALIE_X)]

    @property
    def base_std(self) -> np.ndarray:
        return self._base_std[:, : len(GOALIE_X)]

    @property
    def n(self) -> np.ndarray:
        """Balls seen, per stroke and goalie line."""
        return self._n[:, : len(GOALIE_X)]

    @property
    def residual_sum(self) -> np.ndarray:
        return self._residual_sum[:, : len(GOALIE_X)]

    def observe(self, stroke: str, t0: float) -> Observation:
        """A new view of a ball of ``stroke``, decided (for its timing) at ``t0`` (s)."""
        j = self.names.index(stroke) if stroke in self.names else None
        contact = self._contact[j] if j is not None else 0.0
        return Observation(stroke, t0, self.timing.get(stroke), float(contact))

    def learn(self, obs: Observation) -> None:
        if obs.stroke not in self.names:
            return
        j = self.names.index(obs.stroke)
        expected = float(self._lateness()[j])
        # If it scored, its own time at the goal line says where it was along the way (under
        # encoder offsets or a slope a ball is 0.2 s off its table's time and more). A ball
        # set down again much later than expected was stopped, and the next one set down 3 s
        # after its last touch.
        late = obs.goal_late()
        scored = late is not None and abs(late - expected) <= BACK_WITHIN
        if scored:
            assert late is not None
            seen, blocked = obs.seen(LINES_X, late)
            scored = blocked is None and abs(seen[-1]) < MOUTH - MOUTH_MARGIN
        if not scored:
            seen = obs.crossings(LINES_X, expected)
        ok = np.isfinite(seen)
        self._n[j, ok] += 1
        self._residual_sum[j, ok] += seen[ok] - self._base_y[j, ok]
        if ok.any():
            self._seen[j].append(seen - self._base_y[j])
        if scored:
            assert late is not None
            self._t_n[j] += 1
            self._t_sum[j] += late

    def scatter_factor(self) -> float:
        """How much more (or less) a stroke's balls scatter from shot to shot in this game than
        the tables imply (1): the strokes played more than once say, as the variance of their
        residuals about each stroke's mean in units of that stroke's implied scatter, pooled
        with ``SCATTER_PRIOR_SHOTS`` shots' worth of the tables' word. Bumps twice as high,
        for one, make a stroke's ball land 10 cm apart from one shot to the next."""
        ss, dof = 0.0, 0
        for j, rows in enumerate(self._seen):
            if len(rows) < 2:
                continue
            r = np.array(rows)
            ok = np.isfinite(r).all(axis=0) & (self._scatter_var[j] > 0)
            if not ok.any():
                continue
            d2 = (r[:, ok] - r[:, ok].mean(axis=0)) ** 2 / self._scatter_var[j, ok]
            # The lines of one ball are one path: one degree of freedom a ball, not four.
            ss += float(d2.mean(axis=1).sum())
            dof += len(rows) - 1
        phi2 = (SCATTER_PRIOR_SHOTS + ss) / (SCATTER_PRIOR_SHOTS + dof)
        return float(np.sqrt(max(phi2, MIN_SCATTER_FACTOR**2)))

    def _corrections(self) -> tuple[np.ndarray, np.ndarray]:
        c2 = self.scatter_factor() ** 2 * self._scatter_var
        n = self._n
        denom = n * self._bias_var + c2
        mean_r = np.divide(self._residual_sum, n, out=np.zeros_like(n), where=n > 0)
        with np.errstate(divide="ignore", invalid="ignore"):
            shrink = np.where(denom > 0, n * self._bias_var / denom, 0.0)
            post_var = np.where(denom > 0, self._bias_var * c2 / denom, self._bias_var)
        return mean_r * shrink, np.sqrt(post_var + c2)

    def corrections(self) -> tuple[np.ndarray, np.ndarray]:
        """(bias (m), spread for the next shot (m)) at the goalie lines, each (strokes, 3)."""
        bias, spread = self._corrections()
        return bias[:, : len(GOALIE_X)], spread[:, : len(GOALIE_X)]

    def goal_corrections(self) -> tuple[np.ndarray, np.ndarray]:
        """(bias (m), spread (m)) at the goal line, each (strokes,)."""
        bias, spread = self._corrections()
        return bias[:, -1], spread[:, -1]

    def _lateness(self) -> np.ndarray:
        """Each stroke's lateness at the goal line learned so far (s)."""
        n, var = self._t_n, self._t_bias_var
        mean = np.divide(self._t_sum, n, out=np.zeros_like(n), where=n > 0)
        return np.asarray(mean * n * var / (n * var + TIME_SCATTER**2))

    def timing_corrections(self) -> tuple[np.ndarray, np.ndarray]:
        """(lateness (s), spread of the crossing time (s)) at the goalie lines, each
        (strokes, 3): the same posterior at the goal line as for y, shared out along the way
        in proportion to the time since contact."""
        c2 = TIME_SCATTER**2
        n, var = self._t_n, self._t_bias_var
        denom = n * var + c2
        late = self._lateness()
        post = var * c2 / denom
        table = np.where(np.isfinite(self._t_std_goal), self._t_std_goal, 0.0)
        # The spread left at the goal line, against the table's there, scales every line's.
        left = np.sqrt(post + np.minimum(c2, table**2))
        ratio = np.divide(left, table, out=np.ones_like(left), where=table > 0)
        return late[:, None] * self._t_share, self._t_std * ratio[:, None]

    @property
    def shots_seen(self) -> int:
        return int(self.n.max(axis=1).sum()) if self.n.size else 0


def _timing(table: StrokeTable) -> list[tuple[float, float]] | None:
    """The table's crossings as (x, t) in x order, if at least two lines have a finite time
    that grows with x (a ball that gets there)."""
    pts = sorted((c.x, c.t) for c in table.crossings if np.isfinite(c.t))
    ok = len(pts) >= 2 and all(b[1] > a[1] and b[0] > a[0] for a, b in pairwise(pts))
    return pts if ok else None
