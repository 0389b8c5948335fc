"""Optuna plumbing: samplers, storages and the search space, with one-line errors."""

from __future__ import annotations

import math
import os
import re
import stat
import sys
import time
from pathlib import Path
from typing import Any

import optuna
from optuna.distributions import FloatDistribution, IntDistribution

from batter.base.errors import BatterError, StorageError, choose
from stroke_search.loop.candidates import FRAMES_RANGE, RANGES

SAMPLERS = ("tpe", "cmaes", "random")
JOURNAL_NAME = "study.journal"


WARM_START = "fixed_params"
"""The system attribute Optuna gives an enqueued trial: here, a warm start (``--warm-start``)."""


def distributions() -> dict[str, optuna.distributions.BaseDistribution]:
    d: dict[str, optuna.distributions.BaseDistribution] = {
        k: FloatDistribution(lo, hi) for k, (lo, hi) in RANGES.items()
    }
    d["frames"] = IntDistribution(*FRAMES_RANGE)
    return d


def checked_params(params: object, who: str) -> dict[str, float]:
    """``params`` as a point of the search's space, or a BatterError naming ``who`` (a table,
    a config) and the first parameter out of it."""
    dists = distributions()
    if not isinstance(params, dict) or set(params) != set(dists):
        raise BatterError(f"{who} records no search parameters to start from")
    out = {}
    for k, v in params.items():
        d = dists[k]
        assert isinstance(d, (FloatDistribution, IntDistribution))
        whole = isinstance(d, IntDistribution)
        ok = (
            isinstance(v, (int, float))
            and not isinstance(v, bool)
            and (float(v).is_integer() if whole and isinstance(v, float) else True)
            and (isinstance(v, int) or math.isfinite(v))
            and d.low <= v <= d.high
        )
        if not ok:
            kind = "a whole number" if whole else "a number"
            raise BatterError(
                f"{who}: its search parameter {k} {v!r} is not "
                f"{kind} within {d.low:g}..{d.high:g}, so no search can start from it"
            )
        out[k] = float(v)
    return out


def make_sampler(name: str, seed: int, trials: int) -> optuna.samplers.BaseSampler:
    choose("sampler", name, SAMPLERS)
    if name == "random":
        return optuna.samplers.RandomSampler(seed=seed)
    if name == "cmaes":
        try:
            import cmaes  # noqa: F401
        except ImportError:
            raise StorageError(
                "sampler cmaes needs the 'cmaes' package: pip install cmaes"
            ) from None
        return optuna.samplers.CmaEsSampler(
            seed=seed, n_startup_trials=min(20, max(trials // 10, 1))
        )
    return optuna.samplers.TPESampler(
        seed=seed,
        multivariate=True,
        n_startup_trials=min(30, max(trials // 5, 4)),
        constant_liar=True,
    )


def public_url(url: str) -> str:
    """``url`` without its password, as it may be shown or written down (messages, a run's
    config, a table's provenance, reports). The database's client finds the password in
    PGPASSWORD or ~/.pgpass when a URL carries none; a URL that does not parse is returned
    with whatever stands between ``user:`` and ``@`` cut."""
    if "@" not in url:
        return url
    parsed = _parsed(url)
    if parsed is None:
        return re.sub(r"(//[^:/@]*):[^@/]*@", r"\1@", url)
    if parsed.password is None:
        return url
    # URL.set treats None as "unchanged"; the URL is a named tuple.
    return parsed._replace(password=None).render_as_string(hide_password=False)


def sqlite_file(url: str | None) -> Path | None:
    """The database file a plain SQLite URL names (``sqlite:///rel.db`` is relative to the
    working directory), or None for other storages, URIs and in-memory databases."""
    if url is None or not url.startswith("sqlite:///") or _in_memory(url):
        return None
    path = url.removeprefix("sqlite:///").partition("?")[0]
    return None if path.startswith("file:") else Path(path)


def _in_memory(url: str) -> bool:
    """Whether a SQLite URL names no file: ``sqlite://``, ``sqlite:///``, ``:memory:``, or an
    SQLite URI of one (``file::memory:``, ``mode=memory``)."""
    path, _, query = url.partition("?")
    path = path.removeprefix("sqlite:").lstrip("/")
    uri = path.startswith("file:")
    return (
        path in ("", ":memory:")
        or (uri and path.removeprefix("file:").startswith(":memory:"))
        or "mode=memory" in query.split("&")
    )


CONNECT_TIMEOUT = 10
"""Longest wait for a database server to answer a new connection (s)."""


def open_storage(
    url: str | None, run_dir: Path, repair: bool = True
) -> optuna.storages.BaseStorage:
    """A journal file in the run folder by default (``journal.JournalFile``: a search syncs it
    once a batch); otherwise an RDB (sqlite, postgresql)."""
    if url is None:
        from stroke_search.loop.journal import JournalFile
        from stroke_search.loop.workers import repair_journal

        path = run_dir / JOURNAL_NAME
        try:
            st = os.stat(path) if os.path.lexists(path) else None
            if st is not None and not stat.S_ISREG(st.st_mode):
                # A device or a pipe would be read without end or wait for a writer forever.
                raise StorageError(f"journal {path} is not a regular file")
            run_dir.mkdir(parents=True, exist_ok=True)
            # A worker killed mid-append leaves a torn last line.
            cut = repair_journal(path) if repair else 0
            if cut:
                print(f"note: cut {cut} damaged lines off the end of {path}", file=sys.stderr)
            return JournalFile(path)
        except OSError as e:
            raise StorageError(f"cannot open journal {path}: {e.strerror or e}") from None
        except ValueError as e:  # optuna's "Invalid log format": not a journal
            raise StorageError(f"journal {path} is not a readable study journal: {e}") from None
        except (KeyError, TypeError, AssertionError, IndexError, AttributeError) as e:
            # Lines that parse but that Optuna cannot replay (a wrong op code or field). The
            # search's own opening cuts such lines off the end first (``repair_journal``).
            raise StorageError(
                f"journal {path} holds an operation Optuna cannot replay "
                f"({type(e).__name__}: {e}); move it aside and start the study anew"
            ) from None
    shown = public_url(url)
    if not url.startswith(("sqlite:", "postgresql", "mysql")):
        raise StorageError(f"storage {shown!r} is not an RDB URL (sqlite:///..., postgresql://...)")
    if url.startswith("sqlite:") and _in_memory(url):
        raise StorageError(
            f"storage {shown!r} is an in-memory SQLite database, gone when the search ends (a "
            "resume would start again): give a file, sqlite:///PATH"
        )
    if url.startswith("postgresql"):
        try:
            import psycopg  # noqa: F401  (SQLAlchemy's default driver for postgresql://)
        except ImportError:
            raise StorageError(
                "a PostgreSQL storage needs the psycopg driver: pip install -e '.[postgres]'"
            ) from None
    engine: dict[str, Any] = {}
    if url.startswith("postgresql") and "connect_timeout" not in url:
        # A server that takes the connection but never answers would hold the search forever.
        engine["connect_args"] = {"connect_timeout": CONNECT_TIMEOUT}
    last: Exception | None = None
    for attempt in range(3):
        try:
            return optuna.storages.RDBStorage(url, engine_kwargs=engine, heartbeat_interval=None)
        except Exception as e:  # sqlalchemy raises many kinds; all mean the same to a user
            last = e
            # Workers started together race to create the schema; the loser finds it made.
            if "UNIQUE constraint" not in str(e) and "already exists" not in str(e):
                break
            time.sleep(0.2 * (attempt + 1))
    first = str(last).strip().splitlines()[0] if last and str(last).strip() else type(last).__name__
    parsed = _parsed(url)
    secret = parsed.password if parsed is not None else None
    if secret:
        # Only where a password stands (a short one would mask every letter it matches).
        for where in (f":{secret}@", f"password={secret}", f"'{secret}'", f'"{secret}"'):
            first = first.replace(where, where.replace(secret, "***"))
    raise StorageError(f"cannot open storage {shown}: {first}")


def _parsed(url: str) -> Any:
    """SQLAlchemy's reading of a storage URL (``sqlalchemy.engine.URL``), None if it has none."""
    from sqlalchemy.engine import make_url
    from sqlalchemy.exc import ArgumentError

    try:
        return make_url(url)
    except (ArgumentError, ValueError):
        return None


RULES_ATTR = "rollout_rules"
"""The study's user attribute that records the rollout rules its trials were measured under."""


def check_rules(study: optuna.Study, rules: int, stamp: bool = True) -> None:
    """Refuse a study begun under other rollout rules than ``rules`` (``rollout.RULES``): its
    costs would not compare with new trials'. A new study is stamped with them (``stamp``)."""
    said = study.user_attrs.get(RULES_ATTR)
    if said is None and not study.get_trials(deepcopy=False):
        if stamp:
            study.set_user_attr(RULES_ATTR, rules)
        return
    if said != rules:
        began = f"rollout rules {said!r}" if said is not None else "rollout rules not recorded (1)"
        raise StorageError(
            f"study {study.study_name!r} was measured under {began}; this version measures "
            f"under rules {rules}, so its trials would not compare with new ones: start a new "
            "study (another --out), warm-started from its winner's table with --warm-start DIR"
        )


def peek_study(url: str | None, run_dir: Path, name: str, rules: int, resume: bool) -> None:
    """Before a search writes anything: a storage that cannot be opened, a new study whose
    name the storage holds already, and a resumed study begun under other rollout rules
    (``check_rules``) are refused, and nothing is written to the study."""
    if url is None and not (run_dir / JOURNAL_NAME).is_file():
        return  # a new journal: its folder was checked (``RunFolder.resolve``)
    try:
        storage = open_storage(url, run_dir, repair=False)
    except StorageError:
        if url is None:
            return  # a torn journal: the search repairs it, then checks again
        raise
    try:
        study = optuna.load_study(study_name=name, storage=storage)
    except KeyError:
        return  # the study will be new
    if not resume:
        raise StorageError(
            f"study {name!r} already exists in this storage; pass --resume to continue it"
        )
    check_rules(study, rules, stamp=False)


def open_study(
    name: str,
    storage: optuna.storages.BaseStorage,
    sampler: optuna.samplers.BaseSampler,
    resume: bool,
    pruner: optuna.pruners.BasePruner | None = None,
) -> optuna.Study:
    try:
        return optuna.create_study(
            study_name=name,
            storage=storage,
            sampler=sampler,
            pruner=pruner or optuna.pruners.NopPruner(),
            direction="minimize",
            load_if_exists=resume,
        )
    except optuna.exceptions.DuplicatedStudyError:
        raise StorageError(
            f"study {name!r} already exists in this storage; pass --resume to continue it"
        ) from None
