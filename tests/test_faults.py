"""Faults: a search killed mid-run, rollouts that diverge, sine fits that fail or run long."""

import dataclasses
import json
import os
import signal
import subprocess
import sys
import time

import numpy as np
import optuna
import pytest
from helpers import ROOT
from optuna.trial import TrialState

from batter.robot.fsm import Robot
from batter.robot.predictor import SinePredictor
from batter.strokes.table import load_dir
from batter.world.game import Game
from batter.world.levels import get_level
from stroke_search.engine.measure import programs
from stroke_search.engine.noise import get_preset
from stroke_search.engine.rollout import RolloutEngine
from stroke_search.loop import workers
from stroke_search.loop.hand import hand_engine, hand_specs
from stroke_search.loop.search import SearchConfig, run_search
from stroke_search.loop.study import JOURNAL_NAME, open_storage


def unstable(p):
    """A perturbation under which the simulation blows up (MuJoCo flags the acceleration)."""
    return dataclasses.replace(p, gravity=np.array([0.0, 0.0, -1e11]))


def test_a_diverging_rollout_is_flagged_and_the_others_are_untouched():
    eng = hand_engine()
    perts = eng.perturbations(3, get_preset("default"), 0)
    specs = hand_specs()[:1]
    good = eng.run(programs(specs), perts, [s.swing_start for s in specs])[0]
    eng2 = hand_engine()
    mixed = eng2.run(
        programs(specs), [perts[0], unstable(perts[1]), perts[2]], [s.swing_start for s in specs]
    )[0]
    assert mixed.diverged.tolist() == [False, True, False]
    assert np.array_equal(mixed.cross_y[[0, 2]], good.cross_y[[0, 2]])


class FlakyEngine(RolloutEngine):
    """Real rollouts, but every other batch runs in a world that diverges."""

    calls = 0

    def run(self, programs, perturbations, swing_start):
        FlakyEngine.calls += 1
        if FlakyEngine.calls % 2 == 0:
            perturbations = [unstable(p) for p in perturbations]
        return super().run(programs, perturbations, swing_start)


def test_diverged_trials_fail_and_the_search_goes_on(tmp_path):
    from batter.world import tx90l

    cfg = SearchConfig(
        "center", 0.0, trials=12, rollouts=2, batch=4, out=tmp_path, top_k=1, eval_rollouts=2
    )
    FlakyEngine.calls = 0
    r = run_search(cfg, engine=FlakyEngine(rest=tx90l.HOME))
    trials = r.study.trials
    diverged = [t for t in trials if t.user_attrs.get("reason") == "diverged"]
    assert diverged and all(t.state == TrialState.FAIL for t in diverged)
    assert workers.counted(r.study) == 12  # failed trials were replaced, the budget kept


def _study(out, name):
    return optuna.load_study(study_name=name, storage=open_storage(None, out))


@pytest.mark.slow
def test_kill_9_then_resume_loses_no_completed_trial(tmp_path):
    out = tmp_path / "run"
    name = SearchConfig("center", 0.0, 1, rollouts=4).study_name
    # Enough trials that the kill (after eight) comes long before the end however fast the
    # search runs: the test's own reads of the journal between polls take longer as it grows.
    cmd = [sys.executable, "-m", "stroke_search", "--target", "center", "--trials", "150"]
    cmd += ["--rollouts", "4", "--batch", "2", "--out", str(out), "--quiet"]
    # A short search of four rollouts a trial may find nothing that scores from READY, and the
    # resumed sampler draws other points than an unbroken run would: start from the shipped
    # stroke, so that what this test sees is the kill and the resume, not a short search's luck.
    cmd += ["--warm-start", str(ROOT / "strokes")]
    p = subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    deadline = time.time() + 240
    before = []
    while time.time() < deadline:
        time.sleep(0.5)
        if (out / JOURNAL_NAME).exists():
            before = _study(out, name).get_trials(states=(TrialState.COMPLETE,))
            if len(before) >= 8:
                break
    os.kill(p.pid, signal.SIGKILL)
    p.wait()
    assert len(before) >= 8, "the search made too little progress to test a kill"
    killed = _study(out, name)
    done = {t.number: (t.value, t.params) for t in killed.get_trials(states=(TrialState.COMPLETE,))}
    assert len(done) < 150
    # Nothing a reader could load is half-written: every JSON there parses.
    for f in out.rglob("*.json"):
        json.loads(f.read_text())
    r = subprocess.run([*cmd, "--resume"], capture_output=True, text=True, timeout=600)
    assert r.returncode == 0, r.stderr
    study = _study(out, name)
    after = {t.number: (t.value, t.params) for t in study.get_trials(states=(TrialState.COMPLETE,))}
    assert all(after[n] == v for n, v in done.items())  # no completed trial lost or changed
    assert workers.counted(study) == 150
    assert not study.get_trials(states=(TrialState.RUNNING,))
    lost = [t for t in study.trials if t.state == TrialState.FAIL]
    assert all(t.user_attrs.get("reason") == "worker lost" for t in lost)
    assert (out / "strokes" / "search_center.json").is_file()
    assert not list(out.rglob(".*.tmp*"))


def test_a_torn_journal_line_is_cut_off_and_the_study_survives(tmp_path):
    storage = open_storage(None, tmp_path)
    study = optuna.create_study(study_name="s", storage=storage)
    study.optimize(lambda t: t.suggest_float("x", 0, 1), n_trials=5)
    with open(tmp_path / JOURNAL_NAME, "ab") as f:
        f.write(b'{"op_code": 4, "worker_id": "x", "study_id": 0, "datetime_st')  # kill -9 here
    again = optuna.load_study(study_name="s", storage=open_storage(None, tmp_path))
    assert len(again.get_trials(states=(TrialState.COMPLETE,))) == 5
    again.optimize(lambda t: t.suggest_float("x", 0, 1), n_trials=2)
    third = optuna.load_study(study_name="s", storage=open_storage(None, tmp_path))
    assert len(third.trials) == 7


def test_stale_trials_are_those_of_dead_processes(tmp_path):
    storage = open_storage(None, tmp_path)
    study = optuna.create_study(study_name="s", storage=storage)
    dead = subprocess.Popen([sys.executable, "-c", "pass"])
    dead.wait()
    mine, theirs = study.ask(), study.ask()
    mine.set_user_attr(workers.WORKER, workers.this_worker())
    theirs.set_user_attr(workers.WORKER, {**workers.this_worker(), "pid": dead.pid})
    assert workers.reclaim_stale(study) == 1
    states = {t.number: t.state for t in study.trials}
    assert states == {mine.number: TrialState.RUNNING, theirs.number: TrialState.FAIL}


def _clean_sine(n=300):
    t = np.arange(n) * 0.02
    return t, 0.4 * np.sin(2 * np.pi * t / 4.0 + 0.3) + 0.1


def test_a_fit_that_fails_keeps_the_cached_one(monkeypatch):
    p = SinePredictor()
    t, y = _clean_sine()
    for ti, yi in zip(t, y, strict=True):
        p.add_point(float(ti), {"g": float(yi)})
    first = p.fit("g")
    assert first is not None and first.period == pytest.approx(4.0, rel=0.01)

    def broken(*a, **k):
        raise RuntimeError("Optimal parameters not found")

    monkeypatch.setattr("batter.robot.predictor.curve_fit", broken)
    p.add_point(float(t[-1] + 0.3), {"g": 0.0})
    assert p.fit("g") is first and p.failures == 1
    assert p.predict(7.0, "g") == pytest.approx(float(first(7.0)))


def _runaway(f, xdata, ydata, p0, **kwargs):
    """A curve_fit that never converges: it evaluates the model until something stops it."""
    while True:
        f(xdata, *p0)


def test_a_fit_that_runs_long_is_abandoned_when_its_cycle_is_spent(monkeypatch):
    import batter.robot.predictor as pred

    p = SinePredictor(cycle_evaluations=50)
    t, y = _clean_sine()
    for ti, yi in zip(t, y, strict=True):
        p.add_point(float(ti), {"g": float(yi), "h": float(yi)})
    first, other = p.fit("g"), p.fit("h")  # outside a cycle, each fit has its own allowance
    assert first is not None and other is not None
    calls = [0]
    sine = pred._sine

    def counted(*args):
        calls[0] += 1
        return sine(*args)

    monkeypatch.setattr(pred, "_sine", counted)
    monkeypatch.setattr(pred, "curve_fit", _runaway)
    for k in range(40):  # both names overdue: due even without a refit allowance
        p.add_point(float(t[-1] + 0.02 * (k + 1)), {"g": 0.0, "h": 0.0})
    p.start_cycle()
    assert p.fit("g") is first and p.overruns == 1
    assert calls[0] == 50  # the cycle's evaluations, counted, then the fit is abandoned
    assert p.fit("h") is other and calls[0] == 50  # nothing left this cycle: the cache serves
    p.add_point(float(t[-1] + 0.82), {"g": 0.0, "h": 0.0})  # the next step's sample
    p.start_cycle()
    assert p.fit("h") is other and calls[0] == 100  # a new cycle, a new allowance


def test_a_slow_fit_finds_what_a_fast_one_does(monkeypatch):
    """The bound is a count: a fit that takes 100 times longer is the same fit."""
    import batter.robot.predictor as pred

    t, y = _clean_sine()
    fits = []
    for delay in (0.0, 0.001):
        p = SinePredictor()
        for ti, yi in zip(t, y, strict=True):
            p.add_point(float(ti), {"g": float(yi)})
        sine = pred._sine

        def slow(*args, delay=delay, sine=sine):
            time.sleep(delay)
            return sine(*args)

        monkeypatch.setattr(pred, "_sine", slow)
        p.start_cycle()
        fits.append(p.fit("g"))
        monkeypatch.undo()
    assert fits[0] is not None and fits[0] == fits[1]


@pytest.mark.slow
def test_runaway_fits_never_stall_the_control_loop(monkeypatch):
    """Every third fit never converges: each is cut at the cycle's evaluations, the 20 ms step
    never overruns, and the robot goes on predicting from the fits that did finish."""
    import batter.robot.predictor as pred

    fit = pred.curve_fit
    calls = [0]

    def sometimes_runaway(f, *args, **kwargs):
        calls[0] += 1
        if calls[0] % 3:
            return fit(f, *args, **kwargs)
        return _runaway(f, *args, **kwargs)

    evaluations = [0]
    sine = pred._sine

    def counted(*args):
        evaluations[0] += 1
        return sine(*args)

    monkeypatch.setattr(pred, "curve_fit", sometimes_runaway)
    monkeypatch.setattr(pred, "_sine", counted)
    level = get_level("hard")
    robot = Robot(load_dir(), level)
    game = Game(level, robot, seed=0)
    per_step = []
    for _ in range(1000):  # 20 s: fits run from 1.5 s of history on
        before = evaluations[0]
        game.step()
        per_step.append(evaluations[0] - before)
    times = np.array(game._compute)
    assert robot.predictor.overruns > 0
    # Each fit's last rms evaluation runs outside the count: a few per step at most.
    assert max(per_step) <= pred.CYCLE_EVALUATIONS + 12
    # 400 evaluations of a 500-sample sine take a few ms here; the step stays inside its 20 ms
    # period, and the max allows a shared host's hiccup.
    assert np.percentile(times, 99) < 0.020
    assert times.max() < 0.100, f"slowest step {times.max() * 1e3:.1f} ms"
    assert len(robot.predictor.fits) == 3  # every goalie has a fit to predict with
    assert game.referee.goals > 0


def test_first_ctrl_c_asks_the_second_insists():
    import signal as sig

    from stroke_search.loop.interrupt import GentleStop

    before = sig.getsignal(sig.SIGINT)
    with GentleStop() as stop:
        os.kill(os.getpid(), sig.SIGINT)
        time.sleep(0.01)
        assert stop.requested  # no KeyboardInterrupt: the loop stops at its next safe point
        with pytest.raises(KeyboardInterrupt):
            os.kill(os.getpid(), sig.SIGINT)
            time.sleep(0.1)
    assert sig.getsignal(sig.SIGINT) is before


def test_a_trial_whose_worker_died_before_naming_itself_is_run_again(tmp_path, monkeypatch):
    """Killed between ask and naming itself, a worker leaves a running trial with no owner:
    it is stale after OWNERLESS_AFTER, and a resumed search waits for that and redoes it."""
    import datetime

    cfg = SearchConfig(
        "center", 0.0, trials=4, rollouts=2, batch=2, out=tmp_path, top_k=1, eval_rollouts=2
    )
    first = run_search(cfg)
    orphan = first.study.ask()  # as a worker killed right after asking would leave it
    assert not workers.is_stale(first.study.trials[orphan.number])
    later = datetime.datetime.now() + datetime.timedelta(seconds=workers.OWNERLESS_AFTER + 1)
    assert workers.is_stale(first.study.trials[orphan.number], now=later)
    monkeypatch.setattr(workers, "OWNERLESS_AFTER", 0.5)
    monkeypatch.setattr(workers, "WAIT_POLL", 0.2)
    r = run_search(dataclasses.replace(cfg, trials=5, resume=True))
    assert workers.counted(r.study) == 5
    lost = r.study.trials[orphan.number]
    assert lost.state == TrialState.FAIL and lost.user_attrs["reason"] == "worker lost"
