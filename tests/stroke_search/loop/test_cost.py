"""The cost on constructed ball paths."""

import numpy as np
import pytest
from helpers import result

from stroke_search.engine.outcomes import NO_CONTACT, SCORED, WIDE
from stroke_search.loop.cost import TERMS, CostWeights, stroke_cost


def test_perfect_stroke_costs_nothing():
    c = stroke_cost(result([0.6] * 8), 0.6)
    assert c.total == pytest.approx(sum(v for k, v in c.as_dict().items() if k in TERMS))
    assert c.total == pytest.approx(
        c.miss + c.no_contact + c.early_contact + c.floor + c.target + c.spread
    )


def test_target_and_spread_terms():
    w = CostWeights()
    c = stroke_cost(result([0.5, 0.7, 0.5, 0.7]), 0.0, w)
    assert c.target == pytest.approx(0.6)
    assert c.spread == pytest.approx(w.spread_weight * 0.1)


def test_penalties():
    w = CostWeights()
    r = result(
        [0.0, 0.0, np.nan, 1.2],
        outcomes=[SCORED, SCORED, NO_CONTACT, WIDE],
        early=[True, False, False, False],
        floor=[0, 0.1, 0, 0],
    )
    c = stroke_cost(r, 0.0, w)
    assert c.miss == pytest.approx(w.miss_weight * 0.5)
    assert c.no_contact == pytest.approx(w.no_contact_weight * 0.25)
    assert c.early_contact == pytest.approx(w.early_weight * 0.25)
    assert c.floor == pytest.approx(w.floor_weight * 0.25)
    assert c.success_rate == pytest.approx(0.5)
    assert c.total == pytest.approx(
        sum(
            v
            for k, v in c.as_dict().items()
            if k
            in (
                "target",
                "spread",
                "miss",
                "no_contact",
                "early_contact",
                "floor",
                "limits",
                "slow",
            )
        )
    )


def test_slow_ball_and_unreached_goal():
    w = CostWeights()
    assert stroke_cost(result([0.0] * 4, speed=2.0), 0.0, w).slow == pytest.approx(
        w.slow_weight * (w.fast_speed - 2.0) / w.fast_speed
    )
    assert stroke_cost(result([0.0] * 4, speed=9.0), 0.0, w).slow == 0
    c = stroke_cost(result([np.nan] * 4, outcomes=[NO_CONTACT] * 4), 0.0, w)
    assert c.target == w.unreached


def test_a_stroke_near_a_post_pays_its_tail_though_every_rollout_scored():
    """Eight crossings at 0.82 to 0.98, all in: 64 rollouts could not tell this stroke from a
    safe one, but a Gaussian through them puts a centre past the post (1.0 m) for about one ball
    in 40, and that is what it is charged."""
    import math

    ys = list(np.linspace(0.82, 0.98, 8))
    c = stroke_cost(result(ys), 0.9)
    assert c.success_rate == 1.0
    m, s = float(np.mean(ys)), float(np.std(ys))
    tail = 0.5 * math.erfc((1.0 - m) / (math.sqrt(2) * s))
    assert 0.01 < tail < 0.05
    assert c.miss == pytest.approx(CostWeights().miss_weight * tail, rel=1e-6)
    # The same spread about the mouth's middle: no tail worth a cent.
    safe = stroke_cost(result([y - 0.9 for y in ys]), 0.0)
    assert safe.miss < 1e-9


def test_rollout_costs_carry_the_tail_a_pruner_must_see():
    """Per rollout, each pays an equal share of the tail past the posts that the rollouts'
    own miss rate does not show: their mean's miss charge is the stroke's."""
    from stroke_search.loop.cost import rollout_costs

    near_post = result(list(np.linspace(0.82, 0.98, 8)))
    safe = result([y - 0.9 for y in np.linspace(0.82, 0.98, 8)])
    c = stroke_cost(near_post, 0.9)
    extra = rollout_costs(near_post, 0.9) - rollout_costs(safe, 0.0)
    assert np.allclose(extra, c.miss)
    assert c.miss > 0.1
