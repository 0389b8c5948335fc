"""The verdict on a search's winner: plain words when it is not good enough to play."""

import math

import numpy as np

from stroke_search.loop.verdict import ON_TARGET, Standing, judge

HAND = Standing("hand_left", 0.87, 0.54, 0.11, 1.0)
SHIPPED = Standing("search_left", 0.75, 0.53, 0.025, 1.0)


def test_an_off_target_winner_is_flagged():
    # The short search's winner that lands at -0.45 for a target of +0.60.
    w = Standing("search_left", 3.2, -0.45, 0.05, 0.52)
    v = judge("left", 0.6, w, HAND, SHIPPED, 60, "strokes/search_left.json")
    assert not v.playable
    text = "\n".join(v.lines())
    assert "NOT good enough to play" in text
    assert "1.05 m off its target" in text
    assert "costs more than the hand-tuned hand_left" in text
    assert "--trials 500" in v.advice and "--warm-start strokes/search_left.json" in v.advice


def test_a_good_winner_plays_and_says_how_it_compares():
    w = Standing("search_left", 0.70, 0.58, 0.02, 1.0)
    v = judge("left", 0.6, w, HAND, SHIPPED, 500, "x")
    assert v.playable and not v.advice
    assert any("better than the shipped" in n for n in v.notes)


def test_off_target_within_its_spread_still_counts_as_on_target():
    off = ON_TARGET + 0.05
    w = Standing("s", 0.5, 0.6 + off, off, 1.0)  # 2 spreads cover it
    assert judge("left", 0.6, w, None, None, 500, "x").playable
    w = Standing("s", 0.5, 0.6 + off, 0.01, 1.0)
    assert not judge("left", 0.6, w, None, None, 500, "x").playable


def test_no_goal_line_crossing_is_not_playable_and_json_is_strict():
    import json

    w = Standing("s", 9.0, math.nan, math.nan, 0.0)
    v = judge("left", 0.6, w, HAND, None, 12, "x")
    assert not v.playable and "no rollout reached the goal line" in v.problems
    json.dumps(v.to_json(), allow_nan=False)  # NaN became null


def test_costs_that_round_alike_are_shown_apart():
    shipped = Standing("search_center", 0.05718, 0.0, 0.015, 1.0)
    w = Standing("search_center", 0.05712, 0.0, 0.015, 1.0)
    (note,) = judge("center", 0.0, w, None, shipped, 500, "x").notes
    assert "better than the shipped search_center (0.0571 < 0.0572)" in note


def test_costs_equal_to_six_decimals_are_as_good_as_each_other():
    # The shipped stroke re-solved from its own parameters: its cost differs in the 8th digit.
    shipped = Standing("search_right", 0.0791234567, -0.6, 0.03, 1.0)
    for off in (-3e-8, 3e-8):
        w = Standing("search_right", shipped.cost + off, -0.6, 0.03, 1.0)
        v = judge("right", -0.6, w, None, shipped, 300, "x")
        assert v.notes == ("as good as the shipped search_right (cost 0.079123)",)
        assert not v.advice
    w = Standing("search_right", shipped.cost + 2e-6, -0.6, 0.03, 1.0)
    v = judge("right", -0.6, w, None, shipped, 300, "x")
    assert "is better for this target (0.07912 < 0.07913)" in v.notes[0] and v.advice


def test_a_search_that_began_from_the_shipped_stroke_is_not_told_to_begin_from_it():
    w = Standing("search_left", 3.2, -0.45, 0.05, 0.52)
    v = judge("left", 0.6, w, HAND, SHIPPED, 60, None)
    assert v.advice == "try more trials (--trials 500)"


def test_costs_a_rounding_apart_are_as_good_as_each_other_wherever_the_rounding_falls():
    # 2e-11 apart across a sixth-decimal rounding edge, and 9e-8 apart within one.
    for a, b in ((0.07912349999, 0.07912350001), (0.0791234, 0.07912349)):
        shipped = Standing("search_right", b, -0.6, 0.03, 1.0)
        hand = Standing("hand_right", b, -0.7, 0.09, 1.0)
        v = judge(
            "right", -0.6, Standing("search_right", a, -0.6, 0.03, 1.0), hand, shipped, 300, "x"
        )
        assert v.notes == (f"as good as the shipped search_right (cost {b:.6f})",)
        assert v.playable and not v.advice  # nor does it cost more than the hand-tuned one


def test_the_search_ranks_a_stroke_that_plays_before_a_cheaper_one_that_does_not():
    """Under the cost that charges the tail past the posts, a stroke 11 cm inside its target
    can cost less than one on it; the ranking puts the one that passes the verdict's own
    tests first, then orders each group by cost, and leaves out a diverged one."""
    from helpers import result

    from stroke_search.loop.cost import stroke_cost
    from stroke_search.loop.search import rank_candidates as rank

    target = 0.85
    on_target = stroke_cost(result(list(np.linspace(0.76, 0.96, 8))), target)
    inside = stroke_cost(result(list(np.linspace(0.70, 0.76, 8))), target)
    far = stroke_cost(result(list(np.linspace(0.30, 0.40, 8))), target)
    assert inside.total < on_target.total  # the post's tail makes the safe miss cheaper
    assert rank([inside, on_target, far], [False] * 3, target) == [1, 0, 2]
    assert rank([far, inside], [False, False], target) == [1, 0]  # both fail: by cost
    assert rank([inside, on_target, far], [False, True, False], target) == [0, 2]
