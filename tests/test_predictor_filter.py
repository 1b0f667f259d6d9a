"""Timestamped Kalman filter (21)-(23): convergence, jitter/dropped frames, bounce switching."""

import numpy as np

from predictor.filters.kalman import BallFilter, FilterConfig
from predictor.flight import FlightParams, ModelParams, collision_time, propagate, rebound

TRUE = ModelParams(FlightParams(-0.7, -0.4, -9.7), FlightParams(-0.6, -0.3, -9.9), 0.74, -0.9)
S0, V0 = np.array([-1.5, 0.1, 0.3]), np.array([6.0, -0.3, 1.2])


def flight(t):
    """True positions/velocities of the linear model with one bounce (closed form)."""
    tc = collision_time(S0[2], V0[2], TRUE.before.p_z, TRUE.before.q_z)
    pc, vin = propagate(S0, V0, TRUE.before, tc)
    vout = rebound(vin, TRUE.eta_x, TRUE.eta_z)
    P, V = [], []
    for tt in t:
        p, v = propagate(S0, V0, TRUE.before, tt) if tt < tc else propagate(pc, vout, TRUE.after, tt - tc)
        P.append(p)
        V.append(v)
    return np.array(P), np.array(V), float(tc)


def run(t, noise, rng, upto):
    P, V, _ = flight(t)
    f = BallFilter(TRUE, FilterConfig(meas_sigma=0.003))
    errs = []
    for k, tt in enumerate(t[:upto]):
        f.update(float(tt), tuple(P[k] + rng.normal(0, noise, 3)))
        errs.append(np.linalg.norm(np.array(f.x[3:6]) - V[k]))
    return f, np.array(errs)


def test_velocity_error_shrinks_with_frames():
    rng = np.random.default_rng(0)
    t = np.arange(40) / 120
    e5, e30 = [], []
    for _ in range(20):
        _, err = run(t, 0.003, rng, 30)
        e5.append(err[4])
        e30.append(err[29])
    assert np.mean(e30) < 0.25 * np.mean(e5)
    assert np.mean(e30) < 0.06  # m/s


def test_jitter_and_dropped_frames_rebuild_the_transition():
    rng = np.random.default_rng(1)
    t = np.cumsum(rng.uniform(0.5, 1.5, 60) / 120)  # jittered periods
    t = t[rng.random(60) > 0.2]  # 20 % dropped
    errs = [run(t, 0.003, rng, 25)[1][-1] for _ in range(10)]
    assert np.mean(errs) < 0.08
    # with a constant-dt transition the same data would be far off: the filter must use the stamps
    f = BallFilter(TRUE)
    P, _, _ = flight(t)
    for k in range(25):
        f.update(float(t[k]), tuple(P[k]))
    _, pos, _ = f.state()
    assert np.linalg.norm(np.array(pos) - P[24]) < 0.002


def test_bounce_is_detected_and_after_bounce_parameters_used():
    t = np.arange(0, 0.6, 1 / 120)
    P, V, tc = flight(t)
    rng = np.random.default_rng(2)
    f = BallFilter(TRUE)
    for k, tt in enumerate(t):
        f.update(float(tt), tuple(P[k] + rng.normal(0, 0.002, 3)))
    assert f.bounced
    assert abs(f.bounce_t - tc) < 0.004
    assert np.linalg.norm(np.array(f.x[3:6]) - V[-1]) < 0.1
    assert f.n_outliers == 0


def test_optional_qz_offset_state_recovers_an_unmodelled_vertical_acceleration():
    # extension beyond the paper: the filter's model has q_z wrong by +0.8 m/s^2; the offset state finds it
    wrong = ModelParams(FlightParams(-0.7, -0.4, -9.7 + 0.8), TRUE.after, TRUE.eta_x, TRUE.eta_z)
    t = np.arange(0, 0.3, 1 / 240)
    P, _, tc = flight(t)
    m = t < tc - 0.01
    rng = np.random.default_rng(4)
    for sigma, expect in ((0.0, 0.0), (1.0, -0.8)):
        f = BallFilter(wrong, FilterConfig(meas_sigma=0.001, z_accel_sigma=sigma))
        for k in np.nonzero(m)[0]:
            f.update(float(t[k]), tuple(P[k] + rng.normal(0, 0.001, 3)))
        assert abs(f.qz_offset - expect) < (1e-12 if sigma == 0 else 0.25)


def test_speed_scaled_drag_removes_the_quadratic_drag_bias():
    """On a quadratic-drag flight (independent solve_ivp, no spin), p = -k_d |v| holds only at one speed: with
    FilterConfig.speed_drag and the reference speed set, the velocity estimate at the virtual plane from
    noise-free frames is several times closer to the truth than with the paper's constant p."""
    from predictor_refsim import KD, G, camera, simulate

    t, pos, vel, _ = simulate(np.array([-1.6, 0.1, 0.25]), np.array([7.5, -0.3, 1.0]), t_end=0.6)
    tf, pf = camera(t, pos, sigma=0.0)
    k = int(np.searchsorted(pf[:, 0], -0.3))  # frames up to the virtual plane x = -0.3
    v_true = np.array([np.interp(tf[k - 1], t, vel[:, j]) for j in range(3)])
    speed = float(np.linalg.norm(v_true))
    p = -KD * speed
    params = ModelParams(FlightParams(p, p, -G), FlightParams(p, p, -G), 0.75, -0.9)
    err = {}
    for on in (False, True):
        f = BallFilter(params, FilterConfig(speed_drag=on))
        f.set_drag_ref(speed)
        for tt, pp in zip(tf[:k], pf[:k]):
            f.update(float(tt), tuple(pp))
        err[on] = np.linalg.norm(np.array(f.x[3:6]) - v_true)
    assert err[True] < 0.4 * err[False], err
    assert err[True] < 0.01, err  # [m/s]
