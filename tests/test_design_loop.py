"""The design loop: what batter-search writes plays as it is, mixes with the shipped set,
and a resume can neither mix studies nor overwrite a run it refuses."""

import hashlib
import json
import shutil
import subprocess
import sys

import numpy as np
import pytest
from helpers import TINY_SEARCH

from batter.strokes.table import DEFAULT_DIR, load
from batter.world import tx90l
from stroke_search.commands.search import main

# Eight trials find nothing playable by chance; started from the shipped strokes they do.
TINY = [*TINY_SEARCH, "--warm-start", str(DEFAULT_DIR)]


def search_cmd(*args):
    return [sys.executable, "-m", "stroke_search", *args]


def play_cmd(*args):
    return [sys.executable, "-m", "batter.play", *args]


def digest(folder):
    """Every file's bytes under ``folder``: what a refused run must leave as it was."""
    return {
        str(p.relative_to(folder)): hashlib.sha256(p.read_bytes()).hexdigest()
        for p in sorted(folder.rglob("*"))
        if p.is_file()
    }


@pytest.fixture(scope="module")
def tiny_run(tmp_path_factory):
    out = tmp_path_factory.mktemp("loop") / "left"
    assert main(["--target", "left", *TINY, "--out", str(out)]) == 0
    return out


@pytest.mark.slow
def test_a_search_table_rests_where_the_robot_waits_and_mixes_with_the_shipped(tiny_run):
    table = load(tiny_run / "strokes" / "search_left.json")
    np.testing.assert_allclose(table.pose("postrecovery"), tx90l.READY)
    assert table.provenance["measured_from"] == "ready"
    summary = json.loads((tiny_run / "summary.json").read_text())
    assert summary["verdict"]["winner"]["name"] == "search_left"
    said = table.provenance["verdict"]
    assert said["playable"] == (not summary["verdict"]["problems"])
    r = subprocess.run(
        play_cmd("--level", "easy", "--strokes", str(DEFAULT_DIR), str(tiny_run / "strokes")),
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert r.returncode == 0, r.stderr
    assert f"{tiny_run / 'strokes' / 'search_left.json'} replaces" in r.stdout
    # A tiny search's winner is rarely good enough; if its verdict said so, so does the game.
    assert ("NOT good enough to play" in r.stderr) == (not said["playable"])
    assert "NOT good enough" not in r.stdout
    assert "score:" in r.stdout
    # Alone, it plays as it is.
    r = subprocess.run(
        play_cmd("--level", "easy", "--quiet", "--strokes", str(tiny_run / "strokes")),
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert r.returncode == 0 and r.stdout.startswith("score:"), r.stderr


@pytest.mark.slow
def test_resume_refuses_conflicts_writing_nothing_and_continues_matching_ones(tiny_run):
    before = digest(tiny_run)
    for extra in (
        ["--rollouts", "8"],
        ["--noise", "high"],
        ["--rest", "ready"],
        ["--target", "right"],
        ["--seed", "1"],
    ):
        r = subprocess.run(
            search_cmd("--out", str(tiny_run), "--resume", *extra),
            capture_output=True,
            text=True,
            timeout=300,
        )
        assert r.returncode == 2, (extra, r.stderr)
        assert len(r.stderr.strip().splitlines()) == 1 and extra[0] in r.stderr
        assert digest(tiny_run) == before, extra
    # A new run over it, without --resume, is refused the same way.
    r = subprocess.run(
        search_cmd("--target", "left", *TINY, "--out", str(tiny_run)),
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert r.returncode == 2 and "--resume" in r.stderr and digest(tiny_run) == before
    # Matching arguments (or none) continue the same study.
    r = subprocess.run(
        search_cmd("--out", str(tiny_run), "--resume", "--trials", "12"),
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert r.returncode == 0, r.stderr
    assert "resuming study" in r.stderr and "12 trials done (4 by this run)" in r.stderr
    assert "4 trials in " in r.stdout
    summary = json.loads((tiny_run / "summary.json").read_text())
    assert summary["trials"] == 12
    assert json.loads((tiny_run / "config.json").read_text())["rollouts"] == 4


@pytest.mark.slow
@pytest.mark.parametrize("stamp", [1, None])
def test_resume_refuses_a_study_measured_under_other_rollout_rules(tiny_run, tmp_path, stamp):
    from stroke_search.engine.rollout import RULES

    run = tmp_path / "left"
    shutil.copytree(tiny_run, run)
    # As a study from another version would read: other rules, or none recorded.
    assert _stamp(run, stamp) == RULES  # a new study is stamped
    _assert_resume_refused(run)


@pytest.mark.slow
def test_a_set_in_one_command(tmp_path):
    out = tmp_path / "set"
    code = main(["--targets", "left,-0.35", *TINY, "--out", str(out)])
    assert code == 0
    names = sorted(p.name for p in (out / "strokes").glob("*.json"))
    assert names == ["search_left.json", "search_y-0.35.json"]
    for target in ("left", "y-0.35"):
        assert (out / target / "config.json").is_file()
        # The set's copy of each winner says what its search thought of it, as its own does.
        name = "search_left" if target == "left" else "search_y-0.35"
        mine = load(out / "strokes" / f"{name}.json").provenance["verdict"]
        assert mine == load(out / target / "strokes" / f"{name}.json").provenance["verdict"]
        summary = json.loads((out / target / "summary.json").read_text())
        assert mine["playable"] == (not summary["verdict"]["problems"])
    page = (out / "report" / "index.html").read_text()
    assert "this set" in page and "shipped" in page and "hand-tuned" in page
    assert page.index("Verdict: ") < page.index("Every stroke")  # the verdicts first
    # One target's study from other rollout rules: the set's resume is refused before any
    # target runs again, in one line, writing nothing.
    _stamp(out / "y-0.35", 1)
    _assert_resume_refused(out)


def _stamp(run, rules):
    """Mark a run folder's study as measured under ``rules``, as another version would;
    returns the rules it was stamped with before."""
    import optuna
    from optuna.storages import JournalStorage
    from optuna.storages.journal import JournalFileBackend

    from stroke_search.loop.study import RULES_ATTR

    storage = JournalStorage(JournalFileBackend(str(run / "study.journal")))
    (summary,) = optuna.get_all_study_summaries(storage)
    storage.set_study_user_attr(
        storage.get_study_id_from_name(summary.study_name), RULES_ATTR, rules
    )
    return summary.user_attrs.get(RULES_ATTR)


def _assert_resume_refused(folder):
    """A resume of ``folder`` is one line naming the rollout rules, exit 2, nothing written."""
    before = digest(folder)
    r = subprocess.run(
        search_cmd("--out", str(folder), "--resume", "--trials", "12"),
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert r.returncode == 2, r.stderr
    assert len(r.stderr.strip().splitlines()) == 1 and "rollout rules" in r.stderr
    assert "Traceback" not in r.stderr
    assert digest(folder) == before


def test_a_search_with_nothing_playable_writes_no_table(tmp_path, monkeypatch, capsys):
    from stroke_search.loop import search

    monkeypatch.setattr(search, "_playable", lambda t: False)
    out = tmp_path / "o"
    code = main(
        [
            "--target",
            "left",
            "--trials",
            "4",
            "--rollouts",
            "2",
            "--batch",
            "4",
            "--quiet",
            "--out",
            str(out),
        ]
    )
    err = capsys.readouterr().err.strip().splitlines()
    assert code == 2 and len(err) == 1 and "no playable stroke" in err[0]
    assert not (out / "strokes").exists()
    json.loads((out / "summary.json").read_text())  # strict JSON, still written


@pytest.mark.parametrize(
    "args, message",
    [
        (["--target", "left", "--seed", str(2**32)], "largest seed"),
        (["--target", "left", "--rollouts", "1000000000"], "1..1024"),
        (["--target", "left", "--trials", "10000000"], "1..100000"),
        (["--targets", "left,left"], "more than once"),
        (["--target", "left", "--target", "right", "--set"], "not allowed"),
    ],
)
def test_bounds_are_refused_before_anything_is_written(tmp_path, args, message):
    out = tmp_path / "o"
    r = subprocess.run(
        search_cmd(*args, "--out", str(out)), capture_output=True, text=True, timeout=120
    )
    assert r.returncode == 2 and message in r.stderr, r.stderr
    assert len(r.stderr.strip().splitlines()) == 1
    assert not out.exists()
