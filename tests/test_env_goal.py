"""``PingPongGoal-v0``: the GoalEnv interface (dict observation, ``compute_reward``) against the base env's own
episode, the reward's formula recomputed here, and stable-baselines3's ``HerReplayBuffer`` training on it
unchanged (its relabelled rewards are the env's ``compute_reward`` of the relabelled goals)."""

import math
import warnings

import gymnasium as gym
import numpy as np
import pytest

import pingpong_env  # noqa: F401
from policies.scripted import ScriptedController

warnings.filterwarnings("ignore", category=RuntimeWarning)

HALF_LENGTH, HALF_WIDTH, R = 1.37, 0.7625, 0.02


def _reward(ag, dg):
    """The class docstring's formula with the default weights: 0.2 + 1.0 [on the opponent's half] +
    0.5 exp(-(d / 0.5)^2) for a landing, -0.3 without one (achieved goal (5, 5))."""
    if abs(ag[0]) >= 5 - 1e-6 or abs(ag[1]) >= 5 - 1e-6:
        return -0.3
    on_half = -(HALF_LENGTH + R) <= ag[0] < 0 and abs(ag[1]) <= HALF_WIDTH + R
    d = math.hypot(ag[0] - dg[0], ag[1] - dg[1])
    return 0.2 + 1.0 * on_half + 0.5 * math.exp(-((d / 0.5) ** 2))


@pytest.fixture(scope="module")
def goal_env():
    env = gym.make("PingPongGoal-v0")
    yield env
    env.close()


def test_goal_observation_is_the_base_observation_split(goal_env):
    base = gym.make("PingPong-v0")
    try:
        space = goal_env.observation_space
        assert isinstance(space, gym.spaces.Dict)
        assert space["observation"].shape == (16,) and space["desired_goal"].shape == (2,)
        for seed in range(3):
            g, gi = goal_env.reset(seed=seed)
            o, oi = base.reset(seed=seed)
            assert space.contains(g)
            np.testing.assert_array_equal(g["observation"], o[:-2])
            np.testing.assert_allclose(g["desired_goal"], oi["target"], atol=1e-6)
            np.testing.assert_array_equal(g["achieved_goal"], [5.0, 5.0])  # nothing has landed yet
    finally:
        base.close()


def test_step_reward_is_compute_reward_of_the_landing(goal_env):
    """Scripted and perturbed strokes: the achieved goal is the landing (x, y) of a hit ball that landed, else
    (5, 5); the reward is the formula above, equals compute_reward (single and batched), and equals the base
    task's reward for every hit that landed (the two differ only for misses, by the miss shaping)."""
    ctl = ScriptedController(goal_env)
    rng = np.random.default_rng(0)
    ags, dgs, rs, kinds = [], [], [], set()
    for seed in range(16):
        g, _ = goal_env.reset(seed=seed)
        a = ctl.act(goal_env.unwrapped._obs)  # the flat observation the dict one was split from
        if seed % 2:
            a = np.clip(a + rng.uniform(-0.6, 0.6, 6), -1, 1).astype(np.float32)
        g2, r, term, _, info = goal_env.step(a)
        assert term
        if info["hit"] and info["landing"] is not None:
            np.testing.assert_allclose(g2["achieved_goal"], info["landing"][:2], atol=1e-6)
            assert r == pytest.approx(info["task_reward"], abs=1e-6)
            assert (info["outcome"] == "return") == (r > 1.0)
        else:
            np.testing.assert_array_equal(g2["achieved_goal"], [5.0, 5.0])
        assert r == pytest.approx(_reward(g2["achieved_goal"], g2["desired_goal"]), abs=1e-6)
        assert goal_env.unwrapped.compute_reward(g2["achieved_goal"], g2["desired_goal"], info) == pytest.approx(r)
        ags.append(g2["achieved_goal"])
        dgs.append(g2["desired_goal"])
        rs.append(r)
        kinds.add(info["outcome"])
    assert "return" in kinds and len(kinds) >= 2
    batch = goal_env.unwrapped.compute_reward(np.array(ags), np.array(dgs), [{}] * len(ags))
    np.testing.assert_allclose(batch, rs, atol=1e-6)
    # relabelled to its own landing, a returned ball earns the full landing term
    i = next(k for k, r in enumerate(rs) if r > 1.0)
    assert goal_env.unwrapped.compute_reward(ags[i], ags[i], {}) == pytest.approx(1.7, abs=1e-6)


def test_her_replay_buffer_trains_on_it_unchanged():
    """SAC with HerReplayBuffer (SB3's documented settings: 4 sampled goals, 'future') learns for 120 steps, and
    the buffer's samples, relabelled or not, carry the reward compute_reward gives their goals."""
    from stable_baselines3 import SAC, HerReplayBuffer

    env = gym.make("PingPongGoal-v0")
    model = SAC(
        "MultiInputPolicy",
        env,
        replay_buffer_class=HerReplayBuffer,
        replay_buffer_kwargs=dict(n_sampled_goal=4, goal_selection_strategy="future"),
        buffer_size=1000,  # SB3's default 1e6 transitions take seconds to allocate
        learning_starts=40,
        batch_size=32,
        policy_kwargs=dict(net_arch=[32, 32]),
        seed=0,
        verbose=0,
    )
    model.learn(120)
    buf = model.replay_buffer
    assert buf.size() == 120
    data = buf.sample(256, env=None)
    ag = data.next_observations["achieved_goal"].cpu().numpy()
    dg = data.observations["desired_goal"].cpu().numpy()
    want = np.array([_reward(a, d) for a, d in zip(ag, dg)])
    np.testing.assert_allclose(data.rewards.cpu().numpy().ravel(), want, atol=1e-5)
    relabelled = np.linalg.norm(ag - dg, axis=1) < 1e-6
    assert relabelled.any() and (~relabelled).any()  # both kinds were checked
    env.close()
