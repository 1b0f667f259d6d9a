"""Identification (section 4) recovers known parameters from simulated flights of the model itself."""

import numpy as np
import pytest

from predictor.flight import FlightParams, ModelParams, collision_time, position_z, propagate, rebound
from predictor.identify import SmootherConfig, identify

TRUE = ModelParams(FlightParams(-0.75, -0.5, -9.5), FlightParams(-0.55, -0.35, -10.0), 0.72, -0.88)


def frames(s0, v0, fps=120.0, t_end=0.95):
    t = np.arange(0, t_end, 1 / fps)
    tc = collision_time(s0[2], v0[2], TRUE.before.p_z, TRUE.before.q_z)
    pc, vin = propagate(s0, v0, TRUE.before, tc)
    vout = rebound(vin, TRUE.eta_x, TRUE.eta_z)
    pos = [
        propagate(s0, v0, TRUE.before, tt)[0] if tt < tc else propagate(pc, vout, TRUE.after, tt - tc)[0] for tt in t
    ]
    return t, np.array(pos), float(tc), pc


def test_noise_free_flight_gives_back_the_eight_parameters():
    t, pos, tc, pc = frames(np.array([-1.5, 0.1, 0.3]), np.array([6.0, -0.3, 1.2]))
    r = identify(t, pos, -0.3, 1.6, SmootherConfig(meas_sigma=1e-4, accel_psd=1e-4, passes=3))
    assert r.ok, r.reason
    np.testing.assert_allclose(r.params[[0, 3, 6, 7]], TRUE.as_array()[[0, 3, 6, 7]], atol=0.01)
    # p_z and q_z trade off on a 0.2 s segment (both bend z the same way); what must hold is that the
    # identified z flight from the virtual plane is the true one
    tt = np.linspace(0, r.t_r - r.t_v, 20)
    z_id = position_z(r.S_v[2], r.V_v[2], r.params[1], r.params[2], tt)
    s_true, v_true = propagate(np.array([-1.5, 0.1, 0.3]), np.array([6.0, -0.3, 1.2]), TRUE.before, r.t_v)
    z_true = position_z(s_true[2], v_true[2], TRUE.before.p_z, TRUE.before.q_z, tt)
    assert np.max(np.abs(z_id - z_true)) < 5e-4
    assert -1.5 < r.params[1] < 0 and -11 < r.params[2] < -8.5
    assert r.t_r == pytest.approx(tc, abs=1e-3)
    np.testing.assert_allclose(r.S_r[:2], pc[:2], atol=1e-3)
    assert r.resid_before_mm < 0.5 and r.resid_after_mm < 0.5


def test_noisy_flights_recover_parameters_on_average():
    rng = np.random.default_rng(3)
    P = []
    for _ in range(12):
        s0 = np.array([-1.5, rng.uniform(-0.2, 0.2), rng.uniform(0.2, 0.35)])
        v0 = np.array([rng.uniform(5.5, 7.0), rng.uniform(-0.4, 0.4), rng.uniform(0.8, 1.6)])
        t, pos, _, _ = frames(s0, v0)
        r = identify(t, pos + rng.normal(0, 0.003, pos.shape), -0.3, 1.6)
        assert r.ok, r.reason
        P.append(r.params)
        assert r.resid_before_mm < 3.0
    P = np.array(P)
    med = np.median(P, axis=0)
    assert med[0] == pytest.approx(TRUE.before.p_x, abs=0.08)
    assert med[6] == pytest.approx(TRUE.eta_x, abs=0.03)
    assert med[7] == pytest.approx(TRUE.eta_z, abs=0.03)
    assert med[3] == pytest.approx(TRUE.after.p_x, abs=0.15)


def test_flight_without_bounce_is_reported_not_identified():
    t = np.arange(0, 0.2, 1 / 120)
    pos, _ = propagate(np.array([-1.5, 0, 0.3]), np.array([6.0, 0, 1.0]), TRUE.before, t)
    r = identify(t, pos, -0.3, 1.6)
    assert not r.ok and "bounce" in r.reason


def test_identify_from_true_states_reproduces_an_independent_flight():
    """identify_true on the true states of an independent drag + Magnus flight (solve_ivp): the identified
    before-bounce flight launched at the virtual plane lands within 2 mm of the true bounce, and eta is the
    true velocity ratio (20)."""
    from predictor_refsim import simulate

    from predictor.identify import identify_true

    t, pos, vel, (tb, pb, vin, vout) = simulate(
        np.array([-1.6, 0.1, 0.25]), np.array([6.5, -0.3, 1.2]), spin=(0.0, 15.0, 5.0), t_end=0.8
    )
    iv = int(np.searchsorted(pos[:, 0], -0.3))
    ih = int(np.searchsorted(np.where(t > tb, pos[:, 0], -9.0), 1.6))
    ev = {
        "v_t": t[iv],
        "v_pos": pos[iv],
        "v_vel": vel[iv],
        "r_t": tb,
        "r_pos": pb,
        "r_vel_in": vin,
        "r_vel_out": vout,
        "h_t": t[ih],
        "h_pos": pos[ih],
        "h_vel": vel[ih],
    }
    r = identify_true(t, pos, ev)
    assert r.ok, r.reason
    fp = ModelParams.from_array(r.params).before
    tc = float(collision_time(pos[iv, 2], vel[iv, 2], fp.p_z, fp.q_z))
    pc, _ = propagate(pos[iv], vel[iv], fp, tc)
    assert np.linalg.norm(pc[:2] - pb[:2]) < 0.002
    assert abs(t[iv] + tc - tb) < 0.0005
    np.testing.assert_allclose(r.params[6:8], [vout[0] / vin[0], vout[2] / vin[2]], rtol=1e-9)
    assert -1.2 < r.params[0] < -0.5  # p_x ~ -k_d |v| (k_d ~ 0.13 1/m, |v| ~ 6 m/s)


def test_spinless_flight_identifies_isotropic_drag_and_buoyant_gravity():
    """A spin-free drag flight (independent solve_ivp, gravity 9.81 and no buoyancy): the before-bounce fit
    (0.15 s before v, physical prior centred on -9.67) finds what eqs (3)-(4) say without Magnus -- p_z ~ p_x
    (drag along the velocity) and q_z ~ -9.81, the data's gravity, not the prior's -- while the v -> r segment
    alone with the paper's Table 1 prior ends farther from it; the prediction made at v lands within 1 mm of the
    true bounce."""
    from predictor_refsim import G, simulate

    from predictor.identify import identify_true

    t, pos, vel, (tb, pb, vin, vout) = simulate(
        np.array([-1.6, 0.1, 0.25]), np.array([6.0, -0.3, 1.4]), spin=(0.0, 0.0, 0.0), t_end=0.8
    )
    iv = int(np.searchsorted(pos[:, 0], 0.0))
    ih = int(np.searchsorted(np.where(t > tb, pos[:, 0], -9.0), 1.5))
    ev = {
        "v_t": t[iv],
        "v_pos": pos[iv],
        "v_vel": vel[iv],
        "r_t": tb,
        "r_pos": pb,
        "r_vel_in": vin,
        "r_vel_out": vout,
        "h_t": t[ih],
        "h_pos": pos[ih],
        "h_vel": vel[ih],
    }
    fp = ModelParams.from_array(identify_true(t, pos, ev).params).before
    assert abs(fp.p_z - fp.p_x) < 0.05 and abs(fp.q_z + G) < 0.05, fp
    tc = float(collision_time(pos[iv, 2], vel[iv, 2], fp.p_z, fp.q_z))
    pc, _ = propagate(pos[iv], vel[iv], fp, tc)
    assert np.linalg.norm(pc[:2] - pb[:2]) < 0.001
    short = ModelParams.from_array(
        identify_true(t, pos, ev, cfg=SmootherConfig(fit_before_v=0.0, physical_prior=False)).params
    ).before
    assert abs(short.q_z + G) > abs(fp.q_z + G) + 0.05, short
