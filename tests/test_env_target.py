"""Target-conditioned episodes: each episode's landing target is drawn from the configured region of the
opponent's half (or fixed, or given to ``reset``), shown in the observation and ``info``, and the landing error
is the distance from the landing point (recomputed here from the flight) to that target."""

import warnings

import gymnasium as gym
import numpy as np
import pytest

import pingpong_env  # noqa: F401
from pingpong_env.task import TaskConfig
from policies.scripted import ScriptedController

warnings.filterwarnings("ignore", category=RuntimeWarning)

TARGET_OFFSET, TARGET_SCALE = np.array([-0.7, 0.0]), np.array([0.7, 0.76])  # observations.py docstring table


def _decoded_target(obs):
    return obs[-2:].astype(float) * TARGET_SCALE + TARGET_OFFSET


@pytest.fixture(scope="module")
def oracle():
    env = gym.make("PingPong-v0", obs_mode="oracle")
    yield env
    env.close()


def test_targets_are_drawn_over_the_default_region_and_shown(oracle):
    """The default region is the opponent's half less 15 cm margins (x in [-1.22, -0.15], |y| <= 0.6125): 60
    episodes' targets lie in it and spread over it, the observation and info carry each one, and a seed
    reproduces its target."""
    ts = []
    for seed in range(60):
        obs, info = oracle.reset(seed=seed)
        t = np.array(info["target"])
        np.testing.assert_allclose(_decoded_target(obs), t, atol=1e-6)
        ts.append(t)
    ts = np.array(ts)
    assert np.all((ts[:, 0] >= -1.22) & (ts[:, 0] <= -0.15) & (np.abs(ts[:, 1]) <= 0.6125))
    assert np.ptp(ts[:, 0]) > 0.8 and np.ptp(ts[:, 1]) > 1.0  # spread over the region, not one point
    _, again = oracle.reset(seed=7)
    assert again["target"] == list(ts[7])


def test_targets_do_not_change_the_serves(oracle):
    """A seed plays the same serve and sees the same frames whether its target is drawn, fixed or given."""
    fixed = gym.make("PingPong-v0", obs_mode="oracle", config=TaskConfig(target=(-0.8, 0.0)))
    try:
        for seed in range(5):
            o1, i1 = oracle.reset(seed=seed)
            o2, i2 = fixed.reset(seed=seed)
            assert i1["serve"] == i2["serve"] and i2["target"] == [-0.8, 0.0]
            np.testing.assert_array_equal(o1[:-2], o2[:-2])
            o3, i3 = oracle.reset(seed=seed, options={"target": (-0.4, 0.5)})
            assert i3["serve"] == i1["serve"] and i3["target"] == [-0.4, 0.5]
            np.testing.assert_allclose(_decoded_target(o3), (-0.4, 0.5), atol=1e-6)
    finally:
        fixed.close()


def test_a_region_narrowed_to_a_strip_draws_inside_it():
    env = gym.make("PingPong-v0", obs_mode="oracle", config=TaskConfig(target_region=(-1.0, -0.9, 0.2, 0.3)))
    try:
        for seed in range(10):
            _, info = env.reset(seed=seed)
            x, y = info["target"]
            assert -1.0 <= x <= -0.9 and 0.2 <= y <= 0.3
    finally:
        env.close()


def test_landing_error_and_reward_measure_the_episodes_own_target(oracle):
    """The scripted controller aims at each episode's target: the landing error is |landing - target| (landing
    from the stroke result), and returned balls land near their own target, not near one fixed point."""
    ctl = ScriptedController(oracle)
    errs, spread = [], []
    for seed in range(12):
        obs, info = oracle.reset(seed=seed)
        _, _, _, _, out = oracle.step(ctl.act(obs))
        if out["outcome"] != "return":
            continue
        land = np.array(out["landing"][:2])
        assert out["landing_error_m"] == pytest.approx(float(np.linalg.norm(land - info["target"])), abs=1e-12)
        errs.append(out["landing_error_m"])
        spread.append(land)
    assert len(errs) >= 9
    assert np.median(errs) < 0.10  # each near its own target...
    assert np.ptp(np.array(spread), axis=0).max() > 0.5  # ...and the landings spread with the targets


def test_a_bad_target_is_refused_before_anything_is_simulated(oracle):
    oracle.reset(seed=1)
    before = oracle.unwrapped.episode
    for bad in [(0.3, 0.0), (-0.5, 0.8), (np.nan, 0.0), (-0.5,), [[-0.5, 0.0]]]:
        with pytest.raises(ValueError, match=r"on the opponent's half \(-1\.37 < x < 0, \|y\| <= 0\.7625\)"):
            oracle.reset(seed=0, options={"target": bad})
        with pytest.raises(ValueError, match=r"TaskConfig\.target must be 2 finite numbers"):
            TaskConfig(target=bad)
    assert oracle.unwrapped.episode is before
