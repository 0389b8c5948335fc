"""Rollouts: deterministic, and the same physics as play."""

import os
import signal
import threading
import time

import numpy as np
import pytest

from batter.world import tx90l
from batter.world.game import Game
from batter.world.levels import get_level
from stroke_search.engine.measure import programs
from stroke_search.engine.noise import get_preset
from stroke_search.engine.outcomes import SCORED
from stroke_search.engine.rollout import RolloutEngine
from stroke_search.engine.scenes import setpoints_to_ctrl
from stroke_search.loop.candidates import random_strokes
from stroke_search.loop.hand import hand_engine, hand_specs


@pytest.fixture(scope="module")
def engine():
    return hand_engine()


def test_known_stroke_is_deterministic(engine):
    specs = hand_specs()
    perts = engine.perturbations(8, get_preset("default"), 3)
    a = engine.run(programs(specs), perts, [s.swing_start for s in specs])
    b = engine.run(programs(specs), perts, [s.swing_start for s in specs])
    for x, y in zip(a, b, strict=True):
        assert np.array_equal(x.cross_y, y.cross_y, equal_nan=True)
        assert np.array_equal(x.cross_t, y.cross_t, equal_nan=True)
        assert np.array_equal(x.outcome, y.outcome)
    # A different seed draws different noise, and so different paths.
    c = engine.run(
        programs(specs),
        engine.perturbations(8, get_preset("default"), 4),
        [s.swing_start for s in specs],
    )
    assert not np.array_equal(a[0].cross_y, c[0].cross_y)


def test_hand_strokes_score_in_the_nominal_world(engine):
    specs = hand_specs()
    res = engine.run(
        programs(specs),
        engine.perturbations(1, get_preset("none"), 0),
        [s.swing_start for s in specs],
    )
    for r in res:
        assert r.outcome[0] == SCORED
        assert np.all(np.isfinite(r.cross_y[0]))
        assert np.all(np.diff(r.cross_t[0]) > 0)  # lines crossed in order


class Replay:
    state = "replay"

    def __init__(self, setpoints, delay):
        self.setpoints = list(setpoints)
        self.delay = delay

    def step(self, obs):
        if self.delay > 0:
            self.delay -= 1
            return self.setpoints[0].__class__(tx90l.HOME, np.zeros(6))
        return self.setpoints.pop(0) if len(self.setpoints) > 1 else self.setpoints[0]


def test_rollout_matches_play(engine):
    """The same setpoints from the same settled start give the same ball path in play."""
    spec = next(s for s in hand_specs() if s.name == "hand_center")
    (r,) = engine.run(
        programs([spec]), engine.perturbations(1, get_preset("none"), 0), [spec.swing_start]
    )
    settle = 100  # control steps: the engine's snapshot settles the ball for 2 s
    g = Game(get_level("easy", "report"), Replay(programs([spec])[0], settle), seed=0)
    xs = []
    for _ in range(settle + 150):
        g.step()
        xs.append((g.t - settle * 0.02, *g.ball_pos))
    xs = np.array(xs)
    k = np.flatnonzero(xs[:, 1] >= 2.0)[0]
    # Not bit-identical (play's solver warm start and chunking differ), but the same path.
    assert xs[k, 2] == pytest.approx(r.cross_y[0, 0], abs=0.02)
    assert xs[k, 0] == pytest.approx(r.cross_t[0, 0], abs=0.05)


def test_every_shipped_stroke_hits_and_scores_in_the_nominal_world():
    """Contact holds at stroke speeds (up to 4 m/s, 8 mm a step): no stroke passes through."""
    from batter.strokes.table import load_dir

    tables = load_dir()
    eng = RolloutEngine(rest=tables[0].pose("postrecovery"))
    specs = [t.stroke() for t in tables]
    res = eng.run(
        programs(specs), eng.perturbations(1, get_preset("none"), 0), [s.swing_start for s in specs]
    )
    for t, r in zip(tables, res, strict=True):
        assert np.isfinite(r.contact_t[0]) and not r.early_contact[0], t.name
        assert r.outcome[0] == SCORED, t.name
        # The table's figures are the measured ones: nominal within a few spreads of the mean.
        g = t.crossings[-1]
        assert abs(r.cross_y[0, 3] - g.y) < 4 * g.y_std + 0.02, t.name


def test_arm_model_steps_like_the_whole_scene():
    """The search's stripped arm model is the whole scene near the robot, to rounding: its
    floor is a plane, whose contacts inside the block's edges are the block top's."""
    import mujoco
    import mujoco.rollout

    from batter.world.model import load_model

    eng = hand_engine()
    spec = next(s for s in hand_specs() if s.name == "hand_center")
    # 1.2 s: setup, swing and hit (contact at 0.74 s), the ball still far short of the goalies.
    ctrl = setpoints_to_ctrl(programs([spec])[0], eng.n_substeps, eng.index)[None, :600]
    full = load_model()
    for i in (1, 2, 3):  # goalies out of the way, as the search has none
        full.body_pos[full.body(f"goalie{i}").id] = (0.0, 10.0 * i, -20.0)
    a, _ = mujoco.rollout.rollout(eng.model, [mujoco.MjData(eng.model)], eng.snapshot[None], ctrl)
    b, _ = mujoco.rollout.rollout(full, [mujoco.MjData(full)], eng.snapshot[None], ctrl)
    # Rounding differences, grown over 600 steps of a hit (1e-12 m a step would be 1e-9).
    assert np.abs(a - b).max() < 1e-8


def test_a_rollouts_time_limit_counts_from_its_swing():
    """A stroke is judged the same however long its setup: one searched from HOME and measured
    from READY (a longer way to its prestroke pose) must not lose balls to the clock."""
    import dataclasses

    from batter.strokes.table import load_dir
    from stroke_search.engine.rollout import HORIZON

    table = next(t for t in load_dir() if t.name == "search_right")
    quick = table.stroke()
    slow = dataclasses.replace(quick, frames={**quick.frames, "pre_stroke": 250})
    eng = RolloutEngine(rest=table.pose("postrecovery"))
    perts = eng.perturbations(8, get_preset("default"), 5)
    a, b = eng.run(programs([quick, slow]), perts, [s.swing_start for s in (quick, slow)])
    setup_gap = (slow.swing_start - quick.swing_start) * 0.02
    assert setup_gap > 4.0
    assert np.nanmax(b.cross_t[:, 3]) > HORIZON
    assert np.all(a.outcome == SCORED) and np.all(b.outcome == SCORED)
    # The same stroke after a longer setup (the arm arrives at its prestroke pose otherwise
    # settled, so paths differ by millimetres and times by tens of milliseconds).
    assert np.abs(np.mean(b.cross_t - a.cross_t) - setup_gap) < 0.1


@pytest.mark.parametrize("preset", ["default", "all"])
def test_a_rollouts_figures_do_not_depend_on_its_lane(preset):
    """Rows are dealt into one lane per thread; three lanes give the figures of one call
    across three threads, bit for bit, and count the same steps (three lanes deal each
    stroke's rollouts into all of them)."""
    specs = hand_specs()
    ground = get_preset(preset).has_ground
    one = RolloutEngine(rest=tx90l.HOME, ground=ground, threads=3, lanes=False)
    three = RolloutEngine(rest=tx90l.HOME, ground=ground, threads=3)
    perts = one.perturbations(8, get_preset(preset), 5)
    starts = [s.swing_start for s in specs]
    a = one.run(programs(specs), perts, starts)
    b = three.run(programs(specs), perts, starts)
    for x, y in zip(a, b, strict=True):
        for field in ("cross_t", "cross_y", "speed", "contact_t", "limit_time", "floor_contact"):
            assert np.array_equal(getattr(x, field), getattr(y, field), equal_nan=True), field
        assert np.array_equal(x.outcome, y.outcome)
        assert all(np.array_equal(p, q) for p, q in zip(x.paths, y.paths, strict=True))
    assert (one.steps, one.ball_steps) == (three.steps, three.ball_steps) > (0, 0)


@pytest.mark.parametrize("preset", ["default", "all"])
def test_a_strokes_figures_do_not_depend_on_its_batch(preset):
    """Each stroke rolled out alone gets the figures it gets in a batch with the others (its
    setup is simulated as long as the batch's longest, and its reach over the batch's horizon),
    bit for bit."""
    specs = random_strokes(4, 11)  # from HOME, as the search's
    eng = RolloutEngine(rest=tx90l.HOME, ground=get_preset(preset).has_ground)
    perts = eng.perturbations(6, get_preset(preset), 2)
    assert len({s.swing_start for s in specs}) > 1  # setups of different lengths
    whole = eng.run(programs(specs), perts, [s.swing_start for s in specs])
    for s, w in zip(specs, whole, strict=True):
        (alone,) = eng.run(programs([s]), perts, [s.swing_start])
        for field in ("cross_t", "cross_y", "speed", "contact_t", "limit_time", "floor_contact"):
            assert np.array_equal(getattr(alone, field), getattr(w, field), equal_nan=True), field
        assert np.array_equal(alone.outcome, w.outcome)
        assert all(np.array_equal(p, q) for p, q in zip(alone.paths, w.paths, strict=True))


class _Stop(BaseException):
    """What the test's SIGINT handler raises (a Ctrl-C stands in the same place)."""


def test_a_stop_ends_every_lane_before_it_goes_on():
    """Two SIGINTs 5 ms apart a fifth of the way into a batch: the stop reaches the caller long
    before the batch would have ended, the second does not cut the wait for the lanes short,
    and the engine then rolls out the same figures as before (no lane was left running on its
    MjData, which crashed the next batch)."""
    specs = hand_specs()
    eng = RolloutEngine(rest=tx90l.HOME, threads=2)
    progs, starts = programs(specs), [s.swing_start for s in specs]
    perts = eng.perturbations(96, get_preset("default"), 1)
    t = time.perf_counter()
    want = eng.run(progs, perts, starts)
    full = time.perf_counter() - t
    armed = [True]

    def handler(signum, frame):
        if armed[0]:
            raise _Stop

    def twice():
        time.sleep(0.2 * full)
        os.kill(os.getpid(), signal.SIGINT)
        time.sleep(0.005)
        os.kill(os.getpid(), signal.SIGINT)

    old = signal.signal(signal.SIGINT, handler)
    sender = threading.Thread(target=twice)
    try:
        sender.start()
        t = time.perf_counter()
        with pytest.raises(_Stop):
            eng.run(progs, perts, starts)
        took = time.perf_counter() - t
        armed[0] = False
    finally:
        armed[0] = False
        sender.join()
        signal.signal(signal.SIGINT, old)
    assert took < 0.75 * full
    again = eng.run(progs, perts, starts)
    for x, y in zip(want, again, strict=True):
        assert np.array_equal(x.cross_y, y.cross_y, equal_nan=True)
        assert np.array_equal(x.outcome, y.outcome)
