"""The report of many games (``batter-play --seeds A:B --report DIR``): a table and a figure.

One function computes the figure's data (tested), another draws it.
"""

from __future__ import annotations

import html
import math
from dataclasses import asdict, dataclass
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np

from batter.base.atomic import save_figure, write_json
from batter.base.htmlpage import write_page
from batter.play.evaluate import GameRow, GameSpec, format_score
from batter.world.referee import MAX_BALLS

OUTCOME_COLOURS = {
    "goals": "#3a923a",
    "blocked": "#c0392b",
    "wide": "#e6a23c",
    "unplayed": "#9e9e9e",
}


@dataclass(frozen=True)
class GamesFigure:
    """Balls of each game by how they ended, one stacked bar a seed."""

    seeds: tuple[int, ...]
    counts: dict[str, tuple[int, ...]]
    """Outcome -> balls per game, in the order of ``seeds``."""


FILES = ("games.png", "games.json", "index.html")
"""What a many-games report folder holds (a test holds the report to it)."""


def games_figure(rows: list[GameRow]) -> GamesFigure:
    return GamesFigure(
        tuple(r.seed for r in rows),
        {k: tuple(int(getattr(r, k)) for r in rows) for k in OUTCOME_COLOURS},
    )


def draw_games(data: GamesFigure, path: Path) -> Path:
    fig, ax = plt.subplots(figsize=(max(6.0, 0.32 * len(data.seeds) + 2), 3.2), dpi=100)
    x = np.arange(len(data.seeds))
    bottom = np.zeros(len(data.seeds))
    for k, colour in OUTCOME_COLOURS.items():
        v = np.array(data.counts[k], dtype=float)
        ax.bar(x, v, bottom=bottom, color=colour, label=k, width=0.8)
        bottom += v
    many = len(data.seeds) > 20
    ax.set_xticks(x, [str(s) for s in data.seeds], fontsize=7, rotation=90 if many else 0)
    ax.set_xlabel("seed")
    ax.set_ylabel("balls")
    ax.set_ylim(0, MAX_BALLS + 0.5)
    ax.legend(fontsize=7, ncol=4, loc="upper center", bbox_to_anchor=(0.5, 1.18), frameon=False)
    fig.tight_layout()
    save_figure(fig, path)
    plt.close(fig)
    return path


def build_games_report(out: Path, spec: GameSpec, rows: list[GameRow]) -> Path:
    out.mkdir(parents=True, exist_ok=True)
    draw_games(games_figure(rows), out / "games.png")
    write_json(
        out / "games.json",
        {
            "level": spec.level,
            "rules": spec.rules,
            "challenge": spec.challenge.name,
            "strokes": list(spec.strokes),
            "games": [
                {
                    k: (v if not isinstance(v, float) or math.isfinite(v) else None)
                    for k, v in asdict(r).items()
                }
                for r in rows
            ],
        },
    )
    scores = [r.score for r in rows]
    head = "".join(
        f"<th>{h}</th>"
        for h in (
            "seed",
            "score",
            "goals",
            "blocked",
            "wide",
            "unplayed",
            "penalties",
            "first shot (s)",
        )
    )
    body = "".join(
        f"<tr><td>{r.seed}</td><td>{format_score(r.score)}</td><td>{r.goals}</td>"
        f"<td>{r.blocked}</td><td>{r.wide}</td><td>{r.unplayed}</td><td>{r.penalties:.2f}</td>"
        f"<td>{f'{r.first_shot:.2f}' if math.isfinite(r.first_shot) else 'never'}</td></tr>"
        for r in rows
    )
    page = out / "index.html"
    write_page(
        page,
        f"{len(rows)} games on {spec.level}",
        f"<p>Level <b>{html.escape(spec.level)}</b>, rules {html.escape(spec.rules)}, challenge "
        f"{html.escape(spec.challenge.name)}, strokes {html.escape(' '.join(spec.strokes))}. "
        f"Mean score <b>{format_score(float(np.mean(scores)))}</b>, minimum "
        f"<b>{format_score(min(scores))}</b> over seeds {rows[0].seed} to {rows[-1].seed}. Each "
        "game is the one <code>batter-play --seed S</code> plays with the same options.</p>"
        "<img src='games.png' alt='balls by outcome, per seed'>"
        f"<table><tr>{head}</tr>{body}</table>",
    )
    return page


def rebuild_games_report(out: Path) -> Path:
    """``batter-report`` on a many-games folder: the page again from its ``games.json``."""
    import json

    from batter.base.errors import BatterError
    from batter.world.challenges import get_challenge

    try:
        d = json.loads((out / "games.json").read_text())
        spec = GameSpec(
            str(d["level"]), str(d["rules"]), 0, tuple(d["strokes"]), get_challenge(d["challenge"])
        )
        rows = [
            GameRow(**{**g, "first_shot": math.nan if g["first_shot"] is None else g["first_shot"]})
            for g in d["games"]
        ]
    except (OSError, ValueError, KeyError, TypeError, BatterError) as e:
        raise BatterError(f"{out / 'games.json'} is damaged: {e}") from None
    return build_games_report(out, spec, rows)
