"""``batter-calibrate``: fit our world's physics to ball paths seen elsewhere, and the
observations it fits.

batter-calibrate OBS.csv --strokes DIR [--params default|all|NAME,...] [--holdout auto|none|STROKE,...]
                 [--out DIR] [--trials N] [--draws K] [--jitter MM] [--seed N] [--quiet]
batter-calibrate convert TRACE.csv --report DIR --out OBS.csv [--strokes DIR] [--prefix P]
batter-calibrate synth --strokes DIR --out OBS.csv [--set NAME=VALUE ...] [--only STROKE,...]
                 [--shots N] [--rate HZ] [--noise M] [--jitter MM] [--seed N]

The first form writes ``<out>/physics.json`` (``batter-play --physics``, ``batter-search
--physics``) and ``<out>/report/index.html``. ``convert`` turns a game's ``batter-play
--trace`` and ``--report`` into observations; ``synth`` observes a world of our own with its
physics changed (``--set``), a calibration's test.
"""

from __future__ import annotations

import argparse
import difflib
import hashlib
import sys
from pathlib import Path
from typing import TYPE_CHECKING

from batter.base.atomic import check_apart, check_output, staged_folder
from batter.base.cli import ArgumentParser, add_seed, bounded_int, finite_float, run
from batter.base.errors import BatterError
from batter.base.reading import read_text
from batter.play.observations import parse_observations, write_observations
from batter.strokes.table import StrokeTable, load_dir
from batter.world.physics import DEFAULT_PARAMS, PARAMETERS, WorldPhysics

if TYPE_CHECKING:
    from stroke_search.loop.calib_holdout import Summary

PROG = "batter-calibrate"
SUBCOMMANDS = ("convert", "synth")
MAX_TRIALS = 20_000
MAX_DRAWS = 64


def fit_parser() -> ArgumentParser:
    ap = ArgumentParser(
        prog=PROG,
        description="Fit the world's physics so that rollouts of the observed strokes reproduce "
        "the observed ball paths. Subcommands: convert (a game's trace into observations), "
        "synth (observations of a changed world of our own).",
    )
    ap.add_argument("observations", type=Path, help="observation CSV (shot,stroke,t,ball_x,...)")
    ap.add_argument("--strokes", type=Path, required=True, help="the stroke tables played")
    ap.add_argument(
        "--params",
        default="default",
        help=f"parameters to fit: default ({', '.join(DEFAULT_PARAMS)}), "
        f"all ({', '.join(PARAMETERS)}), or NAME,NAME",
    )
    ap.add_argument(
        "--holdout",
        default="auto",
        help="strokes whose shots are predicted, not fitted: auto (the later half of the strokes "
        "by name; every third shot if one stroke), none, or STROKE,STROKE",
    )
    ap.add_argument(
        "--out", type=Path, help="output folder (default runs/calibrate-<observations>)"
    )
    ap.add_argument(
        "--trials",
        type=bounded_int(8, MAX_TRIALS),
        default=320,
        help="candidate worlds searched (default 320)",
    )
    ap.add_argument(
        "--draws",
        type=bounded_int(1, MAX_DRAWS),
        default=4,
        help="rollouts per stroke and world, their mean the prediction (default 4)",
    )
    ap.add_argument(
        "--jitter",
        type=finite_float,
        default=1.0,
        help="ball placement spread of those rollouts, mm (default 1)",
    )
    add_seed(ap, 0)
    ap.add_argument("--quiet", action="store_true", help="print only the parameters")
    return ap


def convert_parser() -> ArgumentParser:
    ap = ArgumentParser(
        prog=f"{PROG} convert",
        description="Turn a game's batter-play --trace CSV and --report folder into observations.",
    )
    ap.add_argument("trace", type=Path, help="batter-play --trace output")
    ap.add_argument("--report", type=Path, required=True, help="batter-play --report folder")
    ap.add_argument("--out", type=Path, required=True, help="observation CSV to write")
    ap.add_argument(
        "--strokes",
        type=Path,
        help="the game's stroke tables: shots whose swing was late are left out",
    )
    ap.add_argument("--prefix", default="", help="shot names' prefix (default s<seed>-)")
    return ap


def synth_parser() -> ArgumentParser:
    ap = ArgumentParser(
        prog=f"{PROG} synth",
        description="Observe strokes in our world with its physics changed: rollouts seen by a "
        "camera with Gaussian noise.",
    )
    ap.add_argument("--strokes", type=Path, required=True, help="stroke tables to play")
    ap.add_argument("--out", type=Path, required=True, help="observation CSV to write")
    ap.add_argument(
        "--set",
        action="append",
        default=[],
        metavar="NAME=VALUE",
        help=f"a changed parameter (repeatable): {', '.join(PARAMETERS)}",
    )
    ap.add_argument("--only", help="strokes to play, comma-separated (default all)")
    ap.add_argument(
        "--shots", type=bounded_int(1, 100), default=4, help="shots per stroke (default 4)"
    )
    ap.add_argument("--rate", type=finite_float, default=50.0, help="camera rate, Hz (default 50)")
    ap.add_argument(
        "--noise", type=finite_float, default=0.01, help="camera noise, m (default 0.01)"
    )
    ap.add_argument(
        "--jitter", type=finite_float, default=1.0, help="ball placement spread, mm (default 1)"
    )
    add_seed(ap, 0)
    return ap


def _jitter(mm: float) -> float:
    if not 0.0 <= mm <= 50.0:
        raise BatterError(f"--jitter {mm} mm must be within 0..50")
    return mm / 1000.0


def parse_params(text: str) -> tuple[str, ...]:
    if text.strip() == "all":
        return tuple(PARAMETERS)
    if text.strip() == "default":
        return DEFAULT_PARAMS
    names = tuple(n.strip() for n in text.split(",") if n.strip())
    if not names:
        raise BatterError("--params names no parameter; give default, all, or NAME,NAME")
    mixed = sorted({"default", "all"} & set(names))
    if mixed:
        raise BatterError(f"--params: {mixed[0]} stands alone, not among names")
    for n in names:
        if n not in PARAMETERS:
            raise BatterError(
                f"--params: unknown parameter {n!r}; give default, all, or names from "
                f"{', '.join(PARAMETERS)}"
            )
    if not names or len(set(names)) != len(names):
        raise BatterError("--params must name each parameter once")
    return names


def fit(argv: list[str]) -> int:
    import optuna

    from stroke_search.loop.calib_file import physics_json, write_physics
    from stroke_search.loop.calib_fit import FitSettings, held_at
    from stroke_search.loop.calib_report import build_report
    from stroke_search.loop.calib_run import run_calibration, split_holdout

    a = fit_parser().parse_args(argv)
    names = parse_params(a.params)
    jitter = _jitter(a.jitter)
    out: Path = a.out or Path("runs") / f"calibrate-{a.observations.stem}"
    check_output(out, "--out", directory=True, inside={"physics.json": False, "report": True})
    check_apart(
        out,
        "--out",
        {"--strokes": a.strokes, "observations": a.observations},
        writes=("physics.json", "report"),
    )
    # Read once, before the fit: the bytes hashed are the bytes fitted (UTF-8 round-trips).
    observed = read_text(a.observations, "observations")
    shots = parse_observations(observed, str(a.observations))
    tables = {t.name: t for t in load_dir(a.strokes)}
    missing = sorted({s.stroke for s in shots} - set(tables))
    if missing:
        raise BatterError(f"the observations play strokes not in {a.strokes}: {', '.join(missing)}")
    held = split_holdout(shots, a.holdout)
    fitted = [s for s in shots if s.name not in held]
    if not fitted:
        raise BatterError("--holdout leaves no shots to fit")
    optuna.logging.set_verbosity(optuna.logging.WARNING)
    fit_strokes = sorted({s.stroke for s in fitted})
    if not a.quiet:
        print(
            f"fitting {', '.join(names)} to {len(fitted)} shots of {', '.join(fit_strokes)}; "
            f"{len(held)} shots held out",
            file=sys.stderr,
        )
    r = run_calibration(
        shots, dict(tables), names, held, FitSettings(trials=a.trials, seed=a.seed), a.draws, jitter
    )
    c, summary = r.calibration, r.summary
    info = {
        "observations": str(a.observations),
        "observations_sha256": hashlib.sha256(observed.encode("utf-8")).hexdigest(),
        "strokes": str(a.strokes),
        "fitted_strokes": fit_strokes,
        "held_out_strokes": sorted({s.stroke for s in shots if s.name in held}),
        "draws": a.draws,
        "jitter_m": jitter,
        "seed": a.seed,
    }
    physics = out / "physics.json"
    with staged_folder(out) as stage:  # the physics file and its report, or neither
        write_physics(stage / physics.name, physics_json(c, list(r.errors), summary, info))
        built = build_report(
            stage / "report",
            c,
            shots,
            set(held),
            r.before,
            r.after,
            list(r.errors),
            summary,
            f"Calibration: {a.observations.name}",
        )
    page = out / "report" / built.name
    for p in c.parameters:
        state = "" if p.determined else f"  (undetermined: {held_at(p)})"
        unit = PARAMETERS[p.name].unit_shown
        print(
            f"{p.name:18s} {p.value:10.4g} ± {p.sigma:8.2g} {unit:6s} ours {p.nominal:.4g}"
            f"  allowed {p.interval[0]:.4g} to {p.interval[1]:.4g}{state}"
        )
    if not a.quiet:
        print(
            f"fitted shots: position RMS {c.nominal.rms_m * 100:.1f} cm in our world, "
            f"{c.fitted.rms_m * 100:.1f} cm calibrated"
        )
        if summary.read:
            counted = (
                f"{summary.read}"
                if summary.read == summary.shots
                else f"{summary.read} of {summary.shots} whose goal-line crossing was seen"
            )
            print(
                f"held-out shots ({counted}): goal-line y error {summary.y_before * 100:.1f} -> "
                f"{summary.y_after * 100:.1f} cm, time at x = 3.25 {summary.t_before:.3f} -> "
                f"{summary.t_after:.3f} s (mean absolute)"
            )
            per = r.stroke_summary
            print(
                f"held-out strokes ({per.read}, each the mean of its shots): goal-line y error "
                f"{per.y_before * 100:.1f} -> {per.y_after * 100:.1f} cm, time at x = 3.25 "
                f"{per.t_before:.3f} -> {per.t_after:.3f} s"
            )
        print(f"wrote {physics}")
        print(f"wrote {page}")
    if summary.generalizes is False:
        print(f"{PROG}: warning: {not_general(summary)}", file=sys.stderr)
    return 0


def not_general(summary: Summary) -> str:
    return (
        "the calibrated world predicts the held-out shots worse than ours (goal-line y "
        f"{summary.y_before * 100:.1f} -> {summary.y_after * 100:.1f} cm, time "
        f"{summary.t_before:.3f} -> {summary.t_after:.3f} s): the fit explains its own shots "
        "only, and its values and sigmas are not to be trusted; shoot more strokes, or fit "
        "fewer --params"
    )


def convert_cmd(argv: list[str]) -> int:
    from batter.play.trace_shots import PLAY_JSON, convert

    a = convert_parser().parse_args(argv)
    check_output(a.out, "--out")
    # The play report is read for its play.json alone; a stroke directory, for all it holds.
    played = a.report / PLAY_JSON if a.report.is_dir() else a.report
    check_apart(a.out, "--out", {"trace": a.trace, "--report": played, "--strokes": a.strokes})
    strokes: list[StrokeTable] | None = load_dir(a.strokes) if a.strokes else None
    result = convert(a.trace, a.report, strokes, a.prefix)
    if not result.shots:
        raise BatterError(f"no shots in {a.trace}: " + ("; ".join(result.skipped) or "no swing"))
    write_observations(a.out, list(result.shots))
    for line in result.skipped:
        print(f"{PROG}: note: left out {line}", file=sys.stderr)
    samples = sum(s.n for s in result.shots)
    print(f"wrote {a.out}: {len(result.shots)} shots, {samples} samples")
    return 0


def synth_cmd(argv: list[str]) -> int:
    from stroke_search.loop.synthetic import Camera, changed_world, synthetic_shots

    a = synth_parser().parse_args(argv)
    check_output(a.out, "--out")
    check_apart(a.out, "--out", {"--strokes": a.strokes})
    changes: dict[str, float] = {}
    for item in a.set:
        name, sep, value = item.partition("=")
        if not sep:
            raise BatterError(f"--set {item!r} must be NAME=VALUE")
        if name.strip() in changes:
            raise BatterError(f"--set {name.strip()} is given twice")
        try:
            changes[name.strip()] = finite_float(value)
        except argparse.ArgumentTypeError as e:
            raise BatterError(f"--set {item!r}: {e}") from None
    world = changed_world(changes)
    ours = WorldPhysics()
    for name, value in changes.items():
        if PARAMETERS[name].get(world) == PARAMETERS[name].get(ours):
            # Observations of our own world test nothing a calibration could find.
            print(
                f"{PROG}: note: --set {name}={value:g} is our own value: unchanged", file=sys.stderr
            )
    tables = load_dir(a.strokes)
    if a.only:
        wanted = [n.strip() for n in a.only.split(",") if n.strip()]
        by_name = {t.name: t for t in tables}
        unknown = [n for n in wanted if n not in by_name]
        if unknown:
            raise BatterError(f"--only: no stroke {', '.join(unknown)} in {a.strokes}")
        twice = sorted({n for n in wanted if wanted.count(n) > 1})
        if twice:
            # Its shots would be numbered twice over, and the observations refused when read.
            raise BatterError(f"--only names {', '.join(twice)} twice")
        tables = [by_name[n] for n in wanted]
    shots = synthetic_shots(
        world, list(tables), a.shots, Camera(a.rate, a.noise), a.seed, _jitter(a.jitter)
    )
    write_observations(a.out, shots)
    print(f"wrote {a.out}: {len(shots)} shots of {len(tables)} strokes")
    return 0


def calibrate_main(argv: list[str]) -> int:
    if argv and argv[0] == "convert":
        return convert_cmd(argv[1:])
    if argv and argv[0] == "synth":
        return synth_cmd(argv[1:])
    if argv and not argv[0].startswith("-") and not Path(argv[0]).exists():
        # A mistyped subcommand would otherwise read as a missing observations file.
        near = difflib.get_close_matches(argv[0], SUBCOMMANDS, n=1, cutoff=0.6)
        if near:
            raise BatterError(
                f"no subcommand {argv[0]!r} and no observations file of that name: "
                f"did you mean {near[0]}?"
            )
    return fit(argv)


def main(argv: list[str] | None = None) -> int:
    args = list(sys.argv[1:] if argv is None else argv)
    return run(PROG, lambda: calibrate_main(args))


if __name__ == "__main__":
    raise SystemExit(main())
