"""Figures of ball paths: one function computes each figure's data, another draws it."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np

from batter.base.atomic import save_figure
from batter.world.model import BALL_START, FLOOR_HALF, GOAL_LINE_X, GOALIE_X
from stroke_search.engine.outcomes import RolloutResult

FIG_DPI = 100
FAN_SIZE = (9.0, 4.5)
"""Inches: 900 x 450 px at FIG_DPI."""


@dataclass(frozen=True)
class FanData:
    """Ball paths of several strokes seen from above."""

    names: tuple[str, ...]
    paths: tuple[tuple[np.ndarray, ...], ...]
    """Per stroke, per rollout, (k, 2) xy positions (m)."""
    crossings: tuple[np.ndarray, ...]
    """Per stroke, (R, 4) crossing y at x = 2.0, 2.5, 3.0, 3.25 (m)."""


def fan_data(names: list[str], results: list[RolloutResult], max_paths: int = 32) -> FanData:
    paths = tuple(tuple(p[:, :2] for p in r.paths[:max_paths] if len(p)) for r in results)
    return FanData(tuple(names), paths, tuple(r.cross_y for r in results))


def draw_field(ax: plt.Axes) -> None:
    fx, fy = FLOOR_HALF
    ax.add_patch(plt.Rectangle((-fx, -fy), 2 * fx, 2 * fy, fill=True, color="#dfeedd", zorder=0))
    for i, x in enumerate(GOALIE_X):
        ax.axvline(x, color="0.55", lw=0.8, ls="--", zorder=1)
        ax.text(x, fy - 0.15, f"goalie {i + 1}", ha="center", va="top", fontsize=7, color="0.35")
    ax.plot([GOAL_LINE_X, GOAL_LINE_X], [-1.1, 1.15], color=(0.4, 0.3, 0.2), lw=3, zorder=2)
    ax.add_patch(
        plt.Rectangle((3.25, -1.0), 0.5, 2.0, fill=False, ec=(0.4, 0.3, 0.2), lw=1, zorder=2)
    )
    ax.plot(*BALL_START[:2], "o", color="red", ms=6, zorder=5)
    ax.set_xlim(-1.5, 4.0)
    ax.set_ylim(-fy, fy)
    ax.set_aspect("equal")
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")


def draw_fan(data: FanData, path: Path, title: str = "") -> Path:
    fig, ax = plt.subplots(figsize=FAN_SIZE, dpi=FIG_DPI)
    draw_field(ax)
    colours = plt.cm.tab10(np.arange(len(data.names)) % 10)
    for name, paths, colour in zip(data.names, data.paths, colours, strict=True):
        for k, p in enumerate(paths):
            ax.plot(
                p[:, 0], p[:, 1], color=colour, lw=0.7, alpha=0.6, label=name if k == 0 else None
            )
    ax.legend(loc="lower left", fontsize=7)
    ax.set_title(title or "ball paths from above")
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    save_figure(fig, path)
    plt.close(fig)
    return path
