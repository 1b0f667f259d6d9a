"""Net and floor contacts, contact events, trajectory interpolation, the lock-step on_step protocol."""

import math

import numpy as np
import pytest

from pingpong_env.world.bounce import NET_REBOUND
from pingpong_env.world.flight import BallState, BallWorld, ContactEvent
from pingpong_env.world.scene import FLOOR_Z, NET_HEIGHT, NET_THICKNESS

R = 0.02


@pytest.fixture(scope="module")
def world():
    with BallWorld() as w:
        yield w


def test_net_contact_event(world):
    traj, _ = world.fly(BallState([-0.5, 0.0, 0.08], [5.0, 0.0, 0.0], [0, 0, 0]), 0.0, 0.5, stop_on=("net",))
    ev = traj.events[-1]
    assert ev.kind == "net" and traj.stop_reason == "net"
    assert ev.pos[0] == pytest.approx(-NET_THICKNESS / 2 - R, abs=1e-9)
    assert np.allclose(ev.normal, [-1, 0, 0])
    assert ev.vel_out[0] == pytest.approx(-NET_REBOUND.restitution * ev.vel_in[0], rel=1e-9)
    d = ev.to_dict()
    assert set(d) >= {"kind", "t", "pos", "vel_in", "vel_out", "spin_in", "spin_out"}


def test_net_top_edge_normal_is_oblique(world):
    traj, _ = world.fly(
        BallState([-0.1, 0.0, NET_HEIGHT + 0.012], [5.0, 0.0, 0.0], [0, 0, 0]), 0.0, 0.2, stop_on=("net",)
    )
    ev = traj.events[0]
    assert ev.kind == "net" and -0.99 < ev.normal[0] < -0.1 and ev.normal[2] > 0.1
    assert np.linalg.norm(ev.pos - np.array([-NET_THICKNESS / 2, 0.0, NET_HEIGHT])) == pytest.approx(R, abs=1e-9)


def test_floor_contact_and_time_against_closed_form():
    from pingpong_env.world.aero import AeroParams
    from pingpong_env.world.flight import WorldConfig

    with BallWorld(WorldConfig(aero=AeroParams(drag=False, magnus=False, buoyancy=False))) as w:
        traj, final = w.fly(BallState([2.0, 0.0, 0.5], [1.0, 0.0, 0.0], [0, 0, 0]), 0.0, 2.0)
    ev = traj.events[0]
    t_hit = math.sqrt(2 * (0.5 - FLOOR_Z - R) / 9.81)
    assert ev.kind == "floor" and traj.stop_reason == "floor"
    assert ev.t == pytest.approx(t_hit, abs=1e-9)
    assert ev.pos[2] == pytest.approx(FLOOR_Z + R, abs=1e-9)
    assert traj.t[-1] == pytest.approx(ev.t) and np.allclose(final.vel, ev.vel_out)


def test_table_side_reported(world):
    traj, _ = world.fly(BallState([-1.0, 0.0, 0.3], [1.0, 0.0, 0.0], [0, 0, 0]), 0.0, 1.0, stop_on=("table",))
    assert traj.events[0].side == "opponent"
    assert np.allclose(traj.events[0].point, traj.events[0].pos - [0, 0, R])


def test_interpolation_across_a_bounce(world):
    traj, _ = world.fly(BallState([0.0, 0.0, 0.3], [3.0, 0.0, 0.0], [0, 0, 0]), 0.0, 0.5, stop_on=())
    ev = traj.events[0]
    pos, vel, _ = traj.at([ev.t - 1e-9, ev.t + 1e-9])
    assert np.allclose(pos[0], ev.pos, atol=1e-7) and np.allclose(pos[1], ev.pos, atol=1e-7)
    assert np.allclose(vel[0], ev.vel_in, atol=1e-4) and np.allclose(vel[1], ev.vel_out, atol=1e-4)
    # resampled at 120 Hz equals the 1 kHz samples at shared instants (0, 25 ms, 50 ms, ...)
    rs = traj.resample(40.0)
    i = np.round(rs.t / 0.001).astype(int)
    assert np.allclose(rs.pos[:-1], traj.pos[i[:-1]], atol=1e-12)
    with pytest.raises(ValueError, match="within"):
        traj.at([2.0])


def test_on_step_replaces_state_and_records_paddle_event(world):
    """A paddle stand-in: at t >= 0.1 s the callback reverses vx and reports a 'paddle' contact."""
    calls = []

    def on_step(t, before, after, dt):
        calls.append((t, dt))
        if t >= 0.1 - 1e-12 and not any(c[0] == "hit" for c in calls):
            calls.append(("hit", t))
            new = BallState(after.pos, after.vel * [-1, 1, 1], after.spin)
            ev = ContactEvent("paddle", t, after.pos, after.vel, new.vel, after.spin, new.spin)
            return new, ev
        return None

    traj, final = world.fly(
        BallState([0.5, 0.0, 0.4], [2.0, 0.0, 0.0], [0, 0, 0]), 0.0, 1.0, stop_on=("floor", "paddle"), on_step=on_step
    )
    assert traj.stop_reason == "paddle" and traj.events[-1].kind == "paddle"
    assert calls[0] == (pytest.approx(0.001), pytest.approx(0.001))
    assert final.vel[0] < 0
    ball = world.get_ball()
    assert np.allclose(ball.pos, final.pos) and np.allclose(ball.vel, final.vel)


def test_bad_input_errors(world):
    with pytest.raises(ValueError, match="stop"):
        world.simulate(BallState([-1.5, 0, 0.3], [5, 0, 1]), stop="forever")
    with pytest.raises(ValueError, match="duration"):
        world.simulate(BallState([-1.5, 0, 0.3], [5, 0, 1]), duration=-1.0)
    with pytest.raises(ValueError, match="finite"):
        world.simulate(BallState([-1.5, 0, 0.3], [np.nan, 0, 1]))
    with pytest.raises(ValueError, match="t_end"):
        world.fly(BallState([-1.5, 0, 0.3], [5, 0, 1]), 1.0, 0.5)
    with pytest.raises(ValueError, match="stop_on"):
        world.fly(BallState([-1.5, 0, 0.3], [5, 0, 1]), stop_on=("wall",))
    with pytest.raises(ValueError, match="dt"):
        from pingpong_env.world.flight import WorldConfig

        WorldConfig(dt=0.004)


def test_repeated_bounces_conserve_energy_in_vacuum_and_come_to_rest():
    """Without air, the ball arrives at each bounce as fast as it left the last one (energy conservation) and
    each bounce keeps the fraction e of the normal speed; the Zeno sequence ends with stop_reason 'rest'."""
    from pingpong_env.world.aero import AeroParams
    from pingpong_env.world.flight import WorldConfig

    cfg = WorldConfig(aero=AeroParams(drag=False, magnus=False, buoyancy=False))
    with BallWorld(cfg) as w:
        traj, final = w.fly(BallState([0.5, 0.0, 0.3], [0, 0, 0], [0, 0, 0]), 0.0, 15.0, stop_on=())  # e 0.946: ~9 s
    assert traj.stop_reason == "rest" and final.vel[2] == 0.0 and final.pos[2] == pytest.approx(R)
    ev = traj.events
    assert len(ev) > 20
    for a, b in zip(ev[:-1], ev[1:]):
        assert b.vel_in[2] == pytest.approx(-a.vel_out[2], rel=1e-6)
        assert a.vel_out[2] == pytest.approx(-cfg.table_rebound.restitution * a.vel_in[2], rel=1e-12)


def test_state_overlapping_the_table_is_resolved():
    with BallWorld() as w:
        traj, _ = w.fly(BallState([0.5, 0.0, 0.015], [1.0, 0.0, -2.0], [0, 0, 0]), 0.0, 0.1, stop_on=("table",))
    ev = traj.events[0]
    assert ev.t == 0.0 and ev.vel_out[2] > 0


def test_lockstep_advances_other_pybullet_bodies_fast_path_does_not():
    """on_step mode steps PyBullet once per physics step (the arm's motors advance in lock-step)."""
    with BallWorld() as w:
        c = w.client
        box = c.createMultiBody(1.0, c.createCollisionShape(c.GEOM_BOX, halfExtents=[0.05] * 3), -1, [3.0, 3.0, 1.0])
        s0 = BallState([-1.5, 0.0, 0.3], [5.0, 0.0, 1.0], [0, 0, 0])
        w.fly(s0, 0.0, 0.2, stop_on=())
        assert c.getBasePositionAndOrientation(box)[0][2] == pytest.approx(1.0)
        traj, _ = w.fly(s0, 0.0, 0.2, stop_on=(), on_step=lambda *a: None)
        z = c.getBasePositionAndOrientation(box)[0][2]
        n = len(traj) - 1
        # free fall for n steps of 1 ms (PyBullet's integrator: within 1 mm of 1/2 g t^2)
        assert n == 200 and z == pytest.approx(1.0 - 0.5 * 9.81 * (n * 0.001) ** 2, abs=1e-3)
