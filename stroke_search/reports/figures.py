"""Figures of ball paths: one function computes each figure's data, another draws it.

* the fan: ball paths of several strokes seen from above, the winner drawn last and marked,
  each stroke's target on the goal line;
* the crossings: where the balls cross each goalie line and the goal line, one row a stroke,
  with mean ± σ, the target and the posts.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np

from batter.base.atomic import save_figure
from batter.world.model import BALL_START, FLOOR_HALF, GOAL_LINE_X, GOALIE_X, LINES_X
from stroke_search.engine.outcomes import RolloutResult

FIG_DPI = 100
FAN_WIDTH = 10.0
"""Inches (1000 px at FIG_DPI); the height follows the y range the balls use."""
FAN_X = (-1.4, 3.95)
"""x range of the fan (m): from behind the ball's start to the back of the goal."""
POSTS_Y = ((-1.1, -1.05), (1.1, 1.15))
"""y extent of the right and the left goal post (m), as scene.xml places them (a test checks);
the goal mouth is between them."""
MARGIN = 0.12
"""Room around what a figure shows (m)."""
MAX_NAMES_IN_LEGEND = 12


def _colours(n: int) -> np.ndarray:
    return plt.cm.tab10(np.arange(n) % 10)


def _finite(values: list[float]) -> list[float]:
    return [v for v in values if v is not None and math.isfinite(v)]


@dataclass(frozen=True)
class FanData:
    """Ball paths of several strokes seen from above."""

    names: tuple[str, ...]
    paths: tuple[tuple[np.ndarray, ...], ...]
    """Per stroke, per rollout, (k, 2) xy positions (m)."""
    crossings: tuple[np.ndarray, ...]
    """Per stroke, (R, 4) crossing y at x = 2.0, 2.5, 3.0, 3.25 (m)."""
    mean_paths: tuple[np.ndarray, ...]
    """Per stroke, (5, 2): the ball's start, then the mean crossing at each line (m); rows of
    lines no rollout reached are NaN."""
    targets: tuple[float | None, ...]
    """Per stroke, the goal-line y it aims at (m), or None."""
    winner: int | None
    """The stroke marked as the winner, drawn last; None marks none."""
    order: tuple[int, ...]
    """The order the strokes are drawn in: the winner last, on top."""
    ylim: tuple[float, float]
    """y range shown (m): every path, target and goal post, with a margin."""
    means: tuple[int, ...] = ()
    """Strokes whose mean path is drawn over every path (the winner's always is)."""


def fan_data(
    names: list[str],
    results: list[RolloutResult],
    max_paths: int = 32,
    targets: list[float | None] | None = None,
    winner: int | None = None,
    means: bool = False,
) -> FanData:
    """``means``: draw every stroke's mean path over all the paths, so that a stroke drawn
    under the winner still shows."""
    paths = tuple(tuple(p[:, :2] for p in r.paths[:max_paths] if len(p)) for r in results)
    tg = tuple(targets) if targets is not None else tuple(None for _ in names)
    mean_paths = []
    for r in results:
        rows = [BALL_START[:2]]
        for i, x in enumerate(LINES_X):
            y = r.cross_y[:, i]
            ok = np.isfinite(y)
            rows.append(np.array([x, float(y[ok].mean()) if ok.any() else np.nan]))
        mean_paths.append(np.array(rows))
    order = [i for i in range(len(names)) if i != winner] + ([winner] if winner is not None else [])
    ys = [float(BALL_START[1]), *(y for lo, hi in POSTS_Y for y in (lo, hi))]
    ys += _finite([t for t in tg if t is not None])
    for ps in paths:
        for p in ps:
            inside = p[(p[:, 0] >= FAN_X[0]) & (p[:, 0] <= FAN_X[1])]
            if len(inside):
                ys += [float(inside[:, 1].min()), float(inside[:, 1].max())]
    lo = max(min(ys) - MARGIN, -FLOOR_HALF[1])
    hi = min(max(ys) + MARGIN, FLOOR_HALF[1])
    return FanData(
        tuple(names),
        paths,
        tuple(r.cross_y for r in results),
        tuple(mean_paths),
        tg,
        winner,
        tuple(order),
        (lo, hi),
        tuple(range(len(names))) if means else (),
    )


def draw_field(ax: plt.Axes, ylim: tuple[float, float]) -> None:
    """The floor, the goalie lines, the goal line with its posts and the ball's start."""
    fx, fy = FLOOR_HALF
    ax.add_patch(plt.Rectangle((-fx, -fy), 2 * fx, 2 * fy, fill=True, color="#e6f0e4", zorder=0))
    for i, x in enumerate(GOALIE_X):
        ax.axvline(x, color="0.55", lw=0.8, ls="--", zorder=1)
        ax.text(
            x - 0.03,
            ylim[1] - 0.04,
            f"goalie {i + 1} line",
            rotation=90,
            ha="right",
            va="top",
            fontsize=7,
            color="0.35",
        )
    r_hi, l_lo = POSTS_Y[0][1], POSTS_Y[1][0]
    colour = (0.4, 0.3, 0.2)
    ax.plot(
        [GOAL_LINE_X, GOAL_LINE_X],
        [r_hi, l_lo],
        color=colour,
        lw=2.5,
        zorder=2,
        label="goal line, x = 3.25 m",
    )
    for lo, hi in POSTS_Y:
        ax.add_patch(plt.Rectangle((GOAL_LINE_X, lo), 0.05, hi - lo, color=colour, zorder=3, lw=0))
    ax.add_patch(
        plt.Rectangle(
            (GOAL_LINE_X, -1.0), 0.5, 2.0, fill=False, ec=colour, lw=0.8, ls=":", zorder=2
        )
    )
    ax.plot(*BALL_START[:2], "o", color="red", ms=6, zorder=5)
    ax.annotate(
        "ball start",
        (float(BALL_START[0]), float(BALL_START[1])),
        xytext=(0, -12),
        textcoords="offset points",
        ha="center",
        fontsize=7,
        color="0.25",
    )
    ax.set_xlim(*FAN_X)
    ax.set_ylim(*ylim)
    ax.set_aspect("equal")
    ax.set_xlabel("x (m), toward the goal")
    ax.set_ylabel("y (m), + is left")


def draw_fan(data: FanData, path: Path, title: str = "") -> Path:
    span = (data.ylim[1] - data.ylim[0]) / (FAN_X[1] - FAN_X[0])
    fig, ax = plt.subplots(
        figsize=(FAN_WIDTH, max(2.6, 7.4 * span + 1.1)), dpi=FIG_DPI, layout="constrained"
    )
    draw_field(ax, data.ylim)
    colours = _colours(len(data.names))
    many = len(data.names) > MAX_NAMES_IN_LEGEND
    for j in data.order:
        name, paths, colour = data.names[j], data.paths[j], colours[j]
        mine = j == data.winner
        label = f"{name} (winner)" if mine and "winner" not in name else name
        for k, p in enumerate(paths):
            ax.plot(
                p[:, 0],
                p[:, 1],
                color=colour,
                lw=1.2 if mine else 0.8,
                alpha=0.85 if mine else 0.5,
                zorder=4 if mine else 3,
                label=label if k == 0 and not many else None,
            )
        m = data.mean_paths[j]
        if mine:
            ax.plot(
                m[:, 0],
                m[:, 1],
                color="black",
                lw=1.8,
                ls="--",
                zorder=6,
                label="winner's mean path",
            )
        elif j in data.means:
            ax.plot(m[:, 0], m[:, 1], color="black", lw=3.2, zorder=5)
            ax.plot(m[:, 0], m[:, 1], color=colour, lw=2.0, zorder=5, label=f"{name}: mean path")
        t = data.targets[j]
        if t is not None:
            ax.plot(
                GOAL_LINE_X,
                t,
                marker="*" if mine or (data.winner is None and len(data.names) == 1) else "<",
                ms=14 if mine else 8,
                mec="black",
                mfc=colour,
                zorder=7,
                ls="none",
                label=f"target y = {t:+.2f} m" if mine else None,
            )
    if data.winner is None and any(t is not None for t in data.targets):
        ax.plot([], [], "<", color="0.5", mec="black", ls="none", label="each stroke's target")
    ax.legend(loc="upper left", bbox_to_anchor=(1.01, 1.0), fontsize=8, frameon=False)
    ax.set_title(title or "ball paths from above", fontsize=10)
    path.parent.mkdir(parents=True, exist_ok=True)
    save_figure(fig, path)
    plt.close(fig)
    return path


LINE_NAMES = ("goalie 1 line", "goalie 2 line", "goalie 3 line", "goal line")


@dataclass(frozen=True)
class CrossingData:
    """Where each stroke's balls cross each line: one row a stroke in every line's panel."""

    lines: tuple[float, ...]
    names: tuple[str, ...]
    ys: tuple[tuple[np.ndarray, ...], ...]
    """ys[stroke][line]: the finite crossing y values (m)."""
    mean: np.ndarray
    """(strokes, lines) mean crossing y (m); NaN where no rollout crossed."""
    std: np.ndarray
    """(strokes, lines) its standard deviation σ (m)."""
    targets: tuple[float | None, ...]
    """Each stroke's goal-line target (m), or None."""
    winner: int | None
    shift: np.ndarray
    """(strokes, lines): what each row shows its values less (m). All 0 when the strokes share
    a target. When they aim at different places (a set), each row is centred on the stroke's
    own mean at the goalie lines, and on its own target at the goal line (its mean if it has
    none), so that every stroke's spread and aim show at one scale."""
    xlim: tuple[float, float]
    """The range every panel shows (m): all crossings, less their shift; with no shift, the
    target and the posts too."""
    bins: np.ndarray
    """Bin edges every histogram shares (m)."""

    @property
    def relative(self) -> bool:
        return bool(np.any(self.shift != 0))


def crossing_data(
    names: list[str],
    results: list[RolloutResult],
    targets: list[float | None] | None = None,
    winner: int | None = None,
) -> CrossingData:
    nl = len(LINES_X)
    ys = tuple(
        tuple(r.cross_y[np.isfinite(r.cross_y[:, i]), i] for i in range(nl)) for r in results
    )
    mean = np.array([[v.mean() if len(v) else np.nan for v in row] for row in ys]).reshape(-1, nl)
    std = np.array([[v.std() if len(v) else np.nan for v in row] for row in ys]).reshape(-1, nl)
    tg = tuple(targets) if targets is not None else tuple(None for _ in names)
    aims = {t for t in tg if t is not None}
    if len(aims) > 1:
        shift = np.nan_to_num(mean.copy())
        for j, t in enumerate(tg):
            if t is not None:
                shift[j, -1] = t
        every = [
            float(v) - shift[j, i]
            for j, row in enumerate(ys)
            for i, vs in enumerate(row)
            for v in vs
        ] + [0.0]
        half = max(max((abs(v) for v in every), default=0.0) + MARGIN / 3, 0.05)
        lo, hi = -half, half
    else:
        shift = np.zeros_like(mean)
        every = [float(v) for row in ys for v in row for v in v]
        every += [y for lo, hi in POSTS_Y for y in (lo, hi)]
        every += _finite([t for t in tg if t is not None])
        lo, hi = min(every) - MARGIN, max(every) + MARGIN
    sig = std[np.isfinite(std) & (std > 0)]
    width = float(np.clip(np.median(sig) / 3 if sig.size else 0.02, 0.002, 0.03))
    width = max(width, (hi - lo) / 200)
    bins = np.arange(lo, hi + width, width)
    return CrossingData(
        tuple(LINES_X), tuple(names), ys, mean, std, tg, winner, shift, (lo, hi), bins
    )


def draw_crossings(data: CrossingData, path: Path) -> Path:
    n = max(len(data.names), 1)
    fig, axes = plt.subplots(
        2,
        2,
        figsize=(11.0, 2 * (0.34 * n + 1.0)),
        dpi=FIG_DPI,
        sharex=True,
        sharey=True,
        layout="constrained",
    )
    colours = _colours(n)
    for i, ax in enumerate(axes.flat[: len(data.lines)]):
        goal = i == len(data.lines) - 1
        if data.relative:
            ax.axvline(0.0, color="black", lw=1.2, ls="--")
        elif goal:
            for lo, hi in POSTS_Y:
                ax.axvspan(lo, hi, color=(0.4, 0.3, 0.2), alpha=0.6, lw=0)
            ax.axvspan(POSTS_Y[0][1], POSTS_Y[1][0], color="#e6f0e4", zorder=0, lw=0)
        for j in range(len(data.names)):
            base = n - 1 - j  # the first stroke on top
            v = data.ys[j][i] - data.shift[j, i]
            lw = 1.6 if j == data.winner else 0.8
            if len(v):
                h, _ = np.histogram(v, data.bins)
                h = 0.8 * h / max(h.max(), 1)
                ax.stairs(
                    h + base, data.bins, baseline=base, fill=True, color=colours[j], alpha=0.75
                )
                ax.stairs(h + base, data.bins, baseline=base, color="black", lw=lw * 0.5)
                m, s = data.mean[j, i], data.std[j, i]
                d = m - data.shift[j, i]
                ax.errorbar(d, base + 0.88, xerr=s, fmt="o", ms=3, color="black", capsize=2, lw=0.8)
                right = d < 0.5 * (data.xlim[0] + data.xlim[1])
                ax.text(
                    data.xlim[1] if right else data.xlim[0],
                    base + 0.45,
                    f" {m:+.3f} ± {s:.3f} ",
                    ha="right" if right else "left",
                    va="center",
                    fontsize=7,
                    color="0.15",
                )
            else:
                ax.text(data.xlim[0], base + 0.4, "  never reached", fontsize=7, color="0.4")
            t = data.targets[j]
            if goal and t is not None and not data.relative:
                ax.plot([t, t], [base, base + 1.0], color="black", lw=1.4, ls="--")
        ax.set_title(
            f"x = {data.lines[i]} m, {LINE_NAMES[i]}"
            + (": posts shaded, dashed = target" if goal and not data.relative else ""),
            fontsize=9,
        )
        ax.set_xlim(*data.xlim)
        ax.set_ylim(-0.1, n + 0.05)
        ax.set_yticks(
            [n - 1 - j + 0.4 for j in range(n)],
            [f"{s} (winner)" if j == data.winner else s for j, s in enumerate(data.names)],
            fontsize=8,
        )
        ax.grid(axis="x", color="0.85", lw=0.5)
    for k, ax in enumerate(axes[-1]):
        ax.set_xlabel(
            ("crossing y − the stroke's target (m)" if k else "crossing y − the stroke's mean (m)")
            if data.relative
            else "crossing y (m); black bar: mean ± σ"
        )
    fig.suptitle(
        "Where the balls cross each line: a histogram of each stroke's rollouts, scaled to its "
        "peak, and their mean crossing y ± σ"
        + (
            "\neach row centred on its stroke's mean at the goalie lines, and on its target at the "
            "goal line (dashed)"
            if data.relative
            else ""
        ),
        fontsize=10,
    )
    save_figure(fig, path)
    plt.close(fig)
    return path
