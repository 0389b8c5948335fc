"""The search's journal file: Optuna's format, synced once a batch rather than per operation."""

import optuna
from optuna.storages.journal import JournalFileBackend

from stroke_search.loop import journal
from stroke_search.loop.journal import JournalFile

LOGS = [
    {"op_code": 0, "worker_id": "w-0", "study_name": "s", "directions": [1]},
    {"op_code": 4, "worker_id": "w-0", "study_id": 0, "datetime_start": "2026-01-01T00:00:00"},
    {
        "op_code": 5,
        "worker_id": "w-0",
        "trial_id": 0,
        "param_name": "x",
        "param_value_internal": 0.5,
        "distribution": '{"name": "FloatDistribution"}',
    },
]


def test_it_appends_the_bytes_optuna_does(tmp_path):
    ours, theirs = tmp_path / "ours.journal", tmp_path / "theirs.journal"
    a = JournalFile(ours)._appender
    b = JournalFileBackend(str(theirs))
    a.append_logs(LOGS[:1])
    b.append_logs(LOGS[:1])
    a.append_logs(LOGS[1:])
    b.append_logs(LOGS[1:])
    assert ours.read_bytes() == theirs.read_bytes()
    assert not (tmp_path / "ours.journal.lock").exists()  # the lock is released


def test_optuna_reads_a_study_it_wrote(tmp_path):
    path = tmp_path / "study.journal"
    study = optuna.create_study(study_name="s", storage=JournalFile(path))
    for x in (0.25, 0.5, 0.75):
        t = study.ask({"x": optuna.distributions.FloatDistribution(0, 1)})
        t.set_user_attr("note", x)
        study.tell(t, x * x)
    back = optuna.load_study(
        study_name="s", storage=optuna.storages.JournalStorage(JournalFileBackend(str(path)))
    )
    assert [(t.params, t.user_attrs, t.value) for t in back.trials] == [
        (t.params, t.user_attrs, t.value) for t in study.trials
    ]


def test_it_syncs_when_told_and_only_then(tmp_path, monkeypatch):
    synced = []
    monkeypatch.setattr(journal.os, "fsync", lambda fd: synced.append(fd))
    storage = JournalFile(tmp_path / "study.journal")
    study = optuna.create_study(storage=storage)
    for _ in range(5):
        study.tell(study.ask({"x": optuna.distributions.FloatDistribution(0, 1)}), 1.0)
    assert synced == []
    journal.sync(storage)
    assert len(synced) == 2  # the file, and the first time its folder's entry
    journal.sync(storage)
    assert len(synced) == 3
    journal.sync(optuna.storages.InMemoryStorage())  # not ours to sync: nothing happens
    assert len(synced) == 3
