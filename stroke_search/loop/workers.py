"""Many workers on one study, and workers that die: the trial budget and stale trials.

Every trial records the worker that asked for it (host and process id). A trial left RUNNING
by a worker that is gone is *stale*: its process no longer exists on this host, or it has run
for longer than ``STALE_AFTER`` (a worker elsewhere that stopped answering), or it names no
worker ``OWNERLESS_AFTER`` after it started (its worker died between asking and naming itself).
Stale trials are marked failed with the reason ``worker lost``, and they do not count. A worker
with nothing left to ask while trials are still in flight waits for them, so that any of them
that turn out stale are run again and every worker ends with the whole study done.

The budget: a study of ``trials`` ends with exactly that many COMPLETE or PRUNED trials
(Optuna's ``MaxTrialsCallback`` over those states). Before asking, a worker counts those plus
the trials still running anywhere; after asking, a trial whose number comes after a full
budget (another worker asked at the same moment) is told failed as ``over budget`` at once.
Failed trials never count: one that failed because its simulation diverged is replaced by
another, up to ``MAX_FAILURES`` times per worker.

Journal files: a worker killed in the middle of appending can leave a last line without its
newline, which would corrupt the next append. ``repair_journal`` cuts it off, under the
journal's own lock, before a worker opens the file.
"""

from __future__ import annotations

import contextlib
import datetime
import json
import os
import socket
import uuid
from pathlib import Path

import optuna
from optuna.storages.journal import JournalFileSymlinkLock

# The journal is Optuna's format; its operation codes are defined with its storage.
from optuna.storages.journal._storage import JournalOperation
from optuna.trial import TrialState

from batter.base.errors import StorageError

COUNTED = (TrialState.COMPLETE, TrialState.PRUNED)
"""States of a finished trial that uses up the budget."""
IN_FLIGHT = (TrialState.RUNNING, TrialState.WAITING)
STALE_AFTER = 300.0
"""A trial running longer than this is taken as lost (s); a batch takes seconds."""
OWNERLESS_AFTER = 10.0
"""A running trial that names no worker this long after it started is lost (s): a worker
names itself right after asking, so only one killed in between leaves such a trial."""
WAIT_POLL = 1.0
"""How often a worker with nothing left to ask looks at the trials in flight (s)."""
MAX_FAILURES = 50
"""Diverged trials one worker replaces before it gives up on the study (trials)."""
WORKER = "worker"
JOURNAL_OPS = frozenset(int(op) for op in JournalOperation)
"""Operation codes a journal line may hold."""
REASON = "reason"


_TOKEN = uuid.uuid4().hex
"""This process's own name: a pid is reused (a container's first process is always pid 1),
a token never."""


def _start_time(pid: int) -> int | None:
    """When process ``pid`` started, in clock ticks since boot (Linux); None if unknown. A
    process that has a dead worker's pid but another start time is another process."""
    try:
        stat = Path(f"/proc/{pid}/stat").read_text()
    except OSError:
        return None
    fields = stat[stat.rfind(")") + 2 :].split()  # the name may hold spaces and parentheses
    return int(fields[19]) if len(fields) > 19 else None


def this_worker() -> dict[str, object]:
    pid = os.getpid()
    return {"host": socket.gethostname(), "pid": pid, "token": _TOKEN, "started": _start_time(pid)}


def _alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True
    return True


def is_stale(trial: optuna.trial.FrozenTrial, now: datetime.datetime | None = None) -> bool:
    """Whether a RUNNING trial's worker is gone."""
    if trial.state != TrialState.RUNNING:
        return False
    me = this_worker()
    owner = trial.user_attrs.get(WORKER)
    if isinstance(owner, dict) and owner.get("host") == me["host"]:
        if owner.get("token") == me["token"] and owner.get("pid") == me["pid"]:
            return False  # this very process's
        pid = owner.get("pid")
        if isinstance(pid, int):
            if pid == me["pid"] or not _alive(pid):
                return True  # gone, or its pid is this process's now
            started = owner.get("started")
            if started is not None and _start_time(pid) not in (None, started):
                return True  # its pid belongs to another process now
    start = trial.datetime_start
    if start is None:
        return False
    age = ((now or datetime.datetime.now()) - start).total_seconds()
    return age > (STALE_AFTER if isinstance(owner, dict) else OWNERLESS_AFTER)


def reclaim_stale(study: optuna.Study) -> int:
    """Mark the study's stale trials failed (``worker lost``); how many were."""
    storage = study._storage
    n = 0
    for t in study.get_trials(deepcopy=False, states=(TrialState.RUNNING,)):
        if not is_stale(t):
            continue
        # Another worker may reclaim the same trial at the same moment; one of them wins.
        with contextlib.suppress(Exception):
            storage.set_trial_user_attr(t._trial_id, REASON, "worker lost")
            storage.set_trial_state_values(t._trial_id, TrialState.FAIL)
            n += 1
    return n


def used(study: optuna.Study) -> int:
    """Trials that count against the budget or soon may: finished ones and those running. An
    enqueued trial (a warm start) is not one more: the next ask takes it, so counted here it
    left a budget of one trial no room to ask for it, and the search waited forever."""
    return len(study.get_trials(deepcopy=False, states=(*COUNTED, TrialState.RUNNING)))


def counted(study: optuna.Study) -> int:
    """Finished trials that count against the budget."""
    return len(study.get_trials(deepcopy=False, states=COUNTED))


def over_budget(study: optuna.Study, trial: optuna.Trial, budget: int) -> bool:
    """Whether ``trial``, just asked, is beyond the budget: ``budget`` trials that count, or
    may, were asked before it."""
    before = [
        t
        for t in study.get_trials(deepcopy=False, states=COUNTED + IN_FLIGHT)
        if t.number < trial.number
    ]
    return len(before) >= budget


class BudgetReached:
    """Adapts Optuna's ``MaxTrialsCallback`` to an ask-and-tell loop: its ``study.stop()``
    becomes a flag the loop reads."""

    def __init__(self, study: optuna.Study, budget: int) -> None:
        self._study = study
        self._callback = optuna.study.MaxTrialsCallback(budget, states=COUNTED)
        self.reached = False

    def get_trials(self, *args: object, **kwargs: object) -> list[optuna.trial.FrozenTrial]:
        return self._study.get_trials(*args, **kwargs)  # type: ignore[arg-type]

    def stop(self) -> None:
        self.reached = True

    def check(self, trial: optuna.trial.FrozenTrial) -> bool:
        self._callback(self, trial)  # type: ignore[arg-type]
        return self.reached


def _journal_line_ok(line: bytes) -> bool:
    """Whether one journal line is an operation Optuna can replay."""
    try:
        op = json.loads(line)
    except ValueError:
        return False
    return isinstance(op, dict) and op.get("op_code") in JOURNAL_OPS and "worker_id" in op


def repair_journal(path: Path) -> int:
    """Cut damaged lines off the end of a journal file, under its lock: a torn last line (a
    worker killed mid-append), or lines that are not operations Optuna knows. Returns how many
    were cut. Damage followed by good lines is not repairable (what came after may depend on
    what was lost): that is a StorageError."""
    if not path.exists() or path.stat().st_size == 0:
        return 0
    lock = JournalFileSymlinkLock(str(path))
    if not lock.acquire():
        raise StorageError(f"cannot lock journal {path}")
    try:
        with open(path, "rb+") as f:
            data = f.read()
            lines = data.split(b"\n")
            torn = lines.pop()  # after the last newline: empty unless the last line is torn
            bad = [i for i, line in enumerate(lines) if not _journal_line_ok(line)]
            if not bad and not torn:
                return 0
            first = bad[0] if bad else len(lines)
            if any(i > first and i not in bad for i in range(len(lines))):
                raise StorageError(
                    f"journal {path} is damaged at line {first + 1} and goes on after it; it "
                    "cannot be repaired safely: move it aside and start the study anew"
                )
            keep = b"".join(line + b"\n" for line in lines[:first])
            f.seek(0)
            f.truncate(len(keep))
            f.flush()
            os.fsync(f.fileno())
        return len(lines) - first + (1 if torn else 0)
    finally:
        lock.release()
