"""Stroke planner: contact pose and velocity, joint limits, clipping, and tracking by PyBullet's motors."""

import numpy as np
import pybullet as pb
import pytest

from pingpong_env.robot.arm import Arm
from pingpong_env.robot.stroke import PaddleCommand, StrokeConfig, plan_stroke

N = np.array([-0.94, 0.0, 0.34]) / np.linalg.norm([-0.94, 0.0, 0.34])


@pytest.fixture(scope="module")
def arm():
    cid = pb.connect(pb.DIRECT)
    pb.setTimeStep(0.001, physicsClientId=cid)
    pb.setGravity(0, 0, -9.81, physicsClientId=cid)
    a = Arm(cid)
    yield a
    pb.disconnect(cid)


def test_plan_meets_contact_pose_and_velocity_within_limits(arm):
    kin = arm.kin
    cmd = PaddleCommand(0.40, np.array([1.6, 0.2, 0.15]), N, 1.5)
    plan = plan_stroke(kin, cmd, 0.0)
    assert not plan.clipped, plan.reasons
    q, qd = plan.at(plan.t_c)
    p, R = kin.fk(q)
    np.testing.assert_allclose(p + 0.023 * R[:, 2], cmd.pos, atol=1e-4)
    v = kin.jacobian(q) @ qd
    np.testing.assert_allclose(v[:3], 1.5 * N, atol=1e-3)  # paddle moves along its normal at the speed
    w = v[3:]
    np.testing.assert_allclose(w - (w @ R[:, 2]) * R[:, 2], 0.0, atol=1e-3)  # face normal does not tilt
    ts = np.linspace(0.0, plan.t_f + 0.05, 600)
    Q, QD = plan.at(ts)
    assert np.all(np.abs(QD) <= kin.vel_limit + 1e-9)
    assert np.all(Q >= kin.lower - 1e-12) and np.all(Q <= kin.upper + 1e-12)
    np.testing.assert_allclose(QD[0], 0.0)  # starts at rest
    np.testing.assert_allclose(QD[-1], 0.0, atol=1e-9)  # ends at rest


def test_too_fast_command_is_clipped_and_reported(arm):
    plan = plan_stroke(arm.kin, PaddleCommand(0.40, np.array([1.6, 0.0, 0.15]), N, 40.0), 0.0)
    assert "speed" in plan.reasons and plan.speed < 40.0
    _, QD = plan.at(np.linspace(0, plan.t_f, 400))
    assert np.all(np.abs(QD) <= arm.kin.vel_limit + 1e-9)


def test_unreachable_and_too_soon_commands_are_reported(arm):
    far = plan_stroke(arm.kin, PaddleCommand(0.5, np.array([1.6, 2.5, 0.15]), N, 1.0), 0.0)
    assert "ik" in far.reasons
    soon = plan_stroke(arm.kin, PaddleCommand(0.01, np.array([1.6, 0.0, 0.15]), N, 1.0), 0.0)
    assert "time" in soon.reasons and soon.t_c >= 0.1


def test_without_stretch_a_late_swing_is_none_and_every_other_plan_the_same(arm):
    """stretch=False (the re-planner's refusal of late plans) skips only the stretch: None exactly where the
    default planner reports 'late', the same plan elsewhere."""
    kin, rng = arm.kin, np.random.default_rng(4)
    late = 0
    for _ in range(40):
        cmd = PaddleCommand(
            rng.uniform(0.05, 0.5),
            np.array([1.6, rng.uniform(-0.8, 0.8), rng.uniform(-0.1, 0.5)]),
            N,
            rng.uniform(0.0, 8.0),
        )
        full, quick = plan_stroke(kin, cmd, 0.0), plan_stroke(kin, cmd, 0.0, stretch=False)
        if "late" in full.reasons:
            late += 1
            assert quick is None
        else:
            assert quick is not None and quick.reasons == full.reasons and quick.t_c == full.t_c
            np.testing.assert_array_equal(quick.qd_c, full.qd_c)
    assert 0 < late < 40


def _tracking_error(arm, plan, t: float) -> float:
    """The arm reset onto the plan at time t [s] and driven along it by PyBullet's motors at 1 kHz to 30 ms past
    contact: the largest distance [m] of the paddle from the plan's in the last 50 ms before contact and after."""
    arm.reset(*plan.at(t))
    worst = 0.0
    while t < plan.t_c + 0.03 - 1e-9:
        arm.command(*plan.at(t + 0.001))
        arm.p.stepSimulation()
        t += 0.001
        if t > plan.t_c - 0.05 - 1e-9:
            worst = max(worst, float(np.linalg.norm(arm.paddle_state()[0] - arm.kin.fk(plan.at(t)[0])[0])))
    return worst


def test_motors_track_the_plan_at_1khz(arm):
    kin = arm.kin
    plan = plan_stroke(kin, PaddleCommand(0.35, np.array([1.6, -0.3, 0.25]), N, 3.0), 0.0)
    assert _tracking_error(arm, plan, plan.t_c - 0.05) < 0.005  # paddle within 5 mm of the plan around contact
    _, _, tau = arm.joint_state()
    assert np.all(np.abs(tau) <= kin.effort + 1e-6)


def test_peak_acceleration_is_the_reference_velocitys_slope():
    """StrokePlan.peak_accel against central differences of the reference velocity (plan.at), for a swing from
    rest and one re-planned from a moving arm."""
    from pingpong_env.robot.arm import Kinematics

    kin = Kinematics()
    first = plan_stroke(kin, PaddleCommand(0.4, np.array([1.6, -0.3, 0.25]), N, 2.5), 0.0)
    t = 0.2
    q, qd, qdd = first.state(t)
    again = plan_stroke(
        kin,
        PaddleCommand(0.4, np.array([1.6, -0.25, 0.3]), N, 2.0),
        t,
        q,
        None,
        qd_start=qd,
        qdd_start=qdd,
        min_time=0.04,
        q_seed=first.q_c,
    )
    for plan in (first, again):
        h = 1e-5
        ts = np.concatenate(
            [np.linspace(plan.t0 + 2 * h, plan.t_c - h, 2001), np.linspace(plan.t_c + 2 * h, plan.t_f - 2 * h, 2001)]
        )
        acc = (plan.at(ts + h)[1] - plan.at(ts - h)[1]) / (2 * h)
        np.testing.assert_allclose(plan.peak_accel(), np.abs(acc).max(axis=0), rtol=0.01, atol=1e-3)


def test_speed_clip_keeps_the_largest_feasible_contact_speed(arm):
    """A command faster than the joints allow is cut to the largest fraction of its speed that respects the
    velocity limits: the executed plan stays within them, and asking 1 % more than the plan's speed (same pose
    and time) is infeasible (the reference is the stroke's own limit check)."""
    kin = arm.kin
    rng = np.random.default_rng(5)
    vmax = kin.vel_limit * StrokeConfig().limit_margin
    n_cut = 0
    for _ in range(25):
        pos = np.array([1.5, rng.uniform(-0.6, 0.6), rng.uniform(0.0, 0.35)])
        tilt = rng.uniform(-0.6, 0.6, 2)
        n = np.array([-np.cos(tilt[0]) * np.cos(tilt[1]), np.sin(tilt[1]) * np.cos(tilt[0]), np.sin(tilt[0])])
        plan = plan_stroke(kin, PaddleCommand(0.35, pos, n, 4.0), 0.0)
        if "speed" not in plan.reasons or "late" in plan.reasons or "ik" in plan.reasons:
            continue
        n_cut += 1
        _, QD = plan.at(np.linspace(0.0, plan.t_f, 400))
        assert np.all(np.abs(QD) <= vmax * (1 + 1e-6))
        more = plan_stroke(kin, PaddleCommand(0.35, pos, n, 1.01 * plan.speed), 0.0)
        assert "speed" in more.reasons and more.speed < 1.01 * plan.speed
    assert n_cut >= 5


# a fast topspin ball met high at the side (an oracle topspin episode's command): the inverse kinematics' posture
# is too far from the ready pose for the swing's 0.407 s, the fastest posture is not
FAR = PaddleCommand(0.407, np.array([1.5, -0.56, 0.565]), np.array([-0.964, 0.253, -0.079]), 0.54)


def test_fastest_pose_meets_the_constraints_and_is_a_local_minimum_of_the_swing_time(arm):
    """Kinematics.fastest_pose: the same paddle point and normal as the IK (checked by forward kinematics), a
    lower max_i |dq_i| / qd_max_i from the ready pose, and no better pose among random nearby ones put back on
    the constraints by the IK (an independent random search)."""
    kin = arm.kin
    n = FAR.normal
    target = FAR.pos - 0.023 * n
    ik = kin.ik(target, n)
    assert ik.ok
    fast = kin.fastest_pose(target, n, ik.q, kin.home)
    assert fast.ok and fast.iterations > 0
    p, R = kin.fk(fast.q)
    np.testing.assert_allclose(p, target, atol=2e-3)
    assert R[:, 2] @ n > np.cos(0.02)
    assert np.all(fast.q >= kin.lower - 1e-12) and np.all(fast.q <= kin.upper + 1e-12)
    c_ik, c_fast = kin.swing_cost(ik.q, kin.home), kin.swing_cost(fast.q, kin.home)
    assert c_fast < 0.85 * c_ik, (c_ik, c_fast)
    rng = np.random.default_rng(0)
    for _ in range(60):
        trial = kin.ik(target, n, q_seed=fast.q + rng.normal(0.0, 0.05, fast.q.size))
        if trial.ok:
            assert kin.swing_cost(trial.q, kin.home) > c_fast - 2e-3


def test_the_planner_takes_the_fastest_posture_when_the_swing_would_be_late(arm):
    """With StrokeConfig.fastest_posture (default) the command above is met on time at the asked speed, with the
    contact point, the paddle's velocity along the normal and the joint limits as for any plan; without it the
    paddle arrives late and slowed. A command the IK posture meets on time gets the same plan either way."""
    kin = arm.kin
    old = plan_stroke(kin, FAR, 0.0, config=StrokeConfig(fastest_posture=False, flat_top=False))
    new = plan_stroke(kin, FAR, 0.0)
    assert "late" in old.reasons and old.t_c > FAR.t
    assert new.reasons == [] and new.t_c == FAR.t and new.speed == FAR.speed
    q, qd = new.at(new.t_c)
    p, R = kin.fk(q)
    np.testing.assert_allclose(p + 0.023 * R[:, 2], FAR.pos, atol=2e-3)
    np.testing.assert_allclose((kin.jacobian(q) @ qd)[:3], FAR.speed * FAR.normal, atol=1e-3)
    _, QD = new.at(np.linspace(0.0, new.t_f, 600))
    assert np.all(np.abs(QD) <= kin.vel_limit + 1e-9)
    easy = PaddleCommand(0.40, np.array([1.6, 0.2, 0.15]), N, 1.5)
    a, b = plan_stroke(kin, easy, 0.0), plan_stroke(kin, easy, 0.0, config=StrokeConfig(fastest_posture=False))
    np.testing.assert_array_equal(a.q_c, b.q_c)
    with pytest.raises(ValueError, match="fastest_posture"):
        StrokeConfig(fastest_posture=1)


def test_flat_top_swing_meets_the_boundary_values_and_peaks_lower():
    """quintic_coeffs(..., flat=FLAT_TOP): the same start and end position, velocity and acceleration as the
    quintic (random boundary values); its velocity integrates (trapezoid rule) to its position and its
    acceleration is the velocity's slope (central differences); rest to rest, its velocity peaks at 1.432 of its
    mean (the quintic's at 15/8), its acceleration at 6.64 times the move over the duration squared (5.77)."""
    from pingpong_env.robot.stroke import (
        FLAT_TOP,
        FLAT_TOP_PEAK,
        QUINTIC_PEAK,
        quintic_accel,
        quintic_coeffs,
        quintic_eval,
    )

    rng = np.random.default_rng(11)
    for _ in range(5):
        p0, v0, a0, p1, v1, a1 = rng.normal(size=(6, 7))
        T = rng.uniform(0.05, 0.6)
        c = quintic_coeffs(p0, v0, a0, p1, v1, a1, T, FLAT_TOP)
        P, V = quintic_eval(c, [0.0, T])
        A = quintic_accel(c, [0.0, T])
        for got, want in ((P, (p0, p1)), (V, (v0, v1)), (A, (a0, a1))):
            np.testing.assert_allclose(got, np.array(want), atol=1e-8 * max(1.0, 1.0 / T**2))
        s = np.linspace(0.0, T, 20001)
        P, V = quintic_eval(c, s)
        steps = np.cumsum(0.5 * (V[1:] + V[:-1]) * np.diff(s)[:, None], axis=0)
        np.testing.assert_allclose(P[1:] - P[0], steps, atol=1e-6 * np.abs(P).max())
        h = 1e-6
        mid = s[100:-100:500]
        acc = (quintic_eval(c, mid + h)[1] - quintic_eval(c, mid - h)[1]) / (2 * h)
        np.testing.assert_allclose(quintic_accel(c, mid), acc, rtol=1e-5, atol=1e-4 * np.abs(acc).max())
    s = np.linspace(0.0, 1.0, 100001)
    for flat, peak, accel in ((FLAT_TOP, FLAT_TOP_PEAK, 6.64), (0.0, QUINTIC_PEAK, 5.77)):
        c = quintic_coeffs(0.0, 0.0, 0.0, np.ones(1), 0.0, 0.0, 1.0, flat)
        assert quintic_eval(c, s)[1].max() == pytest.approx(peak, abs=1e-3)
        assert np.abs(quintic_accel(c, s)).max() == pytest.approx(accel, abs=0.01)


def test_a_swing_the_quintic_makes_late_is_met_on_time_with_the_flat_top(arm):
    """The far command above without the fastest posture: the quintic's swing is late; with
    StrokeConfig.flat_top (default) it is on time at the asked speed, within the joint velocity limits (densely
    sampled, to the planner's 0.1 % between samples) and the motors' accelerations (ACCEL_LIMIT), at the asked
    contact point and velocity, and PyBullet's motors track it to 5 mm around contact; with accelerations it may
    not ask, late again."""
    from pingpong_env.robot.stroke import ACCEL_LIMIT, FLAT_TOP

    kin = arm.kin
    quintic = plan_stroke(kin, FAR, 0.0, config=StrokeConfig(fastest_posture=False, flat_top=False))
    flat = plan_stroke(kin, FAR, 0.0, config=StrokeConfig(fastest_posture=False))
    assert "late" in quintic.reasons and quintic.flat == 0.0
    assert flat.reasons == [] and flat.flat == FLAT_TOP and flat.t_c == FAR.t and flat.speed == FAR.speed
    np.testing.assert_array_equal(flat.q_c, quintic.q_c)  # the same posture, a faster time law
    q, qd = flat.at(flat.t_c)
    p, R = kin.fk(q)
    np.testing.assert_allclose(p + 0.023 * R[:, 2], FAR.pos, atol=2e-3)
    np.testing.assert_allclose((kin.jacobian(q) @ qd)[:3], FAR.speed * FAR.normal, atol=1e-3)
    _, QD = flat.at(np.linspace(0.0, flat.t_f, 4001))
    assert np.all(np.abs(QD) <= kin.vel_limit * StrokeConfig().limit_margin)
    assert np.all(flat.peak_accel() <= np.array(ACCEL_LIMIT))
    assert _tracking_error(arm, flat, 0.0) < 0.005  # the whole swing from rest driven
    weak = plan_stroke(kin, FAR, 0.0, config=StrokeConfig(fastest_posture=False, accel_limit=(1.0,) * 7))
    assert "late" in weak.reasons and weak.flat == 0.0


def test_stroke_config_rejects_bad_acceleration_limits(arm):
    for bad in ((45.0, -1.0), (), (float("nan"),) * 7, "fast", (True,) * 7):
        with pytest.raises(ValueError, match=r"StrokeConfig\.accel_limit must be a sequence of finite numbers > 0"):
            StrokeConfig(accel_limit=bad)
    with pytest.raises(ValueError, match=r"StrokeConfig.flat_top"):
        StrokeConfig(flat_top="yes")
    with pytest.raises(ValueError, match=r"accel_limit needs one limit per joint of the arm \(7"):
        plan_stroke(arm.kin, FAR, 0.0, config=StrokeConfig(fastest_posture=False, accel_limit=(45.0, 65.0)))
