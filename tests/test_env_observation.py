"""Observation layouts against their sources, per mode (the table in ``pingpong_env.observations``).

* predictor modes (adaptive, paper, fixed, poly, learned): the observation decoded with the documented
  offsets/scales equals what a fresh predictor of that method answers when fed the episode's seen frames (its
  spin at the hit plane and the estimate's sd, 600 rad/s where unknown);
* oracle: equals the true flight: the first table contact after the decision time and the hit-plane crossing
  found here by bisection on the trajectory, with the true spin there and sd 0;
* raw: the last K seen frames, oldest first, zero-padded in front;
* every mode ends with the episode's landing target (``info["target"]``);
* the decision time and the seen frames: the first frame measured at or beyond decision_x, frames arrived by then.

Offsets and scales are written out here from the docstring table, not imported."""

import warnings

import gymnasium as gym
import numpy as np
import pytest

import pingpong_env  # noqa: F401
from pingpong_env.task import TaskConfig
from pingpong_env.world.camera import CameraConfig
from pingpong_env.world.flight import Serve
from predictor import make_predictor

warnings.filterwarnings("ignore", category=RuntimeWarning)

# idx: (offset, scale) of the predictor / oracle layout (observations.py docstring)
OFFSET = np.array([0.7, 0.0, 0.15, 0.0, 0.15, 4.0, 0.0, 0.0, 0.35, 0.0, 0, 0, 0, 0, 0, 0, -0.7, 0.0])
SCALE = np.array([0.7, 0.76, 0.15, 0.76, 0.3, 3.0, 2.0, 3.0, 0.2, 1.0, 300, 300, 300, 300, 300, 300, 0.7, 0.76])
SD_UNKNOWN = 600.0  # rad/s, the sd entry of an unrevealed or unmodelled spin component
# raw layout per frame: (t - t_d) / 0.25, x / 1.5, y / 0.76, (z - 0.15) / 0.3, valid
RAW_OFFSET = np.array([0.0, 0.0, 0.0, 0.15, 0.0])
RAW_SCALE = np.array([0.25, 1.5, 0.76, 0.3, 1.0])
SEEDS = range(6)
PREDICTOR_MODES = ("adaptive", "paper", "fixed", "poly", "learned")


def _f32_tol(obs, scale):
    """float32 rounding of each (value - offset) / scale entry, as a tolerance on the decoded value."""
    return 1e-7 * scale * np.maximum(1.0, np.abs(obs))


def _decode(obs):
    return obs.astype(float) * SCALE + OFFSET


class Envs:
    """One env per (id, config) for the whole module."""

    def __init__(self):
        self._envs = {}

    def get(self, env_id, **kw):
        key = (env_id, repr(sorted(kw.items())))
        if key not in self._envs:
            self._envs[key] = gym.make(env_id, **kw)
        return self._envs[key]

    def close(self):
        for e in self._envs.values():
            e.close()


@pytest.fixture(scope="module")
def envs():
    e = Envs()
    yield e
    e.close()


def _late_start_serve(envs, x_start=-1.1):
    """A legal serve (seed 0's paper serve) started from where its flight passes x = x_start: with decision_x =
    -1.2 its first frame is the decision frame, so only one frame is seen."""
    env = envs.get("PingPong-v0", obs_mode="oracle")
    env.reset(seed=0)
    tr = env.unwrapped.episode.traj_in
    i = int(np.nonzero(tr.pos[:, 0] >= x_start)[0][0])
    return Serve(tr.pos[i].copy(), tr.vel[i].copy(), tr.spin[i].copy())


def _check_target(obs, target):
    """The last two entries decode to the episode's target (x, y) [m]."""
    dec = _decode(obs) if len(obs) == len(SCALE) else None
    if dec is None:  # raw
        dec_t = obs[-2:].astype(float) * SCALE[16:18] + OFFSET[16:18]
    else:
        dec_t = dec[16:18]
    np.testing.assert_allclose(dec_t, target, atol=1e-6)


def _check_against_prediction(obs, pred, t_d):
    """obs[0:3] / obs[3:10] decode to the prediction's bounce / hit, or are exactly zero without them; obs[10:16]
    to the hit's spin and the estimate's sd (zeros and the unknown sd without a spin model)."""
    dec = _decode(obs)
    tol = _f32_tol(obs, SCALE)
    b = pred.bounce if pred.ready else None
    h = pred.hit if pred.ready else None
    if b is None:
        assert np.all(obs[0:3] == 0.0), obs
    else:
        want = [b.pos[0], b.pos[1], b.t - t_d]
        assert np.all(np.abs(dec[0:3] - want) <= tol[0:3]), (dec[0:3], want)
    if h is None:
        assert np.all(obs[3:10] == 0.0), obs
    else:
        want = [h.pos[1], h.pos[2], *h.vel, h.t - t_d, 1.0]
        assert np.all(np.abs(dec[3:10] - want) <= tol[3:10]), (dec[3:10], want)
        assert obs[9] == 1.0
    if h is None or h.spin is None:
        assert np.all(obs[10:13] == 0.0) and np.all(dec[13:16] == pytest.approx(SD_UNKNOWN))
    else:
        assert np.all(np.abs(dec[10:13] - h.spin) <= tol[10:13]), (dec[10:13], h.spin)
        sd = np.where(np.isfinite(pred.spin_sd), np.minimum(pred.spin_sd, SD_UNKNOWN), SD_UNKNOWN)
        assert np.all(np.abs(dec[13:16] - sd) <= tol[13:16]), (dec[13:16], pred.spin_sd)
    return b is not None, h is not None


@pytest.mark.parametrize("mode", PREDICTOR_MODES)
def test_predictor_observation_is_the_predictors_answer(envs, mode):
    """Decoded observation = a fresh predictor's answer for the seen frames, with the bounce ahead (default
    decision plane) and without it (decision at x = 1.2 m, after the bounce), and all zeros when it is not
    ready (one frame seen)."""
    cases = {"bounce": 0, "no_bounce": 0, "hit": 0, "no_hit": 0}
    late = _late_start_serve(envs)
    runs = [(dx, seed, None) for dx in (-0.3, 1.2) for seed in SEEDS] + [(-1.2, 0, late)]
    for dx, seed, serve in runs:
        env = envs.get("PingPong-v0", obs_mode=mode, config=TaskConfig(decision_x=dx))
        assert env.unwrapped.obs_mode == mode
        obs, info = env.reset(seed=seed, options=None if serve is None else {"serve": serve})
        ep = env.unwrapped.episode
        _check_target(obs, info["target"])
        p = make_predictor(mode, hit_plane_x=env.unwrapped.config.hit_plane_x)
        for t, xyz in zip(ep.seen_t, ep.seen_pos):
            p.update(float(t), np.asarray(xyz))
        pred = p.predict()
        assert np.all(np.abs(obs) < 10.0)  # nothing clipped: every entry decodes
        has_b, has_h = _check_against_prediction(obs, pred, ep.t_d)
        cases["bounce" if has_b else "no_bounce"] += 1
        cases["hit" if has_h else "no_hit"] += 1
        if serve is not None:
            assert ep.n_seen == 1 and not pred.ready and np.all(obs[:13] == 0.0)
        if dx == 1.2:
            assert not has_b  # the ball bounced before the decision: no bounce ahead
    assert min(cases.values()) >= 1, cases


def _bisect_crossing(traj, x_plane):
    """(t, pos, vel) of the first crossing of x = x_plane, by bisection on traj.at (1 ms scan, then 60 halvings)."""
    ts = np.arange(traj.t[0], traj.t[-1], 0.001)
    xs = traj.at(ts)[0][:, 0]
    idx = np.nonzero((xs[:-1] < x_plane) & (xs[1:] >= x_plane))[0]
    if len(idx) == 0:
        return None
    a, b = ts[idx[0]], ts[idx[0] + 1]
    for _ in range(60):
        m = 0.5 * (a + b)
        if traj.at(m)[0][0, 0] < x_plane:
            a = m
        else:
            b = m
    p, v, w = traj.at(b)
    return b, p[0], v[0], w[0]


def _check_oracle(obs, ep, x_plane):
    dec = _decode(obs)
    tol = _f32_tol(obs, SCALE)
    bounce = next((e for e in ep.traj_in.events if e.kind == "table" and e.t > ep.t_d), None)
    cross = _bisect_crossing(ep.traj_in, x_plane)
    if bounce is None:
        assert np.all(obs[0:3] == 0.0)
    else:
        want = [bounce.pos[0], bounce.pos[1], bounce.t - ep.t_d]
        assert np.all(np.abs(dec[0:3] - want) <= tol[0:3] + 1e-9), (dec[0:3], want)
    if cross is None:
        assert np.all(obs[3:13] == 0.0)
    else:
        t, p, v, w = cross
        assert p[0] == pytest.approx(x_plane, abs=1e-9)
        want = [p[1], p[2], *v, t - ep.t_d, 1.0, *w, 0.0, 0.0, 0.0]
        assert np.all(np.abs(dec[3:16] - want) <= tol[3:16] + 1e-6), (dec[3:16], want)
    _check_target(obs, ep.target)
    return bounce is not None, cross is not None


@pytest.mark.parametrize("dx, x_plane", [(-0.3, 1.5), (1.2, 1.5), (-0.3, 1.7)])
@pytest.mark.parametrize("serve", ["paper", "mixed"])
def test_oracle_observation_is_the_true_flight(envs, dx, x_plane, serve):
    env = envs.get("PingPong-v0", obs_mode="oracle", config=TaskConfig(decision_x=dx, hit_plane_x=x_plane, serve=serve))
    for seed in SEEDS:
        obs, _ = env.reset(seed=seed)
        ep = env.unwrapped.episode
        assert np.all(np.abs(obs) < 10.0)
        has_b, has_h = _check_oracle(obs, ep, x_plane)
        assert has_h and has_b == (dx < 0)  # legal serves cross the hit plane; at x = 1.2 they have bounced


def test_oracle_without_a_hit_plane_crossing_and_clipping(envs):
    """A legal serve dropped near the side line bounces once and falls to the floor before x = 1.5: bounce
    entries set, hit entries and valid zero. A serve thrown up high bounces 1.9 s after the decision: the
    bounce-time entry (1.9 - 0.15) / 0.15 > 10 is clipped to the Box bound 10. (Both need reach_hit_plane=False:
    by default a serve that does not reach the hit plane is refused.)"""
    env = envs.get("PingPong-v0", obs_mode="oracle", config=TaskConfig(reach_hit_plane=False))
    obs, _ = env.reset(seed=0, options={"serve": Serve(np.array([0.9, 0.3, 0.25]), np.array([0.3, 1.2, 0.0]))})
    ep = env.unwrapped.episode
    assert _check_oracle(obs, ep, 1.5) == (True, False)
    assert obs[9] == 0.0 and np.all(obs[3:13] == 0.0) and obs[0] != 0.0

    obs, _ = env.reset(seed=0, options={"serve": Serve(np.array([0.7, 0.74, 0.3]), np.array([0.15, 0.0, 12.0]))})
    ep = env.unwrapped.episode
    bounce = next(e for e in ep.traj_in.events if e.kind == "table")
    assert (bounce.t - ep.t_d - 0.15) / 0.15 > 10.0
    assert obs[2] == 10.0
    dec = _decode(obs)
    assert dec[0] == pytest.approx(bounce.pos[0], abs=1e-6) and dec[1] == pytest.approx(bounce.pos[1], abs=1e-6)
    assert np.all(obs[3:13] == 0.0)


def test_a_serve_that_does_not_reach_the_hit_plane_is_refused(envs):
    """With the default reach_hit_plane=True the serve dropped near the side line (it falls to the floor before
    x = 1.5) is refused naming the rule, and drawn serves all cross the hit plane at vx >= 1 m/s (sidespin's curve
    included)."""
    env = envs.get("PingPong-v0", obs_mode="oracle")
    with pytest.raises(ValueError, match="reach the hit plane x = 1.5 m moving through it at vx >= 1.0 m/s"):
        env.reset(seed=0, options={"serve": Serve(np.array([0.9, 0.3, 0.25]), np.array([0.3, 1.2, 0.0]))})
    side = envs.get("PingPong-v0", obs_mode="oracle", serve="sidespin")
    for seed in SEEDS:
        obs, _ = side.reset(seed=seed)
        cross = _bisect_crossing(side.unwrapped.episode.traj_in, 1.5)
        assert cross is not None and cross[2][0] >= 1.0 and obs[9] == 1.0


def _expected_raw(ep, k):
    """K x 5 from the frames arrived by t_d (selected here from the arrival times), oldest first, zeros in front."""
    fr = ep.frames
    seen = np.nonzero(fr.arrival <= ep.t_d)[0]
    last = seen[-k:]
    out = np.zeros((k, 5))
    for slot, i in zip(range(k - len(last), k), last):
        x, y, z = fr.pos[i]
        out[slot] = [(fr.t[i] - ep.t_d) / 0.25, x / 1.5, y / 0.76, (z - 0.15) / 0.3, 1.0]
    return out, len(last)


@pytest.mark.parametrize("k", [3, 64])
def test_raw_observation_is_the_last_k_frames(envs, k):
    env = envs.get("PingPong-v0", obs_mode="raw", raw_frames=k)
    assert env.observation_space.shape == (5 * k + 2,)
    for seed in SEEDS:
        obs, info = env.reset(seed=seed)
        ep = env.unwrapped.episode
        _check_target(obs, info["target"])
        o = obs[:-2].reshape(k, 5)
        want, n = _expected_raw(ep, k)
        assert n == min(k, info["frames_seen"])
        assert np.all(np.abs(o - want) <= 1e-7 * np.maximum(1.0, np.abs(o))), np.abs(o - want).max()
        assert np.all(o[: k - n] == 0.0)  # padding in front
        assert np.all(np.diff(o[k - n :, 0]) > 0)  # oldest first
        assert o[-1, 4] == 1.0 and o[-1, 0] == pytest.approx(0.0, abs=1e-9)  # newest = the decision frame at t_d
        if k == 64:
            assert n < 64 and o[0, 4] == 0.0  # padding appears
        else:
            assert n == 3


def test_raw_observation_with_one_frame_seen(envs):
    env = envs.get("PingPong-v0", obs_mode="raw", raw_frames=8, config=TaskConfig(decision_x=-1.2))
    obs, _ = env.reset(seed=0, options={"serve": _late_start_serve(envs)})
    o = obs[:-2].reshape(8, 5)
    want, n = _expected_raw(env.unwrapped.episode, 8)
    assert n == 1 and np.all(o[:7] == 0.0) and o[7, 4] == 1.0
    assert np.all(np.abs(o - want) <= 1e-7 * np.maximum(1.0, np.abs(o)))


def test_decision_time_and_seen_frames_with_latency(envs):
    """t_d = arrival of the first frame measured at or beyond decision_x; seen = frames arrived by t_d. With 20 ms
    latency the newest seen frame was captured 20 ms before t_d (raw time entry -0.02 / 0.25)."""
    lat = 0.02
    env = envs.get("PingPong-v0", obs_mode="raw", raw_frames=4, config=TaskConfig(camera=CameraConfig(latency=lat)))
    for seed in SEEDS:
        obs, info = env.reset(seed=seed)
        ep = env.unwrapped.episode
        fr = ep.frames
        first = int(np.nonzero(fr.pos[:, 0] >= -0.3)[0][0])
        assert ep.t_d == pytest.approx(fr.t[first] + lat, abs=1e-12)
        assert info["decision_time"] == ep.t_d
        assert np.array_equal(ep.seen_t, fr.t[fr.arrival <= ep.t_d])
        assert np.all(fr.pos[:first, 0] < -0.3)
        o = obs[:-2].reshape(4, 5)
        assert o[-1, 0] == pytest.approx(-lat / 0.25, abs=1e-7)
        want, _ = _expected_raw(ep, 4)
        assert np.all(np.abs(o - want) <= 1e-7 * np.maximum(1.0, np.abs(o)))


def test_the_predictors_filters_take_the_cameras_noise():
    """A 10 mm camera: the adaptive and fixed predictors' Kalman filters are set to its noise (their default 3 mm is
    the least they assume), and the adaptive hit point at the decision stays near the truth, where a predictor
    left at 3 mm and fed the same frames gates most of them as outliers."""
    warnings.simplefilter("ignore", RuntimeWarning)
    env = gym.make("PingPong-v0", config={"camera.noise_std": 0.01})
    assert env.unwrapped.predictor.filter.config.meas_sigma == 0.01
    assert env.unwrapped.predictor.ball.config.meas_sigma == 0.01
    assert (
        gym.make(
            "PingPong-v0", obs_mode="fixed", config={"camera.noise_std": 0.01}
        ).unwrapped.predictor.filter.config.meas_sigma
        == 0.01
    )
    assert (
        gym.make("PingPong-v0", config={"camera.noise_std": 0.001}).unwrapped.predictor.filter.config.meas_sigma
        == 0.003
    )
    matched, default = [], []
    for seed in range(8):
        _, info = env.reset(seed=10000 + seed)
        ep = env.unwrapped.episode
        _, _, _, _, info = env.step(np.zeros(6, np.float32))
        matched.append(info["prediction_error_m"])
        p = make_predictor("adaptive", hit_plane_x=env.unwrapped.config.hit_plane_x)
        for t, xyz in zip(ep.seen_t, ep.seen_pos):
            p.update(float(t), np.asarray(xyz))
        h = p.predict().hit
        default.append(np.inf if h is None else float(np.linalg.norm(h.pos - ep.truth.hit_pos)))
    assert np.median(matched) < 0.03, matched
    assert np.median(default) > 3 * np.median(matched), (default, matched)
