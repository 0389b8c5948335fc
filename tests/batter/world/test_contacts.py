"""Contacts: the original's mixing rules, and restitution that MuJoCo actually delivers."""

import math

import mujoco
import numpy as np
import pytest

from batter.world import tx90l
from batter.world.contacts import (
    BALL,
    ENVIRONMENT,
    ROBOT,
    ContactParams,
    Surface,
    damping_for_restitution,
    mix,
    restitution_of_damping_ratio,
)
from batter.world.model import SceneIndex, load_model


def test_mixing_rules():
    bat = mix(BALL, ROBOT)
    floor = mix(BALL, ENVIRONMENT)
    assert bat.restitution == pytest.approx(0.5)
    assert bat.friction == pytest.approx(0.707 * 2 * 0.5 * 1.0 / 1.5)  # ~0.47
    assert floor.restitution == pytest.approx(0.5)
    assert floor.friction == pytest.approx(0.707 * 2 * 0.5 * 0.3 / 0.8)  # ~0.27


def test_damping_inversion_round_trip():
    k = 40000.0
    for e in (0.2, 0.5, 0.9):
        b = damping_for_restitution(e, k) * math.sqrt(0.99)
        zeta = b / (2 * math.sqrt(k))
        assert restitution_of_damping_ratio(zeta) == pytest.approx(e, abs=1e-6)


def test_pairs_carry_params():
    m = load_model(ContactParams(floor=Surface(0.4, 0.2), rolling=0.001))
    i = m.pair("ball_floor").id
    assert m.pair_friction[i][0] == pytest.approx(0.2)
    assert m.pair_friction[i][3] == pytest.approx(0.001)
    assert m.pair_dim[i] == 6
    assert m.pair_solref[i][0] < 0  # direct form
    assert m.pair_solreffriction[i][0] > 0  # friction has its own solref


@pytest.mark.parametrize("e", [0.5, 0.9])
def test_drop_restitution(e):
    """First bounce of a drop from 0.5 m returns e of the speed.

    Tolerance: at 2 ms a contact lasting ~16 ms spans ~8 steps; gravity during contact and the
    discrete release add errors of a few percent of the speed.
    """
    m = load_model(ContactParams(floor=Surface(e, 0.27)))
    ix = SceneIndex(m)
    d = mujoco.MjData(m)
    d.qpos[:6] = d.ctrl[:6] = tx90l.HOME
    a = ix.ball_qpos
    d.qpos[a : a + 3] = (0.0, 0.0, 0.5)
    z, vz = [], []
    for _ in range(1500):
        mujoco.mj_step(m, d)
        z.append(d.qpos[a + 2])
        vz.append(d.qvel[ix.ball_qvel + 2])
    z, vz = np.array(z), np.array(vz)
    apex = np.flatnonzero((vz[:-1] > 0) & (vz[1:] <= 0))[0]
    rest = 0.075 + 0.0025  # radius + margin
    measured = math.sqrt((z[apex] - rest) / (0.5 - rest))
    assert measured == pytest.approx(e, abs=0.03)
    assert np.all(np.isfinite(z))
