"""The search report's figures: the data each one draws, on constructed rollouts and studies."""

import math

import numpy as np
import optuna
import pytest
from helpers import result, table
from optuna.distributions import FloatDistribution, IntDistribution
from optuna.trial import TrialState, create_trial

from stroke_search.loop.config import SearchConfig
from stroke_search.loop.run_folder import RunSummary
from stroke_search.loop.study import distributions
from stroke_search.loop.verdict import Standing, judge
from stroke_search.reports.figures import POSTS_Y, crossing_data, fan_data
from stroke_search.reports.search_report import (
    MIN_IMPORTANCE_TRIALS,
    film_contact,
    film_frames,
    history_data,
    importance_data,
    num,
    parallel_data,
    param_ranges,
    ranking_line,
    reason_category,
    remeasure_data,
    term_labels,
)


def with_paths(ys, start=(-1.0, -0.5)):
    """Rollouts whose ball runs straight from the start to (3.5, y)."""
    r = result(ys)
    paths = tuple(
        np.column_stack(
            [np.linspace(start[0], 3.5, 20), np.linspace(start[1], y, 20), np.zeros(20)]
        )
        for y in ys
    )
    return type(r)(**{**r.__dict__, "paths": paths})


# --- the fan -----------------------------------------------------------------------------------


def test_the_fans_winner_is_drawn_last_and_its_target_is_marked():
    rs = [with_paths([0.6, 0.62]), with_paths([0.2]), with_paths([-0.3])]
    d = fan_data(["win", "b", "c"], rs, targets=[0.6, 0.6, 0.6], winner=0)
    assert d.order[-1] == 0 and sorted(d.order) == [0, 1, 2]
    assert d.targets[0] == 0.6
    assert d.mean_paths[0][-1, 0] == pytest.approx(3.25)
    assert d.mean_paths[0][-1, 1] == pytest.approx(0.61)  # mean goal-line crossing


def test_the_fan_shows_the_y_range_its_balls_and_the_goal_use():
    d = fan_data(["a"], [with_paths([-0.5, -0.45])], targets=[0.3])
    lo, hi = d.ylim
    assert lo <= POSTS_Y[0][0] and hi >= POSTS_Y[1][1]  # both posts
    assert lo > -1.5 and hi < 1.5  # not the whole 4 m wide floor
    wide = fan_data(["a"], [with_paths([1.95])])
    assert wide.ylim[1] == pytest.approx(2.0)  # clipped to the floor


def test_the_posts_are_where_the_scene_puts_them():
    from batter.world.model import load_model

    m = load_model()
    for (lo, hi), name in zip(POSTS_Y, ("post_right", "post_left"), strict=True):
        g = m.geom(name)
        assert (lo, hi) == pytest.approx((g.pos[1] - g.size[1], g.pos[1] + g.size[1]))


# --- the crossings -----------------------------------------------------------------------------


def test_crossing_data_keeps_finite_values_and_their_mean_and_spread():
    d = crossing_data(["a", "b"], [result([0.1, np.nan, 0.3]), result([-0.2, -0.2])], [0.5, None])
    assert d.lines == (2.0, 2.5, 3.0, 3.25)
    assert [len(v) for v in d.ys[0]] == [2, 2, 2, 2]
    assert np.allclose(d.ys[0][3], [0.1, 0.3])
    assert d.mean[0, 3] == pytest.approx(0.2) and d.std[0, 3] == pytest.approx(0.1)
    assert d.std[1, 0] == 0
    lo, hi = d.xlim  # one x range for every panel: the values, the target, both posts
    assert lo < POSTS_Y[0][0] and hi > POSTS_Y[1][1] and lo < -0.2 and hi > 0.5
    assert d.bins[0] <= lo + 1e-9 and d.bins[-1] >= hi - 1e-9
    assert np.allclose(np.diff(d.bins), d.bins[1] - d.bins[0])


# --- tables ------------------------------------------------------------------------------------


def test_numbers_never_print_minus_zero():
    assert num(-0.0001, "+.3f") == "+0.000"
    assert num(-0.0, ".2f") == "0.00"
    assert num(-0.25, "+.2f") == "-0.25"
    assert num(math.nan, ".2f") == num(None, ".2f") == "–"


def test_the_spread_column_says_it_is_weighted():
    assert term_labels()["spread"].startswith("spread: 2·σ")


def test_the_ranking_says_which_is_best():
    w = Standing("search_left", 0.9, 0.5, 0.05, 1.0)
    v = judge("left", 0.6, w, Standing("hand_left", 0.8, 0.55, 0.1, 1.0), None, 60, "T")
    line = ranking_line(v)
    assert line.index("hand_left") < line.index("search_left")


# --- the study ---------------------------------------------------------------------------------


def trial(number, state, value=None, reason=None, pid=1, params=None, fixed=False, **attrs):
    dists = distributions()
    p = params or {k: (d.low + d.high) / 2 for k, d in dists.items()}
    p["frames"] = int(p["frames"])
    user = {"worker": {"host": "h", "pid": pid}, **attrs}
    if reason is not None:
        user["reason"] = reason
    t = create_trial(
        state=state,
        value=value,
        params=p,
        distributions=dists,
        user_attrs=user,
        system_attrs={"fixed_params": p} if fixed else {},
    )
    t.number = number
    return t


def test_reasons_fall_into_kinds():
    P, F = TrialState.PRUNED, TrialState.FAIL
    assert reason_category(P, "pruned after 8 rollouts") == "stopped by the pruner"
    assert "READY" in reason_category(
        P, "from the waiting pose: the move passes 1 cm above the floor"
    )
    assert reason_category(P, "contact pose: touches the floor") == "IK: a pose touches the floor"
    assert reason_category(P, "prestroke: did not converge (5 mm)").startswith("IK: no pose")
    assert (
        reason_category(P, "swing drives joint 4 at 301 deg/s")
        == "swing over a joint's speed limit"
    )
    assert reason_category(F, "diverged") == "failed: diverged"


def test_history_data_marks_warm_starts_resumes_and_reasons():
    trials = [
        trial(0, TrialState.COMPLETE, 3.0, fixed=True),
        trial(1, TrialState.PRUNED, reason="contact pose: touches the floor"),
        trial(2, TrialState.COMPLETE, 2.0),
        trial(3, TrialState.PRUNED, reason="pruned after 8 rollouts", partial_cost=5.0, pid=2),
        trial(4, TrialState.COMPLETE, 2.5, pid=2),
        trial(5, TrialState.FAIL, reason="diverged", pid=2),
    ]
    d = history_data(trials)
    assert d.complete[:, 0].tolist() == [0, 2, 4]
    assert d.best[:, 1].tolist() == [3.0, 2.0, 2.0]
    assert d.stopped.tolist() == [[3.0, 5.0]]
    assert d.pruned == ((1, "IK: a pose touches the floor"), (5, "failed: diverged"))
    assert d.kinds == {
        "IK: a pose touches the floor": 1,
        "stopped by the pruner": 1,
        "failed: diverged": 1,
    }
    assert d.warm == (0,)
    assert d.joined == (3,)  # a second process's first trial: where the run was resumed


def study_of(trials):
    s = optuna.create_study()
    for t in trials:
        s.add_trial(t)
    return s


def test_importances_say_when_there_are_too_few_trials():
    rng = np.random.default_rng(0)
    few = [
        trial(i, TrialState.COMPLETE, float(rng.uniform(1, 2)), params=random_params(rng))
        for i in range(12)
    ]
    d = importance_data(study_of(few))
    assert d.complete == 12 and not d.enough and len(d.names) == 8
    assert d.values == tuple(sorted(d.values, reverse=True))
    assert MIN_IMPORTANCE_TRIALS > 12


def random_params(rng):
    p = {}
    for k, dist in distributions().items():
        if isinstance(dist, IntDistribution):
            p[k] = int(rng.integers(dist.low, dist.high + 1))
        else:
            assert isinstance(dist, FloatDistribution)
            p[k] = float(rng.uniform(dist.low, dist.high))
    return p


def test_parallel_data_scales_each_parameter_to_its_range():
    lo = {k: a for k, (a, _) in param_ranges().items()}
    hi = {k: b for k, (_, b) in param_ranges().items()}
    lo["frames"], hi["frames"] = int(lo["frames"]), int(hi["frames"])
    trials = [
        trial(0, TrialState.COMPLETE, 1.0, params=dict(lo)),
        trial(1, TrialState.COMPLETE, 2.0, params=dict(hi)),
        trial(2, TrialState.PRUNED, reason="x"),
    ]
    d = parallel_data(trials, [1, 0])
    assert d.names == tuple(param_ranges()) and len(d.names) == 8
    assert d.numbers.tolist() == [0, 1]
    assert np.allclose(d.scaled[0], 0) and np.allclose(d.scaled[1], 1)
    assert d.costs.tolist() == [1.0, 2.0] and d.marked == (1, 0)


def test_remeasure_data_pairs_each_candidate_with_its_trial():
    a = table("search_left", [0.5] * 4)
    b = table("search_left_2", [0.4] * 4)
    a = type(a)(
        **{**a.__dict__, "cost": {"total": 0.9}, "provenance": {"trial": 7}, "rollouts": 64}
    )
    b = type(b)(
        **{**b.__dict__, "cost": {"total": 1.1}, "provenance": {"trial": 3}, "rollouts": 64}
    )
    trials = [trial(3, TrialState.COMPLETE, 0.7), trial(7, TrialState.COMPLETE, 0.8)]
    d = remeasure_data([a, b], trials, 8)
    assert d.trials == (7, 3)
    assert d.searched.tolist() == [0.8, 0.7] and d.remeasured.tolist() == [0.9, 1.1]
    assert d.search_rollouts == 8 and d.remeasure_rollouts == 64


# --- the filmstrip -----------------------------------------------------------------------------


def test_the_filmstrip_is_around_the_contact():
    frames = film_frames(120, 40)
    idx = [f.index for f in frames]
    assert 40 in idx and idx == sorted(idx) and min(idx) < 40 < max(idx)
    assert next(f for f in frames if f.index == 40).label.endswith("contact")
    assert frames[0].t == pytest.approx((frames[0].index + 1) * 0.02)
    assert all(0 <= i < 120 for i in [f.index for f in film_frames(120, 2)])
    assert len(film_frames(100, None)) == 6  # never touched: spread over the film
    assert film_frames(0, None) == []


def test_the_films_contact_is_where_the_ball_first_moves():
    q = np.zeros((50, 13))
    q[:, 6:8] = (-1.0, -0.5)
    q[30:, 6] = -1.0 + 0.01 * np.arange(1, 21)
    assert film_contact(q, 6) == 30
    assert film_contact(q[:20], 6) is None


# --- the hand-off ------------------------------------------------------------------------------


def test_a_run_summary_reads_back_what_it_wrote():
    cfg = SearchConfig("left", 0.6, trials=10)
    w = Standing("search_left", 0.5, 0.55, 0.03, 1.0)
    v = judge("left", 0.6, w, Standing("hand_left", 0.8, math.nan, math.nan, 0.0), None, 10, "T")
    s = RunSummary(
        cfg,
        "st",
        10,
        6,
        3,
        4.0,
        1.0,
        False,
        0.4,
        "search_left",
        {"total": 0.5},
        0,
        "ready",
        {},
        v,
        1,
    )
    import json

    back = RunSummary.from_json(json.loads(json.dumps(s.to_json(), allow_nan=False)), "x")
    assert back.config == cfg and back.failed == 1 and back.verdict is not None
    assert back.verdict.winner == w and back.verdict.problems == v.problems
    assert back.verdict.hand is not None and math.isnan(back.verdict.hand.goal_y)


def test_a_sets_crossings_are_each_against_the_strokes_own_aim():
    d = crossing_data(["a", "b"], [result([0.5, 0.6]), result([-0.3, -0.2])], [0.6, -0.3])
    assert d.relative
    assert d.shift[0, 0] == pytest.approx(0.55) and d.shift[0, -1] == pytest.approx(0.6)
    assert d.shift[1, -1] == pytest.approx(-0.3)
    assert d.xlim[0] == pytest.approx(-d.xlim[1]) and d.xlim[1] >= 0.1  # the widest offset
    same = crossing_data(["a", "b"], [result([0.5]), result([0.4])], [0.6, 0.6])
    assert not same.relative and same.xlim[0] < -1.0  # a search's candidates: one absolute axis


def test_a_comparison_fan_draws_every_mean_path():
    rs = [with_paths([0.6]), with_paths([0.2])]
    assert fan_data(["a", "b"], rs, winner=0).means == ()
    assert fan_data(["a", "b"], rs, winner=0, means=True).means == (0, 1)


def test_what_a_table_says_of_itself_is_text_in_the_page_not_markup():
    """A table's provenance is anyone's file: its trial went into the page as it was."""
    import dataclasses

    from stroke_search.reports.search_report import candidates_html, winner_html

    evil = "<script>alert(1)</script>"
    w = dataclasses.replace(table("w", [0.0] * 4), provenance={"trial": evil, "params": {}})
    page = winner_html(w, "strokes/w.json", "runs/x/strokes")
    page += candidates_html([("w", result([0.0] * 4))], {"w": w}, {}, 8, 0.0)
    assert "<script>" not in page and "&lt;script&gt;" in page
