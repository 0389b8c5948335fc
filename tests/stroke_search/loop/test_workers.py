"""Dead workers and damaged journals: what a resume meets after a crash."""

import os
import re
import subprocess
import sys
from pathlib import Path

import optuna
import pytest
from optuna.trial import TrialState

from batter.base.errors import StorageError
from stroke_search.loop import workers
from stroke_search.loop.study import JOURNAL_NAME, open_storage


def running_trial(tmp_path, owner):
    storage = open_storage(None, tmp_path)
    study = optuna.create_study(study_name="s", storage=storage)
    trial = study.ask()
    trial.set_user_attr(workers.WORKER, owner)
    return study, trial


def test_a_dead_worker_whose_pid_is_reused_is_stale(tmp_path):
    me = workers.this_worker()
    # A container restarted: the new worker has the old one's host and pid, not its token.
    study, _ = running_trial(tmp_path, {**me, "token": "the-run-before"})
    (t,) = study.get_trials(states=(TrialState.RUNNING,))
    assert workers.is_stale(t)
    assert workers.reclaim_stale(study) == 1
    (t,) = study.trials
    assert t.state == TrialState.FAIL and t.user_attrs[workers.REASON] == "worker lost"


def test_a_live_pid_of_another_process_is_stale(tmp_path):
    # pid 1 is alive, but it started at another time than the worker that asked.
    owner = {"host": workers.this_worker()["host"], "pid": 1, "token": "x", "started": -1}
    study, _ = running_trial(tmp_path, owner)
    (t,) = study.get_trials(states=(TrialState.RUNNING,))
    assert workers.is_stale(t)


def test_this_worker_and_a_live_one_are_not_stale(tmp_path):
    study, _ = running_trial(tmp_path, workers.this_worker())
    (t,) = study.get_trials(states=(TrialState.RUNNING,))
    assert not workers.is_stale(t)
    child = subprocess.Popen([sys.executable, "-c", "import time; time.sleep(30)"])
    try:
        owner = {
            "host": workers.this_worker()["host"],
            "pid": child.pid,
            "token": "child",
            "started": workers._start_time(child.pid),
        }
        study2, _ = running_trial(tmp_path / "b", owner)
        (t,) = study2.get_trials(states=(TrialState.RUNNING,))
        assert not workers.is_stale(t)  # alive, and the same process as recorded
    finally:
        child.kill()
        child.wait()


def journal_with_trials(tmp_path, n=3):
    storage = open_storage(None, tmp_path)
    study = optuna.create_study(study_name="s", storage=storage)
    for _ in range(n):
        t = study.ask()
        study.tell(t, 1.0)
    return tmp_path / JOURNAL_NAME


@pytest.mark.parametrize(
    "tail", [b"garbage\n", b'{"op_code": 99, "worker_id": "x"}\n', b'{"op_code": 4, "wor']
)
def test_damage_at_the_end_of_a_journal_is_cut_off(tmp_path, tail, capsys):
    path = journal_with_trials(tmp_path)
    good = path.read_bytes()
    path.write_bytes(good + tail)
    open_storage(None, tmp_path)
    assert path.read_bytes() == good
    assert "cut 1 damaged lines" in capsys.readouterr().err
    study = optuna.load_study(study_name="s", storage=open_storage(None, tmp_path))
    assert len(study.trials) == 3


def test_damage_inside_a_journal_is_refused_with_one_line(tmp_path):
    path = journal_with_trials(tmp_path)
    lines = path.read_bytes().split(b"\n")
    lines.insert(2, b"garbage")
    path.write_bytes(b"\n".join(lines))
    before = path.read_bytes()
    with pytest.raises(StorageError, match="damaged at line 3"):
        open_storage(None, tmp_path)
    assert path.read_bytes() == before  # nothing cut


@pytest.mark.parametrize("tail", [b'{"op_code": 99}\n', b'{"foo": 1}\n', b"[1, 2]\n"])
def test_a_resume_first_looks_at_a_damaged_journal_without_a_traceback(tmp_path, tail):
    """The check before a resume writes anything reads the journal unrepaired: lines Optuna
    cannot replay there were a traceback; now the search's own opening cuts them."""
    from stroke_search.loop.study import peek_study

    path = journal_with_trials(tmp_path)
    path.write_bytes(path.read_bytes() + tail)
    peek_study(None, tmp_path, "s", 1, resume=True)  # leaves it to the repair
    open_storage(None, tmp_path)
    assert len(optuna.load_study(study_name="s", storage=open_storage(None, tmp_path)).trials) == 3


def test_an_operation_optuna_cannot_replay_is_one_line(tmp_path):
    path = journal_with_trials(tmp_path)
    path.write_bytes(path.read_bytes() + b'{"op_code": 4, "worker_id": "w"}\n')
    with pytest.raises(StorageError, match="cannot replay") as e:
        open_storage(None, tmp_path)
    assert "\n" not in str(e.value)


def test_journal_op_codes_are_optunas():
    # The repair reads Optuna's journal format; a renamed or renumbered op code shows here.
    assert {0, 4, 5, 6, 8} <= workers.JOURNAL_OPS
    assert os.path.basename(JOURNAL_NAME) == "study.journal"


@pytest.mark.parametrize("kind", ["null", "zero", "fifo", "dir"])
def test_a_journal_that_is_not_a_regular_file_is_refused_at_once(tmp_path, kind):
    """/dev/zero would be read without end, a pipe waits for a writer forever, /dev/null was
    a traceback from inside Optuna."""
    path = tmp_path / JOURNAL_NAME
    if kind == "fifo":
        os.mkfifo(path)
    elif kind == "dir":
        path.mkdir()
    else:
        path.symlink_to(f"/dev/{kind}")
    with pytest.raises(StorageError, match="is not a regular file"):
        open_storage(None, tmp_path)


def never_answering(monkeypatch, user):
    """The error of opening a PostgreSQL storage at ``user``@ a listening socket that never
    speaks, given up after 1 s."""
    import socket

    from stroke_search.loop import study

    monkeypatch.setattr(study, "CONNECT_TIMEOUT", 1)
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        s.listen()
        with pytest.raises(StorageError) as e:
            open_storage(f"postgresql://{user}@127.0.0.1:{s.getsockname()[1]}/x", Path("."))
    return str(e.value)


def test_a_postgresql_server_that_never_answers_is_given_up(monkeypatch):
    """A listening socket that never speaks: the connection times out in one line."""
    assert re.search(r"cannot open storage .*timeout", never_answering(monkeypatch, "u"))


def test_a_short_password_is_masked_where_it_stands_only(monkeypatch):
    error = never_answering(monkeypatch, "u:p")
    assert "psycopg" in error and "***" not in error.split("psycopg")[1][:5]
