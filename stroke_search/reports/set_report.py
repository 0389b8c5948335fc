"""A stroke set's report: its strokes against the shipped and the hand-tuned sets.

Every stroke of every set is rolled out under the same noise draws, each set from its own
rest pose, so the comparison is fair. Built by ``batter-search --set`` (or ``--targets``) into
``<out>/report/``; the verdict of each target's search is read from its run folder.
"""

from __future__ import annotations

import html
import math
import os
from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np

from batter.base.atomic import write_json
from batter.base.errors import BatterError
from batter.base.htmlpage import write_page
from batter.strokes.table import StrokeTable, load_dir
from batter.world.physics import WorldPhysics
from stroke_search.engine.measure import measure
from stroke_search.engine.noise import get_preset
from stroke_search.engine.outcomes import RolloutResult
from stroke_search.engine.rollout import RolloutEngine
from stroke_search.loop.baselines import shipped_dir
from stroke_search.loop.config import read_config
from stroke_search.loop.hand import HAND_DIR
from stroke_search.loop.run_folder import RunFolder
from stroke_search.loop.search import search_world
from stroke_search.loop.verdict import standing
from stroke_search.reports.figures import crossing_data, draw_crossings, draw_fan, fan_data

REPORT_ROLLOUTS = 64
REPORT_SEED = 7
"""The draws every set is measured under (the shipped report's)."""


@dataclass(frozen=True)
class SetRow:
    """One stroke of one set, measured under the report's draws."""

    set_name: str
    stroke: str
    target_y: float | None
    """The goal-line y it was searched for (m), or None for a hand-tuned stroke."""
    goal_y: float
    """Mean goal-line y (m)."""
    goal_std: float
    """Spread of the goal-line y (m)."""
    success: float
    """Fraction of rollouts that scored (1)."""
    speed: float
    """Mean ball speed at the first goalie line (m/s)."""
    setup: float
    """Time from the decision to the swing (s)."""
    cost: float | None
    """Cost against its own target (1), or None without one."""


def measure_sets(
    sets: list[tuple[str, list[StrokeTable]]],
    noise: str,
    rollouts: int,
    seed: int,
    world: WorldPhysics | None = None,
) -> list[tuple[str, list[StrokeTable], list[RolloutResult]]]:
    """Every set's strokes under the same draws, in the calibrated ``world`` if one is given
    (a set searched with ``--physics``), else in ours."""
    out = []
    contacts = world.contacts if world is not None else None
    for name, tables in sets:
        rest = tables[0].pose("postrecovery")
        specs = [t.stroke() for t in tables]
        engine = RolloutEngine(contacts=contacts, rest=rest, ground=get_preset(noise).has_ground)
        out.append((name, tables, measure(engine, specs, noise, rollouts, seed, world=world)[1]))
    return out


def set_rows(measured: list[tuple[str, list[StrokeTable], list[RolloutResult]]]) -> list[SetRow]:
    rows = []
    for set_name, tables, results in measured:
        for t, r in zip(tables, results, strict=True):
            s = standing(t.name, r, t.target_y if t.target_y is not None else 0.0)
            rows.append(
                SetRow(
                    set_name,
                    t.name,
                    t.target_y,
                    s.goal_y,
                    s.goal_std,
                    s.success,
                    float(np.nanmean(r.speed)) if np.isfinite(r.speed).any() else 0.0,
                    t.setup_time,
                    s.cost if t.target_y is not None else None,
                )
            )
    return rows


def _f(v: float | None, fmt: str) -> str:
    return "–" if v is None or not math.isfinite(v) else format(v, fmt)


def rows_html(rows: list[SetRow]) -> str:
    head = "".join(
        f"<th>{h}</th>"
        for h in (
            "set",
            "stroke",
            "target y (m)",
            "goal y (m)",
            "σ goal y (m)",
            "success",
            "speed (m/s)",
            "setup (s)",
            "cost",
        )
    )
    body = "".join(
        f"<tr><td>{html.escape(r.set_name)}</td><td>{html.escape(r.stroke)}</td>"
        f"<td>{_f(r.target_y, '+.2f')}</td><td>{_f(r.goal_y, '+.3f')}</td>"
        f"<td>{_f(r.goal_std, '.3f')}</td><td>{r.success:.2f}</td><td>{r.speed:.2f}</td>"
        f"<td>{r.setup:.2f}</td><td>{_f(r.cost, '.3f')}</td></tr>"
        for r in rows
    )
    return f"<table><tr>{head}</tr>{body}</table>"


@dataclass(frozen=True)
class SetSummary:
    """One set in one line: its strokes' figures, averaged."""

    set_name: str
    strokes: int
    success: float
    """Mean fraction of rollouts that scored (1)."""
    goal_std: float
    """Mean σ of the goal-line crossing (m)."""
    speed: float
    """Mean ball speed at the first goalie line (m/s)."""
    setup: float
    """Mean time from the decision to the swing (s)."""


def set_summaries(rows: list[SetRow]) -> list[SetSummary]:
    out = []
    for name in dict.fromkeys(r.set_name for r in rows):
        mine = [r for r in rows if r.set_name == name]
        stds = [r.goal_std for r in mine if math.isfinite(r.goal_std)]
        out.append(
            SetSummary(
                name,
                len(mine),
                float(np.mean([r.success for r in mine])),
                float(np.mean(stds)) if stds else math.nan,
                float(np.mean([r.speed for r in mine])),
                float(np.mean([r.setup for r in mine])),
            )
        )
    return out


def summaries_html(sums: list[SetSummary]) -> str:
    head = "".join(
        f"<th>{h}</th>"
        for h in ("set", "strokes", "success", "σ goal y (m)", "speed (m/s)", "setup (s)")
    )
    body = "".join(
        f"<tr><td>{html.escape(s.set_name)}</td><td>{s.strokes}</td><td>{s.success:.2f}</td>"
        f"<td>{_f(s.goal_std, '.3f')}</td><td>{s.speed:.2f}</td><td>{s.setup:.2f}</td></tr>"
        for s in sums
    )
    return f"<h2>The sets, averaged over their strokes</h2><table><tr>{head}</tr>{body}</table>"


def _verdicts(root: Path, names: list[str]) -> str:
    """Each target's verdict, plainly, from its run folder's summary."""
    items = []
    bad = 0
    for stroke in names:
        target = stroke.removeprefix("search_")
        folder = RunFolder(root).sub(target)
        try:
            v = folder.read_summary().verdict
        except BatterError:
            v = None
        if v is None:
            continue
        bad += not v.playable
        colour = "#2e7d32" if v.playable else "#c0392b"
        ok = "good enough to play" if v.playable else "<b>NOT good enough to play</b>"
        why = "".join(f"<li>{html.escape(p)}</li>" for p in v.problems)
        notes = "".join(f"<li>note: {html.escape(n)}</li>" for n in v.notes)
        advice = f"<li>{html.escape(v.advice)}</li>" if v.advice else ""
        link = f"../{html.escape(target)}/report/index.html"
        items.append(
            f"<li><a href='{link}'>{html.escape(stroke)}</a> (target {v.target_y:+.2f} m): "
            f"<span style='color:{colour}'>{ok}</span>; cost {v.winner.cost:.3f}"
            + (f", hand-tuned {v.hand.name} {v.hand.cost:.3f}" if v.hand else "")
            + (f", shipped {v.shipped.name} {v.shipped.cost:.3f}" if v.shipped else "")
            + f"<ul>{why}{notes}{advice}</ul></li>"
        )
    if not items:
        return ""
    colour = "#2e7d32" if not bad else "#c0392b"
    head = (
        f"every one of the {len(items)} strokes is good enough to play"
        if not bad
        else f"{bad} of the {len(items)} strokes are NOT good enough to play"
    )
    return (
        f"<div style='border:3px solid {colour};padding:0.6em 1em;margin:1em 0'>"
        f"<p style='font-size:1.25em;color:{colour};margin:0.2em 0'><b>Verdict: {head}</b></p>"
        f"<ul>{''.join(items)}</ul></div>"
    )


def build_comparison(
    out: Path,
    sets: list[tuple[str, Path]],
    noise: str,
    title: str,
    intro: str,
    verdicts: str = "",
    footer: str = "",
    world: WorldPhysics | None = None,
) -> Path:
    """Write ``out/index.html``: every stroke of every set under the same draws (in the
    calibrated ``world``, if given), a fan of each set from above, the first set's crossing
    histograms, and a table of them all."""
    loaded = [(name, load_dir(d)) for name, d in sets]
    measured = measure_sets(loaded, noise, REPORT_ROLLOUTS, REPORT_SEED, world)
    out.mkdir(parents=True, exist_ok=True)
    figs = []
    for k, (name, tables, results) in enumerate(measured):
        p = out / f"set{k}.png"
        draw_fan(
            fan_data([t.name for t in tables], results, 16, targets=[t.target_y for t in tables]),
            p,
            f"{name}: {REPORT_ROLLOUTS} rollouts of each stroke (16 drawn), seen from above",
        )
        figs.append(f"<img src='{p.name}' alt='{html.escape(name)}'>")
    first = measured[0][1]
    draw_crossings(
        crossing_data([t.name for t in first], measured[0][2], [t.target_y for t in first]),
        out / "crossings.png",
    )
    rows = set_rows(measured)
    write_json(
        out / "summary.json",
        {
            "noise": noise,
            "rollouts": REPORT_ROLLOUTS,
            "seed": REPORT_SEED,
            # Relative to the report, so that a report moved with its strokes still names them.
            "sets": [[name, os.path.relpath(d, out)] for name, d in sets],
            "strokes": [_finite(asdict(r)) for r in rows],
        },
    )
    body = (
        verdicts
        + f"<p>{intro} {REPORT_ROLLOUTS} rollouts each under noise <b>{html.escape(noise)}</b>, "
        "the same draws for all, each set from its own rest pose (the searched strokes from "
        "READY, where the robot waits; the hand-tuned from HOME, the report's rest pose). "
        "Costs are against each stroke's own target; σ is the standard deviation of the "
        "goal-line crossing y; setup is the time from the decision to the swing. These draws "
        f"(seed {REPORT_SEED}) are the report's own, the same for every set, so a stroke's "
        "cost here differs a little from its verdict's, measured under its search's draws."
        + (" All in the calibrated world the set was searched in." if world is not None else "")
        + "</p>"
        + summaries_html(set_summaries(rows))
        + "<h2>Every stroke</h2>"
        + rows_html(rows)
        + "<h2>Ball paths</h2>"
        + "".join(figs)
        + f"<h2>{html.escape(sets[0][0])}: crossing y at each line</h2>"
        "<p>Each stroke a row; the triangles on the fans and the dashed lines here are each "
        "stroke's target.</p>"
        "<img src='crossings.png' alt='crossings'>" + footer
    )
    page = out / "index.html"
    write_page(page, title, body)
    return page


def _finite(d: dict[str, object]) -> dict[str, object]:
    return {k: (None if isinstance(v, float) and not math.isfinite(v) else v) for k, v in d.items()}


def build_set_report(
    root: Path,
    strokes: Path,
    noise: str,
    report: Path | None = None,
    shown: Path | None = None,
    world: WorldPhysics | None = None,
) -> Path:
    """Write ``root/report/index.html`` (or ``report/index.html``): the set in ``strokes``
    against the shipped set for ``noise`` and the hand-tuned set, and each target's verdict,
    all in the calibrated ``world`` the set was searched in, if any. ``shown`` is where the
    page says the set is (default ``strokes``): a search stages the set before moving it
    there."""
    own = load_dir(strokes)
    q = html.escape(str(shown or strokes))
    return build_comparison(
        report or root / "report",
        [("this set", strokes), ("shipped", Path(shipped_dir(noise))), ("hand-tuned", HAND_DIR)],
        noise,
        f"Stroke set: {root.name}",
        f"{len(own)} strokes of this set against the shipped set "
        f"({html.escape(shipped_dir(noise))}) and the report's hand-tuned strokes,",
        _verdicts(root, [t.name for t in own]),
        f"<p>Play it: <code>batter-play --level hard --strokes {q}</code>; over many games: "
        f"<code>batter-play --level hard --seeds 0:20 --strokes {q}</code>.</p>",
        world,
    )


def rebuild_set_report(root: Path, report: Path | None = None) -> Path:
    """``batter-report`` on a set's folder; the page into ``report`` (default
    ``root/report``)."""
    noise, world = "default", None
    for config in sorted(root.glob("*/config.json")):
        try:
            cfg = read_config(config)
        except BatterError:
            continue
        noise = cfg.noise
        try:
            world = search_world(cfg)
        except BatterError as e:
            # The set's own report re-measures its strokes in the world they were searched in.
            raise BatterError(
                f"{root} was searched with --physics {cfg.physics}, which its report needs to "
                f"measure the set again and which cannot be used now ({e}); rebuild it from "
                "where the search ran, with that file as it was"
            ) from None
        break
    return build_set_report(root, RunFolder(root).strokes, noise, report=report, world=world)


def build_shipped_report(out: Path, noise: str = "default") -> Path:
    """The shipped strokes against the report's hand-tuned ones (``batter-report --shipped``)."""
    shipped = Path(shipped_dir(noise))
    return build_comparison(
        out,
        [("shipped", shipped), ("hand-tuned", HAND_DIR)],
        noise,
        "Shipped strokes",
        f"The shipped strokes ({len(load_dir(shipped))}) and the report's hand-tuned ones,",
    )
