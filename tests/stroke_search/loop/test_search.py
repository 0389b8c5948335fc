"""batter-search end to end: tiny studies, resume, reproducibility, storages and errors."""

import json
import subprocess
import sys

import numpy as np
import optuna
import pytest
from helpers import TINY_SEARCH, physics_data, run_workers, trial_params

from batter.strokes.table import DEFAULT_DIR, load, load_dir
from stroke_search.commands.search import main
from stroke_search.loop.search import SearchConfig, parse_target, run_search

# Eight trials find nothing playable by chance; started from the shipped strokes they do.
TINY = ["--trials", "8", "--rollouts", "4", "--batch", "4", "--warm-start", str(DEFAULT_DIR)]


def search_cmd(*args):
    """The batter-search command line, run as a module of this interpreter."""
    return [sys.executable, "-m", "stroke_search", *args]


@pytest.mark.slow
def test_tiny_search_writes_a_table_the_runtime_loads(tmp_path):
    out = tmp_path / "run"
    assert main(["--target", "center", *TINY, "--out", str(out), "--quiet"]) == 0
    table = load(out / "strokes" / "search_center.json")
    assert table.kind == "searched" and table.target_y == 0.0
    assert table.provenance["search"]["trials"] == 8 and "versions" in table.provenance
    assert len(table.crossings) == 4 and 0 <= table.success_rate <= 1
    for k in ("target", "spread", "miss", "slow", "total"):
        assert k in table.cost
    # The run folder's strokes/ is a stroke directory batter-play can use as it is.
    assert [t.name for t in load_dir(out / "strokes")] == ["search_center"]
    summary = json.loads((out / "summary.json").read_text())
    assert summary["trials"] == 8
    assert (out / "report" / "index.html").is_file()


def test_a_search_in_a_calibrated_world_says_so_and_records_it(tmp_path, capsys):
    from batter.world.physics import WorldPhysics, read_physics

    physics = tmp_path / "p.json"
    physics.write_text(json.dumps(physics_data(WorldPhysics(servo_gain=0.9))))
    sha = read_physics(physics).sha256
    out = tmp_path / "run"
    args = ["--target", "center", *TINY, "--trials", "4", "--physics", str(physics)]
    assert main([*args, "--out", str(out)]) == 0
    said = capsys.readouterr()
    assert f"physics: {physics} (sha256 {sha[:12]})" in said.err
    # Its last line says how to play it beside the shipped set.
    assert said.out.strip().splitlines()[-1] == (
        f"play it in the shipped set: batter-play --level hard --strokes {DEFAULT_DIR} "
        f"{out / 'strokes'}"
    )
    table = load(out / "strokes" / "search_center.json")
    assert table.provenance["physics"] == {"path": str(physics), "sha256": sha}


def test_a_folder_holds_one_search_or_one_set_never_both(tmp_path, capsys):
    small = ["--trials", "3", "--rollouts", "2", "--batch", "3", "--quiet"]
    s, one = str(tmp_path / "set"), str(tmp_path / "one")
    assert main(["--targets", "left,right", *small, "--out", s]) == 0
    assert main(["--target", "center", *small, "--out", one]) == 0
    capsys.readouterr()
    refused = [
        (["--target", "left", *small, "--out", s], "holds a set"),
        (["--out", s, "--resume", "--target", "left", "--quiet"], "holds a set"),
        (["--out", s, "--resume", "--targets", "left,center", "--quiet"], "is a set of left"),
        (["--targets", "left,right", *small, "--out", one], "holds a search of one target"),
        (["--out", one, "--resume", "--set", "--quiet"], "holds a search of one target"),
    ]
    before = {p: p.stat().st_mtime_ns for p in tmp_path.rglob("*") if p.is_file()}
    for args, why in refused:
        assert main(args) == 2, args
        err = capsys.readouterr().err.strip()
        assert why in err and len(err.splitlines()) == 1, err
    assert {p: p.stat().st_mtime_ns for p in tmp_path.rglob("*") if p.is_file()} == before


@pytest.mark.slow
def test_same_seed_same_trials_and_resume(tmp_path):
    a, b = tmp_path / "a", tmp_path / "b"
    for out in (a, b):
        assert main(["--target", "left", *TINY, "--seed", "3", "--out", str(out), "--quiet"]) == 0
    name = json.loads((a / "summary.json").read_text())["study"]
    assert name == SearchConfig("left", 0.6, 8, rollouts=4, seed=3).study_name
    assert trial_params(a, name) == trial_params(b, name)
    # --resume continues the same study up to the new trial count.
    assert (
        main(
            [
                "--target",
                "left",
                "--trials",
                "12",
                "--rollouts",
                "4",
                "--batch",
                "4",
                "--seed",
                "3",
                "--out",
                str(a),
                "--resume",
                "--quiet",
            ]
        )
        == 0
    )
    resumed = trial_params(a, name)
    assert len(resumed) == 12 and resumed[:8] == trial_params(b, name)
    # A budget the study already holds runs nothing, and says so even when quiet.
    again = ["--target", "left", "--trials", "5", "--rollouts", "4", "--batch", "4"]
    r = subprocess.run(
        search_cmd(*again, "--seed", "3", "--out", str(a), "--resume", "--quiet"),
        capture_output=True,
        text=True,
    )
    assert r.returncode == 0 and "already holds 12 trials, --trials 5: none run" in r.stderr
    assert len(trial_params(a, name)) == 12
    # Without --resume an existing study is an error, not a silent overwrite.
    r = subprocess.run(
        search_cmd("--target", "left", *TINY, "--seed", "3", "--out", str(a)),
        capture_output=True,
        text=True,
    )
    assert r.returncode == 2 and "--resume" in r.stderr and len(r.stderr.strip().splitlines()) == 1


@pytest.mark.slow
def test_sqlite_storage_and_other_samplers(tmp_path):
    url = f"sqlite:///{tmp_path / 's.db'}"
    for sampler in ("random", "cmaes"):
        cfg = SearchConfig(
            "center",
            0.0,
            trials=6,
            rollouts=2,
            sampler=sampler,
            storage=url,
            out=tmp_path / sampler,
            batch=3,
            top_k=1,
            eval_rollouts=2,
        )
        r = run_search(cfg)
        assert len(r.study.trials) == 6
    names = optuna.get_all_study_names(url)
    assert sorted(names) == sorted(
        SearchConfig("center", 0.0, 6, rollouts=2, sampler=s).study_name
        for s in ("cmaes", "random")
    )


@pytest.mark.parametrize(
    "args, message",
    [
        (["--target", "nowhere"], "unknown target"),
        (["--target", "3.0"], "outside the goal"),
        (["--target", "left", "--trials", "0"], "at least 1"),
        (["--target", "left", "--trials", "-5"], "negative"),
        (["--target", "left", "--rollouts", "0"], "at least 1"),
        (["--target", "left", "--noise", "loud"], "noise preset"),
        (["--target", "left", "--sampler", "grid"], "sampler"),
        (
            ["--target", "left", "--storage", "postgresql://nobody@127.0.0.1:1/none"],
            "cannot open storage",
        ),
        (["--target", "left", "--storage", "ftp://x"], "not an RDB URL"),
        (["--target", "left", "--storage", "sqlite:///"], "in-memory"),
        (["--target", "left", "--storage", "sqlite://"], "in-memory"),
        (["--target", "left", "--storage", "sqlite:///:memory:"], "in-memory"),
    ],
)
def test_bad_input(tmp_path, args, message):
    r = subprocess.run(
        search_cmd(*args, "--out", str(tmp_path / "o")),
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert r.returncode == 2
    assert (
        message in r.stderr
        and len(r.stderr.strip().splitlines()) == 1
        and "Traceback" not in r.stderr
    )
    assert not (tmp_path / "o").exists()  # refused before anything is written


def test_a_new_run_naming_a_study_its_storage_holds_is_refused_before_writing(tmp_path):
    url = f"sqlite:///{tmp_path / 's.db'}"
    args = ["--target", "left", *TINY_SEARCH, "--storage", url]
    assert main([*args, "--out", str(tmp_path / "a")]) == 0
    r = subprocess.run(
        search_cmd(*args, "--out", str(tmp_path / "b")),
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert r.returncode == 2 and "already exists" in r.stderr, r.stderr
    assert len(r.stderr.strip().splitlines()) == 1
    assert not (tmp_path / "b").exists()


def test_a_target_no_stroke_reaches_is_one_clear_error(tmp_path, monkeypatch, capsys):
    """Swings that start 3 m from the ball: IK fails for every trial."""
    from stroke_search.loop.candidates import RANGES

    monkeypatch.setitem(RANGES, "before", (3.0, 3.5))
    cold = ["--warm-start", "none"]  # the shipped stroke would reach it
    code = main(["--target", "left", *TINY_SEARCH, *cold, "--out", str(tmp_path / "o")])
    err = capsys.readouterr().err.strip().splitlines()
    assert code == 2 and len(err) == 1
    assert "no stroke reaches target left" in err[0] and "8 trials" in err[0]
    assert not (tmp_path / "o" / "strokes").exists()


def test_a_new_search_starts_from_the_shipped_stroke_unless_told_otherwise(tmp_path, capsys):
    from batter.strokes.table import DEFAULT_DIR
    from stroke_search.loop.search import warm_start_params

    shipped = warm_start_params(load(DEFAULT_DIR / "search_right.json"))
    base = ["--target", "right", *TINY_SEARCH]
    assert main([*base, "--out", str(tmp_path / "a")]) == 0
    first = trial_params(
        tmp_path / "a", json.loads((tmp_path / "a" / "summary.json").read_text())["study"]
    )
    assert first[0][2] == pytest.approx(shipped)
    main([*base, "--warm-start", "none", "--out", str(tmp_path / "b")])
    cold = trial_params(
        tmp_path / "b", json.loads((tmp_path / "b" / "summary.json").read_text())["study"]
    )
    assert cold[0][2] != pytest.approx(shipped)
    capsys.readouterr()
    assert (
        main(
            [
                *base,
                "--warm-start",
                "none",
                "--warm-start",
                str(DEFAULT_DIR),
                "--out",
                str(tmp_path / "c"),
            ]
        )
        == 2
    )
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "--warm-start none" in err[0]
    assert not (tmp_path / "c").exists()


def test_warm_start_tries_the_given_stroke_first(tmp_path):
    from batter.strokes.table import DEFAULT_DIR
    from stroke_search.loop.search import warm_start_params

    params = warm_start_params(load(DEFAULT_DIR / "search_center.json"))
    out = tmp_path / "w"
    warm = ["--warm-start", str(DEFAULT_DIR / "search_center.json")]
    code = main(["--target", "center", *TINY, "--out", str(out), "--quiet", *warm])
    assert code == 0
    first = trial_params(out, json.loads((out / "summary.json").read_text())["study"])[0]
    assert first[0] == 0 and first[2] == pytest.approx(params)
    with pytest.raises(Exception, match="records no search parameters"):
        from stroke_search.loop.hand import HAND_DIR

        warm_start_params(load(HAND_DIR / "hand_center.json"))


@pytest.mark.parametrize(
    ("key", "value"),
    [
        ("direction", "abc"),
        ("direction", None),
        ("direction", [1]),
        ("direction", True),
        ("direction", 10**400),
        ("direction", float("inf")),
        ("direction", 1000.0),
        ("frames", 12.5),
        ("frames", True),
        ("frames", 10**6),
    ],
)
def test_a_warm_start_table_with_bad_search_parameters_is_one_error(key, value):
    import dataclasses

    from batter.base.errors import BatterError
    from stroke_search.loop.search import warm_start_params

    table = load(DEFAULT_DIR / "search_center.json")
    params = {**table.provenance["params"], key: value}
    bad = dataclasses.replace(table, provenance={**table.provenance, "params": params})
    with pytest.raises(BatterError) as e:
        warm_start_params(bad)
    assert key in str(e.value) and "\n" not in str(e.value)


def test_targets():
    from batter.base.errors import BatterError
    from stroke_search.loop.targets import parse_targets

    assert parse_target("left") == ("left", 0.6)
    for bad in ("0_5", "٠.٥", "0.5x"):  # read as numbers by Python's float, not by people
        with pytest.raises(BatterError, match="unknown target"):
            parse_target(bad)
    with pytest.raises(BatterError, match="aim at the same y"):
        parse_targets("left,0.6")
    assert parse_target("-0.35") == ("y-0.35", -0.35)
    # Targets that round to the same two decimals keep names (and studies) of their own.
    assert parse_target("0.351")[0] == "y+0.351" != parse_target("0.35")[0]
    assert (
        SearchConfig("y+0.351", 0.351, 1).study_name != SearchConfig("y+0.35", 0.35, 1).study_name
    )


@pytest.mark.slow
def test_ctrl_c_keeps_what_is_done(tmp_path):
    import signal
    import time

    out = tmp_path / "run"
    p = subprocess.Popen(
        search_cmd(
            "--target",
            "center",
            "--trials",
            "400",
            "--rollouts",
            "4",
            "--batch",
            "4",
            "--out",
            str(out),
            "--quiet",
        ),
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    # Wait until some trials are in the journal, then interrupt.
    deadline = time.time() + 120
    while time.time() < deadline:
        if (out / "study.journal").exists():
            try:
                done = [
                    t
                    for _, t, _ in trial_params(
                        out, SearchConfig("center", 0.0, 1, rollouts=4).study_name
                    )
                    if t == "COMPLETE"
                ]
            except KeyError:  # the study is not created yet
                done = []
            if len(done) >= 8:
                break
        time.sleep(0.5)
    p.send_signal(signal.SIGINT)
    _, stderr = p.communicate(timeout=120)
    assert p.returncode == 130, stderr
    summary = json.loads((out / "summary.json").read_text())
    assert summary["interrupted"] is True and 0 < summary["complete"] < 400
    assert (out / "strokes" / "search_center.json").is_file()
    assert "Traceback" not in stderr


@pytest.mark.slow
def test_two_workers_share_one_study(tmp_path):
    """Two processes on one RDB storage work on one study together."""
    url = f"sqlite:///{tmp_path / 'shared.db'}"
    args = search_cmd(
        "--target",
        "center",
        "--trials",
        "16",
        "--rollouts",
        "2",
        "--batch",
        "4",
        "--storage",
        url,
        "--resume",
        "--quiet",
    )
    run_workers(args, 2, tmp_path, timeout=300)
    study = optuna.load_study(
        study_name=SearchConfig("center", 0.0, 1, rollouts=2).study_name, storage=url
    )
    # Exactly the budget finished; a trial asked past it is failed as over budget at once.
    from stroke_search.loop import workers

    assert workers.counted(study) == 16
    extra = [t for t in study.trials if t.state == optuna.trial.TrialState.FAIL]
    assert all(t.user_attrs.get("reason") == "over budget" for t in extra)
    numbers = sorted(t.number for t in study.trials)
    assert numbers == list(range(len(numbers)))


@pytest.mark.slow
@pytest.mark.parametrize("sampler", ["tpe", "cmaes"])
def test_a_stopped_search_resumed_asks_what_an_uninterrupted_one_does(tmp_path, sampler):
    """Ctrl-C after the second batch, then --resume: the same trials as in one go (the
    sampler's random state is kept in the study), and a stop during the last batch is a stop."""
    import os
    import signal

    def cfg(out, **kw):
        return SearchConfig(
            "left",
            0.6,
            trials=16,
            rollouts=2,
            batch=4,
            sampler=sampler,
            out=tmp_path / out,
            top_k=1,
            eval_rollouts=2,
            **kw,
        )

    def ctrl_c_after(batches):
        seen = []

        def progress(done, total, best):
            seen.append(done)
            if len(seen) == batches:
                os.kill(os.getpid(), signal.SIGINT)

        return progress

    whole = run_search(cfg("whole"))
    assert not whole.interrupted
    stopped = run_search(cfg("parts"), progress=ctrl_c_after(2))
    assert stopped.interrupted and len(stopped.study.trials) == 8
    resumed = run_search(cfg("parts", resume=True))
    assert [t.params for t in resumed.study.trials] == [t.params for t in whole.study.trials]
    assert [t.value for t in resumed.study.trials] == [t.value for t in whole.study.trials]
    last = run_search(cfg("last"), progress=ctrl_c_after(4))
    assert last.interrupted and len(last.study.trials) == 16


def test_a_resume_from_elsewhere_does_not_start_a_relative_sqlite_study_again(
    tmp_path, monkeypatch, capsys
):
    (tmp_path / "a").mkdir()
    (tmp_path / "b").mkdir()
    run = tmp_path / "run"
    monkeypatch.chdir(tmp_path / "a")
    args = ["--target", "left", "--trials", "4", "--rollouts", "2", "--batch", "4"]
    assert main([*args, "--storage", "sqlite:///rel.db", "--out", str(run), "--quiet"]) == 0
    monkeypatch.chdir(tmp_path / "b")
    capsys.readouterr()
    assert main(["--out", str(run), "--resume", "--trials", "8", "--quiet"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "names no database file from here" in err[0]
    assert not (tmp_path / "b" / "rel.db").exists()


@pytest.mark.slow
def test_a_stop_while_the_outputs_are_written_waits_for_them(tmp_path, monkeypatch, capsys):
    """Ctrl-C and SIGTERM in the middle of writing a run's outputs: all of them are written,
    then the command stops (exit 130)."""
    import os
    import signal

    import stroke_search.commands.search as cmd

    real_save = cmd.save_artifacts

    def interrupted_save(*args, **kwargs):
        os.kill(os.getpid(), signal.SIGINT)
        os.kill(os.getpid(), signal.SIGINT)  # the second would insist during the search
        return real_save(*args, **kwargs)

    monkeypatch.setattr(cmd, "save_artifacts", interrupted_save)
    out = tmp_path / "run"
    code = main([*TINY, "--target", "left", "--out", str(out), "--quiet"])
    assert code == 130
    for name in ("summary.json", "film.npz", "rollouts.npz", "winner_paths.png"):
        assert (out / name).is_file(), name
    assert (out / "report" / "index.html").is_file()
    assert (out / "strokes" / "search_left.json").is_file()


def test_a_trial_another_worker_told_first_is_dropped(tmp_path, monkeypatch):
    """Optuna's RDB storages can hand one enqueued trial to two workers. Here another worker
    finishes this worker's first trial while its rollouts run: the search drops that trial
    (it once stopped with a traceback) and still ends with exactly its budget."""
    import stroke_search.loop.search as loop

    url = f"sqlite:///{tmp_path / 'shared.db'}"
    cfg = SearchConfig("center", 0.0, 6, rollouts=2, batch=3, storage=url, out=tmp_path / "run")
    real = loop._evaluate
    stolen = []

    def evaluate(engine, study, batch, *args):
        if not stolen:
            other = optuna.load_study(study_name=study.study_name, storage=url)
            first = batch[0][0]
            # Another worker got there first (it told it, or failed it as lost).
            other.tell(first.number, state=optuna.trial.TrialState.FAIL)
            stolen.append(first.number)
        yield from real(engine, study, batch, *args)

    monkeypatch.setattr(loop, "_evaluate", evaluate)
    result = run_search(cfg)
    study = optuna.load_study(study_name=cfg.study_name, storage=url)
    from stroke_search.loop import workers

    assert workers.counted(study) == 6
    taken = study.trials[stolen[0]]
    assert taken.state == optuna.trial.TrialState.FAIL  # the other worker's word stands
    assert "terms" not in taken.user_attrs
    assert result.winner is not None


def test_a_budget_of_one_trial_runs_the_warm_start_and_ends(tmp_path):
    """The enqueued warm start was counted as in flight, so a budget of one left no room to ask
    for it, and the search waited forever."""
    out = tmp_path / "one"
    r = subprocess.run(
        [
            *(sys.executable, "-m", "stroke_search", "--target", "left", "--trials", "1"),
            *("--rollouts", "2", "--out", str(out), "--quiet"),
        ],
        capture_output=True,
        text=True,
        timeout=240,
    )
    assert r.returncode == 0, r.stderr
    summary = json.loads((out / "summary.json").read_text())
    assert summary["trials"] == 1 and summary["complete"] + summary["pruned"] == 1


@pytest.mark.slow
def test_the_strokes_a_search_starts_from_are_measured_with_its_best(tmp_path):
    """A warm start outside the search's best by its own few rollouts is still measured again,
    so the winner is never worse, measured the same way, than a stroke the search was given."""
    r = run_search(
        warm_center_config(tmp_path, ("center", "y+0.35"), trials=6, rollouts=4, batch=3)
    )
    measured = {t.provenance["trial"] for t in r.top}
    # Both warm starts (trials 0 and 1) reach the goal and score; at most one is the best.
    assert {0, 1} <= measured
    costs = [t.cost["total"] for t in r.top]
    assert costs == sorted(costs) and r.winner is not None


@pytest.mark.slow
def test_the_baselines_are_measured_in_the_calibrated_world_the_winner_was():
    """Under --physics the hand-tuned and the shipped strokes are rolled out in the fitted
    world, as the winner is: a dead bat slows their balls too."""
    from batter.world.physics import PARAMETERS, WorldPhysics
    from stroke_search.engine.rollout import RolloutEngine
    from stroke_search.loop.baselines import measure_baselines
    from stroke_search.loop.config import PLAY_REST, RESTS

    dead = PARAMETERS["bat_restitution"].put(WorldPhysics(), 0.2)
    ours = measure_baselines("center", 0.0, "default", 4, 1, RolloutEngine(rest=RESTS[PLAY_REST]))
    there = measure_baselines(
        "center",
        0.0,
        "default",
        4,
        1,
        RolloutEngine(contacts=dead.contacts, rest=RESTS[PLAY_REST]),
        dead,
    )
    for (_, a), (_, b) in [*zip(ours.hand, there.hand, strict=True), (ours.shipped, there.shipped)]:
        # (1 + e) of the paddle's speed: 0.2 against 0.5 is a fifth slower off the bat.
        assert np.nanmean(b.speed) < 0.9 * np.nanmean(a.speed)


class _PruneAll(optuna.pruners.BasePruner):
    def prune(self, study, trial):
        return True


@pytest.mark.slow
def test_a_pruner_never_stops_the_stroke_the_search_started_from(tmp_path, monkeypatch):
    import stroke_search.loop.search as search_mod

    monkeypatch.setattr(search_mod, "make_pruner", lambda name: _PruneAll())
    cfg = warm_center_config(
        tmp_path, ("center",), trials=5, rollouts=16, batch=5, pruner="halving"
    )
    r = run_search(cfg)
    states = {t.number: t.state.name for t in r.study.trials}
    assert states[0] == "COMPLETE"
    # Every other trial that was rolled out was stopped after its first stage.
    rolled = [t for t in r.study.trials[1:] if "rollouts" in t.user_attrs]
    assert rolled and all(t.state.name == "PRUNED" for t in rolled)
    assert r.winner is not None and r.winner.provenance["trial"] == 0


def warm_center_config(out, warm, **settings):
    """A small search for the centre started from the shipped strokes for ``warm``, its best
    one measured again with them."""
    from stroke_search.loop.search import warm_start_params

    given = tuple(warm_start_params(load(DEFAULT_DIR / f"search_{n}.json")) for n in warm)
    return SearchConfig(
        "center", 0.0, top_k=1, eval_rollouts=8, out=out, warm_start=given, **settings
    )
