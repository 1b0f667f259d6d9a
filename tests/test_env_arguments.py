"""Bad arguments to the environments: each a clear error naming the problem and the accepted values, raised
before anything changes; the environment still works afterwards."""

import warnings

import gymnasium as gym
import numpy as np
import pytest

import pingpong_env  # noqa: F401
from pingpong_env.world.flight import Serve

warnings.filterwarnings("ignore", category=RuntimeWarning)


@pytest.fixture(scope="module")
def env():
    e = gym.make("PingPong-v0", obs_mode="oracle")
    # gymnasium's PassiveEnvChecker (1.4) checks the first reset and step; if that first reset raises, its first
    # step fails on the missing reset data. A good episode first keeps the wrapper out of these tests.
    e.reset(seed=0)
    e.step(np.zeros(6, np.float32))
    yield e
    e.close()


@pytest.mark.filterwarnings("ignore:.*render_mode='bogus'")  # gymnasium's own warning before ours
def test_unknown_render_mode():
    with pytest.raises(ValueError, match=r"unknown render_mode 'bogus'; accepted: None, 'rgb_array', 'human'"):
        gym.make("PingPong-v0", render_mode="bogus")


@pytest.mark.parametrize("k", [0, 65, -1, 2.5, 8.0, "8", True, None])
def test_bad_raw_frames(k):
    with pytest.raises(ValueError, match=r"raw_frames must be an integer in \[1, 64\], got "):
        gym.make("PingPong-v0", obs_mode="raw", raw_frames=k)


@pytest.mark.parametrize("k", [1, 64, np.int64(8)])
def test_raw_frames_bounds_accepted(k):
    e = gym.make("PingPong-v0", obs_mode="raw", raw_frames=k)
    try:
        assert e.observation_space.shape == (5 * int(k) + 2,)
        obs, _ = e.reset(seed=0)
        assert obs.shape == (5 * int(k) + 2,)
    finally:
        e.close()


def test_reset_and_step_after_close():
    e = gym.make("PingPong-v0", obs_mode="oracle")
    e.reset(seed=0)
    e.close()
    with pytest.raises(RuntimeError, match=r"step\(\) on a closed environment.*make a new environment"):
        e.unwrapped.step(np.zeros(6, np.float32))
    with pytest.raises(RuntimeError, match=r"reset\(\) on a closed environment.*make a new environment"):
        e.unwrapped.reset(seed=0)
    with pytest.raises(RuntimeError, match=r"closed environment"):  # through gymnasium's wrappers too
        e.reset(seed=0)


ILLEGAL = {
    "into the floor": Serve(np.array([-1.5, 0.0, 0.3]), np.array([1.0, 0.0, -5.0])),
    "onto the opponent's half": Serve(np.array([-1.5, 0.0, 0.3]), np.array([2.0, 0.0, 0.0])),
    "over the whole table": Serve(np.array([-1.5, 0.0, 0.3]), np.array([12.0, 0.0, 1.0])),
}


@pytest.mark.parametrize("name", list(ILLEGAL))
def test_illegal_serve_option(env, name):
    with pytest.raises(ValueError, match=r"not legal: its first contact must be a bounce on the robot's half"):
        env.reset(seed=0, options={"serve": ILLEGAL[name]})
    obs, _ = env.reset(seed=0)  # still usable
    assert env.observation_space.contains(obs)


NOT_A_SERVE = r"reset option 'serve' must be a pingpong_env\.world\.flight\.Serve\(pos, vel, spin\) or None"


@pytest.mark.parametrize(
    "options, match",
    [
        ({"serve": "not a serve"}, NOT_A_SERVE),
        ({"serve": {"pos": [-1.5, 0, 0.3], "vel": [6, 0, 0]}}, r"reset option 'serve' must be a .*Serve"),
        ({"bogus": 1}, r"unknown reset option\(s\) \['bogus'\]; accepted: \['serve', 'target'\]"),
        ({"serve": None, "seed": 3}, r"unknown reset option\(s\) \['seed'\]; accepted: \['serve', 'target'\]"),
        ("serve", r"reset options must be None or a dict with keys \['serve', 'target'\]"),
        *[
            (
                {"target": bad},
                r"reset option 'target' must be 2 finite numbers \(x, y\) \[m\] on the opponent's half "
                r"\(-1\.37 < x < 0, \|y\| <= 0\.7625\)",
            )
            for bad in [(0.5, 0.0), (-0.8, 0.9), (np.nan, 0.0), (-0.8,), np.zeros((2, 2)), "a", (-1.37, 0.0)]
        ],
        ([("serve", None)], r"reset options must be None or a dict"),
    ],
)
def test_bad_reset_options(env, options, match):
    env.reset(seed=1)
    before = env.unwrapped.episode
    with pytest.raises(ValueError, match=match):
        env.reset(seed=0, options=options)
    assert env.unwrapped.episode is before  # refused before anything changed
    env.step(np.zeros(6, np.float32))  # the episode started before is still playable


def test_accepted_reset_options_and_an_exact_serve(env):
    o1, _ = env.reset(seed=7)
    o2, _ = env.reset(seed=7, options={})
    o3, _ = env.reset(seed=7, options={"serve": None})
    assert np.array_equal(o1, o2) and np.array_equal(o1, o3)
    drawn = env.unwrapped.episode
    replay = Serve(drawn.serve.pos.copy(), drawn.serve.vel.copy(), drawn.serve.spin.copy())
    _, info = env.reset(seed=3, options={"serve": replay})
    assert info["serve"] == replay.to_dict() and info["serve_draws"] == 1
    ep = env.unwrapped.episode
    np.testing.assert_array_equal(ep.traj_in.pos[0], replay.pos)
    np.testing.assert_array_equal(ep.traj_in.pos, drawn.traj_in.pos)  # the same flight as when it was drawn
