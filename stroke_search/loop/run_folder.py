"""A search's run folder: where each of its files lives, and what it may hold before a run.

    <out>/config.json      the search's settings, written first (SearchConfig)
    <out>/study.journal    the Optuna study (unless --storage names an RDB)
    <out>/strokes/         the winner's table: a stroke directory batter-play takes as it is
    <out>/top/             the next-best candidates' tables
    <out>/summary.json     what the run did, and the verdict on its winner
    <out>/rollouts.npz     rollouts of the top candidates and the baselines (for the report)
    <out>/film.npz         the winner's nominal replay (for the report's filmstrip)
    <out>/winner_paths.png the winner's ball paths from above
    <out>/report/          the HTML report

A set of targets (``--targets``, ``--set``) is one folder with a run folder per target under
it, the winners of all of them in ``<out>/strokes/``, and the set's report in ``<out>/report/``.
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path

from batter.base.atomic import replacing
from batter.base.errors import BatterError
from stroke_search.loop.config import SearchConfig, read_config
from stroke_search.loop.study import JOURNAL_NAME


def write_json(path: Path, data: object) -> None:
    """Strict JSON (no NaN), written whole or not at all."""
    try:
        text = json.dumps(data, indent=2, allow_nan=False) + "\n"
    except ValueError as e:
        raise BatterError(f"cannot write {path}: {e}") from None
    with replacing(path) as tmp:
        tmp.write_text(text)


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

    def sub(self, name: str) -> RunFolder:
        """The run folder of one target of a set."""
        return RunFolder(self.root / name)

    def check_usable(self) -> None:
        if self.root.exists() and not self.root.is_dir():
            raise BatterError(f"--out {self.root} exists and is not a directory")
        for p in self.root.parents:
            if p.exists():
                if not p.is_dir():
                    raise BatterError(f"--out {self.root}: {p} is a file")
                break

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
                raise BatterError(
                    f"{self.root} holds a search already; pass --resume to continue it, "
                    "or choose another --out"
                )
            return asked
        if not self.config.is_file():
            if self.journal.exists():
                raise BatterError(
                    f"{self.root} has a study journal but no config.json to resume from"
                )
            return asked  # nothing to continue: --resume on a new folder starts the study
        first = read_config(self.config)
        conflicts = first.conflicts(asked_only(first, asked, given))
        if conflicts:
            raise BatterError(
                f"--resume of {self.root} asks for another study: "
                + "; ".join(conflicts)
                + ". Drop those arguments to continue it, or choose another --out"
            )
        return SearchConfig(
            **{
                **first.__dict__,
                "trials": asked.trials if "trials" in given else first.trials,
                "batch": asked.batch if "batch" in given else first.batch,
                "resume": True,
                "out": asked.out,
            }
        )


def asked_only(first: SearchConfig, asked: SearchConfig, given: set[str]) -> SearchConfig:
    """``first`` with the settings given on this command line taken from ``asked``: settings
    left out of a resume are the first run's, and cannot conflict."""
    over = {k: getattr(asked, k) for k in given if hasattr(asked, k)}
    if "target" in given:
        over["target_y"] = asked.target_y
    return SearchConfig(**{**first.__dict__, **over})
