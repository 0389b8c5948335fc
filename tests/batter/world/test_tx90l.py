"""The arm in the MJCF means what the original's kinematics table means."""

import math

import mujoco
import numpy as np
import pinocchio as pin
import pytest

from batter.world import tx90l
from batter.world.model import ARM_XML, load_model


@pytest.fixture(scope="module")
def arm():
    m = mujoco.MjModel.from_xml_path(str(ARM_XML))
    return m, mujoco.MjData(m)


def mj_link6(arm, q):
    m, d = arm
    d.qpos[:] = q
    mujoco.mj_kinematics(m, d)
    b = m.body("link6").id
    return d.xpos[b].copy(), d.xmat[b].reshape(3, 3).copy()


def test_reference_poses():
    # The two checks the reference gives, computed from the table alone.
    p0, r0 = tx90l.forward_kinematics(np.zeros(6))
    assert np.allclose(p0, [-0.974, 0.55, 1.668], atol=1e-3)
    assert np.allclose(r0, np.eye(3), atol=1e-9)
    p1, _ = tx90l.forward_kinematics(np.array([1.0, -0.98, 1.32, math.pi / 2, 0, 0]))
    assert np.allclose(p1, [-1.545, -0.217, 0.286], atol=1e-3)


def test_mjcf_matches_table(arm):
    rng = np.random.default_rng(0)
    for _ in range(50):
        q = rng.uniform(tx90l.JOINT_LOWER, tx90l.JOINT_UPPER)
        p_table, r_table = tx90l.forward_kinematics(q)
        p_mj, r_mj = mj_link6(arm, q)
        assert np.allclose(p_mj, p_table, atol=1e-6)
        # Orientation too: the link 6 origin does not depend on joint 6.
        assert np.allclose(r_mj, r_table, atol=1e-6)


def test_pinocchio_loads_the_same_arm(arm):
    pm = pin.buildModelFromMJCF(str(ARM_XML))
    pd = pm.createData()
    assert pm.nq == 6
    rng = np.random.default_rng(1)
    for _ in range(20):
        q = rng.uniform(tx90l.JOINT_LOWER, tx90l.JOINT_UPPER)
        pin.forwardKinematics(pm, pd, q)
        p_mj, r_mj = mj_link6(arm, q)
        # Pinocchio places the root body at the origin; the base sits at BASE_POSITION.
        assert np.allclose(pd.oMi[6].translation + tx90l.BASE_POSITION, p_mj, atol=1e-9)
        assert np.allclose(pd.oMi[6].rotation, r_mj, atol=1e-9)


def test_limits_masses_and_servo():
    m = load_model()
    assert np.allclose(m.jnt_range[:6, 0], tx90l.JOINT_LOWER, atol=1e-5)
    assert np.allclose(m.jnt_range[:6, 1], tx90l.JOINT_UPPER, atol=1e-5)
    masses = [m.body_mass[m.body(f"link{i}").id] for i in range(7)]
    assert masses == pytest.approx([20, 10, 10, 5, 5, 1, 0.1])
    assert np.allclose(m.actuator_gainprm[:6, 0], tx90l.KP)
    assert np.allclose(-m.actuator_biasprm[:6, 2], tx90l.KD)
    assert np.allclose(m.actuator_forcerange[:6, 1], tx90l.MAX_TORQUE)
    assert np.allclose(m.dof_damping[:6], tx90l.VISCOUS_FRICTION)
    assert np.allclose(m.dof_frictionloss[:6], tx90l.DRY_FRICTION)


def test_servo_holds_pose_against_gravity():
    m = load_model()
    d = mujoco.MjData(m)
    q = np.array([0.5, -0.6, 1.0, 0.3, 0.4, 0.2])
    d.qpos[:6] = q
    d.ctrl[:6] = q
    d.qpos[6:9] = (0, 1.5, 0.08)  # ball out of the way
    for _ in range(500):
        mujoco.mj_step(m, d)
    # Gravity compensation: only dry friction (<= 5 N m against kp >= 200 N m/rad) may remain.
    assert np.all(np.abs(d.qpos[:6] - q) < tx90l.DRY_FRICTION / tx90l.KP + 1e-4)
