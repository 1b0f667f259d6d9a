"""The lift and drag laws (pingpong_env.world.aero's ``model``): closed forms at their anchors, hand computations,
today's force bit for bit, and the world's flights under each law."""

import dataclasses
import math

import numpy as np
import pytest

from pingpong_env.world.aero import (
    AERO_MODELS,
    DRAG_SP,
    AeroParams,
    acceleration,
    drag_coefficient,
    drag_force,
    lift_coefficient,
    magnus_force,
    spin_derivative,
    spin_parameter,
)
from pingpong_env.world.flight import BallState, BallWorld, FlightIntegrator, WorldConfig, make_rk4
from predictor.constants import AIR_DENSITY, BALL_MASS, BALL_RADIUS, C_D, C_L

VALLEY = AeroParams(model="sp_valley")
AREA = math.pi * BALL_RADIUS**2


def test_the_models_and_a_bad_one():
    assert AERO_MODELS == ("constant", "sp_valley", "mujoco")
    assert AeroParams().model == "constant"
    with pytest.raises(ValueError, match="constant, sp_valley, mujoco"):
        AeroParams(model="magnus")
    for bad in ({"lift_max": 0.0}, {"lift_max": float("nan")}, {"drag_f0": 0.1}, {"viscosity": -1.0}):
        with pytest.raises(ValueError, match=next(iter(bad))):
            AeroParams(**bad)


def test_the_model_is_a_task_setting():
    from pingpong_env.task import parse_task_settings, task_config_with

    assert "world.aero.model" in parse_task_settings(["world.aero.model=sp_valley"])
    assert task_config_with({"world.aero.model": "mujoco"}).world.aero.model == "mujoco"
    with pytest.raises(ValueError, match="sp_valley"):
        task_config_with({"world.aero.model": "linear"})


def test_sp_valley_is_the_identified_slope_at_small_spin():
    # the code's F = 1/2 rho C_L A r (w x v) is, for w across v, 1/2 rho A (C_L SP) v^2: slope dC_L/dSP = 1.47
    for re in (1e4, 3e4, 9e4):
        sp = np.array([1e-5, 1e-4])
        assert np.allclose(lift_coefficient(sp, re, VALLEY) / sp, C_L, rtol=1e-6)
    v, w = np.array([5.0, 0.0, 0.0]), np.array([0.0, -50.0, 0.0])
    sp = BALL_RADIUS * 50.0 / 5.0
    hand = 0.5 * AIR_DENSITY * AREA * (C_L * sp) * 25.0
    assert magnus_force(v, w)[2] == pytest.approx(hand, rel=1e-12)


def test_sp_valley_is_bounded_and_never_negative():
    sp = np.linspace(0.0, 5.0, 501)[:, None]
    re = np.linspace(0.0, 2e5, 81)[None, :]
    cl = lift_coefficient(sp, re, VALLEY)
    assert np.all(cl >= 0.0)  # no negative Magnus region (Tanaka 2014; 2e4 <= Re <= 9e4 measured)
    assert cl.max() <= VALLEY.lift_max < 1.0
    # the linear law exceeds it where play goes (SP ~2: the issue's 600 rad/s at 5 m/s is SP 2.4, C_L 3.5)
    assert lift_coefficient(2.4, 1.3e4, AeroParams()) == pytest.approx(3.53, abs=0.01)
    assert lift_coefficient(2.4, 1.3e4, VALLEY) < 0.6


def test_sp_valley_has_the_lift_crisis_at_high_reynolds():
    # Miyazaki et al. 2017: a deep valley near SP 0.5, lift almost vanishing at Re 9e4 for 0.48 < SP < 0.5
    band = lift_coefficient(np.linspace(0.48, 0.5, 5), 9e4, VALLEY)
    assert np.all(band < 0.05 * VALLEY.lift_max)
    assert lift_coefficient(0.5, 9e4, VALLEY) < 0.01
    below, dip, above = lift_coefficient(np.array([0.25, 0.5, 0.8]), 9e4, VALLEY)
    assert below > 10 * dip and above > 10 * dip  # C_L does not rise steadily with SP
    # the valley deepens with Re: shallow at a rally's Re (~1.5e4)
    assert lift_coefficient(0.5, 1.5e4, VALLEY) > 0.8 * lift_coefficient(0.5, 0.0, VALLEY)
    assert lift_coefficient(0.5, 3e4, VALLEY) > lift_coefficient(0.5, 6e4, VALLEY) > lift_coefficient(0.5, 9e4, VALLEY)


def test_mujoco_force_against_a_hand_computation():
    p = AeroParams(model="mujoco")
    v, w = np.array([5.0, 0.0, 1.0]), np.array([0.0, -100.0, 0.0])  # w across v
    speed = math.sqrt(26.0)
    sp = BALL_RADIUS * 100.0 / speed
    cl = 8.0 / 3.0 * sp
    f = magnus_force(v, w, p)
    cross = np.cross(w, v)
    hand = 0.5 * AIR_DENSITY * AREA * cl * speed**2 * cross / np.linalg.norm(cross)
    assert np.allclose(f, hand, rtol=1e-12, atol=0)
    # MuJoCo's own form, F = C_M rho V (w x v) with C_M = 1.0 (fluidcoef's last entry)
    volume = 4.0 / 3.0 * math.pi * BALL_RADIUS**3
    assert np.allclose(f, 1.0 * AIR_DENSITY * volume * cross, rtol=1e-12)
    # drag: blunt drag 0.235 in F = -C_blunt rho A |v| v
    assert np.allclose(drag_force(v, p, w), -0.235 * AIR_DENSITY * AREA * speed * v, rtol=1e-12)


def test_constant_is_todays_force_bit_for_bit():
    rng = np.random.default_rng(3)
    v = rng.normal(0, 6, (50, 3))
    w = rng.normal(0, 300, (50, 3))
    p = AeroParams()
    # today's expressions, written out
    assert np.array_equal(magnus_force(v, w, p), 0.5 * p.rho * p.c_l * p.area * p.radius * np.cross(w, v))
    speed = np.linalg.norm(v, axis=-1, keepdims=True)
    assert np.array_equal(drag_force(v, p, w), -0.5 * p.rho * p.c_d * p.area * speed * v)
    assert p.k_m == 0.5 * AIR_DENSITY * C_L * (math.pi * BALL_RADIUS**2) * BALL_RADIUS / BALL_MASS
    # the world's flight is today's stepper with today's constants
    s = (0.0, 0.0, 0.3, 5.0, 0.2, 1.0, 10.0, -200.0, 30.0)
    old = make_rk4(p.k_d, p.k_m, p.g_eff, p.spin_decay, 0.001)(s, 0.001, 400)
    assert FlightIntegrator(WorldConfig())._rk4(s, 0.001, 400) == old


@pytest.mark.parametrize("kw", [{"model": "sp_valley"}, {"model": "sp_valley", "lift_max": 0.3}, {"model": "mujoco"}])
def test_the_world_flies_each_law_as_the_force_functions_say(kw):
    from scipy.integrate import solve_ivp

    p = AeroParams(**kw)
    fi = FlightIntegrator(WorldConfig(aero=p))

    def f(t, y):
        return np.concatenate([y[3:6], acceleration(y[3:6], y[6:9], p), spin_derivative(y[6:9], p)])

    for s0 in ([0, 0, 1, 30, 0, 2, 0, -150, 0], [0, 0, 1, 5, 0.5, 0.6, 0, -600, 40], [0, 0, 1, 6, 0, 1, 0, 60, 0]):
        ref = solve_ivp(f, (0, 0.5), np.array(s0, float), rtol=1e-12, atol=1e-13, method="DOP853").y[:, -1]
        got = np.array(fi._rk4(tuple(map(float, s0)), 0.001, 500))
        assert np.abs(got[:3] - ref[:3]).max() < 1e-5
        assert np.abs(got[3:6] - ref[3:6]).max() < 1e-4


def test_sp_valley_drag_depends_on_the_spin_parameter():
    p = dataclasses.replace(VALLEY, drag_f0=0.85, drag_f1=1.13)
    assert drag_coefficient(0.0, p) == pytest.approx(C_D * 0.85)
    assert drag_coefficient(10.0, p) == pytest.approx(C_D * 1.13, rel=1e-6)  # its bound at high SP
    assert drag_coefficient(DRAG_SP, p) == pytest.approx(C_D * (0.85 + 0.28 * (1 - math.exp(-1))), rel=1e-12)
    v, w = np.array([5.0, 0.0, 0.0]), np.array([0.0, 100.0, 0.0])
    sp = float(spin_parameter(v, w))
    assert sp == pytest.approx(0.4)
    assert drag_force(v, p, w)[0] == pytest.approx(-0.5 * AIR_DENSITY * float(drag_coefficient(sp, p)) * AREA * 25)
    # spin along the flight makes neither lift nor a spin parameter
    assert spin_parameter(v, np.array([100.0, 0.0, 0.0])) == 0.0


def _issue_ball(model):
    with BallWorld(WorldConfig(aero=AeroParams(model=model), max_duration=3.0)) as world:
        ball = BallState([-1.6, 0.0, 0.2], [5.0, 0.0, 0.6], [0.0, -600.0, 0.0])
        traj, _ = world.fly(ball, 0.0, 3.0, ("table", "floor"))
    return traj


def test_a_600_rad_s_backspin_ball_comes_down_under_sp_valley():
    # 5 m/s with 600 rad/s of backspin (w x v up): the linear law's C_L 3.5 lifts 2.4 times the ball's weight
    traj = _issue_ball("sp_valley")
    assert traj.stop_reason in ("table", "floor") and traj.t[-1] < 2.0
    assert traj.pos[:, 2].max() < 1.5
    const = _issue_ball("constant")
    assert const.stop_reason == "duration" and const.pos[:, 2].max() > traj.pos[:, 2].max() + 0.5


def test_recorded_drag_rises_with_the_spin_parameter():
    # the data behind sp_valley's drag: per ball, C_D fitted with the spin; the sets ordered by SP are ordered by C_D
    from pingpong_env.world.calibration import drag_vs_spin
    from pingpong_env.world.realdata import load_mpi

    sets = ("no_spin_robot_simple", "mn5008_no_spin", "mn5008_topspin")
    rows = [drag_vs_spin(load_mpi(st)[:4]) for st in sets]
    for lo, hi in zip(rows, rows[1:]):
        assert max(r["sp"] for r in lo) < min(r["sp"] for r in hi)
        assert max(r["c_d"] for r in lo) < min(r["c_d"] for r in hi)
