"""The search report: an offline HTML page with PNG figures, built from a run folder alone.

One function computes each figure's data (tested); another draws it.
"""

from __future__ import annotations

import html
import json
import time
from dataclasses import dataclass
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np
import optuna

from batter.base.atomic import save_figure
from batter.base.errors import BatterError
from batter.base.htmlpage import write_page
from batter.world.model import LINES_X
from stroke_search.engine.outcomes import OUTCOME_NAMES, RolloutResult
from stroke_search.loop.cost import TERMS, stroke_cost
from stroke_search.loop.study import open_storage
from stroke_search.reports.artifacts import FILM, RESULTS, load_film, load_results
from stroke_search.reports.figures import FIG_DPI, draw_fan, fan_data

CROSS_SIZE = (10.0, 2.8)
HISTORY_SIZE = (6.0, 3.5)
FILM_FRAMES = 6


@dataclass(frozen=True)
class CrossingData:
    """Crossing y at each line, per stroke."""

    lines: tuple[float, ...]
    names: tuple[str, ...]
    ys: tuple[tuple[np.ndarray, ...], ...]
    """ys[stroke][line]: the finite crossing y values (m)."""


def crossing_data(names: list[str], results: list[RolloutResult]) -> CrossingData:
    ys = tuple(
        tuple(r.cross_y[np.isfinite(r.cross_y[:, i]), i] for i in range(len(LINES_X)))
        for r in results
    )
    return CrossingData(tuple(float(x) for x in LINES_X), tuple(names), ys)


def draw_crossings(data: CrossingData, path: Path) -> Path:
    fig, axes = plt.subplots(1, len(data.lines), figsize=CROSS_SIZE, dpi=FIG_DPI, sharey=True)
    for i, (ax, x) in enumerate(zip(axes, data.lines, strict=True)):
        for name, ys in zip(data.names, data.ys, strict=True):
            if len(ys[i]):
                ax.hist(ys[i], bins=15, alpha=0.6, label=name)
        ax.set_title(
            f"x = {x} m" + (" (goal line)" if i == len(data.lines) - 1 else ""), fontsize=9
        )
        ax.set_xlabel("crossing y (m)")
    axes[0].set_ylabel("rollouts")
    axes[-1].legend(fontsize=7)
    fig.tight_layout()
    save_figure(fig, path)
    plt.close(fig)
    return path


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


def film_indices(n_frames: int, k: int = FILM_FRAMES) -> list[int]:
    """Which stored frames make the filmstrip: evenly spread over the stroke."""
    if n_frames <= 0:
        return []
    return sorted({round(float(i)) for i in np.linspace(0, n_frames - 1, min(k, n_frames))})


def draw_filmstrip(frames: list[np.ndarray], times: list[float], path: Path) -> Path:
    from PIL import Image, ImageDraw

    h, w, _ = frames[0].shape
    strip = Image.new("RGB", (w * len(frames), h), "white")
    for i, (f, t) in enumerate(zip(frames, times, strict=True)):
        im = Image.fromarray(f)
        ImageDraw.Draw(im).text((6, 6), f"t = {t:.2f} s", fill=(255, 255, 255))
        strip.paste(im, (i * w, 0))
    strip.save(path)
    return path


def draw_optuna(study: optuna.Study, out: Path) -> list[Path]:
    """Optimization history and parameter importances, with Optuna's matplotlib backend."""
    import warnings

    from optuna.visualization import matplotlib as ovm

    paths = []
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # the matplotlib backend is marked experimental
        for name, fn in (
            ("history", ovm.plot_optimization_history),
            ("importances", ovm.plot_param_importances),
        ):
            try:
                ax = fn(study)
            except (ValueError, RuntimeError) as e:  # e.g. too few complete trials for importances
                fig, ax = plt.subplots()
                ax.text(0.5, 0.5, f"not available: {e}", ha="center", wrap=True)
            fig = ax.get_figure(root=True)  # type: ignore[assignment]
            fig.set_size_inches(*HISTORY_SIZE)
            fig.set_dpi(FIG_DPI)
            fig.tight_layout()
            p = out / f"{name}.png"
            save_figure(fig, p)
            plt.close(fig)
            paths.append(p)
    return paths


def table_html(rows: list[Row], highlight: str | None = None) -> str:
    keys = ["total", *TERMS]
    head = "".join(
        f"<th>{k}</th>"
        for k in ["stroke", *keys, "success", "goal y (m)", "spread (m)", "speed (m/s)"]
    )
    body = []
    for r in rows:
        style = ' style="font-weight:bold"' if r.name == highlight else ""
        cells = "".join(f"<td>{r.terms.get(k, float('nan')):.3f}</td>" for k in keys)
        body.append(
            f"<tr{style}><td>{html.escape(r.name)}</td>{cells}<td>{r.success_rate:.2f}</td>"
            f"<td>{r.goal_y:+.3f}</td><td>{r.goal_std:.3f}</td><td>{r.speed:.2f}</td></tr>"
        )
    return f"<table><tr>{head}</tr>{''.join(body)}</table>"


def build_search_report(run_dir: Path) -> Path:
    """Write ``run_dir/report/index.html`` and its PNGs from what the run folder holds."""
    t0 = time.perf_counter()
    run_dir = Path(run_dir)
    summary_path = run_dir / "summary.json"
    if not summary_path.is_file():
        raise BatterError(f"{run_dir} is not a search run folder (no summary.json)")
    summary = json.loads(summary_path.read_text())
    cfg = summary["config"]
    out = run_dir / "report"
    out.mkdir(parents=True, exist_ok=True)
    groups = load_results(run_dir / RESULTS) if (run_dir / RESULTS).is_file() else {}
    top = groups.get("top", [])
    baseline = groups.get("baseline", [])
    target_y = float(cfg["target_y"])
    parts = [
        f"<p>Target {html.escape(cfg['target'])} (goal-line y {target_y:+.2f} m), "
        f"{summary['trials']} trials ({summary['complete']} rolled out, {summary['pruned']} pruned by IK), "
        f"{cfg['rollouts']} rollouts per trial under noise <b>{html.escape(cfg['noise'])}</b>, "
        f"sampler {html.escape(cfg['sampler'])}, seed {cfg['seed']}; "
        f"{summary['seconds']:.1f} s of search.</p>"
    ]
    if top:
        names = [n for n, _ in top]
        draw_fan(
            fan_data(names, [r for _, r in top], max_paths=24),
            out / "fan.png",
            "winner and next-best candidates, seen from above",
        )
        parts.append("<h2>Ball paths</h2><img src='fan.png' alt='ball-path fan'>")
        draw_crossings(crossing_data(names[:3], [r for _, r in top[:3]]), out / "crossings.png")
        parts.append(
            "<h2>Crossing y at each goalie line and the goal line</h2><img src='crossings.png' alt='crossings'>"
        )
        parts.append(
            "<h2>Top candidates (measured again under fresh noise)</h2>"
            + table_html(table_rows(top, target_y), names[0])
        )
    if baseline and top:
        both = [top[0], *baseline]
        draw_fan(
            fan_data([n for n, _ in both], [r for _, r in both], max_paths=24),
            out / "baseline.png",
            "winner against the report's hand-tuned strokes, same noise",
        )
        parts.append(
            "<h2>Winner against the hand-tuned baseline</h2><img src='baseline.png' alt='baseline'>"
            + table_html(table_rows(both, target_y), top[0][0])
        )
    study = _load_study(run_dir, cfg, str(summary.get("study", "")))
    if study is not None:
        draw_optuna(study, out)
        parts.append(
            "<h2>Optimization</h2><img src='history.png' alt='history'> <img src='importances.png' alt='importances'>"
        )
    if (run_dir / FILM).is_file():
        parts.append(_filmstrip(run_dir, out))
    parts.append(
        f"<p><small>Built in {time.perf_counter() - t0:.2f} s from {html.escape(str(run_dir))}.</small></p>"
    )
    write_page(out / "index.html", f"Stroke search: {cfg['target']}", "\n".join(parts))
    return out / "index.html"


def _filmstrip(run_dir: Path, out: Path) -> str:
    """The winner's stroke as frames, or a note saying why there are none (no GL here)."""
    from batter.world.model import load_model
    from batter.world.render import FrameRenderer

    qpos = load_film(run_dir / FILM)
    idx = film_indices(len(qpos))
    try:
        r = FrameRenderer(load_model(), "overview")
    except BatterError as e:
        return f"<h2>The winner's stroke</h2><p>No filmstrip: {html.escape(str(e))}</p>"
    frames = [r.render_qpos(qpos[i]) for i in idx]
    r.close()
    draw_filmstrip(frames, [0.02 * (i + 1) for i in idx], out / "filmstrip.png")
    return "<h2>The winner's stroke</h2><img src='filmstrip.png' alt='filmstrip'>"


def _load_study(run_dir: Path, cfg: dict[str, object], name: str) -> optuna.Study | None:
    storage_url = cfg.get("storage")
    if storage_url is None and not (run_dir / "study.journal").is_file():
        return None
    storage = open_storage(storage_url if isinstance(storage_url, str) else None, run_dir)
    try:
        return optuna.load_study(study_name=name, storage=storage)
    except KeyError:
        return None
