"""Ball-paddle contact: restitution at rest, speed transfer, reflection geometry, no tunnelling."""

import numpy as np
import pybullet as pb
import pytest

from pingpong_env.robot.arm import Arm
from pingpong_env.robot.paddle import PaddleConfig, apply_contact, swept_contact
from pingpong_env.robot.stroke import PaddleCommand, plan_stroke

R_BALL = 0.02
CFG = PaddleConfig()
H = R_BALL + CFG.half_thickness
EYE = np.eye(3)


def _hit(v_ball, paddle_vel=np.zeros(3), R=EYE, cfg=CFG, spin=np.zeros(3)):
    """Ball arriving at a paddle (centre at the origin, rotation R) along -normal; one 1 ms step."""
    dt = 1e-3
    n = R[:, 2]
    p0 = n * (H + 1e-4) - v_ball * 0.0  # just outside the front face
    p1 = p0 + v_ball * dt
    c1 = paddle_vel * dt
    res = swept_contact(p0, p1, np.zeros(3), R, c1, R, H, cfg.radius)
    assert res is not None
    s, face = res
    contact, *_ = apply_contact(
        s, face, 0.0, dt, p0, v_ball, p1, v_ball, spin, s * c1, R, paddle_vel, np.zeros(3), cfg, R_BALL, gravity=0.0
    )
    return contact


def test_paddle_at_rest_returns_ball_with_rubber_restitution():
    for speed in (1.0, 5.0, 12.0, 25.0):
        c = _hit(np.array([0.0, 0.0, -speed]))
        e = CFG.restitution(speed)
        assert 0.7 <= e <= 0.9
        np.testing.assert_allclose(c.vel_out, [0.0, 0.0, e * speed], rtol=1e-9, atol=1e-12)


def test_faster_paddle_sends_ball_faster_as_closed_form():
    v = np.array([0.0, 0.0, -4.0])
    outs = []
    for u in (0.0, 1.0, 2.0, 3.0):
        c = _hit(v, paddle_vel=np.array([0.0, 0.0, u]))
        e = CFG.restitution(4.0 + u)
        # relative normal speed reverses with restitution e: v' = u + e (u - v)
        assert c.vel_out[2] == pytest.approx(u + e * (u + 4.0), rel=1e-9)
        outs.append(c.vel_out[2])
    assert np.all(np.diff(outs) > 0)


def test_angled_frictionless_paddle_reflects_by_geometry():
    cfg = PaddleConfig(friction=0.0)
    tilt = np.radians(30.0)
    R = np.array([[1, 0, 0], [0, np.cos(tilt), -np.sin(tilt)], [0, np.sin(tilt), np.cos(tilt)]])
    n = R[:, 2]
    v = np.array([0.0, 0.0, -5.0])
    c = _hit(v, R=R, cfg=cfg)
    vn = v @ n
    e = cfg.restitution(abs(vn))
    expected = v - (1 + e) * vn * n  # tangential kept, normal reversed and scaled
    np.testing.assert_allclose(c.vel_out, expected, atol=1e-12)
    # reflection law with restitution: tan(out angle) = tan(in angle) / e, in the plane of incidence
    out_angle = np.arctan2(np.linalg.norm(np.cross(c.vel_out, n)), c.vel_out @ n)
    assert np.tan(out_angle) == pytest.approx(np.tan(tilt) / e, rel=1e-9)
    assert abs(np.cross(v, n) @ c.vel_out) < 1e-12


def test_friction_gives_spin_and_slows_tangential_speed():
    tilt = np.radians(30.0)
    R = np.array([[1, 0, 0], [0, np.cos(tilt), -np.sin(tilt)], [0, np.sin(tilt), np.cos(tilt)]])
    c_f = _hit(np.array([0.0, 0.0, -5.0]), R=R)
    c_0 = _hit(np.array([0.0, 0.0, -5.0]), R=R, cfg=PaddleConfig(friction=0.0))
    n = R[:, 2]
    t_f = np.linalg.norm(c_f.vel_out - (c_f.vel_out @ n) * n)
    t_0 = np.linalg.norm(c_0.vel_out - (c_0.vel_out @ n) * n)
    assert t_f < t_0 and np.linalg.norm(c_f.spin_out) > 10.0


@pytest.mark.parametrize("closing", [5.0, 20.0, 60.0, 200.0])
def test_swept_contact_never_tunnels(closing):
    """Ball and paddle close at up to 200 m/s (far above the arm's ~4 m/s): the crossing is always found."""
    rng = np.random.default_rng(int(closing))
    dt = 1e-3
    for _ in range(200):
        R = np.linalg.qr(rng.normal(size=(3, 3)))[0]
        if np.linalg.det(R) < 0:
            R[:, 0] *= -1
        n = R[:, 2]
        u = rng.uniform(0.0, 4.0)  # paddle speed along its normal
        lateral = rng.normal(0, 0.5, 3)
        vb = -(closing - u) * n + lateral - (lateral @ n) * n
        off = R[:, 0] * rng.uniform(-0.05, 0.05)
        start = off + n * (H + rng.uniform(0.0, 0.99) * closing * dt)  # the face is reached within this step
        p1 = start + vb * dt
        c1 = u * n * dt
        assert swept_contact(start, p1, np.zeros(3), R, c1, R, H, CFG.radius) is not None


def test_arm_swing_at_top_speed_hits_ball_in_pybullet():
    """A full-speed swing by the motors against a ball placed on the paddle's path: contact is detected."""
    cid = pb.connect(pb.DIRECT)
    try:
        pb.setTimeStep(0.001, physicsClientId=cid)
        pb.setGravity(0, 0, -9.81, physicsClientId=cid)
        arm = Arm(cid)
        n = np.array([-1.0, 0.0, 0.2]) / np.linalg.norm([-1.0, 0.0, 0.2])
        target = np.array([1.6, 0.0, 0.15])
        plan = plan_stroke(arm.kin, PaddleCommand(0.4, target, n, 10.0), 0.0)  # clipped to the top speed
        assert "speed" in plan.reasons and plan.speed > 2.0
        t = plan.t_c - 0.02
        arm.reset(*plan.at(t))
        ball = plan.contact_pos + 0.0  # resting ball where the paddle will meet it
        prev = arm.paddle_state()
        hit = None
        while t < plan.t_c + 0.02:
            arm.command(*plan.at(t + 1e-3))
            arm.p.stepSimulation()
            t += 1e-3
            cur = arm.paddle_state()
            res = swept_contact(ball, ball, prev[0], prev[1], cur[0], cur[1], H, CFG.radius)
            prev = cur
            if res is not None:
                hit = t
                break
        assert hit is not None and abs(hit - plan.t_c) < 0.003
    finally:
        pb.disconnect(cid)
