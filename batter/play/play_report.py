"""The play report: how a game went, as an offline HTML page with PNG figures.

A recorder gathers what the figures need while the game runs and saves it to the report
folder (``play.json``, ``steps.npz``), so that ``batter-report DIR`` rebuilds the page later.
"""

from __future__ import annotations

import html
import json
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
from batter.robot.fsm import STATES, Robot
from batter.world.game import Game, GameResult, StepRecord

HORIZON = 1.5
"""How far ahead the recorded goalie predictions look (s): about a shot's travel time."""
FIG_DPI = 100
TIMELINE_SIZE = (10.0, 2.6)
PREDICTION_SIZE = (10.0, 6.0)


class PlayRecorder:
    """Called every control step; keeps the truth and the robot's predictions.

    It only reads: the predictions are the robot's last fits as they stand (``peek_model``),
    never a refit of its own, so a game with a report plays exactly as one without.
    """

    def __init__(self, game: Game, robot: Robot, horizon: float = HORIZON) -> None:
        self.game, self.robot, self.horizon = game, robot, horizon
        self.t: list[float] = []
        self.true_y: list[np.ndarray] = []
        self.pred_y: list[np.ndarray] = []
        self.state: list[int] = []

    def __call__(self, r: StepRecord) -> None:
        self.t.append(r.t)
        self.true_y.append(self.game.goalies.corner_y(r.t))
        ahead = np.array([r.t + self.horizon])
        self.pred_y.append(np.array([self.robot.peek_model(i, ahead)[0] for i in range(3)]))
        self.state.append(STATES.index(r.state) if r.state in STATES else -1)

    def save(self, out: Path, result: GameResult) -> None:
        save_npz(
            out / "steps.npz",
            t=np.array(self.t),
            true_y=np.array(self.true_y),
            pred_y=np.array(self.pred_y),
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
                    "predicted_y": list(s.shot.predicted_y),
                    "swung": s.swung,
                }
                for s in self.robot.shots
            ],
            "transitions": [[t, s] for t, s in self.robot.transitions],
            "strokes": {t.name: [c.t for c in t.crossings[:3]] for t in self.robot.strokes},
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
                "bias_m": [float(v) for v in bias[j]],
                "spread_m": [float(v) for v in spread[j]],
                "table_spread_m": [float(v) for v in learner.base_std[j]],
            }
            for j, name in enumerate(learner.names)
        ]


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


@dataclass(frozen=True)
class PredictionData:
    """Goalie y predicted HORIZON ahead, aligned with the truth at the predicted time."""

    t: np.ndarray
    """Times the predictions are for (s)."""
    true_y: np.ndarray
    """(n, 3) true corner y (m)."""
    pred_y: np.ndarray
    """(n, 3) predicted corner y (m); NaN where the robot had no fit yet."""
    rms: np.ndarray
    """(3,) RMS error over the finite predictions (m)."""


def prediction_data(
    t: np.ndarray, true_y: np.ndarray, pred_y: np.ndarray, horizon: float
) -> PredictionData:
    shift = round(float(horizon / np.median(np.diff(t)))) if len(t) > 1 else 0
    if shift <= 0 or shift >= len(t):
        empty = np.zeros((0, 3))
        return PredictionData(np.zeros(0), empty, empty, np.full(3, np.nan))
    target_t = t[shift:]
    truth = true_y[shift:]
    pred = pred_y[:-shift]
    err = pred - truth
    ok = np.isfinite(err)
    rms = np.array(
        [np.sqrt(np.mean(err[ok[:, i], i] ** 2)) if ok[:, i].any() else np.nan for i in range(3)]
    )
    return PredictionData(target_t, truth, pred, rms)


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


def draw_prediction(data: PredictionData, path: Path, horizon: float) -> Path:
    fig, axes = plt.subplots(3, 1, figsize=PREDICTION_SIZE, dpi=FIG_DPI, sharex=True)
    for i, ax in enumerate(axes):
        ax.plot(data.t, data.true_y[:, i], "k-", lw=1, label="true")
        ax.plot(data.t, data.pred_y[:, i], "r--", lw=1, label=f"predicted {horizon:.1f} s ahead")
        ax.set_ylabel(f"goalie {i + 1} y (m)")
        ax.set_title(f"RMS error {data.rms[i] * 100:.1f} cm", fontsize=9, loc="right")
    axes[0].legend(fontsize=8, loc="upper left")
    axes[-1].set_xlabel("time (s)")
    fig.tight_layout()
    save_figure(fig, path)
    plt.close(fig)
    return path


def shot_rows(play: dict[str, Any], t: np.ndarray, true_y: np.ndarray) -> list[dict[str, Any]]:
    """Each shot: stroke, clearance, and the goalies' predicted against true y at the crossings."""
    rows = []
    strokes = play["strokes"]
    for s in play["shots"]:
        crossing = strokes.get(s["stroke"], [np.nan] * 3)
        truth = []
        for i in range(3):
            tc = s["t"] + crossing[i]
            k = int(np.searchsorted(t, tc))
            truth.append(float(true_y[min(k, len(t) - 1), i]) if len(t) else np.nan)
        rows.append({**s, "true_y": truth})
    return rows


def _challenge_html(play: dict[str, Any]) -> str:
    """The challenge the game was played under and what the robot learned of its strokes."""
    ch = play.get("challenge")
    if not ch:
        return ""
    enc = ", ".join(f"{1e3 * v:+.1f}" for v in ch["encoder_offsets_rad"])
    rows = "".join(
        f"<tr><td>{html.escape(r['stroke'])}</td><td>{r['shots_seen']}</td>"
        f"<td>{', '.join(f'{100 * v:+.1f}' for v in r['bias_m'])}</td>"
        f"<td>{', '.join(f'{100 * v:.1f}' for v in r['table_spread_m'])} &rarr; "
        f"{', '.join(f'{100 * v:.1f}' for v in r['spread_m'])}</td></tr>"
        for r in play.get("learned", [])
    )
    bx, by = ch["camera_bias_px"]
    ex, ey = ch["estimated_camera_bias_px"]
    return f"""<h2>Challenge: {html.escape(ch["name"])}</h2>
<p>Encoder offsets (mrad): {enc}. Camera bias ({bx:.2f}, {by:.2f}) px, tails {ch["camera_tail_px"]} px;
the robot estimated ({ex:.2f}, {ey:.2f}) px. Ground: {ch["ground_tilt_deg"]}&deg; slope, {ch["bumps"]} bumps.</p>
<h3>What the robot learned of its strokes</h3>
<table><tr><th>stroke</th><th>shots seen</th><th>bias at the goalie lines (cm)</th>
<th>spread, table &rarr; now (cm)</th></tr>{rows}</table>"""


def build_play_report(out: Path) -> Path:
    out = Path(out)
    if not (out / "play.json").is_file():
        raise BatterError(f"{out} holds no game (play.json)")
    play: dict[str, Any] = json.loads((out / "play.json").read_text())
    z = np.load(out / "steps.npz")
    t, true_y, pred_y, horizon = z["t"], z["true_y"], z["pred_y"], float(z["horizon"])
    draw_timeline(
        timeline_data([(a, b) for a, b in play["transitions"]], float(play["sim_time"])),
        play["balls"],
        out / "timeline.png",
    )
    pdata = prediction_data(t, true_y, pred_y, horizon)
    draw_prediction(pdata, out / "prediction.png", horizon)
    balls = "".join(
        f"<tr><td>{b['index']}</td><td>{b['outcome']}{' by goalie ' + str(b['goalie']) if b['outcome'] == 'blocked' else ''}</td>"
        f"<td>{b['t_spawn']:.2f}</td><td>{b['t_end']:.2f}</td></tr>"
        for b in play["balls"]
    )
    shots = "".join(
        f"<tr><td>{s['t']:.2f}</td><td>{html.escape(s['stroke'])}</td><td>{s['clearance']:.3f}</td>"
        f"<td>{' / '.join(f'{c:.2f}' for c in s['per_goalie'])}</td>"
        f"<td>{' / '.join(f'{p:+.2f} vs {q:+.2f}' for p, q in zip(s['predicted_y'], s['true_y'], strict=True))}</td>"
        f"<td>{'yes' if s['swung'] else 'given up'}</td></tr>"
        for s in shot_rows(play, t, true_y)
    )
    pen = play["penalties"]
    pen_rows = "".join(
        f"<tr><td>{html.escape(k)}</td><td>{v:.3f}</td></tr>" for k, v in pen.items()
    )
    body = f"""
<p>Level <b>{play["level"]}</b>, rules <b>{play["rules"]}</b>, seed {play["seed"]}:
<b>score {play["score"]:.2f}/100</b>, {play["goals"]} goals{", forfeited" if play["forfeited"] else ""}.</p>
<h2>Balls</h2><table><tr><th>ball</th><th>outcome</th><th>spawned (s)</th><th>ended (s)</th></tr>{balls}</table>
<h2>FSM states</h2><img src="timeline.png" alt="timeline">
<h2>Goalie prediction</h2><img src="prediction.png" alt="prediction">
<h2>Shots</h2><table><tr><th>t (s)</th><th>stroke</th><th>clearance (m)</th><th>per goalie (m)</th>
<th>goalie y at crossing, predicted vs true (m)</th><th>swung</th></tr>{shots}</table>
<h2>Penalties (points)</h2><table>{pen_rows}</table>
{_challenge_html(play)}
"""
    write_page(
        out / "index.html", f"Game: {play['level']} ({play['rules']}), seed {play['seed']}", body
    )
    return out / "index.html"
