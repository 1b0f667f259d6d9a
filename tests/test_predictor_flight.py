"""Flight model (9)-(18), rebound (20), event times (24): against independent numerics."""

import numpy as np
import pytest
from scipy.integrate import solve_ivp
from scipy.optimize import brentq

from predictor.flight import (
    PAPER_TABLE1,
    FlightParams,
    collision_time,
    collision_time_lambertw,
    collision_time_scalar,
    crossing_time_x,
    discrete_from_params,
    discrete_params,
    discrete_step,
    from_discrete_velocity,
    position_z,
    propagate,
    rebound,
    to_discrete_velocity,
    velocity_z,
)

FP = FlightParams(-0.7, -0.3, -9.7)


def test_closed_form_matches_numerical_integration_of_the_ode():
    # dv/dt = p v + q per axis (x, y: p_x, q = 0; z: p_z, q_z), integrated independently
    def rhs(t, y):
        v = y[3:]
        return np.concatenate([v, [FP.p_x * v[0], FP.p_x * v[1], FP.p_z * v[2] + FP.q_z]])

    y0 = np.array([-1.5, 0.2, 0.3, 6.0, -0.4, 1.5])
    ts = np.linspace(0, 0.8, 41)
    sol = solve_ivp(rhs, (0, 0.8), y0, t_eval=ts, rtol=1e-12, atol=1e-13)
    p, v = propagate(y0[:3], y0[3:], FP, ts)
    np.testing.assert_allclose(p, sol.y[:3].T, atol=1e-9)
    np.testing.assert_allclose(v, sol.y[3:].T, atol=1e-9)


def test_sign_convention_drag_slows_and_gravity_pulls_down():
    assert PAPER_TABLE1.before.p_x < 0 and PAPER_TABLE1.before.q_z < 0 and PAPER_TABLE1.eta_z < 0
    _, v = propagate(np.zeros(3), np.array([5.0, 0.0, 0.0]), FP, 0.5)
    assert 0 < v[0] < 5.0
    assert velocity_z(0.0, FP.p_z, FP.q_z, 0.1) < 0  # falls from rest
    # eq (10) with the corrected exponent: terminal velocity q/(-p) reached for t -> infinity
    assert velocity_z(0.0, FP.p_z, FP.q_z, 200.0) == pytest.approx(FP.q_z / -FP.p_z, rel=1e-6)


def test_drag_free_limit_is_ballistic():
    assert position_z(0.3, 1.0, 0.0, -9.81, 0.2) == pytest.approx(0.3 + 0.2 - 0.5 * 9.81 * 0.04, abs=1e-12)


def test_discrete_form_equals_continuous_on_noise_free_frames():
    dt = 1 / 120
    s = np.array([-1.5, 0.2, 0.3])
    v = np.array([6.0, -0.4, 1.5])
    ps = np.array([FP.p_x, FP.p_x, FP.p_z])
    qs = np.array([0.0, 0.0, FP.q_z])
    vd = to_discrete_velocity(v, ps, qs, dt)  # displacement over the next frame, eq (13)
    for i in range(1, 60):
        s, vd = discrete_step(s, vd, ps, qs, dt)  # (13)-(17)
        pc, vc = propagate(np.array([-1.5, 0.2, 0.3]), np.array([6.0, -0.4, 1.5]), FP, i * dt)
        np.testing.assert_allclose(s, pc, atol=1e-12)
        np.testing.assert_allclose(from_discrete_velocity(vd, ps, qs, dt), vc, atol=1e-9)
    # parameter conversion both ways (18)
    pp, u = discrete_params(FP.p_z, FP.q_z, dt)
    p, q = discrete_from_params(pp, u, dt)
    assert p == pytest.approx(FP.p_z) and q == pytest.approx(FP.q_z)


def test_collision_time_matches_brute_force_root_finding():
    rng = np.random.default_rng(0)
    n = 300
    s0 = rng.uniform(0.05, 0.6, n)
    v0 = rng.uniform(-3.0, 3.0, n)
    p = rng.uniform(-1.5, -0.01, n)
    q = rng.uniform(-12.0, -8.0, n)
    tv = collision_time(s0, v0, p, q, 0.02)
    tw = collision_time_lambertw(s0, v0, p, q, 0.02)
    for i in range(n):
        f = lambda t: position_z(s0[i], v0[i], p[i], q[i], t) - 0.02  # noqa: E731
        grid = np.linspace(1e-6, 3.0, 30001)
        k = np.nonzero(np.diff(np.sign(f(grid))) < 0)[0][0]  # the descending crossing
        t_ref = brentq(f, grid[k], grid[k + 1], xtol=1e-14)
        assert tv[i] == pytest.approx(t_ref, abs=1e-10)
        assert tw[i] == pytest.approx(t_ref, abs=1e-8)
        assert collision_time_scalar(s0[i], v0[i], p[i], q[i], 0.02) == pytest.approx(t_ref, abs=1e-10)


def test_collision_time_scalar_says_never_where_the_closed_form_overflows():
    """A state no real ball has (gravity 1e-9 m/s^2, a drag rate that speeds the ball up): e^{pt} overflows at
    the drag-free root. The vectorised path gives NaN there; the scalar fast path, on the predictor's every frame,
    gives the same, not an OverflowError."""
    with np.errstate(over="ignore", invalid="ignore"):
        ref = collision_time(0.3, 1.0, 0.5, -1e-9, 0.02)
    assert np.isnan(ref)
    assert np.isnan(collision_time_scalar(0.3, 1.0, 0.5, -1e-9, 0.02))


def test_collision_time_none_below_table_moving_down():
    assert np.isnan(collision_time(0.0, -1.0, -0.3, -9.7, 0.02))
    assert np.isnan(collision_time_scalar(0.0, -1.0, -0.3, -9.7, 0.02))


def test_hit_plane_crossing_time_is_exact_and_says_never():
    t = crossing_time_x(-0.3, 5.0, -0.8, 1.6)
    p, _ = propagate(np.array([-0.3, 0, 0.3]), np.array([5.0, 0, 0]), FlightParams(-0.8, -0.3, -9.7), t)
    assert p[0] == pytest.approx(1.6, abs=1e-12)
    assert np.isnan(crossing_time_x(0.0, 1.0, -0.8, 2.0))  # drag stops it at x = 1.25
    assert crossing_time_x(0.0, -1.0, -0.8, 2.0) < 0  # moving away: it crossed in the past
    assert np.isnan(crossing_time_x(0.0, -1.0, -0.8, -2.0))  # moving away, drag stops it first
    assert crossing_time_x(0.0, 5.0, -0.8, -0.5) < 0  # plane behind: back-tracing


def test_rebound_scales_per_axis():
    np.testing.assert_allclose(rebound([4.0, 1.0, -3.0], 0.75, -0.9), [3.0, 0.75, 2.7])
