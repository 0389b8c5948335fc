"""The README's calibration figures: synthetic worlds fitted, and the loop in one of them.

    python benchmarks/calibration.py worlds [--out reports/calibration] [--trials 320]
    python benchmarks/calibration.py loop CALIBRATED_RUN UNCALIBRATED_RUN [--out ...]

``worlds`` observes four worlds of our own with their physics changed (``batter-calibrate
synth``: three shots of each of six shipped strokes, 1 cm camera noise, 1 mm ball placement),
fits each with ``batter-calibrate``'s defaults (three strokes fitted, three held out), and
writes each world's physics file and report under ``<out>/<world>/`` and the table of all of
them in ``<out>/worlds.md``. ``loop`` plays the winners of two ``batter-search`` runs for one
target, one run with ``--physics <out>/slow/physics.json`` and one without, and the shipped
stroke for that target, in the slow world itself; it writes ``<out>/loop.md`` and
``<out>/loop.png``.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import math
import os
import sys
from pathlib import Path

sys.path.insert(0, os.path.join(os.path.dirname(__file__), ".."))

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt

from batter.base.atomic import save_figure, write_text
from batter.strokes.table import DEFAULT_DIR, load, load_dir
from batter.world.physics import DEFAULT_PARAMS, PARAMETERS
from stroke_search.engine.measure import measure
from stroke_search.engine.rollout import RolloutEngine
from stroke_search.engine.world_paths import WorldRollouts
from stroke_search.loop.calib_file import physics_json, write_physics
from stroke_search.loop.calib_fit import FitSettings, held_at
from stroke_search.loop.calib_holdout import by_stroke, shot_errors, summarize
from stroke_search.loop.calib_report import build_report
from stroke_search.loop.calib_run import run_calibration, split_holdout
from stroke_search.loop.synthetic import Camera, changed_world, launch_ratio, synthetic_shots

FIT = ("search_center", "search_right", "search_y+0.35")
HELD = ("search_y+0.80", "search_y-0.35", "search_y-0.80")
DRAWS, JITTER = 4, 0.001
"""Rollouts per stroke and world, and their ball placement spread (m): ``batter-calibrate``'s
defaults, for the fit and for the true world's own prediction alike."""
WORLDS = {
    "slow": ({"bat_restitution": 0.15, "servo_gain": 0.2}, 50.0, "a dead bat, a lagging servo"),
    "fast": ({"bat_restitution": 0.95}, 10.0, "the liveliest bat"),
    "floor": (
        {"floor_friction": PARAMETERS["floor_friction"].nominal / 2},
        50.0,
        "floor friction / 2",
    ),
    "bounce": ({"floor_restitution": 0.3}, 10.0, "floor restitution 0.3"),
}


def worlds(out: Path, trials: int) -> None:
    tables = {t.name: t for t in load_dir(DEFAULT_DIR)}
    rows = [
        "| world | off the bat | camera | changed | fitted (± sigma) | held-out y error, ours -> "
        "fitted | held-out time error, ours -> fitted | per held-out stroke (its shots "
        "averaged): y, time, ours -> fitted | the true world's own: y, time; per stroke | "
        "fit RMS, ours -> fitted | s |",
        "| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |",
    ]
    for name, (changes, rate, label) in WORLDS.items():
        world = changed_world(changes)
        ratio = launch_ratio(world, [tables[n] for n in FIT + HELD])
        shots = synthetic_shots(world, [tables[n] for n in FIT + HELD], 3, Camera(rate, 0.01), 7)
        held = split_holdout(shots, ",".join(HELD))
        settings = FitSettings(trials=trials)
        r = run_calibration(shots, tables, DEFAULT_PARAMS, held, settings, DRAWS, JITTER)
        c, s = r.calibration, r.summary
        # The bound: the changed world's own rollouts, drawn as the fit draws its worlds, cannot
        # predict a shot closer than the shots scatter (a bounce's outcome jumps with a
        # millimetre of where the ball sat).
        every = WorldRollouts([tables[n] for n in sorted(FIT + HELD)], DRAWS, JITTER, settings.seed)
        (own,) = every.predict([world])
        own_errors = [e for e in shot_errors(shots, set(held), own, own) if e.held_out]
        truth, truth_per = summarize(own_errors), summarize(by_stroke(own_errors))
        per = r.stroke_summary
        d = out / name
        write_physics(d / "physics.json", physics_json(c, list(r.errors), s, {"world": changes}))
        build_report(d / "report", c, shots, set(held), r.before, r.after, list(r.errors), s, label)
        fitted = "; ".join(
            f"{n} {changes[n]:.4g} -> {p.estimate:.4g} ± {p.sigma:.2g} (allowed "
            f"{p.interval[0]:.3g} to {p.interval[1]:.3g}"
            f"{'' if p.determined else '; undetermined, ' + held_at(p)})"
            for n, p in ((n, c.parameter(n)) for n in changes)
        )
        others = [p for p in c.parameters if p.name not in changes]
        within = sum(abs(p.estimate - p.nominal) <= 2 * p.sigma for p in others)
        rows.append(
            f"| {label} | {ratio:.2f}x | {rate:.0f} Hz | {', '.join(changes)} | {fitted}; the other "
            f"{len(others)} within 2 sigma of ours: {within} | {s.y_before * 100:.1f} -> "
            f"{s.y_after * 100:.1f} cm (worst {s.y_worst_after * 100:.1f}) | {s.t_before:.3f} -> "
            f"{s.t_after:.3f} s (worst {s.t_worst_after:.3f}) | {per.y_before * 100:.1f} -> "
            f"{per.y_after * 100:.1f} cm, {per.t_before:.3f} -> {per.t_after:.3f} s (worst "
            f"{per.t_worst_after:.3f}) | {truth.y_after * 100:.1f} cm, "
            f"{truth.t_after:.3f} s (worst {truth.t_worst_after:.3f}); "
            f"{truth_per.y_after * 100:.1f} cm, {truth_per.t_after:.3f} s | "
            f"{c.nominal.rms_m * 100:.1f} -> "
            f"{c.fitted.rms_m * 100:.1f} cm | {c.seconds:.0f} |"
        )
        print(rows[-1], flush=True)
    write_text(out / "worlds.md", "\n".join(rows) + "\n")


def loop(cal: Path, nocal: Path, out: Path) -> None:
    changes = WORLDS["slow"][0]
    world = changed_world(changes)
    winner = load(next((cal / "strokes").glob("*.json")))
    target = winner.target_y
    assert target is not None
    shipped = next(t for t in load_dir(DEFAULT_DIR) if t.target_y == target)
    plain = load(next((nocal / "strokes").glob("*.json")))
    strokes = [
        dataclasses.replace(winner, name="calibrated"),
        dataclasses.replace(plain, name="uncalibrated"),
        dataclasses.replace(shipped, name="shipped"),
    ]
    nominal = WorldRollouts(strokes, draws=16, jitter=0.001, seed=3).predict([world])[0]
    engine = RolloutEngine(contacts=world.contacts)
    noisy, results = measure(engine, strokes, "default", 64, 5, world=world)
    lines = [
        f"Target y = {target:+.2f} m, played in the slow world ({json.dumps(changes)}).",
        "",
        "| stroke | its table (the world it was measured in) | slow world, 1 mm placement: y, t | "
        "slow world, `default` noise: y ± sd, success |",
        "| --- | --- | --- | --- |",
    ]
    fig, ax = plt.subplots(figsize=(8, 4))
    for s, t, r in zip(strokes, noisy, results, strict=True):
        p = nominal[s.name]
        g = t.crossings[-1]
        own = s.crossings[-1]
        lines.append(
            f"| {s.name} | y {own.y:+.3f}, t {own.t:.2f} s | y {p.cross_y[-1]:+.3f} "
            f"({p.cross_y[-1] - target:+.3f}), t {p.cross_t[-1]:.2f} s | {g.y:+.3f} ± {g.y_std:.3f} "
            f"({g.y - target:+.3f}), {t.success_rate:.2f} |"
        )
        for path in r.paths[:24]:
            ax.plot(path[:, 0], path[:, 1], lw=0.5, alpha=0.4, color=_colour(s.name))
        ax.plot([], [], color=_colour(s.name), label=f"{s.name}: {g.y - target:+.3f} m")
    ax.axhline(target, color="k", ls=":", lw=0.8)
    ax.axvline(3.25, color="k", lw=0.8)
    ax.set_xlim(-1.1, 3.5)
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    ax.set_title("The slow world: balls of each stroke (default noise), target dotted")
    ax.legend(fontsize=8)
    fig.tight_layout()
    save_figure(fig, out / "loop.png", dpi=100)
    write_text(out / "loop.md", "\n".join(lines) + "\n")
    print("\n".join(lines))
    assert all(math.isfinite(t.crossings[-1].y) for t in noisy)


def _colour(name: str) -> str:
    return {"calibrated": "#1f77b4", "uncalibrated": "#ff7f0e", "shipped": "#7f7f7f"}[name]


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    sub = ap.add_subparsers(dest="what", required=True)
    w = sub.add_parser("worlds")
    w.add_argument("--out", type=Path, default=Path("reports/calibration"))
    w.add_argument("--trials", type=int, default=320)
    lp = sub.add_parser("loop")
    lp.add_argument("calibrated", type=Path)
    lp.add_argument("uncalibrated", type=Path)
    lp.add_argument("--out", type=Path, default=Path("reports/calibration"))
    a = ap.parse_args()
    if a.what == "worlds":
        worlds(a.out, a.trials)
    else:
        loop(a.calibrated, a.uncalibrated, a.out)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
