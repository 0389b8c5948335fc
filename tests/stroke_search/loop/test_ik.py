"""Pinocchio IK on the arm MJCF."""

import math

import numpy as np
import pinocchio as pin
import pytest

from batter.world import tx90l
from stroke_search.engine.scenes import REACH, SHOULDER
from stroke_search.loop.candidates import RANGES, CandidateBuilder, StrokeParams
from stroke_search.loop.ik import BAT_HALF, PaddleIK, paddle_frame


@pytest.fixture(scope="module")
def ik():
    return PaddleIK()


def test_reaches_targets_of_known_poses(ik):
    rng = np.random.default_rng(0)
    reached = 0
    for _ in range(20):
        q_true = tx90l.HOME + rng.uniform(-0.3, 0.3, size=6)
        target = ik.pose(q_true)
        r = ik.solve(target, [tx90l.HOME])
        if r.position_error < 1e-4 and r.rotation_error < 1e-3:
            reached += 1
            got = ik.pose(r.q)
            assert np.allclose(got.translation, target.translation, atol=1e-4)
            assert np.allclose(got.rotation, target.rotation, atol=1e-3)
        assert np.all(r.q >= tx90l.JOINT_LOWER) and np.all(r.q <= tx90l.JOINT_UPPER)
    assert reached >= 18


def test_jacobian_matches_finite_differences(ik):
    rng = np.random.default_rng(1)
    for _ in range(5):
        q = rng.uniform(tx90l.JOINT_LOWER, tx90l.JOINT_UPPER) * 0.8
        J = ik.jacobian(q)
        base = ik.pose(q)
        eps = 1e-6
        fd = np.zeros((6, 6))
        for j in range(6):
            dq = np.zeros(6)
            dq[j] = eps
            fd[:, j] = pin.log6(base.actInv(ik.pose(q + dq))).vector / eps
        assert np.allclose(J, fd, atol=1e-5)


def test_paddle_frame_faces_the_normal():
    n = np.array([math.cos(0.2), math.sin(0.2), -0.3])
    n /= np.linalg.norm(n)
    for roll in (-1.0, 0.0, 0.5):
        R = paddle_frame(n, roll)
        assert np.allclose(R.T @ R, np.eye(3), atol=1e-12) and np.linalg.det(R) == pytest.approx(1)
        assert np.allclose(-R[:, 0], n)  # the -x face looks along the normal


def test_unreachable_and_floor_poses_are_rejected(ik):
    far = pin.SE3(np.eye(3), np.array([3.0, 0.0, 0.5]))
    assert not ik.solve(far).ok
    low = ik.pose(tx90l.HOME)
    low.translation = low.translation + np.array([0, 0, -0.3])  # paddle into the floor
    r = ik.solve(low)
    assert not r.ok


def test_infeasible_parameters_prune_not_crash():
    b = CandidateBuilder()
    bad = StrokeParams(
        direction=0.0, pitch=0.0, roll=1.5, along=0.01, across=0.0, before=0.4, after=0.4, frames=8
    )
    c = b.build(bad, "x")
    assert c.spec is None and c.reason


def test_feasible_candidate_meets_the_ball(ik):
    b = CandidateBuilder()
    p = StrokeParams(
        direction=0.2,
        pitch=-0.4,
        roll=-0.5,
        along=0.19,
        across=0.01,
        before=0.27,
        after=0.39,
        frames=16,
    )
    c = b.build(p, "x")
    assert c.spec is not None
    # The contact pose's face point touches the resting ball's surface.
    target = b.contact_target(p)
    face = target.rotation @ np.array([-BAT_HALF[0], p.across, p.along]) + target.translation
    from stroke_search.loop.candidates import BALL_REST, CONTACT_GAP

    assert np.linalg.norm(face - BALL_REST) == pytest.approx(0.075 + CONTACT_GAP)
    assert c.spec.waypoints["postrecovery"] == pytest.approx(list(tx90l.READY))
    assert set(RANGES) <= set(p.as_dict())


def test_reach_bounds_every_pose(ik):
    """The rollouts' handoff radius really bounds the arm."""
    rng = np.random.default_rng(2)
    corners = (
        np.array([[sx, sy, sz] for sx in (-1, 1) for sy in (-1, 1) for sz in (0, 2)]) * BAT_HALF
    )
    worst = 0.0
    for _ in range(5000):
        m6 = ik.pose(rng.uniform(tx90l.JOINT_LOWER, tx90l.JOINT_UPPER))
        pts = (m6.rotation @ corners.T).T + m6.translation
        worst = max(worst, float(np.linalg.norm(pts - SHOULDER, axis=1).max()))
    assert worst + 0.1 < REACH  # 0.1 m: the largest link capsule radius
