"""The motion queue."""

import numpy as np
import pytest

from batter.strokes.motion import MotionQueue, Segment, frames_for_move, program_setpoints
from batter.world import tx90l
from batter.world.model import CONTROL_DT


def test_linear_interpolation_and_velocity():
    a, b = np.zeros(6), np.arange(6, dtype=float)
    sp = Segment(a, b, 4).setpoints()
    assert len(sp) == 4
    assert np.allclose([s.q for s in sp], [a + (b - a) * k / 4 for k in range(1, 5)])
    assert np.allclose(sp[0].qd, (b - a) / (4 * CONTROL_DT))
    assert np.allclose(sp[-1].qd, 0)


def test_queue_feeds_then_holds():
    q = MotionQueue(np.zeros(6))
    assert np.allclose(q.next().q, 0)
    q.push(Segment(np.zeros(6), np.ones(6), 2, "go"))
    assert not q.empty and np.allclose(q.target, 1)
    q.next()
    last = q.next()
    assert q.empty and q.label == "go" and np.allclose(last.q, 1)
    assert np.allclose(q.next().q, 1) and np.allclose(q.next().qd, 0)


def test_program_concatenates():
    s1 = Segment(np.zeros(6), np.ones(6), 3)
    s2 = Segment(np.ones(6), np.zeros(6), 5)
    assert len(program_setpoints([s1, s2])) == 8


def test_frames_for_move_respects_speed():
    end = tx90l.HOME + np.array([0, 0, 0, 0, 0, 1.6])
    n = frames_for_move(tx90l.HOME, end, fraction=0.6)
    speed = 1.6 / (n * CONTROL_DT)
    assert (
        speed
        <= 0.6 * min(tx90l.MAX_SPEED[5], tx90l.MAX_TORQUE[5] / tx90l.VISCOUS_FRICTION[5]) + 1e-9
    )
    with pytest.raises(ValueError):
        Segment(np.zeros(6), np.zeros(6), 0).setpoints()
