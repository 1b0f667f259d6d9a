"""Gymnasium/SB3 API of the hitting environments: env checkers, bad actions, episode end, close."""

import warnings

import gymnasium as gym
import numpy as np
import pybullet as pb
import pytest

import pingpong_env  # noqa: F401
from pingpong_env.observations import OBS_MODES

warnings.filterwarnings("ignore", category=RuntimeWarning)


@pytest.mark.parametrize("obs_mode", OBS_MODES)
def test_checkers_pass_for_every_obs_mode(obs_mode):
    from gymnasium.utils.env_checker import check_env
    from stable_baselines3.common.env_checker import check_env as sb3_check_env

    env = gym.make("PingPong-v0", obs_mode=obs_mode)
    assert env.unwrapped.obs_mode == obs_mode
    check_env(env.unwrapped, skip_render_check=True)
    sb3_check_env(env.unwrapped, warn=True)
    env.close()


def test_obs_mode_and_serve_kwargs():
    env = gym.make("PingPong-v0", obs_mode="raw", serve="mixed")
    assert env.unwrapped.obs_mode == "raw" and env.unwrapped.config.serve == "mixed"
    assert env.observation_space.shape == (42,)
    env.close()
    with pytest.raises(ValueError, match="obs_mode"):
        gym.make("PingPong-v0", obs_mode="bogus")
    with pytest.raises(ValueError, match="serve preset"):
        gym.make("PingPong-v0", serve="bogus")


@pytest.fixture(scope="module")
def env():
    e = gym.make("PingPong-v0", obs_mode="oracle")
    yield e
    e.close()


def test_info_keys_and_outcome(env):
    obs, info = env.reset(seed=3)
    assert env.observation_space.contains(obs)
    _, reward, terminated, truncated, info = env.step(np.zeros(6, np.float32))
    assert terminated and not truncated
    assert info["outcome"] in ("return", "net", "out", "miss", "double_bounce")
    assert isinstance(info["hit"], bool) and isinstance(info["landing_error_m"], float)
    # the reward's value per outcome is checked against the documented formula in test_env_reward.py
    assert set(info["reward_terms"]) == {"return", "hit", "landing", "miss_distance"}
    assert -0.3 <= reward <= 1.7
    if not info["hit"]:
        assert np.isnan(info["landing_error_m"])


def test_out_balls_land_on_the_plane_of_the_playing_surface():
    """A ball hit past the table ends where it comes down through the playing surface's plane (centre height r)
    outside the table, and its landing error is measured from there: no table contact and no floor in between."""
    from pingpong_env.world.scene import BALL_RADIUS, HALF_WIDTH, ROBOT_END_X, TABLE_Z

    env = gym.make("PingPong-v0")
    rng = np.random.default_rng(5)
    outs = 0
    for seed in range(40):
        env.reset(seed=seed)
        _, _, _, _, info = env.step(rng.uniform(-0.3, 0.3, 6).astype(np.float32))
        r = env.unwrapped.last_result
        if info["outcome"] != "out" or r.traj_after.stop_reason != "off_table":
            continue
        outs += 1
        x, y, z = r.landing
        assert z == pytest.approx(TABLE_Z + BALL_RADIUS, abs=1e-9)
        assert abs(x) > ROBOT_END_X + BALL_RADIUS or abs(y) > HALF_WIDTH + BALL_RADIUS
        assert not [e for e in r.traj_after.events if e.kind in ("table", "floor")]
        tx, ty = info["target"]
        assert info["landing_error_m"] == pytest.approx(np.hypot(x - tx, y - ty), abs=1e-12)
    env.close()
    assert outs >= 5


@pytest.mark.parametrize("bad", [np.full(6, np.nan), np.array([0, 0, 0, np.inf, 0, 0]), np.zeros(5), np.zeros((2, 6))])
def test_bad_actions_raise_clear_errors(env, bad):
    env.reset(seed=0)
    with pytest.raises(ValueError, match="action"):
        env.step(bad)


def test_out_of_bounds_action_is_clipped_and_reported(env):
    env.reset(seed=0)
    _, _, _, _, info = env.step(np.array([0, 0, 0, 0, 0, 5.0]))
    assert info["action_clipped"] is True
    env.reset(seed=0)
    _, _, _, _, info = env.step(np.zeros(6))
    assert info["action_clipped"] is False


def test_step_after_end_raises(env):
    env.reset(seed=1)
    env.step(np.zeros(6))
    with pytest.raises(RuntimeError, match="reset"):
        env.step(np.zeros(6))


def test_close_disconnects_the_client():
    e = gym.make("PingPong-v0", obs_mode="oracle")
    cid = e.unwrapped.task.world.client.id
    assert pb.isConnected(physicsClientId=cid)
    e.close()
    assert not pb.isConnected(physicsClientId=cid)
    e.close()  # idempotent


def test_rgb_array_render_gives_frames():
    e = gym.make("PingPong-v0", obs_mode="oracle", render_mode="rgb_array", render_size=(64, 48))
    e.reset(seed=0)
    e.step(np.zeros(6))
    img = e.render()
    assert img.shape == (48, 64, 3) and img.dtype == np.uint8 and img.std() > 0
    assert len(e.unwrapped.frames) > 10
    e.close()
