"""The search report: an offline HTML page with PNG figures, built from a run folder alone.

It reads what the search handed over (``RunSummary``, the tables, ``rollouts.npz``,
``film.npz`` and the study) and runs nothing but the renderer. One function computes each
figure's data (tested); another draws it.
"""

from __future__ import annotations

import html
import math
import shlex
import time
import warnings
from collections import Counter
from dataclasses import dataclass
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np
import optuna
from matplotlib.collections import LineCollection
from optuna.trial import FrozenTrial, TrialState

from batter.base.atomic import save_figure
from batter.base.drawings import Drawings
from batter.base.errors import BatterError
from batter.base.htmlpage import write_page
from batter.strokes.table import StrokeTable, load
from batter.world.model import CONTROL_DT
from stroke_search.engine.outcomes import OUTCOME_NAMES, RolloutResult
from stroke_search.loop.candidates import FRAMES_RANGE, RANGES
from stroke_search.loop.config import PLAY_REST
from stroke_search.loop.cost import TERMS, CostWeights, stroke_cost
from stroke_search.loop.run_folder import RunFolder, RunSummary
from stroke_search.loop.study import WARM_START, open_storage, public_url
from stroke_search.loop.verdict import Standing, Verdict
from stroke_search.reports.artifacts import load_film, load_results
from stroke_search.reports.figures import (
    FIG_DPI,
    crossing_data,
    draw_crossings,
    draw_fan,
    fan_data,
)

__all__ = [
    "build_search_report",
    "crossing_data",
    "film_frames",
    "history_data",
    "importance_data",
    "outcome_counts",
    "parallel_data",
    "reason_category",
    "remeasure_data",
    "table_rows",
]

MIN_IMPORTANCE_TRIALS = 100
"""Fewer complete trials than this, and fANOVA's importances of 8 parameters are mostly noise:
the page says so, and greys them."""
FILM_OFFSETS = (-15, -6, -2, 0, 3, 10)
"""The filmstrip's frames, in control steps from the contact (0.02 s each)."""
FILM_SIZE = (270, 360)
"""Filmstrip frame height and width (px)."""
FILM_COLUMNS = 3
CONTACT_MOVE = 0.002
"""The film's contact frame: the first in which the ball has moved this far (m)."""
PARAM_UNITS = {
    "direction": "rad",
    "pitch": "rad",
    "roll": "rad",
    "along": "m",
    "across": "m",
    "before": "m",
    "after": "m",
    "frames": "steps",
}
"""Units of the stroke parameters (stroke_search.loop.candidates)."""


# --- tables ------------------------------------------------------------------------------------


@dataclass(frozen=True)
class Row:
    """One line of a candidates table."""

    name: str
    terms: dict[str, float]
    success_rate: float
    goal_y: float
    goal_std: float
    speed: float


def table_rows(named: list[tuple[str, RolloutResult]], target_y: float) -> list[Row]:
    rows = []
    for name, r in named:
        c = stroke_cost(r, target_y)
        rows.append(Row(name, c.as_dict(), c.success_rate, c.mean_y, c.std_y, c.speed))
    return rows


@dataclass(frozen=True)
class OutcomeCounts:
    names: tuple[str, ...]
    counts: tuple[dict[str, int], ...]


def outcome_counts(named: list[tuple[str, RolloutResult]]) -> OutcomeCounts:
    counts = tuple(
        {OUTCOME_NAMES[k]: int(np.sum(r.outcome == k)) for k in range(len(OUTCOME_NAMES))}
        for _, r in named
    )
    return OutcomeCounts(tuple(n for n, _ in named), counts)


def term_labels(w: CostWeights | None = None) -> dict[str, str]:
    """Column heads of the cost terms, saying what each is in its own units."""
    w = w or CostWeights()
    return {
        "total": "total",
        "target": "target: |mean y − target| (m)",
        "spread": f"spread: {w.spread_weight:g}·σ (m)",
        "miss": f"miss: {w.miss_weight:g}·not scored (or its Gaussian tail past the posts)",
        "no_contact": f"no contact: {w.no_contact_weight:g}·share",
        "early_contact": f"early contact: {w.early_weight:g}·share",
        "floor": f"floor: {w.floor_weight:g}·share",
        "limits": f"limits: {w.limit_weight:g}·share",
        "slow": f"slow: {w.slow_weight:g}·shortfall of {w.fast_speed:g} m/s",
    }


def num(v: float | None, fmt: str) -> str:
    """A number as text: '–' for None or NaN, and never '-0.000'."""
    if v is None or not math.isfinite(v):
        return "–"
    text = format(v, fmt)
    if text.lstrip("+-").strip("0.") == "" and text[0] in "+-":
        text = format(0.0, fmt)
    return text


LEFT = ' style="text-align:left"'


def _numeric(cell: str) -> bool:
    """Whether a table cell holds a number (right-aligned) rather than words."""
    return bool(cell) and (
        cell[0].isdigit()
        or cell[:2] in ("+0", "-0", "+1", "-1")
        or cell == "–"
        or (cell[0] in "+-" and cell[1:2].isdigit())
    )


def _html_table(head: list[str], rows: list[list[str]], bold: set[int] | None = None) -> str:
    th = "".join(f"<th>{h}</th>" for h in head)
    strong = ' style="font-weight:bold"'
    body = "".join(
        f"<tr{strong if k in (bold or set()) else ''}>"
        + "".join(f"<td{'' if _numeric(c) else LEFT}>{c}</td>" for c in r)
        + "</tr>"
        for k, r in enumerate(rows)
    )
    return f"<table><tr>{th}</tr>{body}</table>"


def costs_html(rows: list[Row], bold: int | None = 0) -> str:
    labels = term_labels()
    keys = ["total", *TERMS]
    return _html_table(
        ["stroke", *(labels[k] for k in keys)],
        [[html.escape(r.name), *(num(r.terms.get(k), ".3f") for k in keys)] for r in rows],
        {bold} if bold is not None else None,
    )


# --- the study: reasons, history, importances, parameters --------------------------------------


def reason_category(state: TrialState, reason: str) -> str:
    """A pruned or failed trial's reason, as one of a few kinds (the page lists them)."""
    if state == TrialState.PRUNED and reason.startswith("pruned after"):
        return "stopped by the pruner"
    if reason.startswith("from the waiting pose"):
        return f"infeasible from {PLAY_REST.upper()} (floor or ball in the way)"
    if "floor" in reason:
        return "IK: a pose touches the floor"
    if "did not converge" in reason:
        return "IK: no pose reaches the paddle's target"
    if "elbow or shoulder down" in reason:
        return "IK: elbow or shoulder down"
    if reason.startswith("swing drives joint"):
        return "swing over a joint's speed limit"
    if state == TrialState.FAIL:
        return f"failed: {reason or 'no reason recorded'}"
    return reason.split(":")[0] or state.name.lower()


@dataclass(frozen=True)
class HistoryData:
    """Every trial of the study: the cost of those that ran, and why the others stopped."""

    complete: np.ndarray
    """(n, 2): trial number, cost."""
    best: np.ndarray
    """(n, 2): trial number, lowest cost so far, over the complete trials."""
    stopped: np.ndarray
    """(k, 2): trial number, cost of its rollouts so far, for trials the pruner stopped."""
    pruned: tuple[tuple[int, str], ...]
    """Pruned and failed trials that never rolled out: trial number, kind of reason."""
    kinds: dict[str, int]
    """Every pruned or failed trial's kind of reason and how many, most first."""
    examples: dict[str, str]
    """One reason of each kind, word for word."""
    warm: tuple[int, ...]
    """Trials the study was told to try first (--warm-start)."""
    joined: tuple[int, ...]
    """The first trial of each process after the first: a resume, or another worker."""


def history_data(trials: list[FrozenTrial]) -> HistoryData:
    trials = sorted(trials, key=lambda t: t.number)
    done = [
        (t.number, float(t.value))
        for t in trials
        if t.state == TrialState.COMPLETE and t.value is not None
    ]
    complete = np.array(done, dtype=float).reshape(-1, 2)
    best = complete.copy()
    if len(best):
        best[:, 1] = np.minimum.accumulate(best[:, 1])
    stopped, pruned = [], []
    kinds: Counter[str] = Counter()
    examples: dict[str, str] = {}
    for t in trials:
        if t.state not in (TrialState.PRUNED, TrialState.FAIL):
            continue
        reason = str(t.user_attrs.get("reason", ""))
        kind = reason_category(t.state, reason)
        kinds[kind] += 1
        examples.setdefault(kind, reason)
        partial = t.user_attrs.get("partial_cost")
        if kind == "stopped by the pruner" and isinstance(partial, (int, float)):
            stopped.append((t.number, float(partial)))
        else:
            pruned.append((t.number, kind))
    warm = tuple(t.number for t in trials if WARM_START in t.system_attrs)
    seen: set[tuple[object, object]] = set()
    joined = []
    for t in trials:
        w = t.user_attrs.get("worker")
        key = (w.get("host"), w.get("pid")) if isinstance(w, dict) else (None, None)
        if key not in seen:
            if seen and key != (None, None):
                joined.append(t.number)
            seen.add(key)
    return HistoryData(
        complete,
        best,
        np.array(stopped, dtype=float).reshape(-1, 2),
        tuple(pruned),
        dict(kinds.most_common()),
        examples,
        warm,
        tuple(joined),
    )


def draw_history(
    data: HistoryData, path: Path, rollouts: int, rest: str, marked: tuple[int, ...] = ()
) -> Path:
    """``marked``: the top candidates' trial numbers, the winner's first."""
    kinds = [k for k in data.kinds if k != "stopped by the pruner"]
    rows = max(len(kinds), 1)
    fig, (ax, strip) = plt.subplots(
        2,
        1,
        figsize=(10.0, 3.8 + 0.28 * rows),
        dpi=FIG_DPI,
        sharex=True,
        height_ratios=[3.6, 0.35 + 0.28 * rows],
        layout="constrained",
    )
    c = data.complete
    if len(c):
        ax.plot(
            c[:, 0], c[:, 1], "o", ms=3.5, color="C0", label=f"trial's cost ({rollouts} rollouts)"
        )
        ax.step(
            data.best[:, 0], data.best[:, 1], where="post", color="C3", lw=1.5, label="best so far"
        )
    if len(data.stopped):
        ax.plot(
            data.stopped[:, 0],
            data.stopped[:, 1],
            "o",
            ms=4,
            mfc="none",
            color="0.45",
            label="stopped by the pruner (cost so far)",
        )
    warm = [n for n in data.warm if len(c) and n in set(c[:, 0].astype(int))]
    if warm:
        wc = [float(c[c[:, 0] == n, 1][0]) for n in warm]
        ax.plot(warm, wc, "*", ms=12, color="gold", mec="black", label="warm start (tried first)")
    top = [
        (n, float(c[c[:, 0] == n, 1][0]))
        for n in marked
        if len(c) and n in set(c[:, 0].astype(int))
    ]
    if top:
        ax.plot(
            [n for n, _ in top[1:]],
            [v for _, v in top[1:]],
            "o",
            ms=9,
            mfc="none",
            mec="black",
            label="top candidates (measured again)",
        )
        ax.plot(*top[0], "o", ms=11, mfc="none", mec="C3", mew=2.2, label="the winner")
    for n in data.joined:
        for a in (ax, strip):
            a.axvline(n - 0.5, color="0.3", ls="--", lw=1)
        ax.text(
            n - 0.3, 1.0, " resumed here", transform=ax.get_xaxis_transform(), fontsize=7, va="top"
        )
    if len(c) and np.all(c[:, 1] > 0):
        from matplotlib.ticker import FuncFormatter

        ax.set_yscale("log")
        ax.yaxis.set_major_formatter(FuncFormatter(lambda v, _: f"{v:g}"))
        # 7 and 9 times a power of ten sit too close to their neighbours to be read.
        ax.yaxis.set_minor_formatter(
            FuncFormatter(lambda v, _: f"{v:g}" if _mantissa(v) in (2, 3, 4, 5, 6, 8) else "")
        )
    ax.set_ylabel("cost (m-equivalent; lower is better)")
    ax.set_title(
        f"Search history: cost of each trial as the search measured it ({rollouts} rollouts from "
        f"{rest.upper()})",
        fontsize=10,
    )
    ax.legend(fontsize=8, loc="upper left", bbox_to_anchor=(1.01, 1.0), frameon=False)
    ax.grid(color="0.9", lw=0.5)
    for k, kind in enumerate(kinds):
        xs = [n for n, what in data.pruned if what == kind]
        strip.plot(xs, [k] * len(xs), "|", ms=9, mew=1.5, color=plt.cm.tab10(k % 10))
    strip.set_yticks(range(len(kinds)), [f"{k} ({data.kinds[k]})" for k in kinds], fontsize=7)
    strip.set_ylim(-0.6, rows - 0.4)
    strip.invert_yaxis()
    strip.set_xlabel("trial number")
    strip.set_title("trials pruned before rolling out, by reason", fontsize=8, loc="left")
    if not kinds:
        strip.set_yticks([])
        strip.text(
            0.5, 0.5, "none", transform=strip.transAxes, ha="center", va="center", fontsize=8
        )
    save_figure(fig, path)
    plt.close(fig)
    return path


def _mantissa(v: float) -> int:
    """The leading digit of ``v`` > 0 (1 to 9)."""
    return round(v / 10 ** math.floor(math.log10(v) + 1e-9)) if v > 0 else 0


@dataclass(frozen=True)
class ImportanceData:
    names: tuple[str, ...]
    """Parameters, most important first."""
    values: tuple[float, ...]
    complete: int
    """Complete trials behind them."""
    enough: bool
    """At least MIN_IMPORTANCE_TRIALS complete trials."""
    error: str = ""
    """Why there are none, if there are none."""


def importance_data(study: optuna.Study) -> ImportanceData:
    n = sum(t.state == TrialState.COMPLETE for t in study.get_trials(deepcopy=False))
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            imp = optuna.importance.get_param_importances(study)
    except (ValueError, RuntimeError) as e:
        return ImportanceData((), (), n, False, str(e))
    return ImportanceData(
        tuple(imp), tuple(float(v) for v in imp.values()), n, n >= MIN_IMPORTANCE_TRIALS
    )


def draw_importances(data: ImportanceData, path: Path) -> Path:
    fig, ax = plt.subplots(figsize=(6.0, 3.4), dpi=FIG_DPI, layout="constrained")
    if data.names:
        colour = "C0" if data.enough else "0.7"
        y = np.arange(len(data.names))[::-1]
        ax.barh(y, data.values, color=colour)
        ax.set_yticks(y, data.names)
        for yi, v in zip(y, data.values, strict=True):
            ax.text(v, yi, f" {v:.2f}", va="center", fontsize=8)
        ax.set_xlabel("share of the cost's variance (fANOVA)")
        ax.set_xlim(0, max(data.values) * 1.2 + 1e-9)
    else:
        ax.text(0.5, 0.5, f"not available: {data.error}", ha="center", wrap=True)
        ax.set_axis_off()
    title = f"Which parameters mattered ({data.complete} complete trials)"
    if data.names and not data.enough:
        title += f"\ntoo few trials for this to mean much (< {MIN_IMPORTANCE_TRIALS})"
    ax.set_title(title, fontsize=9, color="black" if data.enough else "#a04000")
    save_figure(fig, path)
    plt.close(fig)
    return path


@dataclass(frozen=True)
class ParallelData:
    """The complete trials' parameters, each scaled to its search range (0 low, 1 high)."""

    names: tuple[str, ...]
    ranges: tuple[tuple[float, float], ...]
    numbers: np.ndarray
    """(n,) trial numbers."""
    scaled: np.ndarray
    """(n, parameters) in 0..1."""
    costs: np.ndarray
    """(n,) costs."""
    marked: tuple[int, ...]
    """Trial numbers of the top candidates, the winner first."""


def param_ranges() -> dict[str, tuple[float, float]]:
    return {**RANGES, "frames": (float(FRAMES_RANGE[0]), float(FRAMES_RANGE[1]))}


def parallel_data(trials: list[FrozenTrial], marked: list[int]) -> ParallelData:
    ranges = param_ranges()
    names = tuple(ranges)
    done = [
        t
        for t in trials
        if t.state == TrialState.COMPLETE and t.value is not None and set(names) <= set(t.params)
    ]
    lo = np.array([ranges[k][0] for k in names])
    hi = np.array([ranges[k][1] for k in names])
    raw = np.array([[float(t.params[k]) for k in names] for t in done]).reshape(-1, len(names))
    return ParallelData(
        names,
        tuple(ranges[k] for k in names),
        np.array([t.number for t in done], dtype=int),
        (raw - lo) / (hi - lo),
        np.array([float(t.value) for t in done]),  # type: ignore[arg-type]
        tuple(marked),
    )


def draw_parallel(data: ParallelData, path: Path) -> Path:
    from matplotlib.colors import LogNorm

    fig, ax = plt.subplots(figsize=(10.0, 4.2), dpi=FIG_DPI, layout="constrained")
    x = np.arange(len(data.names))
    if len(data.costs):
        order = np.argsort(-data.costs)  # the best drawn last
        costs = np.maximum(data.costs, 1e-3)
        norm = LogNorm(float(costs.min()), float(costs.max()) * (1 + 1e-9))
        cmap = plt.cm.viridis_r
        # One collection for hundreds of trials: a line each drew ten times slower, the same.
        rest = [int(i) for i in order if int(data.numbers[i]) not in data.marked]
        lines = LineCollection(
            [np.column_stack([x, data.scaled[i]]) for i in rest],
            colors=[cmap(norm(costs[i])) for i in rest],
            linewidths=0.8,
            alpha=0.6,
        )
        ax.add_collection(lines)
        for rank, n in reversed(list(enumerate(data.marked))):
            hit = np.flatnonzero(data.numbers == n)
            if not hit.size:
                continue
            i = int(hit[0])
            win = rank == 0
            ax.plot(
                x,
                data.scaled[i],
                color="C3" if win else "black",
                lw=2.8 if win else 1.3,
                ls="-" if win else "--",
                zorder=5 if win else 4,
                label=f"winner (trial {n})"
                if win
                else ("the other top candidates" if rank == 1 else None),
            )
        from matplotlib.ticker import FuncFormatter

        sm = plt.cm.ScalarMappable(norm=norm, cmap=cmap)
        bar = fig.colorbar(sm, ax=ax, pad=0.01)
        bar.set_label("cost in the search (yellow is better)")
        plain = FuncFormatter(lambda v, _: f"{v:g}")
        bar.ax.yaxis.set_major_formatter(plain)
        bar.ax.yaxis.set_minor_formatter(plain)
        bar.ax.tick_params(labelsize=7, which="both")
        ax.legend(fontsize=8, loc="upper left", bbox_to_anchor=(0.0, -0.13), ncol=2, frameon=False)
    for xi, (lo, hi) in zip(x, data.ranges, strict=True):
        ax.axvline(float(xi), color="0.6", lw=0.8, zorder=0)
        ax.text(xi + 0.03, 0.0, f"{lo:g}", ha="left", va="bottom", fontsize=7, color="0.3")
        ax.text(xi + 0.03, 1.0, f"{hi:g}", ha="left", va="top", fontsize=7, color="0.3")
    ax.set_xticks(x, [f"{n}\n({PARAM_UNITS.get(n, '')})" for n in data.names], fontsize=8)
    ax.set_yticks([])
    ax.set_ylim(-0.03, 1.03)
    ax.set_xlim(-0.2, len(data.names) - 0.6)
    ax.set_title(
        f"The parameters of all {len(data.costs)} complete trials, each axis its search range "
        "(low at the bottom)",
        fontsize=10,
    )
    save_figure(fig, path)
    plt.close(fig)
    return path


@dataclass(frozen=True)
class RemeasureData:
    """Each top candidate's cost in the search against its cost measured again."""

    names: tuple[str, ...]
    trials: tuple[int | None, ...]
    searched: np.ndarray
    """Cost in the search (NaN if its trial is not in the study)."""
    remeasured: np.ndarray
    """Cost measured again, from PLAY_REST under fresh draws."""
    search_rollouts: int
    remeasure_rollouts: int


def remeasure_data(
    tables: list[StrokeTable], trials: list[FrozenTrial], search_rollouts: int
) -> RemeasureData:
    by_number = {t.number: t for t in trials}
    numbers: list[int | None] = []
    searched = []
    for t in tables:
        n = t.provenance.get("trial")
        n = int(n) if isinstance(n, int) else None
        numbers.append(n)
        tr = by_number.get(n) if n is not None else None
        searched.append(float(tr.value) if tr is not None and tr.value is not None else math.nan)
    return RemeasureData(
        tuple(t.name for t in tables),
        tuple(numbers),
        np.array(searched),
        np.array([float(t.cost.get("total", math.nan)) for t in tables]),
        search_rollouts,
        tables[0].rollouts if tables else 0,
    )


def draw_remeasure(data: RemeasureData, path: Path, rest: str) -> Path:
    n = len(data.names)
    fig, ax = plt.subplots(figsize=(10.0, 0.42 * n + 1.5), dpi=FIG_DPI, layout="constrained")
    y = np.arange(n)[::-1]
    for yi, a, b in zip(y, data.searched, data.remeasured, strict=True):
        if math.isfinite(a) and math.isfinite(b):
            ax.annotate(
                "", (b, yi), (a, yi), arrowprops={"arrowstyle": "->", "color": "0.4", "lw": 1.2}
            )
    ax.plot(
        data.searched,
        y,
        "o",
        color="C0",
        ms=7,
        label=f"in the search ({data.search_rollouts} rollouts from {rest.upper()})",
    )
    ax.plot(
        data.remeasured,
        y,
        "D",
        color="C3",
        ms=7,
        label=f"measured again ({data.remeasure_rollouts} fresh rollouts from {PLAY_REST.upper()})",
    )
    labels = [
        f"{name} (trial {t})" if t is not None else name
        for name, t in zip(data.names, data.trials, strict=True)
    ]
    ax.set_yticks(y, labels, fontsize=8)
    ax.set_ylim(-0.7, n - 0.3)
    ax.set_xlabel("cost (m-equivalent; lower is better)")
    ax.grid(axis="x", color="0.9", lw=0.5)
    ax.legend(fontsize=8, loc="upper left", bbox_to_anchor=(1.01, 1.0), frameon=False)
    ax.set_title(
        "Lucky in the search? Each top candidate's cost then and measured again (ranked by the latter)",
        fontsize=10,
    )
    save_figure(fig, path)
    plt.close(fig)
    return path


# --- the filmstrip -----------------------------------------------------------------------------


@dataclass(frozen=True)
class FilmFrame:
    index: int
    """Index into the film (frame k is the state after control step k + 1)."""
    t: float
    """Time from the decision (s)."""
    label: str


def film_contact(qpos: np.ndarray, ball_adr: int) -> int | None:
    """The first film frame in which the ball has moved CONTACT_MOVE from its start."""
    if not len(qpos):
        return None
    xy = qpos[:, ball_adr : ball_adr + 2]
    moved = np.flatnonzero(np.linalg.norm(xy - xy[0], axis=1) > CONTACT_MOVE)
    return int(moved[0]) if moved.size else None


def film_frames(
    n: int, contact: int | None, offsets: tuple[int, ...] = FILM_OFFSETS
) -> list[FilmFrame]:
    """The filmstrip's frames: around the contact (frame ``contact``), or spread evenly over
    the film if the ball was never touched."""
    if n <= 0:
        return []
    if contact is None:
        idx = sorted({round(float(i)) for i in np.linspace(0, n - 1, min(len(offsets), n))})
        return [
            FilmFrame(i, (i + 1) * CONTROL_DT, f"t = {(i + 1) * CONTROL_DT:.2f} s") for i in idx
        ]
    out: dict[int, FilmFrame] = {}
    for k in offsets:
        i = min(max(contact + k, 0), n - 1)
        dk = i - contact
        when = (
            "contact"
            if dk == 0
            else f"contact {'+' if dk > 0 else '-'} {abs(dk) * CONTROL_DT:.2f} s"
        )
        out.setdefault(
            i, FilmFrame(i, (i + 1) * CONTROL_DT, f"t = {(i + 1) * CONTROL_DT:.2f} s, {when}")
        )
    return [out[i] for i in sorted(out)]


def draw_filmstrip(
    frames: list[np.ndarray], labels: list[str], path: Path, columns: int = FILM_COLUMNS
) -> Path:
    from PIL import Image

    from batter.world.render import caption

    h, w, _ = frames[0].shape
    rows = math.ceil(len(frames) / columns)
    cols = min(columns, len(frames))
    strip = Image.new("RGB", (w * cols, h * rows), "white")
    for k, (f, label) in enumerate(zip(frames, labels, strict=True)):
        strip.paste(Image.fromarray(caption(f, [label])), ((k % cols) * w, (k // cols) * h))
    save_figure_image(strip, path)
    return path


def save_figure_image(image: object, path: Path) -> None:
    """A PIL image, written whole or not at all."""
    from batter.base.atomic import replacing

    with replacing(path) as tmp:
        image.save(tmp, format="PNG")  # type: ignore[attr-defined]


def _filmstrip(folder: RunFolder, out: Path, winner: StrokeTable | None) -> str:
    """The winner's stroke as frames around the contact, from close by, or a note saying why
    there are none (no GL here)."""
    from batter.world.model import SceneIndex, load_model
    from batter.world.render import FrameRenderer

    qpos = load_film(folder.film)
    model = load_model()
    contact = film_contact(qpos, SceneIndex(model).ball_qpos)
    source = "the film"
    if contact is None and winner is not None and math.isfinite(winner.contact_time):
        contact = max(round(winner.contact_time / CONTROL_DT) - 1, 0)
        source = "the table's contact_time"
    frames = film_frames(len(qpos), contact)
    try:
        r = FrameRenderer(model, "closeup", FILM_SIZE)
    except BatterError as e:
        return f"<h2>The winner's stroke</h2><p>No filmstrip: {html.escape(str(e))}</p>"
    pictures = [r.render_qpos(qpos[f.index]) for f in frames]
    r.close()
    draw_filmstrip(pictures, [f.label for f in frames], out / "filmstrip.png")
    said = (
        f"the ball is first moved {(contact + 1) * CONTROL_DT:.2f} s after the decision (from {source})"
        if contact is not None
        else "the paddle never touched the ball in the nominal world"
    )
    table_ct = (
        f"; over the noisy rollouts the table's mean contact is {winner.contact_time:.2f} s"
        if winner is not None and math.isfinite(winner.contact_time)
        else ""
    )
    return (
        "<h2>The winner's stroke at contact</h2>"
        f"<p>The nominal world (no noise), from {PLAY_REST.upper()}, seen from in front of the ball: "
        f"{said}{table_ct}. Times count from the decision.</p>"
        "<img src='filmstrip.png' alt='filmstrip of the winner around its contact'>"
    )


# --- the page ----------------------------------------------------------------------------------


def _standing_row(who: str, s: Standing) -> list[str]:
    return [
        who,
        html.escape(s.name),
        num(s.cost, ".3f"),
        f"{num(s.goal_y, '+.3f')} ± {num(s.goal_std, '.3f')}",
        num(s.success, ".2f"),
    ]


def ranking_line(v: Verdict) -> str:
    """Which of the winner, the hand-tuned and the shipped stroke is best, in one sentence."""
    entries = [("this search's winner", v.winner)]
    if v.hand is not None:
        entries.append(("the hand-tuned", v.hand))
    if v.shipped is not None:
        entries.append(("the shipped", v.shipped))
    ranked = sorted(entries, key=lambda e: e[1].cost if math.isfinite(e[1].cost) else math.inf)
    said = ", then ".join(
        f"{who} {html.escape(s.name)} ({num(s.cost, '.3f')})" for who, s in ranked
    )
    return f"Best for this target: {said}."


def verdict_html(v: Verdict | None, summary: RunSummary) -> str:
    if v is None:
        why = (
            "the run was interrupted before a winner was found"
            if summary.interrupted
            else "no stroke was good enough to measure"
        )
        return (
            "<div style='border:3px solid #888;padding:0.6em 1em;margin:1em 0'>"
            f"<p style='font-size:1.2em'><b>No verdict</b>: {why}.</p></div>"
        )
    colour = "#2e7d32" if v.playable else "#c0392b"
    head = (
        f"<b>{html.escape(v.winner.name)} is good enough to play</b>"
        if v.playable
        else f"<b>{html.escape(v.winner.name)} is NOT good enough to play</b>"
    )
    problems = "".join(f"<li>{html.escape(p)}</li>" for p in v.problems)
    notes = "".join(f"<li>{html.escape(n)}</li>" for n in v.notes)
    rows = [_standing_row("winner", v.winner)]
    if v.hand is not None:
        rows.append(_standing_row("hand-tuned", v.hand))
    if v.shipped is not None:
        rows.append(_standing_row("shipped", v.shipped))
    table = _html_table(["", "stroke", "cost", "goal y ± σ (m)", "success"], rows, {0})
    return (
        f"<div style='border:3px solid {colour};padding:0.6em 1em;margin:1em 0'>"
        f"<p style='font-size:1.25em;color:{colour};margin:0.2em 0'>Verdict: {head} "
        f"for target {html.escape(v.target)} (goal-line y {v.target_y:+.2f} m).</p>"
        + (f"<p>Why not:</p><ul>{problems}</ul>" if problems else "")
        + (f"<p>Notes:</p><ul>{notes}</ul>" if notes else "")
        + (f"<p><b>What to do:</b> {html.escape(v.advice)}</p>" if v.advice else "")
        + f"<p>{ranking_line(v)} All three measured under the same noise draws, each from its "
        "own rest pose.</p>" + table + "</div>"
    )


def _times(n: int) -> str:
    return {1: "once", 2: "twice"}.get(n, f"{n} times")


def _trials(numbers: tuple[int, ...]) -> str:
    return ("trial " if len(numbers) == 1 else "trials ") + ", ".join(map(str, numbers))


def interrupted_html(s: RunSummary) -> str:
    """A line above everything for a run that was stopped before its end."""
    cfg = s.config
    return (
        "<p style='color:#c0392b'><b>The run was interrupted</b> (Ctrl-C or SIGTERM): it kept "
        f"the {s.trials} trials done and measured its top candidates again with only "
        f"{cfg.rollouts} rollouts each. Resume it with <code>batter-search --resume --out "
        f"{html.escape(str(cfg.out))}</code>.</p>"
        if s.interrupted
        else ""
    )


def run_html(s: RunSummary, history: HistoryData | None, folder: RunFolder) -> str:
    cfg = s.config
    kinds = history.kinds if history is not None else {}
    why = "; ".join(f"{n} {html.escape(k)}" for k, n in kinds.items()) or "none"
    warm = (
        f"<b>warm-started</b>: {len(cfg.warm_start)} earlier strokes' parameters were tried first"
        + (f" ({_trials(history.warm)})" if history and history.warm else "")
        if cfg.warm_start
        else "not warm-started"
    )
    resumed = (
        f"<b>resumed</b> {_times(len(history.joined))} (or run by several workers), at "
        + _trials(history.joined)
        if history is not None and history.joined
        else ("<b>resumed</b>" if cfg.resume else "run in one go")
    )
    storage = (
        html.escape(public_url(cfg.storage))
        if cfg.storage is not None
        else html.escape(str(folder.journal))
    )
    return (
        f"<p>Target <b>{html.escape(cfg.target)}</b>: goal-line y {cfg.target_y:+.2f} m. "
        f"{s.trials} trials: {s.complete} rolled out in full, {s.pruned} pruned (by IK and the "
        f"swing's checks before any rollout, or by the pruner), {s.failed} failed "
        f"(by reason: {why}). Each trial: {cfg.rollouts} rollouts under noise "
        f"<b>{html.escape(cfg.noise)}</b>; sampler {html.escape(cfg.sampler)}, pruner "
        f"{html.escape(cfg.pruner)}, seed {cfg.seed}; {warm}; {resumed}. "
        f"{s.seconds:.1f} s of search, {s.eval_seconds:.1f} s to measure the top again.</p>"
        f"<p><b>Rest poses.</b> The search started its strokes from <b>{cfg.rest.upper()}</b>; "
        f"the best {min(cfg.top_k, s.complete)}, and the trials it started from, were then "
        "measured again from "
        f"<b>{s.measured_from.upper()}</b>, "
        "the pose the robot waits in, with "
        f"{cfg.rollouts if s.interrupted else max(cfg.eval_rollouts, cfg.rollouts)} fresh "
        f"rollouts (seed {cfg.seed + 1}). Every table and figure below is that measurement, "
        "setup and crossing times counted from the decision in that pose, except the search "
        "history, importances and parameters, which are the search's own.</p>"
        + (
            f"<p>{s.unplayable_top} of the top candidates "
            f"{'was' if s.unplayable_top == 1 else 'were'} left out: none of their balls "
            "scored when measured again.</p>"
            if s.unplayable_top
            else ""
        )
        + f"<p>Open the study in optuna-dashboard (<code>pip install optuna-dashboard</code>): "
        f"<code>optuna-dashboard {storage}</code>; its name is <code>{html.escape(s.study)}</code>.</p>"
    )


def _tables(folder: RunFolder, names: list[str]) -> dict[str, StrokeTable]:
    out = {}
    for n in names:
        for d in (folder.strokes, folder.top):
            p = d / f"{n}.json"
            if p.is_file():
                out[n] = load(p)
                break
    return out


def winner_html(w: StrokeTable, rel: str, path: str) -> str:
    """The winner's section; ``rel`` links its table from the report, ``path`` is how the
    commands shown name it: from where the search was run."""
    cmd = html.escape(path)
    params = w.provenance.get("params", {})
    p = (
        ", ".join(
            f"{k} {float(v):{'.0f' if k == 'frames' else '.3f'}} {PARAM_UNITS.get(k, '')}"
            for k, v in params.items()
        )
        if isinstance(params, dict)
        else ""
    )
    return (
        f"<h2>The winner: {html.escape(w.name)}</h2>"
        f"<p>Table <a href='{html.escape(rel)}'>{html.escape(rel)}</a> (play it with "
        f"<code>batter-play --strokes {cmd}</code>, or watch it alone with "
        f"<code>batter-play --replay {cmd} --video stroke.gif</code>). "
        f"Setup {w.setup_time:.2f} s from the decision to the swing, contact at "
        f"{num(w.contact_time, '.2f')} s, ball {w.ball_speed:.2f} m/s at the first goalie line, "
        f"goal line reached at {num(w.crossings[-1].t, '.2f')} ± {num(w.crossings[-1].t_std, '.2f')} s; "
        f"trial {html.escape(str(w.provenance.get('trial', '?')))}.</p>"
        + (f"<p>Parameters: {html.escape(p)}.</p>" if p else "")
    )


def candidates_html(
    top: list[tuple[str, RolloutResult]],
    tables: dict[str, StrokeTable],
    trials: dict[int, FrozenTrial],
    cfg_rollouts: int,
    target_y: float,
) -> str:
    rows = table_rows(top, target_y)
    counts = outcome_counts(top)
    fig_rows = []
    for r, c in zip(rows, counts.counts, strict=True):
        t = tables.get(r.name)
        n = t.provenance.get("trial") if t else None
        tr = trials.get(n) if isinstance(n, int) else None
        fig_rows.append(
            [
                html.escape(r.name),
                html.escape(str(n)) if n is not None else "–",
                num(tr.value if tr is not None else None, ".3f"),
                num(r.terms["total"], ".3f"),
                num(r.success_rate, ".2f"),
                num(r.goal_y, "+.3f"),
                num(r.goal_std, ".3f"),
                num(r.speed, ".2f"),
                num(t.setup_time if t else None, ".2f"),
                num(t.contact_time if t else None, ".2f"),
                ", ".join(f"{k} {v}" for k, v in c.items() if v),
            ]
        )
    figures = _html_table(
        [
            "stroke",
            "trial",
            f"cost in the search ({cfg_rollouts} rollouts)",
            "cost measured again",
            "success",
            "goal y mean (m)",
            "σ goal y (m)",
            "speed (m/s)",
            "setup (s)",
            "contact (s)",
            "outcomes",
        ],
        fig_rows,
        {0},
    )
    names = list(param_ranges())
    prm = []
    for name, _ in top:
        t = tables.get(name)
        p = t.provenance.get("params", {}) if t else {}
        prm.append(
            [html.escape(name)]
            + [
                num(float(p[k]), ".0f" if k == "frames" else ".3f") if k in p else "–"
                for k in names
            ]
        )
    params = _html_table(["stroke", *(f"{k} ({PARAM_UNITS[k]})" for k in names)], prm, {0})
    return (
        "<h2>Top candidates, measured again</h2>"
        "<p>Ranked by the cost measured again; the winner is first. σ is the standard deviation of "
        "the goal-line crossing y in metres; the cost's spread term is that σ weighted (see "
        "its column head). Setup is the time from the decision to the swing, contact the "
        "mean time from the decision to the first touch.</p>"
        + figures
        + "<h3>Their cost, term by term (m-equivalent; total = sum of the terms)</h3>"
        + costs_html(rows)
        + "<h3>Their parameters</h3>"
        + params
    )


def _baselines(
    baseline: list[tuple[str, RolloutResult]], v: Verdict | None, target_y: float
) -> tuple[tuple[str, RolloutResult] | None, tuple[str, RolloutResult] | None, list[str]]:
    """(the hand-tuned stroke for this target, the shipped one, the other hand strokes' names)."""
    hands = [(n, r) for n, r in baseline if n.startswith("hand_")]
    others = [(n, r) for n, r in baseline if not n.startswith("hand_")]
    if v is not None and v.hand is not None:
        hand = next(((n, r) for n, r in hands if n == v.hand.name), None)
    else:
        hand = min(
            hands,
            key=lambda e: (
                abs(stroke_cost(e[1], target_y).mean_y - target_y)
                if math.isfinite(stroke_cost(e[1], target_y).mean_y)
                else math.inf
            ),
            default=None,
        )
    shipped = others[-1] if others else None
    rest = [n for n, _ in hands if hand is None or n != hand[0]]
    return hand, shipped, rest


def baseline_html(
    winner: tuple[str, RolloutResult],
    baseline: list[tuple[str, RolloutResult]],
    v: Verdict | None,
    target_y: float,
    out: Path,
    drawings: Drawings,
) -> str:
    hand, shipped, rest = _baselines(baseline, v, target_y)
    entries = [(f"winner: {winner[0]}", winner[1])]
    if hand is not None:
        entries.append((f"hand-tuned: {hand[0]}", hand[1]))
    if shipped is not None:
        entries.append((f"shipped: {shipped[0]}", shipped[1]))
    drawings.add(
        draw_fan,
        fan_data(
            [n for n, _ in entries],
            [r for _, r in entries],
            max_paths=24,
            targets=[target_y] + [None] * (len(entries) - 1),
            winner=0,
            means=True,
        ),
        out / "baseline.png",
        "the winner against the hand-tuned and the shipped stroke for this target, same draws",
    )
    rows = table_rows(entries, target_y)
    ranked = sorted(rows, key=lambda r: r.terms["total"])
    line = (
        "Best for this target: "
        + ", then ".join(f"{html.escape(r.name)} ({r.terms['total']:.3f})" for r in ranked)
        + "."
    )
    skipped = (
        f" The other hand-tuned strokes ({', '.join(map(html.escape, rest))}) aim elsewhere and "
        "are not compared."
        if rest
        else ""
    )
    measured = _html_table(
        ["stroke", "cost", "success", "goal y mean (m)", "σ goal y (m)", "speed (m/s)"],
        [
            [
                html.escape(r.name),
                num(r.terms["total"], ".3f"),
                num(r.success_rate, ".2f"),
                num(r.goal_y, "+.3f"),
                num(r.goal_std, ".3f"),
                num(r.speed, ".2f"),
            ]
            for r in rows
        ],
        {0},
    )
    return (
        "<h2>The winner against the hand-tuned and the shipped stroke</h2>"
        f"<p>{line} All measured against this target (y {target_y:+.2f} m) under the same "
        "noise draws; the hand-tuned stroke from the report's rest pose (HOME), where it "
        f"starts, the others from {PLAY_REST.upper()}.{skipped}</p>"
        "<img src='baseline.png' alt='the winner against the baselines'>"
        + measured
        + "<h3>Their cost, term by term</h3>"
        + costs_html(rows)
    )


def build_search_report(
    run_dir: Path,
    live: Path | None = None,
    report: Path | None = None,
    drawings: Drawings | None = None,
) -> Path:
    """Write ``run_dir/report/index.html`` and its PNGs from what the run folder holds.

    ``live`` is the run folder the study and its settings live in, when ``run_dir`` is where
    a search stages its outputs before they all move there at once (default ``run_dir``);
    ``report`` is where the page and its figures go (default ``run_dir/report``), staged too
    by ``batter-report``; ``drawings`` holds figures of the run's to draw with the page's.
    The page links the run's files as ``../``, from ``report/``."""
    t0 = time.perf_counter()
    drawings = drawings if drawings is not None else Drawings()
    folder = RunFolder(Path(run_dir))
    home = RunFolder(Path(live)) if live is not None else folder
    summary = folder.read_summary()
    cfg = summary.config
    out = Path(report) if report is not None else folder.report
    out.mkdir(parents=True, exist_ok=True)
    groups = load_results(folder.rollouts) if folder.rollouts.is_file() else {}
    top = groups.get("top", [])
    baseline = groups.get("baseline", [])
    target_y = cfg.target_y
    tables = _tables(folder, [n for n, _ in top])
    study = _load_study(home, summary)
    trials = study.get_trials(deepcopy=False) if study is not None else []
    by_number = {t.number: t for t in trials}
    history = history_data(trials) if study is not None else None
    verdict = summary.verdict
    parts = [
        interrupted_html(summary),
        verdict_html(verdict, summary),
        run_html(summary, history, home),
    ]
    if top:
        winner = tables.get(top[0][0])
        if winner is not None:
            parts.append(
                winner_html(
                    winner,
                    f"../strokes/{winner.name}.json",
                    # Where the search wrote it, as the search was told: from where it ran.
                    shlex.quote(str(RunFolder(summary.config.out).strokes / f"{winner.name}.json")),
                )
            )
        names = [n for n, _ in top]
        results = [r for _, r in top]
        drawings.add(
            draw_fan,
            fan_data(names, results, max_paths=24, targets=[target_y] * len(names), winner=0),
            out / "fan.png",
            f"the winner and the next-best candidates from above, {results[0].n} rollouts each",
        )
        parts.append(
            "<h2>Ball paths</h2><p>Up to 24 rollouts of each candidate from above; the winner is drawn "
            "last, with its mean path in black, and the star is the target on the goal line. "
            "<a href='../winner_paths.png'>The winner's paths alone</a>.</p>"
            "<img src='fan.png' alt='ball-path fan'>"
        )
        drawings.add(
            draw_crossings,
            crossing_data(names, results, [target_y] * len(names), winner=0),
            out / "crossings.png",
        )
        parts.append(
            "<h2>Crossing y at each goalie line and the goal line</h2>"
            "<img src='crossings.png' alt='crossings'>"
        )
        parts.append(candidates_html(top, tables, by_number, cfg.rollouts, target_y))
        if study is not None and tables:
            ordered = [tables[n] for n in names if n in tables]
            drawings.add(
                draw_remeasure,
                remeasure_data(ordered, trials, cfg.rollouts),
                out / "remeasure.png",
                cfg.rest,
            )
            parts.append(
                "<h3>Lucky winners</h3><p>A candidate whose cost rises much when measured again was "
                "lucky in its few search rollouts (or plays worse from the waiting pose).</p>"
                "<img src='remeasure.png' alt='search cost against the cost measured again'>"
            )
        if baseline:
            parts.append(baseline_html(top[0], baseline, verdict, target_y, out, drawings))
    if study is not None and history is not None:
        imp = importance_data(study)
        drawings.add(draw_importances, imp, out / "importances.png")
        marked = [
            t.provenance["trial"]
            for n in [n for n, _ in top]
            if (t := tables.get(n)) is not None and isinstance(t.provenance.get("trial"), int)
        ]
        drawings.add(
            draw_history, history, out / "history.png", cfg.rollouts, cfg.rest, tuple(marked)
        )
        drawings.add(draw_parallel, parallel_data(trials, marked), out / "parallel.png")
        reasons = _html_table(
            ["why the trial stopped", "trials", "for example"],
            [
                [html.escape(k), str(n), html.escape(history.examples.get(k, ""))]
                for k, n in history.kinds.items()
            ],
        )
        caveat = (
            ""
            if imp.enough
            else f"<p><b>Only {imp.complete} complete trials</b>: too few (under "
            f"{MIN_IMPORTANCE_TRIALS}) for the importances to say much; they are greyed.</p>"
        )
        parts.append(
            "<h2>The search</h2><img src='history.png' alt='search history'>"
            + ("<h3>Why trials stopped</h3>" + reasons if history.kinds else "")
            + "<h3>Parameters</h3><img src='parallel.png' alt='parameters of every trial'>"
            + caveat
            + "<img src='importances.png' alt='parameter importances'>"
        )
    # The filmstrip renders with GL here while the other figures are drawn beside it.
    film = drawings.run(
        (lambda: _filmstrip(folder, out, tables.get(top[0][0]) if top else None))
        if folder.film.is_file()
        else None
    )
    if film is not None:
        parts.append(film)
    files = [
        ("../summary.json", "summary.json"),
        ("../config.json", "config.json"),
        ("../winner_paths.png", "winner_paths.png"),
        ("../strokes/", "strokes/ (the winner's table)"),
        ("../top/", "top/ (the other candidates' tables)"),
    ]
    parts.append(
        "<h2>Files</h2><p>"
        + " · ".join(f"<a href='{a}'>{html.escape(b)}</a>" for a, b in files)
        + f"</p><p><small>Built in {time.perf_counter() - t0:.2f} s from "
        f"{html.escape(str(home.root))}; rebuild with <code>batter-report "
        f"{html.escape(str(home.root))}</code>.</small></p>"
    )
    write_page(out / "index.html", f"Stroke search: {cfg.target}", "\n".join(parts))
    return out / "index.html"


def _load_study(folder: RunFolder, s: RunSummary) -> optuna.Study | None:
    storage_url = s.config.storage
    if storage_url is None and not folder.journal.is_file():
        return None
    storage = open_storage(storage_url, folder.root)
    try:
        return optuna.load_study(study_name=s.study, storage=storage)
    except KeyError:
        return None
