"""Arm model: URDF limits, numpy kinematics against PyBullet, Jacobian against finite differences, IK."""

import numpy as np
import pybullet as pb
import pytest

from pingpong_env.robot.arm import Arm, ArmConfig, Kinematics


@pytest.fixture(scope="module")
def arm():
    cid = pb.connect(pb.DIRECT)
    a = Arm(cid)
    yield a
    pb.disconnect(cid)


def test_urdf_has_six_revolute_joints_rail_and_datasheet_limits(arm):
    kin = arm.kin
    assert kin.names == ["rail", "A1", "A2", "A3", "A4", "A5", "A6"]
    assert int((~kin.prismatic).sum()) == 6
    # KR 6 R900 sixx datasheet: A1 +-170 deg, 360 deg/s; A6 615 deg/s
    assert np.degrees(kin.upper[1]) == pytest.approx(170.0, abs=0.01)
    assert np.degrees(kin.vel_limit[1]) == pytest.approx(360.0, abs=0.01)
    assert np.degrees(kin.vel_limit[6]) == pytest.approx(615.0, abs=0.01)
    assert np.all(kin.effort > 0)
    assert kin.base_pos[0] > 1.37  # behind the robot's end line


def test_numpy_fk_matches_pybullet(arm):
    rng = np.random.default_rng(1)
    for _ in range(10):
        q = rng.uniform(arm.kin.lower, arm.kin.upper)
        arm.reset(q)
        p_pb, R_pb, _, _ = arm.paddle_state()
        p, R = arm.kin.fk(q)
        np.testing.assert_allclose(p, p_pb, atol=1e-6)
        np.testing.assert_allclose(R, R_pb, atol=1e-6)


def test_jacobian_matches_finite_differences_and_pybullet_velocity(arm):
    kin = arm.kin
    rng = np.random.default_rng(2)
    q = kin.home + rng.normal(0, 0.2, kin.n)
    J = kin.jacobian(q)
    eps = 1e-6
    for k in range(kin.n):
        dq = np.zeros(kin.n)
        dq[k] = eps
        p1, _ = kin.fk(q + dq)
        p0, _ = kin.fk(q - dq)
        np.testing.assert_allclose(J[:3, k], (p1 - p0) / (2 * eps), atol=1e-6)
    qd = rng.normal(0, 1, kin.n)
    arm.reset(q, qd)
    _, _, v, w = arm.paddle_state()
    np.testing.assert_allclose(J @ qd, np.concatenate([v, w]), atol=1e-6)


def test_ik_reaches_hitting_band_with_normal():
    kin = Kinematics(ArmConfig())
    for y in (-0.75, -0.3, 0.0, 0.4, 0.75):
        for z in (-0.15, 0.1, 0.35):
            n = np.array([-0.94, 0.1 * np.sign(y), 0.33])
            n /= np.linalg.norm(n)
            target = np.array([1.6, y, z]) - 0.023 * n
            r = kin.ik(target, n)
            assert r.ok, (y, z, r)
            p, R = kin.fk(r.q)
            assert np.linalg.norm(p - target) < 1e-4
            assert R[:, 2] @ n > np.cos(1e-3)
            assert np.all(r.q >= kin.lower) and np.all(r.q <= kin.upper)


def test_ik_reports_unreachable_target():
    kin = Kinematics(ArmConfig())
    r = kin.ik(np.array([0.5, 0.0, 0.2]), np.array([-1.0, 0.0, 0.0]))  # 2 m in front of the base
    assert not r.ok and r.pos_error > 0.5
    # the descent stalls there: it stops early, and 40 more iterations would not have come nearer
    assert r.iterations < 40
    more = kin.ik(np.array([0.5, 0.0, 0.2]), np.array([-1.0, 0.0, 0.0]), q_seed=r.q)
    assert more.pos_error > r.pos_error - 0.01


def test_config_rejects_base_in_front_of_end_line():
    with pytest.raises(ValueError, match="behind the robot's end line"):
        ArmConfig(base_pos=(1.0, 0.0, -0.3))


def test_a_wider_rail_reaches_balls_far_to_the_side_and_pybullet_holds_its_limit():
    """``ArmConfig.rail_limit``: the numpy limits, the PyBullet joint limit and the rail body follow it; a paddle
    pose 1.3 m to the side at the hit plane is out of the packaged rail's reach (+-0.80 m) and inside +-1.2 m."""
    default, wide = Kinematics(ArmConfig()), Kinematics(ArmConfig(rail_limit=1.2))
    assert (default.lower[0], default.upper[0]) == (-0.8, 0.8)  # the URDF's own
    assert (wide.lower[0], wide.upper[0]) == (-1.2, 1.2)
    np.testing.assert_array_equal(wide.lower[1:], default.lower[1:])
    np.testing.assert_array_equal(wide.home, default.home)  # the ready pose is the same posture
    n = np.array([-0.94, 0.1, 0.33])
    n /= np.linalg.norm(n)
    target = np.array([1.5, 1.3, 0.2]) - 0.023 * n
    assert not default.ik(target, n).ok
    r = wide.ik(target, n)
    assert r.ok and abs(r.q[0]) > 0.8  # beyond the packaged travel (the base is turned: the rail runs along -y)
    cid = pb.connect(pb.DIRECT)
    try:
        arm = Arm(cid, ArmConfig(rail_limit=1.2))
        rail = arm.joint_ids[0]
        assert pb.getJointInfo(arm.body, rail, physicsClientId=cid)[8:10] == (-1.2, 1.2)
        box = pb.getVisualShapeData(arm.body, physicsClientId=cid)[0]  # the rail link (the base)
        assert box[1] == -1 and box[3][1] == pytest.approx(2 * 1.2 + 0.30)
        for target_y, expected in ((1.0, 1.0), (1.5, 1.2)):  # the motor drives it there; the joint limit stops it
            arm.reset(arm.kin.home)
            for _ in range(3000):
                pb.setJointMotorControl2(
                    arm.body, rail, pb.POSITION_CONTROL, targetPosition=target_y, force=2000, physicsClientId=cid
                )
                pb.stepSimulation(physicsClientId=cid)
            assert pb.getJointState(arm.body, rail, physicsClientId=cid)[0] == pytest.approx(expected, abs=2e-3)
    finally:
        pb.disconnect(cid)


@pytest.mark.parametrize("bad", [0.0, -0.5, 3.5, float("nan"), "1.2", True])
def test_config_rejects_a_bad_rail_limit(bad):
    with pytest.raises(ValueError, match=r"ArmConfig.rail_limit must be in \(0, 3\] m"):
        ArmConfig(rail_limit=bad)
