"""Table bounce: the world's rebound against the closed form of the spin-aware model, computed here."""

import math

import numpy as np
import pytest

from pingpong_env.world.bounce import LEGACY_TABLE_REBOUND, TABLE_REBOUND, ReboundParams, rebound
from pingpong_env.world.flight import BallState, BallWorld, WorldConfig

R = 0.02


def closed_form_table(v, w, e, mu, alpha=2 / 3, r=R, et=0.0):
    """Horizontal table (normal +z), written from impulse/angular-momentum balance about the contact point.
    et: tangential restitution (a gripping ball leaves with its contact-point slip reversed, scaled by et)."""
    vx, vy, vz = v
    wx, wy, wz = w
    vz_out = -e * vz
    jn = (1 + e) * abs(vz)
    # contact-point slip: v + w x (-r z)
    sx, sy = vx - r * wy, vy + r * wx
    s = math.hypot(sx, sy)
    grip = s == 0 or mu * jn >= (1 + et) * alpha / (1 + alpha) * s
    if grip and et == 0.0:  # rolling: angular momentum about the contact conserved
        vx_o = (vx + alpha * r * wy) / (1 + alpha)
        vy_o = (vy - alpha * r * wx) / (1 + alpha)
        wy_o = vx_o / r
        wx_o = -vy_o / r
        return np.array([vx_o, vy_o, vz_out]), np.array([wx_o, wy_o, wz])
    if grip:  # the slip leaves reversed: s' = -et s; an impulse p changes the slip by p (1 + 1/alpha)
        px, py = -(1 + et) * alpha / (1 + alpha) * sx, -(1 + et) * alpha / (1 + alpha) * sy
    else:  # sliding: friction mu * J_n against the slip
        px, py = -mu * jn * sx / s, -mu * jn * sy / s
    vx_o, vy_o = vx + px, vy + py
    # torque of the tangential impulse at -r z: (-r z) x p = r (p_y, -p_x, 0)... per unit I = alpha m r^2
    wx_o = wx + py / (alpha * r)
    wy_o = wy - px / (alpha * r)
    return np.array([vx_o, vy_o, vz_out]), np.array([wx_o, wy_o, wz])


def drop(world, v_in, w_in, x=0.6, y=0.1):
    """Fly a ball into the table so that it arrives with about v_in, w_in; return the table event."""
    traj, _ = world.fly(BallState([x, y, 0.0205], v_in, w_in), 0.0, 0.2, stop_on=("table",))
    return traj.events[0]


GRID = [
    (s, ang, spin)
    for s in (1.0, 4.0, 8.0, 15.0)
    for ang in (15.0, 45.0, 80.0)
    for spin in (-600.0, -150.0, 0.0, 150.0, 600.0)
]


@pytest.mark.parametrize("table", [TABLE_REBOUND, LEGACY_TABLE_REBOUND], ids=["calibrated", "legacy"])
@pytest.mark.parametrize("speed,angle,spin", GRID)
def test_world_bounce_matches_closed_form(speed, angle, spin, table):
    a = math.radians(angle)
    v = np.array([speed * math.cos(a), 0.3 * speed * math.cos(a) * 0.1, -speed * math.sin(a)])
    w = np.array([0.1 * spin, spin, 0.05 * spin])
    with BallWorld(WorldConfig(table_rebound=table)) as world:
        ev = drop(world, v, w)
    assert ev.kind == "table" and ev.side == "robot"
    assert abs(ev.pos[2] - R) < 1e-9  # located exactly at contact
    v_exp, w_exp = closed_form_table(
        ev.vel_in, ev.spin_in, table.restitution, table.friction, et=table.tangential_restitution
    )
    assert np.allclose(ev.vel_out, v_exp, atol=1e-9)
    assert np.allclose(ev.spin_out, w_exp, atol=1e-6)


def test_rebound_any_normal_and_moving_surface():
    """Rotation and Galilean invariance of the general model against the table closed form."""
    rng = np.random.default_rng(1)
    p = ReboundParams(0.85, 0.5)
    for _ in range(50):
        v = rng.normal(size=3) * 5
        v[2] = -abs(v[2]) - 0.5
        w = rng.normal(size=3) * 200
        v_exp, w_exp = closed_form_table(v, w, p.restitution, p.friction)
        # random rotation Q: the surface normal is Q z
        q, _ = np.linalg.qr(rng.normal(size=(3, 3)))
        q *= np.sign(np.linalg.det(q))
        u = rng.normal(size=3) * 3  # surface moving with u: solve in its frame
        vo, wo = rebound(q @ v + u, q @ w, q @ np.array([0, 0, 1.0]), p, R, surface_vel=u)
        assert np.allclose(vo, q @ v_exp + u, atol=1e-9)
        assert np.allclose(wo, q @ w_exp, atol=1e-9)


@pytest.mark.parametrize("et", [0.0, 0.25])
def test_tangential_restitution_reverses_the_slip_of_a_gripping_ball(et):
    """The general model (any normal, moving surface) against the table closed form with tangential restitution;
    a gripping ball's contact point leaves with the slip reversed and scaled by e_t."""
    rng = np.random.default_rng(2)
    p = ReboundParams(0.95, 0.6, tangential_restitution=et)  # mu high enough to grip
    for _ in range(30):
        v = rng.normal(size=3) * 3
        v[2] = -abs(v[2]) - 1.0
        w = rng.normal(size=3) * 100
        v_exp, w_exp = closed_form_table(v, w, p.restitution, p.friction, et=et)
        vo, wo = rebound(v, w, np.array([0, 0, 1.0]), p, R)
        assert np.allclose(vo, v_exp, atol=1e-9) and np.allclose(wo, w_exp, atol=1e-9)
        s_in = np.array([v[0] - R * w[1], v[1] + R * w[0]])
        s_out = np.array([vo[0] - R * wo[1], vo[1] + R * wo[0]])
        if p.friction * (1 + p.restitution) * abs(v[2]) >= (1 + et) * 0.4 * np.linalg.norm(s_in):
            assert np.allclose(s_out, -et * s_in, atol=1e-9)


def test_drop_height_follows_the_table_cor():
    """Dropped from 30.5 cm without air drag, the ball rises to e^2 x 30.5 cm (energy of the normal motion); the
    calibrated table (e = 0.946, the recorded bounces' median) sends it higher than the ITTF's 24-26 cm for a
    steel block (COR 0.89-0.92): a table top is not a steel block."""
    from pingpong_env.world.aero import AeroParams

    with BallWorld(WorldConfig(aero=AeroParams(drag=False, buoyancy=False))) as world:
        traj, _ = world.fly(BallState([0.5, 0.0, 0.305 + R], [0, 0, 0], [0, 0, 0]), 0.0, 1.0, stop_on=())
    ev = traj.events[0]
    cor = -ev.vel_out[2] / ev.vel_in[2]
    assert cor == pytest.approx(0.946, abs=1e-9)
    apex = traj.pos[traj.t > ev.t, 2].max() - R
    assert apex == pytest.approx(cor**2 * 0.305, abs=2e-4)  # 1 ms samples: the apex lies between two
    with BallWorld(WorldConfig(aero=AeroParams(drag=False, buoyancy=False), table_rebound=LEGACY_TABLE_REBOUND)) as w:
        traj, _ = w.fly(BallState([0.5, 0.0, 0.305 + R], [0, 0, 0], [0, 0, 0]), 0.0, 1.0, stop_on=())
    assert 0.24 <= traj.pos[traj.t > traj.events[0].t, 2].max() - R <= 0.26  # the ITTF range, e = 0.9


@pytest.mark.slow
def test_table_calibration_holds_on_recorded_bounces_left_out():
    """Real data: the table fitted to every other spin-free MPI bounce reproduces the other half's recorded
    median COR within 0.01 and vx ratio within 0.03 (measured one way for both, pingpong_env.world.calibration);
    the shipped default does so on all of them."""
    from pingpong_env.world.calibration import calibrate_table, compare, recorded_bounces
    from pingpong_env.world.realdata import load_mpi

    free = [rb for rb in recorded_bounces(load_mpi()) if rb.spin == "none"]
    assert len(free) >= 50
    fitted, _ = calibrate_table(free[0::2])
    held = compare(free[1::2], WorldConfig(table_rebound=fitted))["none"]
    assert abs(held["model_cor"] - held["real_cor"]) < 0.01
    assert abs(held["model_vx_ratio"] - held["real_vx_ratio"]) < 0.03
    default = compare(free, WorldConfig())["none"]
    assert abs(default["model_cor"] - default["real_cor"]) < 0.01
    assert abs(default["model_vx_ratio"] - default["real_vx_ratio"]) < 0.03
    # the legacy table (e 0.9, rolling exit) misses the recorded COR by more than the tolerance
    legacy = compare(free, WorldConfig(table_rebound=LEGACY_TABLE_REBOUND))["none"]
    assert abs(legacy["model_cor"] - legacy["real_cor"]) > 0.03


def test_slow_ball_still_bounces():
    with BallWorld() as world:
        traj, _ = world.fly(BallState([0.5, 0.0, R + 0.005], [0.5, 0, -0.3], [0, 0, 0]), 0.0, 0.3, stop_on=())
    ev = traj.events[0]
    assert ev.vel_in[2] < 0 < ev.vel_out[2]
    assert -ev.vel_out[2] / ev.vel_in[2] == pytest.approx(TABLE_REBOUND.restitution, rel=1e-9)


def test_drop_height_in_air():
    """With drag the same drop loses a little more than e^2 (drag ~8 % of g at 2.4 m/s): below the vacuum apex."""
    with BallWorld() as world:
        traj, _ = world.fly(BallState([0.5, 0.0, 0.305 + R], [0, 0, 0], [0, 0, 0]), 0.0, 1.0, stop_on=())
    ev = traj.events[0]
    apex = traj.pos[traj.t > ev.t, 2].max() - R
    e = TABLE_REBOUND.restitution
    assert 0.85 * e**2 * 0.305 <= apex <= 0.98 * e**2 * 0.305


def test_topspin_speeds_up_backspin_slows():
    v = [2.0, 0.0, -3.0]
    with BallWorld() as world:
        top = drop(world, v, [0, 400.0, 0])
        none = drop(world, v, [0, 0.0, 0])
        back = drop(world, v, [0, -400.0, 0])
    assert top.vel_out[0] > top.vel_in[0]
    assert back.vel_out[0] < none.vel_out[0] < none.vel_in[0]
    assert back.vel_out[0] < top.vel_out[0]
