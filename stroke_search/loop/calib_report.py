"""The calibration report: an offline HTML page with PNG figures.

* the fitted parameters (value, ours, sigma and its three sources, determined or not);
* identifiability: the singular values of the data Jacobian and the weakest direction;
* observed against predicted paths, from above and against time, per stroke, in our world and
  in the calibrated one;
* the goal-line errors of every shot, the held-out ones apart, before and after.
"""

from __future__ import annotations

import html
import math
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np

from batter.base.atomic import save_figure
from batter.base.htmlpage import write_page
from batter.play.observations import Shot
from batter.world.model import GOAL_LINE_X
from batter.world.physics import PARAMETERS
from stroke_search.engine.world_paths import Prediction
from stroke_search.loop.calib_fit import Calibration, held_at
from stroke_search.loop.calib_holdout import ShotError, Summary, held_out_per_stroke

DPI = 100
OURS, FITTED, SEEN = "#888888", "#1f77b4", "#d62728"


def _grid(n: int) -> tuple[int, int]:
    cols = min(n, 3)
    return math.ceil(n / cols), cols


def _strokes(shots: list[Shot], held: set[str]) -> list[tuple[str, bool]]:
    names = sorted({s.stroke for s in shots})
    return [(n, any(s.stroke == n and s.name in held for s in shots)) for n in names]


def _clip(p: Prediction) -> tuple[np.ndarray, np.ndarray]:
    keep = p.path.position[:, 0] <= GOAL_LINE_X + 0.3
    return p.path.t[keep], p.path.position[keep]


def draw_top(
    shots: list[Shot],
    held: set[str],
    before: dict[str, Prediction],
    after: dict[str, Prediction],
    path: Path,
) -> None:
    strokes = _strokes(shots, held)
    rows, cols = _grid(len(strokes))
    fig, axes = plt.subplots(rows, cols, figsize=(4.2 * cols, 3.0 * rows), squeeze=False)
    for ax, (name, is_held) in zip(axes.flat, strokes, strict=False):
        for s in shots:
            if s.stroke == name:
                ax.plot(s.position[:, 0], s.position[:, 1], ".", ms=3, color=SEEN, alpha=0.6)
        for p, colour, label in (
            (before[name], OURS, "our world"),
            (after[name], FITTED, "fitted"),
        ):
            _, pos = _clip(p)
            ax.plot(pos[:, 0], pos[:, 1], "-", color=colour, lw=1.5, label=label)
        ax.axvline(GOAL_LINE_X, color="k", lw=0.6)
        ax.set_title(f"{name} ({'held out' if is_held else 'fitted'})", fontsize=9)
        ax.set_xlim(-1.2, GOAL_LINE_X + 0.4)
        ax.set_xlabel("x (m)")
        ax.set_ylabel("y (m)")
    for ax in list(axes.flat)[len(strokes) :]:
        ax.axis("off")
    axes.flat[0].legend(fontsize=7, loc="best")
    fig.suptitle("Ball paths from above: observed samples (dots), predicted means (lines)")
    fig.tight_layout()
    save_figure(fig, path, dpi=DPI)
    plt.close(fig)


def draw_time(
    shots: list[Shot],
    held: set[str],
    before: dict[str, Prediction],
    after: dict[str, Prediction],
    path: Path,
) -> None:
    strokes = _strokes(shots, held)
    fig, axes = plt.subplots(2, len(strokes), figsize=(3.2 * len(strokes), 5.0), squeeze=False)
    for k, (name, is_held) in enumerate(strokes):
        ax_x, ax_z = axes[0, k], axes[1, k]
        for s in shots:
            if s.stroke == name:
                ax_x.plot(s.t, s.position[:, 0], ".", ms=3, color=SEEN, alpha=0.6)
                ax_z.plot(s.t, s.position[:, 2], ".", ms=3, color=SEEN, alpha=0.6)
        for p, colour in ((before[name], OURS), (after[name], FITTED)):
            t, pos = _clip(p)
            ax_x.plot(t, pos[:, 0], "-", color=colour, lw=1.3)
            ax_z.plot(t, pos[:, 2], "-", color=colour, lw=1.3)
        ax_x.set_title(f"{name}\n({'held out' if is_held else 'fitted'})", fontsize=8)
        ax_x.set_ylabel("x (m)")
        ax_z.set_ylabel("z (m)")
        ax_z.set_xlabel("t from decision (s)")
    fig.suptitle("Against time: observed (dots), our world (grey), fitted (blue)")
    fig.tight_layout()
    save_figure(fig, path, dpi=DPI)
    plt.close(fig)


def draw_errors(errors: list[ShotError], path: Path) -> None:
    held = [e for e in errors if e.held_out and math.isfinite(e.observed_t)]
    fig, (ay, at) = plt.subplots(1, 2, figsize=(10, 3.4))
    if held:
        x = np.arange(len(held))
        ay.bar(x - 0.2, [abs(e.dy_before) * 100 for e in held], 0.4, color=OURS, label="our world")
        ay.bar(x + 0.2, [abs(e.dy_after) * 100 for e in held], 0.4, color=FITTED, label="fitted")
        at.bar(x - 0.2, [abs(e.dt_before) for e in held], 0.4, color=OURS)
        at.bar(x + 0.2, [abs(e.dt_after) for e in held], 0.4, color=FITTED)
        for ax in (ay, at):
            ax.set_xticks(x, [e.shot for e in held], rotation=60, fontsize=7)
        ay.axhline(5, color="k", lw=0.6, ls=":")
        at.axhline(0.05, color="k", lw=0.6, ls=":")
        ay.legend(fontsize=8)
    ay.set_ylabel("|goal-line y error| (cm)")
    at.set_ylabel("|error of time at x = 3.25| (s)")
    fig.suptitle("Held-out shots: predicted against observed at the goal line")
    fig.tight_layout()
    save_figure(fig, path, dpi=DPI)
    plt.close(fig)


def _f(v: float, digits: int = 3) -> str:
    return (
        "" if not math.isfinite(v) else f"{v:.{digits}g}" if abs(v) >= 1000 else f"{v:.{digits}f}"
    )


def _verdict(summary: Summary) -> str:
    """Whether the fit predicts what it was not fitted to, said where a reader looks first."""
    if summary.generalizes is None:
        return "<p>No held-out shot was read: nothing says whether the fit generalizes.</p>"
    if summary.generalizes:
        return "<p>The fitted world predicts the held-out shots no worse than ours.</p>"
    return (
        "<p><b>The fit does not generalize</b>: the fitted world predicts the held-out shots "
        "worse than ours. Its values explain its own shots only; its sigmas are not to be "
        "trusted, however small. Shoot more strokes, or fit fewer parameters.</p>"
    )


def build_report(
    out: Path,
    c: Calibration,
    shots: list[Shot],
    held: set[str],
    before: dict[str, Prediction],
    after: dict[str, Prediction],
    errors: list[ShotError],
    summary: Summary,
    title: str,
) -> Path:
    out.mkdir(parents=True, exist_ok=True)
    strokes = held_out_per_stroke(errors)
    draw_top(shots, held, before, after, out / "paths_top.png")
    draw_time(shots, held, before, after, out / "paths_time.png")
    draw_errors(errors, out / "held_out.png")
    rows = "".join(
        f"<tr><td>{p.name}</td><td>{_f(p.value, 4)}</td><td>{_f(p.estimate, 4)}</td>"
        f"<td>{_f(p.nominal, 4)}</td><td>{_f(p.sigma, 3)}</td><td>{_f(p.sigma_jacobian, 3)}</td>"
        f"<td>{_f(p.sigma_bootstrap, 3)}</td><td>{_f(p.sigma_search, 3)}</td>"
        f"<td>{_f(p.sigma_probe, 3)}</td><td>{_f(p.sigma_profile, 3)}</td><td>{_f(p.interval[0], 4)} to {_f(p.interval[1], 4)}</td>"
        f"<td>{'yes' if p.determined else '<b>no</b>: ' + held_at(p)}</td></tr>"
        for p in c.parameters
    )
    shot_rows = "".join(
        f"<tr><td>{html.escape(e.shot)}</td><td>{html.escape(e.stroke)}</td>"
        f"<td>{'held out' if e.held_out else 'fitted'}</td><td>{_f(e.observed_y)}</td>"
        f"<td>{_f(e.dy_before)}</td><td>{_f(e.dy_after)}</td><td>{_f(e.observed_t)}</td>"
        f"<td>{_f(e.dt_before)}</td><td>{_f(e.dt_after)}</td>"
        f"<td>{_f(e.rms_before)}</td><td>{_f(e.rms_after)}</td></tr>"
        for e in errors
    )
    fitted = {p.name for p in c.parameters}
    kept = ", ".join(f"{n} {q.shown(q.nominal)}" for n, q in PARAMETERS.items() if n not in fitted)
    unfitted = (
        f"<p>Not fitted, at our values: {kept} (<code>--params</code> names them, "
        "<code>--params all</code> fits all seven).</p>"
        if kept
        else ""
    )
    sv = ", ".join(f"{v:.3g}" for v in c.singular_values)
    weak = ", ".join(f"{p.name} {v:+.2f}" for p, v in zip(c.parameters, c.weakest, strict=True))
    body = f"""
<p>{len(shots)} shots, {len(held)} held out. Residual RMS per coordinate of the fitted shots:
{c.nominal.rms_m * 100:.1f} cm in our world, {c.fitted.rms_m * 100:.1f} cm calibrated
({c.evaluations} candidate worlds, {c.seconds:.0f} s).</p>
<h2>Held-out shots at the goal line</h2>
<p>{summary.read} of {summary.shots} held-out shots read. Mean |y error|
{_f(summary.y_before * 100, 1)} cm before, {_f(summary.y_after * 100, 1)} cm after (worst
{_f(summary.y_worst_after * 100, 1)} cm); mean |time error at x = 3.25|
{_f(summary.t_before)} s before, {_f(summary.t_after)} s after (worst {_f(summary.t_worst_after)} s).
Each held-out stroke's shots averaged ({strokes.read} strokes): |y error|
{_f(strokes.y_before * 100, 1)} cm before, {_f(strokes.y_after * 100, 1)} cm after; |time error|
{_f(strokes.t_before)} s before, {_f(strokes.t_after)} s after (worst {_f(strokes.t_worst_after)} s).
A single shot also scatters about its stroke's mean, which no world predicts.</p>
{_verdict(summary)}
<img src="held_out.png" alt="held-out errors">
<h2>Parameters</h2>
<table><tr><th>parameter</th><th>world</th><th>estimate</th><th>ours</th><th>sigma</th>
<th>Jacobian</th><th>bootstrap</th><th>search</th><th>probes</th><th>profile</th><th>the observations allow</th>
<th>determined</th></tr>{rows}</table>
{unfitted}
<p>Singular values of the data Jacobian (unit space, over the residuals' sigma): {sv}.
Weakest direction: {weak}.</p>
<h2>Paths</h2>
<img src="paths_top.png" alt="paths from above">
<img src="paths_time.png" alt="paths against time">
<h2>Every shot</h2>
<table><tr><th>shot</th><th>stroke</th><th>role</th><th>observed y (m)</th><th>dy ours</th>
<th>dy fitted</th><th>observed t (s)</th><th>dt ours</th><th>dt fitted</th>
<th>RMS ours (m)</th><th>RMS fitted (m)</th></tr>{shot_rows}</table>
"""
    page = out / "index.html"
    write_page(page, title, body)
    return page
