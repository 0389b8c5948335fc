"""The shipped strokes' report: every table in ``strokes/`` against the hand-tuned baseline.

    python -m stroke_search.report_shipped [--out reports/strokes] [--rollouts 64] [--noise default]

All strokes are rolled out under the same noise draws, so the comparison is fair.
"""

from __future__ import annotations

import html
from pathlib import Path

from batter.atomic import write_json
from batter.cli import ArgumentParser, positive_int, run
from batter.htmlpage import write_page
from batter.strokes import DEFAULT_DIR, load_dir
from stroke_search.figures import draw_fan, fan_data
from stroke_search.measure import StrokeSpec, measure
from stroke_search.noise import get_preset
from stroke_search.remeasure_hand import HAND_DIR
from stroke_search.report import crossing_data, draw_crossings, table_html, table_rows
from stroke_search.rollout import RolloutEngine

REPORT_DIR = Path(__file__).resolve().parent.parent / "reports" / "strokes"


def build(out: Path, rollouts: int, noise: str, seed: int = 7) -> dict[str, object]:
    get_preset(noise)
    shipped = load_dir(DEFAULT_DIR)
    hand = load_dir(HAND_DIR)
    specs = [
        StrokeSpec(t.name, t.waypoints, t.frames, t.kind, t.target_y) for t in [*shipped, *hand]
    ]
    results = []
    for group in (shipped, hand):  # each set from its own rest pose, under the same draws
        rest = group[0].pose("postrecovery")
        part = [s for s in specs if s.name in {t.name for t in group}]
        results += measure(RolloutEngine(rest=rest), part, noise, rollouts, seed)[1]
    named = list(zip([s.name for s in specs], results, strict=True))
    out.mkdir(parents=True, exist_ok=True)
    draw_fan(
        fan_data([n for n, _ in named[: len(shipped)]], results[: len(shipped)], 16),
        out / "shipped.png",
        "shipped (searched) strokes, seen from above",
    )
    draw_fan(
        fan_data([n for n, _ in named[len(shipped) :]], results[len(shipped) :], 16),
        out / "hand.png",
        "the report's hand-tuned strokes, same noise",
    )
    draw_crossings(crossing_data([n for n, _ in named], results), out / "crossings.png")
    rows = []
    for (name, r), spec in zip(named, specs, strict=True):
        row = table_rows([(name, r)], spec.target_y if spec.target_y is not None else 0.0)[0]
        rows.append(row)
    summary = {
        "noise": noise,
        "rollouts": rollouts,
        "seed": seed,
        "strokes": [
            {
                "name": r.name,
                "kind": s.kind,
                "goal_y": r.goal_y,
                "goal_std": r.goal_std,
                "success": r.success_rate,
                "speed": r.speed,
            }
            for r, s in zip(rows, specs, strict=True)
        ],
    }
    # A stroke whose balls never reach the goal line has NaN there, as Python's json reads it.
    write_json(out / "summary.json", summary, strict=False, indent=1)
    body = (
        f"<p>{len(shipped)} shipped strokes and {len(hand)} hand-tuned ones, {rollouts} rollouts each "
        f"under noise <b>{html.escape(noise)}</b> (the same draws for all).</p>"
        "<img src='shipped.png' alt='shipped'><img src='hand.png' alt='hand'>"
        "<h2>Crossing y at each line</h2><img src='crossings.png' alt='crossings'>"
        "<h2>Every stroke (cost against its own target; hand-tuned strokes against 0)</h2>"
        + table_html(rows)
    )
    write_page(out / "index.html", "Shipped strokes", body)
    return summary


def main(argv: list[str] | None = None) -> int:
    def body() -> int:
        ap = ArgumentParser(prog="report_shipped", description=__doc__.splitlines()[0])
        ap.add_argument("--out", type=Path, default=REPORT_DIR)
        ap.add_argument("--rollouts", type=positive_int, default=64)
        ap.add_argument("--noise", default="default")
        a = ap.parse_args(argv)
        s = build(a.out, a.rollouts, a.noise)
        for row in s["strokes"]:  # type: ignore[attr-defined]
            print(
                f"{row['name']:18s} {row['kind']:10s} goal y {row['goal_y']:+.3f} ± {row['goal_std']:.3f} m  "
                f"success {row['success']:.2f}  speed {row['speed']:.2f} m/s"
            )
        print(f"wrote {a.out / 'index.html'}")
        return 0

    return run("report_shipped", body)


if __name__ == "__main__":
    raise SystemExit(main())
