"""The stroke machinery end to end: the scripted controller returns paper serves; the short stroke window
changes no outcome compared with simulating the arm's motors for the whole swing."""

import dataclasses
import warnings

import gymnasium as gym
import numpy as np
import pytest

import pingpong_env  # noqa: F401
from pingpong_env.scripted import ScriptedController
from pingpong_env.task import TaskConfig

warnings.filterwarnings("ignore", category=RuntimeWarning)


@pytest.mark.parametrize("env_id", ["PingPongOracle-v0", "PingPong-v0"])  # true state; adaptive predictor
def test_scripted_controller_returns_most_paper_serves(env_id):
    env = gym.make(env_id, serve="paper")
    ctl = ScriptedController(env)
    outcomes = []
    for seed in range(100):
        obs, _ = env.reset(seed=1000 + seed)
        _, _, _, _, info = env.step(ctl.act(obs))
        outcomes.append(info["outcome"])
    env.close()
    rate = outcomes.count("return") / len(outcomes)
    assert rate >= 0.80, (rate, {o: outcomes.count(o) for o in set(outcomes)})


def test_zero_speed_paddle_off_the_ball_path_misses():
    env = gym.make("PingPongOracle-v0")
    obs, _ = env.reset(seed=4)
    a = np.zeros(6, np.float32)
    a[2] = -1.0  # 15 cm below the ball: the blade (7.5 cm radius) cannot touch it
    _, r, _, _, info = env.step(a)
    assert not info["hit"] and info["outcome"] in ("miss", "double_bounce") and info["closest_m"] > 0.03
    assert r == info["reward_terms"]["miss_distance"] < 0
    env.close()


def test_stroke_window_matches_full_motor_simulation():
    short = gym.make("PingPongOracle-v0")
    full = gym.make("PingPongOracle-v0", config=dataclasses.replace(TaskConfig(), full_physics=True))
    ctl = ScriptedController(short)
    for seed in range(6):
        o1, _ = short.reset(seed=seed)
        o2, _ = full.reset(seed=seed)
        a = ctl.act(o1)
        _, _, _, _, i1 = short.step(a)
        _, _, _, _, i2 = full.step(a)
        assert i1["outcome"] == i2["outcome"] and i1["hit"] == i2["hit"]
        assert i2["physics_steps"] > 3 * i1["physics_steps"]
        if i1["hit"]:
            assert abs(i1["landing_error_m"] - i2["landing_error_m"]) < 0.05
    short.close()
    full.close()


def test_scripted_config_rejects_unknown_drag_mode_and_empty_flight_time_range():
    from pingpong_env.scripted import ScriptedConfig

    with pytest.raises(ValueError, match="drag must be 'lob', 'always' or 'never', got 'lobs'"):
        ScriptedConfig(drag="lobs")
    with pytest.raises(ValueError, match="flight_time <= max_flight_time"):
        ScriptedConfig(flight_time=0.8, max_flight_time=0.6)
