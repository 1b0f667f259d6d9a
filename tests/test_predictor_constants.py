"""The physical constants have one home (predictor.constants) with the published values (physics.md: ITTF, the
MPI-IS identification), and the world, the robot and the predictor use those same constants."""

import math

import pytest

from predictor import constants as c


def test_the_constants_are_the_published_values():
    assert (c.BALL_RADIUS, c.BALL_MASS) == (0.020, 0.0027)  # ITTF: 40 mm, 2.7 g
    assert (c.TABLE_LENGTH, c.TABLE_WIDTH, c.TABLE_HEIGHT, c.NET_HEIGHT) == (2.74, 1.525, 0.76, 0.1525)
    assert c.TABLE_HALF_LENGTH == c.TABLE_LENGTH / 2 and c.TABLE_HALF_WIDTH == c.TABLE_WIDTH / 2
    assert c.FLOOR_Z == -c.TABLE_HEIGHT
    assert (c.AIR_DENSITY, c.GRAVITY, c.C_D, c.C_L, c.SPIN_DECAY) == (1.18, 9.81, 0.47, 1.47, 0.005)  # MPI-IS
    area = math.pi * 0.02**2
    assert c.K_DRAG == pytest.approx(0.5 * 1.18 * 0.47 * area / 0.0027, rel=1e-14)
    assert c.K_MAGNUS == pytest.approx(0.5 * 1.18 * 1.47 * area * 0.02 / 0.0027, rel=1e-14)
    assert c.G_EFF == pytest.approx(9.81 - 1.18 * (4 / 3 * math.pi * 0.02**3) * 9.81 / 0.0027, rel=1e-14)


def test_world_robot_and_predictor_share_the_constants():
    from pingpong_env.robot import stroke
    from pingpong_env.world import bounce, scene
    from pingpong_env.world.aero import AeroParams
    from predictor import flight, identify, spin
    from predictor.filters.spin import SpinFilterConfig
    from predictor.methods import physics

    for mod in (scene, stroke, flight):
        assert mod.BALL_RADIUS is c.BALL_RADIUS, mod.__name__
    assert (scene.TABLE_LENGTH, scene.TABLE_WIDTH, scene.NET_HEIGHT, scene.BALL_MASS) == (
        c.TABLE_LENGTH,
        c.TABLE_WIDTH,
        c.NET_HEIGHT,
        c.BALL_MASS,
    )
    assert (scene.ROBOT_END_X, scene.HALF_WIDTH, scene.FLOOR_Z) == (c.TABLE_HALF_LENGTH, c.TABLE_HALF_WIDTH, c.FLOOR_Z)
    a = AeroParams()
    assert (a.rho, a.c_d, a.c_l, a.spin_decay, a.g, a.mass, a.radius) == (
        c.AIR_DENSITY,
        c.C_D,
        c.C_L,
        c.SPIN_DECAY,
        c.GRAVITY,
        c.BALL_MASS,
        c.BALL_RADIUS,
    )
    assert a.k_m == pytest.approx(c.K_MAGNUS, rel=1e-14) and a.k_d == pytest.approx(c.K_DRAG, rel=1e-14)
    assert a.g_eff == pytest.approx(c.G_EFF, rel=1e-14)
    t = bounce.TABLE_REBOUND
    assert (t.restitution, t.friction, t.tangential_restitution) == (
        c.TABLE_RESTITUTION,
        c.TABLE_FRICTION,
        c.TABLE_TANGENTIAL_RESTITUTION,
    )
    assert bounce.SHELL_INERTIA is spin.SHELL_INERTIA is c.SHELL_INERTIA
    f = SpinFilterConfig()
    assert (f.k_magnus, f.friction, f.tangential_restitution) == (c.K_MAGNUS, c.TABLE_FRICTION, 0.25)
    assert (physics.K_DRAG, physics.G_EFF, physics.TABLE_ETA_Z) == (c.K_DRAG, c.G_EFF, -c.TABLE_RESTITUTION)
    assert identify.Q_Z_BUOYANT == -c.G_EFF and spin.K_MAGNUS == c.K_MAGNUS
