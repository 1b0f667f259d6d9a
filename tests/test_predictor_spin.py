"""The spin extension of the predictor: the closed form with the Magnus force against an independent integration,
the spin-aware table rebound against impulse balance, the filter's spin estimate on flights of known spin, the
nested-model choice on spin-free balls, and the adaptive predictor against the paper's fixed one on spinning serves."""

from __future__ import annotations

import math
import warnings

import numpy as np
import pytest
from predictor_refsim import KD, KM, camera, simulate
from scipy.integrate import solve_ivp

from predictor import make_predictor
from predictor.spin import (
    K_MAGNUS,
    collision_time_spin,
    crossing_time_spin,
    fit_table_rebound,
    propagate_spin,
    propagate_spin_scalar,
    table_rebound,
)

R = 0.02


def _linear_flight(s0, v0, px, pz, qz, m, T, table=True):
    """dv/dt = diag(px, px, pz) v + (0, 0, qz) + m x v, integrated by scipy (an independent reference)."""
    P = np.diag([px, px, pz])

    def f(t, y):
        v = y[3:]
        a = P @ v + np.cross(m, v)
        a[2] += qz
        return np.concatenate([v, a])

    hit = lambda t, y: y[2] - R  # noqa: E731
    hit.terminal, hit.direction = table, -1
    cross = lambda t, y: y[0] - 1.5  # noqa: E731
    cross.direction = 1
    return solve_ivp(
        f, (0, T), np.concatenate([s0, v0]), rtol=1e-12, atol=1e-13, events=(hit, cross), dense_output=True
    )


SPINS = [(0.0, 0.0, 0.0), (0.0, 0.4, 0.0), (0.0, -2.4, 0.0), (0.0, 0.0, 4.9), (1.0, 3.0, -2.0), (0.3, -4.9, 0.5)]


@pytest.mark.parametrize("m", SPINS)
def test_closed_form_with_magnus_matches_an_integration(m):
    """Isotropic drag: the closed form is exact (position, velocity, the table contact and the hit plane)."""
    m = np.array(m)
    s0, v0 = np.array([-1.5, 0.1, 0.3]), np.array([6.0, -0.4, 1.2])
    ref = _linear_flight(s0, v0, -0.7, -0.7, -9.7, m, 1.5)
    for t in (0.05, 0.2, 0.35):
        if t < ref.t[-1]:
            y = ref.sol(t)
            s, v = propagate_spin(s0, v0, (-0.7, -0.7, -9.7), m, t)
            ss, vs = propagate_spin_scalar(s0, v0, (-0.7, -0.7, -9.7), m, t)
            np.testing.assert_allclose(s, y[:3], atol=1e-10)
            np.testing.assert_allclose(v, y[3:], atol=1e-10)
            np.testing.assert_allclose(ss, s, atol=1e-12)
            np.testing.assert_allclose(vs, v, atol=1e-12)
    tc = collision_time_spin(s0, v0, (-0.7, -0.7, -9.7), m)
    if len(ref.t_events[0]):
        assert tc == pytest.approx(ref.t_events[0][0], abs=1e-9)
    else:
        assert math.isnan(tc)
    # the hit-plane crossing of the same flight without the table
    free = _linear_flight(s0, v0, -0.7, -0.7, -9.7, m, 1.5, table=False)
    tx = crossing_time_spin(s0, v0, (-0.7, -0.7, -9.7), m, 1.5)
    if len(free.t_events[1]):
        assert tx == pytest.approx(free.t_events[1][0], abs=1e-9)
    else:
        assert math.isnan(tx)


def test_the_correction_is_exact_only_for_isotropic_drag_and_close_otherwise():
    m = np.array([0.0, 0.4, 0.0])
    s0, v0 = np.array([-1.5, 0.1, 0.3]), np.array([6.0, -0.4, 1.2])
    ref = _linear_flight(s0, v0, -0.7, -0.6, -9.7, m, 0.2).sol(0.2)
    s, _ = propagate_spin(s0, v0, (-0.7, -0.6, -9.7), m, 0.2)
    err = np.linalg.norm(s - ref[:3])
    assert 1e-6 < err < 1e-3  # not exact, 0.3 mm after 0.2 s (the module docstring)


def _impulse_rebound(v, w, eta_z, mu, e_t, alpha=2 / 3):
    """Rebound from impulse balance, written here: the slip after grip is -e_t times the slip before."""
    vz_out = eta_z * v[2]
    jn = (1 - eta_z) * abs(v[2])
    slip = np.array([v[0] - R * w[1], v[1] + R * w[0]])
    s = np.linalg.norm(slip)
    need = (1 + e_t) * alpha / (1 + alpha) * s  # impulse that reverses the slip to -e_t slip
    p = -slip / s * min(mu * jn, need) if s > 0 else np.zeros(2)
    v_out = np.array([v[0] + p[0], v[1] + p[1], vz_out])
    w_out = np.array([w[0] + p[1] / (alpha * R), w[1] - p[0] / (alpha * R), w[2]])
    return v_out, w_out


@pytest.mark.parametrize("w", [(0, 0, 0), (0, 150, 0), (0, -150, 0), (30, 0, 200), (0, 600, 0)])
def test_spin_aware_rebound_matches_impulse_balance(w):
    v = np.array([5.0, 0.3, -3.0])
    w = np.array(w, float)
    vo, wo = table_rebound(v, w, -0.946, 0.26, 0.25)
    ve, we = _impulse_rebound(v, w, -0.946, 0.26, 0.25)
    np.testing.assert_allclose(vo, ve, atol=1e-12)
    np.testing.assert_allclose(wo, we, atol=1e-9)
    # topspin sends the ball on faster than backspin
    if w[1] != 0:
        vb, _ = table_rebound(v, -w, -0.946, 0.26, 0.25)
        assert (vo[0] > vb[0]) == (w[1] > 0)


def test_friction_and_tangential_restitution_are_recovered_from_bounces():
    rng = np.random.default_rng(3)
    vin = np.column_stack([rng.uniform(3, 8, 80), rng.normal(0, 0.5, 80), -rng.uniform(1.5, 4, 80)])
    win = rng.normal(0, 150, (80, 3))
    vout = np.array([table_rebound(v, w, -0.946, 0.3, 0.2)[0] for v, w in zip(vin, win)])
    mu, e_t, rms = fit_table_rebound(vin, win, vout, -0.946)
    assert mu == pytest.approx(0.3, abs=1e-4) and e_t == pytest.approx(0.2, abs=1e-3) and rms < 1e-6


def _frames_of(pos0, vel0, spin, seed=0, sigma=0.003):
    t, pos, vel, bounce = simulate(np.array(pos0), np.array(vel0), spin=spin)
    tf, pf = camera(t, pos, 120.0, sigma, np.random.default_rng(seed))
    return t, pos, vel, bounce, tf, pf


def _robot_half_flight(spin, seed: int):
    """A reference flight with ``spin`` that crosses the net and bounces on the robot's half."""
    rng = np.random.default_rng(seed)
    for _ in range(500):
        vel0 = [rng.uniform(5, 8), rng.uniform(-0.3, 0.3), rng.uniform(-0.2, 2.5)]
        t, pos, vel, bounce, tf, pf = _frames_of([-1.6, rng.uniform(-0.2, 0.2), 0.3], vel0, spin, seed=seed)
        if bounce is not None and 0.2 < bounce[1][0] < 1.2 and abs(bounce[1][1]) < 0.6:
            return t, pos, vel, bounce, tf, pf
    raise AssertionError(f"no reference flight with spin {spin} bounces on the robot's half")


def _up_to_the_net(method: str, tf, pf):
    """A fresh predictor fed the frames before the net (x <= 0)."""
    p = make_predictor(method)
    for tt, xyz in zip(tf, pf):
        if xyz[0] > 0.0:
            break
        p.update(tt, xyz)
    return p


@pytest.mark.parametrize("spin", [(0.0, 150.0, 0.0), (0.0, -100.0, 0.0), (0.0, 0.0, 200.0), (0.0, 80.0, -80.0)])
def test_the_spin_across_the_flight_is_estimated_from_the_frames(spin):
    """Flights of known spin (the reference integration, not the project's world): the spin across the velocity
    within 20 % after the frames up to the net, the spin along it reported as not revealed (NaN sd)."""
    t, pos, vel, bounce, tf, pf = _robot_half_flight(spin, 1)
    p = _up_to_the_net("adaptive", tf, pf)
    pr = p.predict()
    w_true = np.array(spin)
    v = vel[np.searchsorted(t, p.state()[0])]
    u = v / np.linalg.norm(v)
    perp = lambda w: w - (w @ u) * u  # noqa: E731
    err = np.linalg.norm(perp(pr.spin) - perp(w_true))
    assert err < 0.2 * np.linalg.norm(perp(w_true)), (pr.spin, w_true)
    along = np.argmax(np.abs(u))
    assert np.isnan(pr.spin_sd[along]) and np.all(np.isfinite(np.delete(pr.spin_sd, along)))
    assert pr.params["p_spinning"] > 0.99


def test_a_spin_free_ball_is_recognised_and_predicted_like_the_papers_filter():
    """Spin-free reference flights: the frames favour the spin-free model, the spin estimate is near 0, and the
    bounce point is predicted as well as by the paper's fixed-parameter filter (within 25 %)."""
    errs = {"adaptive": [], "fixed": []}
    for k in range(12):
        t, pos, vel, bounce, tf, pf = _robot_half_flight((0.0, 0.0, 0.0), k)
        for m in errs:
            pr = _up_to_the_net(m, tf, pf).predict()
            errs[m].append(np.linalg.norm(pr.bounce.pos[:2] - bounce[1][:2]))
            if m == "adaptive":
                assert pr.params["p_spinning"] < 0.5
                assert np.linalg.norm(pr.spin) < 30.0
    assert np.mean(errs["adaptive"]) < 1.25 * np.mean(errs["fixed"]), errs


def _spinning_flights(n: int, seed: int):
    """Reference flights with 60-200 rad/s of topspin or backspin that bounce on the robot's half."""
    rng = np.random.default_rng(seed)
    out = []
    for _ in range(2000):
        if len(out) == n:
            break
        spin = (0.0, rng.choice([-1, 1]) * rng.uniform(60, 200), 0.0)
        vel0 = [rng.uniform(5, 8), rng.uniform(-0.2, 0.2), rng.uniform(-0.2, 2.5)]
        t, pos, vel, bounce, tf, pf = _frames_of([-1.6, 0.0, 0.3], vel0, spin, seed=len(out))
        if bounce is not None and 0.2 < bounce[1][0] < 1.2:
            out.append((spin, bounce, tf, pf))
    return out


def test_adaptive_beats_the_fixed_predictor_on_spinning_balls():
    errs = {"adaptive": [], "fixed": [], "poly": [], "physics": []}
    for _spin, bounce, tf, pf in _spinning_flights(8, 9):
        for m in errs:
            pr = _up_to_the_net(m, tf, pf).predict()
            errs[m].append(np.inf if pr.bounce is None else np.linalg.norm(pr.bounce.pos[:2] - bounce[1][:2]))
    med = {m: float(np.median(e)) for m, e in errs.items()}
    assert med["adaptive"] < 0.02 and med["physics"] < 0.02, med
    assert med["adaptive"] < 0.25 * med["fixed"] and med["adaptive"] < 0.25 * med["poly"], med


def test_k_magnus_is_the_physics_constant():
    assert K_MAGNUS == pytest.approx(KM / 1.2 * 1.18, rel=1e-12)
    assert KD > 0


def test_a_model_without_the_spin_model_runs_the_papers_filter_with_a_warning(tmp_path):
    from predictor.methods.paper import ModelPredictor
    from predictor.model import load_model

    m = load_model()
    old = type(m)(
        m.fixed,
        m.maps,
        m.poly,
        m.virtual_plane_x,
        {k: v for k, v in m.meta.items() if k != "spin"},
        m.param_lo,
        m.param_hi,
    )
    path = old.save(tmp_path / "old.npz")
    with pytest.warns(RuntimeWarning, match="no spin model"):
        p = make_predictor("adaptive", model=path)
    assert isinstance(p, ModelPredictor) and p.adaptive
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        p = make_predictor("adaptive")  # the packaged model has it: no warning
    from predictor.methods.adaptive import SpinPredictor

    assert isinstance(p, SpinPredictor)  # (by default its compiled subclass, predictor.methods.compiled)


def test_predict_json_carries_the_spin_estimate(tmp_path, capsys):
    import json

    from agents.cli import main

    t, pos, vel, bounce, tf, pf = _robot_half_flight((0.0, 150.0, 0.0), 1)
    f = tmp_path / "ball.csv"
    f.write_text("t,x,y,z\n" + "\n".join(f"{a},{b[0]},{b[1]},{b[2]}" for a, b in zip(tf, pf) if b[0] < 0.0) + "\n")
    assert main(["predict", "--csv", str(f), "--json"]) == 0
    d = json.loads(capsys.readouterr().out)
    assert len(d["spin"]) == 3 and len(d["spin_sd"]) == 3
    assert d["spin"][1] == pytest.approx(150.0, rel=0.2)
    assert d["spin_sd"][0] is None  # the spin about the flight direction (x here) is not revealed
    assert main(["predict", "--csv", str(f), "--obs-mode", "fixed", "--json"]) == 0
    d = json.loads(capsys.readouterr().out)
    assert d["spin"] is None and d["spin_sd"] is None


def test_a_known_spin_component_is_folded_in_where_the_flight_reveals_none():
    """Spin about the direction of flight bends nothing before the bounce: the filter's least-revealed axis lies
    along the flight, and a known value there (a launcher's setting) is taken up by the estimate, the other
    components kept."""
    spin = (200.0, 0.0, 120.0)  # about x (close to the flight direction) and sidespin about z
    t, pos, vel, bounce, tf, pf = _robot_half_flight(spin, 2)
    p = _up_to_the_net("adaptive", tf, pf)
    before = p.predict().spin
    u = p.filter.least_revealed_spin_axis()
    v = vel[np.searchsorted(t, p.state()[0])]
    assert abs(u @ v) / np.linalg.norm(v) > 0.9
    assert abs(before @ u - np.array(spin) @ u) > 100.0  # not revealed: near its prior's 0
    p.observe_spin(u, float(np.array(spin) @ u), sd=1.0)
    after = p.predict()
    assert after.spin @ u == pytest.approx(np.array(spin) @ u, abs=5.0)
    assert np.linalg.norm(after.spin - np.array(spin)) < 0.2 * np.linalg.norm(spin), after.spin
    with pytest.raises(ValueError, match="finite nonzero axis"):
        p.observe_spin((0.0, 0.0, 0.0), 10.0)


def test_the_bayes_factors_are_savage_dickey_of_the_posterior():
    """The per-frame closed forms (3 x 3 cofactors, the Schur complement on the drag offset) against numpy's
    linear algebra on the same posterior: log BF = log N(0; mu, S) - log N(0; 0, S0)."""
    t, pos, vel, bounce, tf, pf = _robot_half_flight((0.0, 120.0, 40.0), 4)
    p = make_predictor("adaptive")
    for tt, xyz in zip(tf[:25], pf[:25]):
        p.update(tt, xyz)
    f = p.filter
    P0 = np.zeros((10, 10))
    P0[6:9, 6:9] = f.prior_m
    P0[9, 9] = f.config.drag_sigma**2
    for block, sl in (("spin", slice(6, 9)), ("drag", slice(9, 10)), ("both", slice(6, 10))):
        mu, S, S0 = f.x[sl], f.P[sl, sl], P0[sl, sl]
        ref = -0.5 * mu @ np.linalg.solve(S, mu) - 0.5 * (np.linalg.slogdet(S)[1] - np.linalg.slogdet(S0)[1])
        assert f.log_bayes_zero(block) == pytest.approx(ref, rel=1e-9, abs=1e-9)
        # the smaller model's estimate: the Gaussian's conditional mean given the block = 0
        cond = f.x - f.P[:, sl] @ np.linalg.solve(S, mu)
        cond[sl] = 0.0
        assert np.allclose(f.zero_state(block), cond, atol=1e-12)


def test_the_narrow_corkscrew_models_replace_the_prior_in_closed_form():
    """The nested models with the corkscrew spin's prior narrowed (SpinFilter.along_null) against independent
    numerics on the same posterior: the Bayes factor as the quadrature of the prior ratio over the posterior of
    a = u.m, the state as numpy's conditioning on the pseudo-measurement; with the drag offset also held at 0, its
    Savage-Dickey ratio on that state."""
    from scipy.integrate import quad
    from scipy.stats import norm

    t, pos, vel, bounce, tf, pf = _robot_half_flight((40.0, 120.0, 150.0), 4)
    p = make_predictor("adaptive")
    for tt, xyz in zip(tf[:25], pf[:25]):
        p.update(tt, xyz)
    f = p.filter
    u = f.along_axis
    assert u is not None and u[2] == 0.0 and np.isclose(np.linalg.norm(u), 1.0)
    h = np.zeros(10)
    h[6:9] = u
    mu, S = float(h @ f.x), float(h @ f.P @ h)
    s_w, s_n = float(u @ f.prior_m @ u), (f.config.spin_along_sigma * f.config.k_magnus) ** 2
    ratio = quad(
        lambda a: norm.pdf(a, mu, np.sqrt(S)) * norm.pdf(a, 0, np.sqrt(s_n)) / norm.pdf(a, 0, np.sqrt(s_w)),
        mu - 12 * np.sqrt(S),
        mu + 12 * np.sqrt(S),
        points=[0.0],
        limit=200,
    )[0]
    lbf, xs = f.along_null("along")
    assert lbf == pytest.approx(np.log(ratio), rel=1e-6, abs=1e-6)
    r = 1.0 / (1.0 / s_n - 1.0 / s_w)  # the pseudo-measurement 0 = h.x with variance r
    K = f.P @ h / (S + r)
    assert np.allclose(xs, f.x - K * mu, atol=1e-12)
    Ps = f.P - np.outer(K, h @ f.P)
    lbf2, xs2 = f.along_null("along_drag")
    d, c = xs[9], Ps[9, 9]
    ref = np.log(ratio) + norm.logpdf(0.0, d, np.sqrt(c)) - norm.logpdf(0.0, 0.0, f.config.drag_sigma)
    assert lbf2 == pytest.approx(ref, rel=1e-6, abs=1e-6)
    cond = xs - Ps[:, 9] * d / c
    assert np.allclose(xs2, cond, atol=1e-12) and xs2[9] == 0.0


def test_the_predicted_state_is_the_posterior_mean_of_the_models_estimates():
    """The state the predictor predicts from (one product over the models, SpinPredictor._state) against the
    models' own estimates summed by their weights: each nested model's conditional mean (numpy's solve on the
    spin filter's posterior, or the corkscrew pseudo-measurement) and the paper's per-axis filter's state."""
    t, pos, vel, bounce, tf, pf = _robot_half_flight((0.0, 30.0, 0.0), 4)  # a light topspin: every model weighs
    p = make_predictor("adaptive")
    for tt, xyz in zip(tf[:25], pf[:25]):
        p.update(tt, xyz)
    f = p.filter
    w = p.model_weights()
    assert all(v > 1e-3 for v in w.values()), w
    ests = {"full": f.x.copy()}
    for name, sl in (("spin0", slice(6, 9)), ("drag0", slice(9, 10)), ("both0", slice(6, 10))):
        x = f.x - f.P[:, sl] @ np.linalg.solve(f.P[sl, sl], f.x[sl])
        x[sl] = 0.0
        ests[name] = x
    h = np.zeros(10)
    h[6:9] = f.along_axis
    s_w, s_n = float(h[6:9] @ f.prior_m @ h[6:9]), (f.config.spin_along_sigma * f.config.k_magnus) ** 2
    K = f.P @ h / (float(h @ f.P @ h) + 1.0 / (1.0 / s_n - 1.0 / s_w))
    xs, Ps = f.x - K * float(h @ f.x), f.P - np.outer(K, h @ f.P)
    ests["along0"] = xs
    ests["along_drag0"] = xs - Ps[:, 9] * xs[9] / Ps[9, 9]
    ests["along_drag0"][9] = 0.0
    _, bp, bv = p.ball.state()
    ests["paper"] = np.concatenate([bp, bv, np.zeros(4)])
    ref = sum(w[k] * ests[k] for k in ests)
    _, s, v, m, d = p._state()
    assert np.allclose(np.concatenate([s, v, m, [d]]), ref, rtol=1e-9, atol=1e-12)


def test_sidespin_on_a_rising_launch_is_estimated_and_its_bounce_predicted():
    """Reference flights with 200-350 rad/s of sidespin (about z) launched upward at 25-35 deg: the vertical spin
    axis is not the corkscrew axis (the horizontal direction of flight), so the spin comes out within 10 % and the
    bounce within 2 cm (median of 8). Narrowed about the launch's 3-D velocity instead (as before), the prior held
    most of that spin: 71 mm median."""
    rng = np.random.default_rng(5)
    errs, spins = [], []
    for k in range(60):
        wz = rng.choice([-1, 1]) * rng.uniform(200, 350)
        vel0 = [rng.uniform(4.0, 5.5), -np.sign(wz) * rng.uniform(0.8, 1.8), rng.uniform(2.5, 3.5)]
        t, pos, vel, bounce, tf, pf = _frames_of([-1.6, rng.uniform(-0.2, 0.2), 0.3], vel0, (0.0, 0.0, wz), seed=k)
        if bounce is None or not (0.2 < bounce[1][0] < 1.3 and abs(bounce[1][1]) < 0.7):
            continue
        pr = _up_to_the_net("adaptive", tf, pf).predict()
        errs.append(np.inf if pr.bounce is None else np.linalg.norm(pr.bounce.pos[:2] - bounce[1][:2]))
        spins.append(abs(pr.spin[2] - wz) / abs(wz))
        if len(errs) == 8:
            break
    assert len(errs) == 8
    assert np.median(errs) < 0.02, errs
    assert np.median(spins) < 0.1, spins


def test_the_bounce_is_seen_when_the_frames_pull_the_estimate_under_the_table_top():
    """The frame before the bounce measured 8 mm low puts the filtered ball under the contact height on its way
    down, where eq (24) has no root: the bounce must still be recognised (by the adaptive and by the paper's
    fixed predictor), and every later frame (until the ball
    is near the hit plane) must give a hit prediction near the true crossing (the reference integration)."""
    rng = np.random.default_rng(11)
    k = 0
    while k < 6:
        spin = rng.uniform(-1, 1, 3) * np.array([150.0, 150.0, 250.0])
        pos0, vel0 = np.array([-1.6, rng.uniform(-0.2, 0.2), 0.3]), np.array([5.5, rng.uniform(-0.3, 0.3), 0.6])
        t, pos, _, bounce = simulate(pos0, vel0, spin)
        if bounce is None or pos[:, 0].max() < 1.6 or pos[np.searchsorted(pos[:, 0], 1.5), 2] < 0.05:
            continue  # a ball that falls short of the hit plane or reaches it under the table top: draw again
        k += 1
        tf, pf = camera(t, pos, sigma=0.001, rng=np.random.default_rng(k))
        i_b = int(np.searchsorted(tf, bounce[0]))
        pf[i_b - 1, 2] = pos[np.searchsorted(t, tf[i_b - 1]), 2] - 0.008
        x_hit = np.interp(1.5, pos[pos[:, 0] < 1.7, 0], np.arange((pos[:, 0] < 1.7).sum()))
        y_true = np.interp(x_hit, np.arange(len(pos)), pos[:, 1])
        for method in ("adaptive", "fixed"):
            p = make_predictor(method)
            missing = []
            for j, (tj, pj) in enumerate(zip(tf, pf)):
                p.update(float(tj), pj)
                if j >= i_b + 2 and pj[0] < 1.3:
                    pr = p.predict()
                    if pr.hit is None or abs(pr.hit.pos[1] - y_true) > 0.1:
                        missing.append((j, pr.reason))
            assert p.filter.bounced and not missing, (method, k, missing[:3])


def test_the_corkscrew_spin_is_weighed_by_the_frames_after_the_bounce():
    """40 `mixed` serves of the world (spin about any axis): at the bounce the corkscrew spin, which the flight
    before it hardly shows, kicks the ball sideways, and the filter carries both of its priors on as branches.
    Re-predicted 30 ms after the bounce, the frames since have weighed them: the wide prior wins on the balls that
    carry over 150 rad/s of it and loses on those with under 50 (the world's true spin just before the bounce),
    and the hit's y error against the world's crossing is smaller than with the single decision at the bounce."""
    from predictor_refsim import world_dataset

    from predictor.commands import trajectories_from_dataset
    from predictor.evaluate import feed_and_predict

    ds = world_dataset(40, "mixed", 11)
    a = ds.arrays
    errs: dict[str, list[float]] = {"branches": [], "single": []}
    wide: dict[str, list[float]] = {"small": [], "large": []}
    for i, (t, p) in enumerate(trajectories_from_dataset(ds)):
        if not (np.isfinite(a["r_t"][i]) and np.all(np.isfinite(a["h_pos"][i]))):
            continue
        preds = {}
        for name in errs:
            # single: the filter's decision at the bounce alone
            preds[name] = pred = make_predictor("adaptive", branch=name == "branches")
            pr = feed_and_predict(pred, t, p, a["r_t"][i] + 0.03)
            assert pr.hit is not None, (i, pr.reason)
            errs[name].append(abs(pr.hit.pos[1] - a["h_pos"][i][1]))
        rec, tb = ds[i], a["r_t"][i] - 0.01
        w = np.array([np.interp(tb, rec.true_t, rec.true_spin[:, k]) for k in range(3)])
        v = np.array([np.interp(tb, rec.true_t, rec.true_vel[:, k]) for k in range(2)])
        along = abs(w[:2] @ v / np.linalg.norm(v))
        cw = preds["branches"].corkscrew_weights()
        assert cw is not None and abs(cw["narrow"] + cw["wide"] - 1.0) < 1e-12
        if along < 50.0:
            wide["small"].append(cw["wide"])
        elif along > 150.0:
            wide["large"].append(cw["wide"])
    assert len(wide["small"]) >= 8 and len(wide["large"]) >= 8, {k: len(v) for k, v in wide.items()}
    assert np.mean(wide["large"]) > 0.75 and np.mean(wide["small"]) < 0.2, wide
    assert np.mean(errs["branches"]) < np.mean(errs["single"]), {k: np.mean(v) for k, v in errs.items()}
