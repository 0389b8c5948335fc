"""The play report: how a game went, as an offline HTML page with PNG figures.

A recorder gathers what the figures need while the game runs and saves it to the report
folder (``play.json``, ``steps.npz``), so that ``batter-report DIR`` rebuilds the page later.
One function computes each figure's data (tested); another draws it.

Goalie positions here are box centres, as in the trace (``goalie1_y`` ...): a box's y extent is
its centre ± 0.25 m.
"""

from __future__ import annotations

import html
import json
import math
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np

from batter.base.atomic import save_figure, save_npz, write_json
from batter.base.errors import BatterError
from batter.base.htmlpage import write_page
from batter.play.evaluate import format_score
from batter.robot.fsm import STATES, Robot
from batter.world.game import Game, GameResult, StepRecord
from batter.world.goalies import HALF_WIDTH
from batter.world.model import BALL_START, GOAL_LINE_X, GOALIE_X, LINES_X

FILES = ("play.json", "steps.npz", "timeline.png", "prediction.png", "paths.png", "index.html")
"""What a play report folder holds (a test holds the report to it)."""
HORIZON = 1.5
"""How far ahead the recorded goalie predictions look (s): about a shot's travel time."""
FIG_DPI = 100
TIMELINE_SIZE = (10.0, 2.6)
PREDICTION_SIZE = (10.0, 7.6)
STEPS_VERSION = 2
"""Layout of steps.npz: 2 records goalie centres, the sine part and the chase apart, and the
ball."""


class PlayRecorder:
    """Called every control step; keeps the truth and the robot's predictions.

    It only reads: the predictions are the robot's last fits as they stand (``peek_model``),
    never a refit of its own, and the goalies' sine part is their formula at the step's time, so
    a game with a report plays exactly as one without.
    """

    def __init__(self, game: Game, robot: Robot, horizon: float = HORIZON) -> None:
        self.game, self.robot, self.horizon = game, robot, horizon
        self.t: list[float] = []
        self.centre_y: list[np.ndarray] = []
        """True goalie centre y, chase included (m)."""
        self.sine_y: list[np.ndarray] = []
        """True goalie centre y without the chase: the goalies' sine alone (m)."""
        self.pred_y: list[np.ndarray] = []
        """The robot's sine model of each goalie's corner y, ``horizon`` ahead (m)."""
        self.ball: list[np.ndarray] = []
        self.state: list[int] = []

    def __call__(self, r: StepRecord) -> None:
        self.t.append(r.t)
        self.centre_y.append(np.array(r.goalie_centre_y, dtype=float))
        self.sine_y.append(self.game.goalies.sine_y(r.t) + HALF_WIDTH)
        ahead = np.array([r.t + self.horizon])
        self.pred_y.append(np.array([self.robot.peek_model(i, ahead)[0] for i in range(3)]))
        self.ball.append(np.array(r.ball, dtype=float))
        self.state.append(STATES.index(r.state) if r.state in STATES else -1)

    def save(self, out: Path, result: GameResult) -> None:
        save_npz(
            out / "steps.npz",
            version=np.array(STEPS_VERSION),
            t=np.array(self.t),
            centre_y=np.array(self.centre_y).reshape(-1, 3),
            sine_y=np.array(self.sine_y).reshape(-1, 3),
            pred_y=np.array(self.pred_y).reshape(-1, 3) + HALF_WIDTH,
            ball=np.array(self.ball).reshape(-1, 3),
            state=np.array(self.state),
            horizon=np.array(self.horizon),
        )
        play = {
            "level": result.level.name,
            "rules": result.level.rules,
            "seed": result.seed,
            "score": result.score,
            "goals": result.goals,
            "forfeited": result.forfeited,
            "sim_time": result.sim_time,
            "penalties": asdict(result.penalties),
            "balls": [
                {
                    "index": b.index,
                    "outcome": b.outcome.value,
                    "goalie": b.goalie,
                    "t_spawn": b.t_spawn,
                    "t_end": b.t_end,
                }
                for b in result.balls
            ],
            "shots": [
                {
                    "t": s.t,
                    "stroke": s.shot.stroke,
                    "clearance": s.shot.clearance,
                    "per_goalie": list(s.shot.per_goalie),
                    "predicted_centre_y": [y + HALF_WIDTH for y in s.shot.predicted_y],
                    "swung": s.swung,
                }
                for s in self.robot.shots
            ],
            "transitions": [[t, s] for t, s in self.robot.transitions],
            "strokes": {
                t.name: {
                    "t": [c.t for c in t.crossings],
                    "y": [c.y for c in t.crossings],
                    "y_std": [c.y_std for c in t.crossings],
                }
                for t in self.robot.strokes
            },
            "challenge": self._challenge(),
            "learned": self._learned(),
        }
        # A stroke's unreached line has NaN crossing times, which Python's json reads back.
        write_json(out / "play.json", play, strict=False, indent=1)

    def _challenge(self) -> dict[str, Any]:
        g = self.game
        return {
            "name": g.challenge.name,
            "encoder_offsets_rad": [float(v) for v in g.draw.encoder_offsets],
            "camera_bias_px": list(g.draw.camera.bias_px),
            "camera_tail_px": g.draw.camera.tail_px,
            "ground_tilt_deg": g.draw.terrain.tilt_deg,
            "bumps": len(g.draw.terrain.bumps),
            "estimated_camera_bias_px": list(self.robot.estimator.bias),
        }

    def _learned(self) -> list[dict[str, Any]]:
        learner = self.robot.learner
        bias, spread = learner.corrections()
        return [
            {
                "stroke": name,
                "shots_seen": int(learner.n[j].max()),
                "swings": sum(s.swung and s.shot.stroke == name for s in self.robot.shots),
                "bias_m": [float(v) for v in bias[j]],
                "spread_m": [float(v) for v in spread[j]],
                "table_spread_m": [float(v) for v in learner.base_std[j]],
            }
            for j, name in enumerate(learner.names)
        ]


# --- numbers as text ---------------------------------------------------------------------------


def num(v: float | None, fmt: str) -> str:
    """A number as text: '–' for None or NaN, and never '-0.0'."""
    if v is None or not math.isfinite(v):
        return "–"
    text = format(v, fmt)
    if text[0] in "+-" and text.lstrip("+-").strip("0.") == "":
        text = format(0.0, fmt)
    return text


# --- the FSM's timeline ------------------------------------------------------------------------


@dataclass(frozen=True)
class Span:
    state: str
    start: float
    end: float


def timeline_data(transitions: list[tuple[float, str]], t_end: float) -> list[Span]:
    """The FSM's states as time spans, from its transitions."""
    spans: list[Span] = []
    prev_t, prev_s = 0.0, "precycle"
    for t, s in transitions:
        if t > prev_t or spans == []:
            spans.append(Span(prev_s, prev_t, t))
        prev_t, prev_s = t, s
    spans.append(Span(prev_s, prev_t, t_end))
    return [s for s in spans if s.end > s.start]


def draw_timeline(spans: list[Span], balls: list[dict[str, Any]], path: Path) -> Path:
    fig, ax = plt.subplots(figsize=TIMELINE_SIZE, dpi=FIG_DPI)
    colours = dict(zip(STATES, plt.cm.Set2(np.arange(len(STATES))), strict=True))
    for s in spans:
        row = STATES.index(s.state) if s.state in STATES else len(STATES)
        ax.broken_barh(
            [(s.start, s.end - s.start)], (row - 0.4, 0.8), color=colours.get(s.state, "grey")
        )
    for b in balls:
        mark = "g^" if b["outcome"] == "scored" else "rx"
        ax.plot(float(b["t_end"]), -1, mark)
    ax.set_yticks(range(-1, len(STATES)), ["ball ends", *STATES])
    ax.set_xlabel("time (s)")
    ax.set_title("FSM states; green: goal, red: other outcomes")
    fig.tight_layout()
    save_figure(fig, path)
    plt.close(fig)
    return path


# --- goalie prediction -------------------------------------------------------------------------


@dataclass(frozen=True)
class PredictionData:
    """Each goalie's centre y predicted HORIZON ahead by the robot's sine model, aligned with
    the truth at the predicted time. The sine model predicts the goalie's sine alone: the chase
    the chooser models apart, from the ball's path, so the model's own error is measured against
    the sine alone, and the chase is shown on its own."""

    t: np.ndarray
    """Times the predictions are for (s)."""
    centre_y: np.ndarray
    """(n, 3) true centre y, chase included (m)."""
    sine_y: np.ndarray
    """(n, 3) true centre y without the chase (m)."""
    pred_y: np.ndarray
    """(n, 3) predicted centre y (m); NaN where the robot had no fit yet."""
    chase: np.ndarray
    """(n, 3) the chase offset: centre_y - sine_y (m)."""
    model_rms: np.ndarray
    """(3,) RMS of predicted - sine_y over the finite predictions (m): the model's own error."""
    total_rms: np.ndarray
    """(3,) RMS of predicted - centre_y (m): what the chase adds to it."""
    chase_max: np.ndarray
    """(3,) largest |chase| (m)."""


def _rms(err: np.ndarray) -> np.ndarray:
    ok = np.isfinite(err)
    return np.array(
        [np.sqrt(np.mean(err[ok[:, i], i] ** 2)) if ok[:, i].any() else np.nan for i in range(3)]
    )


def prediction_data(
    t: np.ndarray, centre_y: np.ndarray, sine_y: np.ndarray, pred_y: np.ndarray, horizon: float
) -> PredictionData:
    shift = round(float(horizon / np.median(np.diff(t)))) if len(t) > 1 else 0
    if shift <= 0 or shift >= len(t):
        empty = np.zeros((0, 3))
        nan = np.full(3, np.nan)
        return PredictionData(np.zeros(0), empty, empty, empty, empty, nan, nan, nan)
    truth, sine, pred = centre_y[shift:], sine_y[shift:], pred_y[:-shift]
    chase = truth - sine
    return PredictionData(
        t[shift:],
        truth,
        sine,
        pred,
        chase,
        _rms(pred - sine),
        _rms(pred - truth),
        np.max(np.abs(chase), axis=0) if len(chase) else np.zeros(3),
    )


def draw_prediction(data: PredictionData, path: Path, horizon: float) -> Path:
    fig, axes = plt.subplots(
        4,
        1,
        figsize=PREDICTION_SIZE,
        dpi=FIG_DPI,
        sharex=True,
        height_ratios=[1, 1, 1, 0.8],
        layout="constrained",
    )
    for i, ax in enumerate(axes[:3]):
        ax.plot(data.t, data.centre_y[:, i], "k-", lw=1, label="true, chase included")
        ax.plot(
            data.t, data.sine_y[:, i], "-", color="0.6", lw=2.2, alpha=0.6, label="its sine alone"
        )
        ax.plot(data.t, data.pred_y[:, i], "r--", lw=1, label=f"sine model, {horizon:.1f} s ahead")
        ax.set_ylabel(f"goalie {i + 1}\ncentre y (m)")
        ax.set_title(
            f"sine model's error {100 * data.model_rms[i]:.1f} cm RMS against the sine; "
            f"{100 * data.total_rms[i]:.1f} cm against the truth with its chase "
            f"(up to {100 * data.chase_max[i]:.0f} cm)",
            fontsize=8,
            loc="right",
        )
    fig.legend(*axes[0].get_legend_handles_labels(), loc="outside upper center", ncol=3, fontsize=8)
    for i in range(3):
        axes[3].plot(data.t, data.chase[:, i], lw=1, label=f"goalie {i + 1}")
    axes[3].axhline(0, color="0.7", lw=0.6)
    axes[3].set_ylabel("chase offset\n(m)")
    axes[3].set_title(
        "the chase: true centre less its sine (the chooser models it apart)",
        fontsize=8,
        loc="right",
    )
    axes[3].legend(fontsize=7, loc="upper left", ncol=3)
    axes[-1].set_xlabel("time the prediction is for (s)")
    save_figure(fig, path)
    plt.close(fig)
    return path


# --- shots -------------------------------------------------------------------------------------


@dataclass(frozen=True)
class ShotRow:
    """One shot the robot set up: what it expected, and what happened."""

    t: float
    """Decision time (s)."""
    ball: int
    """The ball it was for (1..10; 0 if none was in play)."""
    outcome: str
    """How that ball ended, on its last swing; 'given up' for a shot not swung; 'set up
    again' for a swing after which the ball came back to the robot."""
    stroke: str
    clearance: float
    per_goalie: tuple[float, ...]
    swung: bool
    table_y: tuple[float, ...]
    """The stroke table's crossing y at each goalie line (m)."""
    real_y: tuple[float, ...]
    """Where the ball really crossed each goalie line (m); NaN if it did not."""
    predicted_y: tuple[float, ...]
    """Each goalie's centre y the chooser predicted for the crossing, chase included (m)."""
    true_y: tuple[float, ...]
    """Each goalie's true centre y when the ball was due at its line (m)."""


def ball_of(balls: list[dict[str, Any]], t: float) -> dict[str, Any] | None:
    """The ball in play at ``t``."""
    for b in balls:
        if b["t_spawn"] <= t < b["t_end"]:
            return b
    return None


def crossings(t: np.ndarray, ball: np.ndarray, t0: float, t1: float) -> np.ndarray:
    """Where the ball's path between t0 and t1 (exclusive: at t1 a new ball stands at the start)
    first crosses each goalie line, interpolated between control steps (m); NaN if not."""
    keep = (t >= t0) & (t < t1)
    xy = ball[keep, :2]
    out = np.full(len(GOALIE_X), np.nan)
    for i, x in enumerate(GOALIE_X):
        k = np.flatnonzero((xy[:-1, 0] < x) & (xy[1:, 0] >= x))
        if k.size:
            a, b = xy[k[0]], xy[k[0] + 1]
            out[i] = a[1] + (b[1] - a[1]) * (x - a[0]) / (b[0] - a[0])
    return out


def shot_rows(
    play: dict[str, Any], t: np.ndarray, centre_y: np.ndarray, ball: np.ndarray
) -> list[ShotRow]:
    rows = []
    strokes = play["strokes"]
    shots = play["shots"]
    balls = play["balls"]
    for k, s in enumerate(shots):
        table = strokes.get(s["stroke"], {})
        cross_t = table.get("t", [np.nan] * 4)
        b = ball_of(balls, s["t"])
        later = [
            o
            for o in shots[k + 1 :]
            if o["swung"] and b is not None and ball_of(balls, o["t"]) is b
        ]
        if not s["swung"]:
            outcome = "given up"
        elif b is None:
            outcome = "–"
        elif later:
            outcome = "set up again"
        else:
            outcome = b["outcome"] + (
                f" by goalie {b['goalie']}" if b["outcome"] == "blocked" else ""
            )
        truth = []
        for i in range(3):
            k_t = int(np.searchsorted(t, s["t"] + cross_t[i])) if math.isfinite(cross_t[i]) else -1
            truth.append(
                float(centre_y[min(k_t, len(t) - 1), i]) if len(t) and k_t >= 0 else math.nan
            )
        end = (later[0]["t"] if later else b["t_end"]) if b is not None else s["t"]
        real = crossings(t, ball, s["t"], end) if s["swung"] else np.full(3, np.nan)
        rows.append(
            ShotRow(
                s["t"],
                b["index"] if b is not None else 0,
                outcome,
                s["stroke"],
                s["clearance"],
                tuple(s["per_goalie"]),
                s["swung"],
                tuple(table.get("y", [np.nan] * 4)[:3]),
                tuple(float(v) for v in real),
                tuple(s["predicted_centre_y"]),
                tuple(truth),
            )
        )
    return rows


# --- ball paths --------------------------------------------------------------------------------


@dataclass(frozen=True)
class ShotPath:
    """One swing's ball from above, against its table's fan."""

    label: str
    path: np.ndarray
    """(k, 2) the ball's xy from the decision until the ball ended (m)."""
    fan_x: np.ndarray
    """(5,) x of the fan's points: the ball's start, then each line (m)."""
    fan_y: np.ndarray
    """(5,) the table's mean crossing y there (m)."""
    fan_std: np.ndarray
    """(5,) the table's σ there (m); 0 at the start."""


def shot_paths(play: dict[str, Any], t: np.ndarray, ball: np.ndarray) -> list[ShotPath]:
    out = []
    shots = [s for s in play["shots"] if s["swung"]]
    for k, s in enumerate(shots):
        b = ball_of(play["balls"], s["t"])
        if b is None:
            continue
        nxt = [o["t"] for o in shots[k + 1 :] if ball_of(play["balls"], o["t"]) is b]
        end = nxt[0] if nxt else b["t_end"]
        keep = (t >= s["t"]) & (t < end)
        table = play["strokes"].get(s["stroke"], {})
        ys = [float(BALL_START[1]), *table.get("y", [np.nan] * 4)]
        sd = [0.0, *table.get("y_std", [np.nan] * 4)]
        outcome = b["outcome"] if not nxt else "set up again"
        out.append(
            ShotPath(
                f"ball {b['index']}: {s['stroke']}, {outcome}",
                ball[keep, :2],
                np.array([float(BALL_START[0]), *LINES_X]),
                np.array(ys, dtype=float),
                np.array(sd, dtype=float),
            )
        )
    return out


def draw_shot_paths(paths: list[ShotPath], path: Path) -> Path:
    cols = 3
    rows = max(1, math.ceil(len(paths) / cols))
    fig, axes = plt.subplots(
        rows,
        cols,
        figsize=(11.0, 2.3 * rows + 0.6),
        dpi=FIG_DPI,
        sharex=True,
        sharey=True,
        layout="constrained",
        squeeze=False,
    )
    for ax, p in zip(axes.flat, paths, strict=False):
        ax.set_facecolor("#e6f0e4")
        for x in GOALIE_X:
            ax.axvline(x, color="0.6", lw=0.6, ls="--")
        ax.plot([GOAL_LINE_X, GOAL_LINE_X], [-1.05, 1.1], color=(0.4, 0.3, 0.2), lw=2)
        ok = np.isfinite(p.fan_y)
        x, y, s = p.fan_x[ok], p.fan_y[ok], np.nan_to_num(p.fan_std[ok])
        ax.fill_between(
            x, y - 2 * s, y + 2 * s, color="C0", alpha=0.3, lw=0, label="its table: mean ± 2σ"
        )
        ax.errorbar(x[1:], y[1:], yerr=2 * s[1:], fmt="o", ms=2.5, color="C0", capsize=2, lw=0.8)
        scored = "scored" in p.label
        ax.plot(
            p.path[:, 0],
            p.path[:, 1],
            "-",
            color="C2" if scored else "C3",
            lw=1.0,
            label="the ball",
        )
        ax.set_title(p.label, fontsize=8)
        ax.set_xlim(-1.3, 3.9)
        ax.set_ylim(-1.3, 1.3)
        ax.set_aspect("equal")
    for ax in axes.flat[len(paths) :]:
        ax.set_axis_off()
    if paths:
        fig.legend(
            *axes[0, 0].get_legend_handles_labels(), loc="outside upper right", ncol=2, fontsize=8
        )
    for ax in axes[-1]:
        ax.set_xlabel("x (m)", fontsize=8)
    for ax in axes[:, 0]:
        ax.set_ylabel("y (m)", fontsize=8)
    fig.suptitle(
        "Each swing's ball from above (green scored, red not) against its table's fan",
        fontsize=10,
        x=0.02,
        ha="left",
    )
    save_figure(fig, path)
    plt.close(fig)
    return path


# --- the page ----------------------------------------------------------------------------------


def _challenge_html(play: dict[str, Any]) -> str:
    """The challenge the game was played under and what the robot learned of its strokes."""
    ch = play.get("challenge")
    if not ch:
        return ""
    enc = ", ".join(num(1e3 * v, "+.1f") for v in ch["encoder_offsets_rad"])
    rows = "".join(
        f"<tr><td>{html.escape(r['stroke'])}</td><td>{r.get('swings', '–')}</td><td>{r['shots_seen']}</td>"
        f"<td>{', '.join(num(100 * v, '+.1f') for v in r['bias_m'])}</td>"
        f"<td>{', '.join(num(100 * v, '.1f') for v in r['table_spread_m'])} &rarr; "
        f"{', '.join(num(100 * v, '.1f') for v in r['spread_m'])}</td></tr>"
        for r in play.get("learned", [])
    )
    bx, by = ch["camera_bias_px"]
    ex, ey = ch["estimated_camera_bias_px"]
    return f"""<h2>Challenge: {html.escape(ch["name"])}</h2>
<p>Encoder offsets (mrad): {enc}. Camera bias ({num(bx, ".2f")}, {num(by, ".2f")}) px, tails {ch["camera_tail_px"]} px;
the robot estimated ({num(ex, ".2f")}, {num(ey, ".2f")}) px. Ground: {ch["ground_tilt_deg"]}&deg; slope, {ch["bumps"]} bumps.</p>
<h3>What the robot learned of its strokes</h3>
<p>"Swings" are the swings of each stroke; "balls seen" are those of its balls the camera
followed to a goalie line and the robot learned from. A ball blocked before the first line, one
lost from view, and the last swing's ball (still being watched when the game ended) teach
nothing, so the two counts can differ.</p>
<table><tr><th>stroke</th><th>swings</th><th>balls seen</th><th>bias at the goalie lines (cm)</th>
<th>spread, table &rarr; now (cm)</th></tr>{rows}</table>"""


def _lines(values: list[str]) -> str:
    """One line per goalie, numbered."""
    return "<br>".join(f"{i + 1}: {v}" for i, v in enumerate(values))


def _shots_html(rows: list[ShotRow]) -> str:
    def vs(a: tuple[float, ...], b: tuple[float, ...]) -> str:
        return _lines([f"{num(p, '+.2f')} vs {num(q, '+.2f')}" for p, q in zip(a, b, strict=True)])

    left = " style='text-align:left'"
    body = "".join(
        f"<tr><td>{r.ball or '–'}</td><td>{num(r.t, '.2f')}</td>"
        f"<td{left}>{html.escape(r.stroke)}</td><td{left}>{html.escape(r.outcome)}</td>"
        f"<td>{num(r.clearance, '.3f')}</td>"
        f"<td>{_lines([num(c, '.2f') for c in r.per_goalie])}</td>"
        f"<td>{vs(r.table_y, r.real_y)}</td><td>{vs(r.predicted_y, r.true_y)}</td></tr>"
        for r in rows
    )
    return (
        "<h2>Shots</h2><p>Every shot the robot set up, in order, for goalies 1, 2 and 3. Ball y "
        "at each goalie line: the stroke table's mean against where the ball really crossed. "
        "Goalie centre y when the ball was due at its line: the chooser's prediction (chase "
        "included) against the truth. A shot whose hole closed during the setup is given up, "
        "and the ball waits for the next.</p>"
        "<table><tr><th>ball</th><th>t (s)</th><th>stroke</th><th>outcome</th>"
        "<th>clearance (m)</th><th>clearance per goalie (m)</th>"
        "<th>ball y at the goalie line:<br>table vs real (m)</th>"
        "<th>goalie centre y:<br>predicted vs true (m)</th></tr>"
        f"{body}</table>"
    )


def load_steps(out: Path) -> dict[str, np.ndarray]:
    try:
        z = np.load(out / "steps.npz")
    except (OSError, ValueError) as e:
        raise BatterError(f"cannot read {out / 'steps.npz'}: {e}") from None
    if "version" not in z.files or int(z["version"]) != STEPS_VERSION:
        raise BatterError(
            f"{out / 'steps.npz'} was written by another version of batter-play; play the game "
            "again with --report"
        )
    return {k: z[k] for k in z.files}


def build_play_report(out: Path, shown: Path | None = None) -> Path:
    """Write ``out/index.html`` from the game ``out`` holds; ``shown`` is the folder the page
    names as its own (default ``out``): a game's report is staged before it moves there."""
    out = Path(out)
    home = Path(shown) if shown is not None else out
    if not (out / "play.json").is_file():
        raise BatterError(f"{out} holds no game (play.json)")
    play: dict[str, Any] = json.loads((out / "play.json").read_text())
    z = load_steps(out)
    t, horizon = z["t"], float(z["horizon"])
    draw_timeline(
        timeline_data([(a, b) for a, b in play["transitions"]], float(play["sim_time"])),
        play["balls"],
        out / "timeline.png",
    )
    pdata = prediction_data(t, z["centre_y"], z["sine_y"], z["pred_y"], horizon)
    draw_prediction(pdata, out / "prediction.png", horizon)
    paths = shot_paths(play, t, z["ball"])
    draw_shot_paths(paths, out / "paths.png")
    balls = "".join(
        f"<tr><td>{b['index']}</td><td style='text-align:left'>{b['outcome']}{' by goalie ' + str(b['goalie']) if b['outcome'] == 'blocked' else ''}</td>"
        f"<td>{b['t_spawn']:.2f}</td><td>{b['t_end']:.2f}</td></tr>"
        for b in play["balls"]
    )
    pen = play["penalties"]
    pen_rows = "".join(
        f"<tr><td>{html.escape(k)}</td><td>{num(v, '.3f')}</td></tr>" for k, v in pen.items()
    )
    swung = sum(s["swung"] for s in play["shots"])
    body = f"""
<p>Level <b>{play["level"]}</b>, rules <b>{play["rules"]}</b>, seed {play["seed"]}:
<b>score {format_score(play["score"])}/100</b>, {play["goals"]} goals{", forfeited" if play["forfeited"] else ""};
{len(play["shots"])} shots set up, {swung} swung. Rebuild this page with <code>batter-report {html.escape(str(home))}</code>.</p>
<h2>Balls</h2><table><tr><th>ball</th><th>outcome</th><th>spawned (s)</th><th>ended (s)</th></tr>{balls}</table>
<h2>FSM states</h2><img src="timeline.png" alt="timeline">
{_shots_html(shot_rows(play, t, z["centre_y"], z["ball"]))}
<h2>Ball paths</h2><img src="paths.png" alt="each shot's ball from above">
<h2>Goalie prediction</h2>
<p>Goalie positions are box centres, as in the trace. The robot's sine model predicts each
goalie's sine; under the final rules a goalie also chases the ball, which the chooser models
apart from the ball's path. So the model's own error is against the sine alone, and the chase
is drawn on its own below.</p>
<img src="prediction.png" alt="prediction">
<h2>Penalties (points)</h2><table>{pen_rows}</table>
{_challenge_html(play)}
"""
    write_page(
        out / "index.html", f"Game: {play['level']} ({play['rules']}), seed {play['seed']}", body
    )
    return out / "index.html"
