"""Action -> paddle command mapping (the table in ``pingpong_env.observations``), written out here from the
docstring and checked on the function and through the environment (the command the stroke planner receives).

==  ==========================  =====================  ===========================
ch  meaning                     predictor / oracle     raw and no-hit fallback
==  ==========================  =====================  ===========================
0   contact time                t_hit + 0.05 a         t_d + 0.35 + 0.25 a [s]
1   contact y                   y_hit + 0.20 a         0.75 a [m]
2   contact z                   z_hit + 0.15 a         0.15 + 0.35 a [m]
3   face pitch p                60 deg * a             same
4   face yaw y                  60 deg * a             same
5   paddle speed                2 (a + 1) m/s          same
==  ==========================  =====================  ===========================

normal n = (-cos p cos y, sin y cos p, sin p); contact x = the hit plane."""

import math
import warnings

import gymnasium as gym
import numpy as np
import pytest

import pingpong_env  # noqa: F401
from pingpong_env.observations import ActionScale, HitEstimate, action_to_command
from pingpong_env.task import TaskConfig
from pingpong_env.world.flight import Serve

warnings.filterwarnings("ignore", category=RuntimeWarning)

DEG60 = math.radians(60.0)
OFFSET = np.array([0.7, 0.0, 0.15, 0.0, 0.15, 4.0, 0.0, 0.0, 0.35, 0.0])
SCALE = np.array([0.7, 0.76, 0.15, 0.76, 0.3, 3.0, 2.0, 3.0, 0.2, 1.0])


def _expected(a, hit, t_d, x_plane):
    """(t, pos, normal, speed) from the table; hit = (t_hit, y_hit, z_hit) or None for the fallback."""
    a = np.clip(np.asarray(a, float), -1.0, 1.0)
    if hit is not None:
        t_hit, y_hit, z_hit = hit
        t, y, z = t_hit + 0.05 * a[0], y_hit + 0.20 * a[1], z_hit + 0.15 * a[2]
    else:
        t, y, z = t_d + 0.35 + 0.25 * a[0], 0.75 * a[1], 0.15 + 0.35 * a[2]
    p, yw = DEG60 * a[3], DEG60 * a[4]
    n = np.array([-math.cos(p) * math.cos(yw), math.sin(yw) * math.cos(p), math.sin(p)])
    return t, np.array([x_plane, y, z]), n, 2.0 * (a[5] + 1.0)


def _actions(rng, n=12):
    corners = [np.zeros(6), np.ones(6), -np.ones(6), np.array([1, -1, 1, -1, 1, -1.0])]
    return corners + [rng.uniform(-1, 1, 6) for _ in range(n)]


def _assert_command(got, want, tol=1e-12):
    t, pos, n, speed = got
    wt, wpos, wn, wspeed = want
    assert t == pytest.approx(wt, abs=tol)
    np.testing.assert_allclose(pos, wpos, rtol=0, atol=tol)
    np.testing.assert_allclose(n, wn, rtol=0, atol=max(tol, 1e-12))
    assert speed == pytest.approx(wspeed, abs=tol)


def test_mapping_function_predictor_and_fallback():
    rng = np.random.default_rng(0)
    est = HitEstimate(np.array([0.4, 0.1, 0.02]), 0.33, np.array([1.5, -0.21, 0.18]), np.array([4.5, -0.3, -1.0]), 0.61)
    no_hit = HitEstimate(np.array([0.4, 0.1, 0.02]), 0.33, None, None, None)
    for a in _actions(rng):
        _assert_command(action_to_command(a, est, 0.2, 1.5, ActionScale()), _expected(a, (0.61, -0.21, 0.18), 0.2, 1.5))
        for e in (None, no_hit):  # raw mode, and a predictor without a hit: the nominal point
            _assert_command(action_to_command(a, e, 0.2, 1.7, ActionScale()), _expected(a, None, 0.2, 1.7))


def test_channel_meanings():
    """+pitch opens the face upward, +yaw turns it to +y, (0, 0) faces the opponent (-x); speed 0..4 m/s; the
    normal is a unit vector."""

    def cmd(a):
        return action_to_command(np.asarray(a, float), None, 0.0, 1.5, ActionScale())

    assert np.allclose(cmd([0, 0, 0, 0, 0, 0])[2], [-1, 0, 0])
    assert cmd([0, 0, 0, 1, 0, 0])[2][2] == pytest.approx(math.sin(DEG60))
    assert cmd([0, 0, 0, -1, 0, 0])[2][2] == pytest.approx(-math.sin(DEG60))
    assert cmd([0, 0, 0, 0, 1, 0])[2][1] == pytest.approx(math.sin(DEG60))
    assert cmd([0, 0, 0, 0, -1, 0])[2][1] == pytest.approx(-math.sin(DEG60))
    assert cmd([0, 0, 0, 0, 0, -1])[3] == 0.0 and cmd([0, 0, 0, 0, 0, 1])[3] == 4.0
    rng = np.random.default_rng(1)
    for a in _actions(rng):
        assert np.linalg.norm(cmd(a)[2]) == pytest.approx(1.0, abs=1e-12)


def _planned(env):
    c = env.unwrapped.last_result.plan.command
    return c.t, c.pos, c.normal, c.speed


@pytest.fixture(scope="module")
def envs():
    made = {}

    def get(env_id, **kw):
        key = (env_id, repr(sorted(kw.items())))
        if key not in made:
            made[key] = gym.make(env_id, **kw)
        return made[key]

    yield get
    for e in made.values():
        e.close()


@pytest.mark.parametrize("obs_mode", ["oracle", "adaptive", "poly", "raw"])
def test_env_sends_the_mapped_command_to_the_stroke(envs, obs_mode):
    """The command in the stroke plan = the table applied to the action, relative to the predicted hit decoded
    from the observation (float32: 1e-6 tolerance), or to the nominal point in raw mode; out-of-range actions are
    clipped first."""
    env = envs("PingPong-v0", obs_mode=obs_mode)
    rng = np.random.default_rng(2)
    for seed in range(4):
        a = rng.uniform(-1, 1, 6) if seed < 3 else np.array([1.5, -2.0, 3.0, -1.2, 1.7, 9.0])
        obs, info = env.reset(seed=seed)
        t_d = info["decision_time"]
        if env.unwrapped.obs_mode == "raw":
            hit = None
        else:
            dec = obs[:10].astype(float) * SCALE + OFFSET
            assert dec[9] == 1.0
            hit = (t_d + dec[8], dec[3], dec[4])
        _, _, _, _, step_info = env.step(a.astype(np.float32))
        assert step_info["action_clipped"] == bool(np.any(np.abs(a) > 1))
        _assert_command(_planned(env), _expected(a.astype(np.float32), hit, t_d, 1.5), tol=1e-6)


def test_no_hit_prediction_falls_back_to_the_nominal_point(envs):
    """PingPong-v0 with only one frame seen (decision plane x = -1.2, serve started at x = -1.1): no hit predicted
    (valid = 0), so the command uses the raw mode's nominal point."""
    ref = envs("PingPong-v0", obs_mode="oracle")
    ref.reset(seed=0)
    tr = ref.unwrapped.episode.traj_in
    i = int(np.nonzero(tr.pos[:, 0] >= -1.1)[0][0])
    serve = Serve(tr.pos[i].copy(), tr.vel[i].copy(), tr.spin[i].copy())
    env = envs("PingPong-v0", config=TaskConfig(decision_x=-1.2))
    a = np.array([0.3, -0.4, 0.5, 0.2, -0.6, 0.1], np.float32)
    obs, info = env.reset(seed=0, options={"serve": serve})
    assert obs[9] == 0.0
    env.step(a)
    _assert_command(_planned(env), _expected(a, None, info["decision_time"], 1.5), tol=1e-12)


def test_contact_x_is_the_configured_hit_plane(envs):
    """hit_plane_x = 1.7: the raw command's x is 1.7, and the oracle's y/z/t are relative to the crossing of
    x = 1.7 (decoded from its observation)."""
    cfg = TaskConfig(hit_plane_x=1.7)
    a = np.array([0.2, 0.1, -0.3, 0.0, 0.4, -0.5], np.float32)
    raw = envs("PingPong-v0", obs_mode="raw", config=cfg)
    _, info = raw.reset(seed=5)
    raw.step(a)
    _assert_command(_planned(raw), _expected(a, None, info["decision_time"], 1.7))
    orc = envs("PingPong-v0", obs_mode="oracle", config=cfg)
    obs, info = orc.reset(seed=5)
    dec = obs[:10].astype(float) * SCALE + OFFSET
    orc.step(a)
    _assert_command(
        _planned(orc),
        _expected(a, (info["decision_time"] + dec[8], dec[3], dec[4]), info["decision_time"], 1.7),
        tol=1e-6,
    )
    assert orc.unwrapped.estimate.hit_pos[0] == pytest.approx(1.7, abs=1e-9)
