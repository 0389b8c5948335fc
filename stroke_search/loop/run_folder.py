"""A search's run folder: where each of its files lives, and what it may hold before a run.

    <out>/config.json      the search's settings, written first (SearchConfig)
    <out>/study.journal    the Optuna study (unless --storage names an RDB)
    <out>/strokes/         the winner's table: a stroke directory batter-play takes as it is
    <out>/top/             the next-best candidates' tables
    <out>/summary.json     what the run did, and the verdict on its winner (RunSummary)
    <out>/rollouts.npz     rollouts of the top candidates and the baselines (for the report)
    <out>/film.npz         the winner's nominal replay (for the report's filmstrip)
    <out>/winner_paths.png the winner's ball paths from above
    <out>/report/          the HTML report

A set of targets (``--targets``, ``--set``) is one folder with a run folder per target under
it, the winners of all of them in ``<out>/strokes/``, and the set's report in ``<out>/report/``.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from batter.base.atomic import check_output
from batter.base.errors import BatterError, StorageError
from batter.base.reading import read_json
from stroke_search.loop.config import SearchConfig, read_config
from stroke_search.loop.study import JOURNAL_NAME
from stroke_search.loop.verdict import Standing, Verdict

ROLLOUTS = "rollouts.npz"
FILM = "film.npz"
WINNER_PATHS = "winner_paths.png"
RUN_ENTRIES = (
    "config.json",
    JOURNAL_NAME,
    "strokes",
    "top",
    "summary.json",
    ROLLOUTS,
    FILM,
    WINNER_PATHS,
    "report",
)
"""What a search writes in its run folder (files, and folders it writes into)."""


@dataclass(frozen=True)
class RunFolder:
    root: Path

    @property
    def config(self) -> Path:
        return self.root / "config.json"

    @property
    def journal(self) -> Path:
        return self.root / JOURNAL_NAME

    @property
    def strokes(self) -> Path:
        return self.root / "strokes"

    @property
    def top(self) -> Path:
        return self.root / "top"

    @property
    def summary(self) -> Path:
        return self.root / "summary.json"

    @property
    def report(self) -> Path:
        return self.root / "report"

    @property
    def rollouts(self) -> Path:
        return self.root / ROLLOUTS

    @property
    def film(self) -> Path:
        return self.root / FILM

    @property
    def winner_paths(self) -> Path:
        return self.root / WINNER_PATHS

    def read_summary(self) -> RunSummary:
        """What the run did, as its search wrote it (``summary.json``)."""
        if not self.summary.exists():
            raise BatterError(f"{self.root} is not a search run folder (no summary.json)")
        data = read_json(self.summary, "search summary")
        return RunSummary.from_json(data, str(self.summary))

    def sub(self, name: str) -> RunFolder:
        """The run folder of one target of a set."""
        return RunFolder(self.root / name)

    def check_usable(self) -> None:
        if self.root.exists() and not self.root.is_dir():
            raise StorageError(f"--out {self.root} exists and is not a directory")
        for p in self.root.parents:
            if p.exists():
                if not p.is_dir():
                    raise StorageError(f"--out {self.root}: {p} is a file")
                break

    def check_writable(self, targets: Sequence[str] = (), top_k: int = 0) -> None:
        """Refuse, before any work, a run folder where a file this run writes is a directory
        or a directory it writes is a file, the winners' tables of ``targets`` and their top
        ``top_k`` candidates' among them (``stroke_search.loop.search``'s names)."""
        inside = {
            p.name: False
            for p in (self.config, self.journal, self.summary, self.rollouts, self.film)
        }
        inside |= {WINNER_PATHS: False, "strokes": True, "top": True, "report": True}
        for target in targets:
            inside[f"strokes/search_{target}.json"] = False
            inside |= {f"top/search_{target}_{k}.json": False for k in range(2, top_k + 1)}
        check_output(self.root, "--out", directory=True, inside=inside)

    def started(self) -> bool:
        """Whether a search has already written here."""
        return self.config.exists() or self.journal.exists()

    def resolve(self, asked: SearchConfig, given: set[str]) -> SearchConfig:
        """The config to run with: ``asked`` for a new run, the first run's own config (with
        the trial budget and batch size asked now) for a resume. Refuses, writing nothing, a
        new run over an old one and a resume that asks for another study."""
        self.check_usable()
        if not asked.resume:
            if self.started():
                raise StorageError(
                    f"{self.root} holds a search already; pass --resume to continue it, "
                    "or choose another --out"
                )
            return asked
        if not self.config.is_file():
            if self.journal.exists():
                raise StorageError(
                    f"{self.root} has a study journal but no config.json to resume from"
                )
            return asked  # nothing to continue: --resume on a new folder starts the study
        first = read_config(self.config)
        conflicts = first.conflicts(asked_only(first, asked, given))
        if conflicts:
            raise ResumeConflict(self.root, conflicts)
        return SearchConfig(
            **{
                **first.__dict__,
                "trials": asked.trials if "trials" in given else first.trials,
                "batch": asked.batch if "batch" in given else first.batch,
                "resume": True,
                "out": asked.out,
            }
        )


class ResumeConflict(StorageError):
    """A resume that asks for another study than its run folder holds."""

    def __init__(self, root: Path, conflicts: list[tuple[str, str, str]]) -> None:
        self.root, self.conflicts = root, conflicts
        super().__init__(self.describe({}))

    def describe(self, names: dict[str, str]) -> str:
        """The message, with each setting called by ``names`` (e.g. its flag) where given."""
        said = "; ".join(
            f"{names.get(k, k)} {theirs} (the run has {ours})" for k, theirs, ours in self.conflicts
        )
        return (
            f"resuming {self.root} asks for another study: {said}. Drop those settings to "
            "continue it, or choose another run folder"
        )


def asked_only(first: SearchConfig, asked: SearchConfig, given: set[str]) -> SearchConfig:
    """``first`` with the settings given on this command line taken from ``asked``: settings
    left out of a resume are the first run's, and cannot conflict."""
    over = {k: getattr(asked, k) for k in given if hasattr(asked, k)}
    if "target" in given:
        over["target_y"] = asked.target_y
    return SearchConfig(**{**first.__dict__, **over})


@dataclass(frozen=True)
class RunSummary:
    """What one search run did, and the verdict on its winner: the hand-off from the search
    (``write_outputs``) to its report, as ``summary.json``."""

    config: SearchConfig
    study: str
    """The Optuna study's name in the run's storage."""
    trials: int
    """Trials in the study, of every state."""
    complete: int
    pruned: int
    """Trials pruned: infeasible strokes (IK, floor, speed, the waiting pose) and trials the
    pruner stopped; each trial's own reason is its ``reason`` user attribute."""
    seconds: float
    """Wall time of the trials (s)."""
    eval_seconds: float
    """Wall time of the final measurement of the top candidates (s)."""
    interrupted: bool
    """The run was stopped (Ctrl-C, SIGTERM) and kept what it had done."""
    best_trial_cost: float | None
    """Lowest cost of a complete trial, as the search measured it."""
    winner: str | None
    winner_cost: dict[str, float] | None
    """The winner's cost terms, re-measured from ``measured_from``."""
    unplayable_top: int
    """Top candidates left out because none of their re-measured rollouts scored."""
    measured_from: str
    """The rest pose the tables were measured from (the robot's waiting pose)."""
    stats: dict[str, float] = field(default_factory=dict)
    verdict: Verdict | None = None
    failed: int = 0
    """Trials that failed (diverged, interrupted, over budget, worker lost); they do not count."""

    def to_json(self) -> dict[str, Any]:
        return {
            "config": self.config.to_json(),
            "study": self.study,
            "trials": self.trials,
            "complete": self.complete,
            "pruned": self.pruned,
            "failed": self.failed,
            "seconds": self.seconds,
            "eval_seconds": self.eval_seconds,
            "interrupted": self.interrupted,
            "best_trial_cost": _finite_or_none(self.best_trial_cost),
            "winner": self.winner,
            "winner_cost": self.winner_cost,
            "unplayable_top": self.unplayable_top,
            "measured_from": self.measured_from,
            "stats": dict(self.stats),
            **({"verdict": self.verdict.to_json()} if self.verdict is not None else {}),
        }

    @classmethod
    def from_json(cls, data: Any, source: str) -> RunSummary:
        if not isinstance(data, dict):
            raise BatterError(f"{source} is not a run summary (not a JSON object)")
        try:
            cfg = SearchConfig.from_json(data["config"], source)
            v = data.get("verdict")
            return cls(
                config=cfg,
                study=str(data["study"]),
                trials=int(data["trials"]),
                complete=int(data["complete"]),
                pruned=int(data["pruned"]),
                failed=int(data.get("failed", 0)),
                seconds=float(data["seconds"]),
                eval_seconds=float(data.get("eval_seconds", 0.0)),
                interrupted=bool(data.get("interrupted", False)),
                best_trial_cost=_float_or_none(data.get("best_trial_cost")),
                winner=None if data.get("winner") is None else str(data["winner"]),
                winner_cost=(
                    {str(k): float(x) for k, x in data["winner_cost"].items()}
                    if isinstance(data.get("winner_cost"), dict)
                    else None
                ),
                unplayable_top=int(data.get("unplayable_top", 0)),
                measured_from=str(data.get("measured_from", "ready")),
                stats={str(k): float(x) for k, x in dict(data.get("stats", {})).items()},
                verdict=verdict_from_json(v) if isinstance(v, dict) else None,
            )
        except (KeyError, TypeError, ValueError, AttributeError) as e:
            raise BatterError(f"{source} is not a readable run summary: {e!r}") from None


def _float_or_none(v: object) -> float | None:
    return None if v is None else float(v)  # type: ignore[arg-type]


def _finite_or_none(v: float | None) -> float | None:
    return v if v is not None and math.isfinite(v) else None


def _nan(v: object) -> float:
    return math.nan if v is None else float(v)  # type: ignore[arg-type]


def _standing(d: object) -> Standing | None:
    if not isinstance(d, dict):
        return None
    return Standing(
        str(d["name"]), _nan(d["cost"]), _nan(d["goal_y"]), _nan(d["goal_std"]), _nan(d["success"])
    )


def verdict_from_json(d: dict[str, Any]) -> Verdict:
    """A verdict read back from a summary (``Verdict.to_json``; None there is NaN here)."""
    winner = _standing(d["winner"])
    if winner is None:
        raise ValueError("the verdict names no winner")
    return Verdict(
        str(d["target"]),
        float(d["target_y"]),
        winner,
        _standing(d.get("hand")),
        _standing(d.get("shipped")),
        tuple(str(p) for p in d.get("problems", ())),
        tuple(str(n) for n in d.get("notes", ())),
        str(d.get("advice", "")),
    )
