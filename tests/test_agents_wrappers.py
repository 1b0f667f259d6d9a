"""Training-side reward wrappers named by the YAML ``env_wrapper`` key."""

from __future__ import annotations

import math
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest
from test_agents_harness import ENV_ID  # registers the one-step test env

from agents.config import validate_hyperparams
from agents.wrappers import LandingShaping, apply_wrappers, parse_wrapper_spec


def test_landing_shaping_adds_the_closed_form_bell():
    base = gym.make(ENV_ID)
    env = apply_wrappers(gym.make(ENV_ID), [{"agents.wrappers.LandingShaping": {"weight": 0.8, "scale_m": 0.15}}])
    assert isinstance(env, LandingShaping)
    for seed, offset in ((0, 0.0), (1, 0.1), (2, 0.3)):
        o, _ = base.reset(seed=seed)
        o2, _ = env.reset(seed=seed)
        assert np.array_equal(o, o2)
        a = o - np.array([offset * np.sign(o[0]), 0.0], np.float32)
        _, r0, *_, info0 = base.step(a)
        _, r1, *_, info1 = env.step(a)
        expect = 0.8 * math.exp(-((offset / 0.15) ** 2))
        assert r1 - r0 == pytest.approx(expect, abs=1e-6) and info1["shaping"] == pytest.approx(expect, abs=1e-6)
        assert info1["outcome"] == info0["outcome"]  # what evaluation scores is untouched


def test_bad_wrapper_specs_are_named():
    with pytest.raises(ValueError, match=r"key 'env_wrapper': cannot import 'agents.wrappers.Nope'"):
        validate_hyperparams("sac", {"n_timesteps": 1, "policy": "MlpPolicy", "env_wrapper": "agents.wrappers.Nope"})
    with pytest.raises(ValueError, match="arguments of 'agents.wrappers.LandingShaping' must be a mapping"):
        parse_wrapper_spec([{"agents.wrappers.LandingShaping": [1, 2]}])
    with pytest.raises(ValueError, match="scale_m must be in"):
        apply_wrappers(gym.make(ENV_ID), {"agents.wrappers.LandingShaping": {"scale_m": 0.0}})


def _residual_replays_scripted(action, seeds=(0, 1, 2)) -> None:
    """One-step episodes of PingPong-v0 played by the scripted controller and by :class:`ResidualScripted` (scale
    0.3) with the residual ``action(obs)``: the same outcome and landing error, seed by seed."""
    import warnings

    import pingpong_env  # noqa: F401
    from agents.wrappers import ResidualScripted
    from policies.scripted import ScriptedController

    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)
        plain = gym.make("PingPong-v0")
        ctl = ScriptedController(plain)
        wrapped = ResidualScripted(gym.make("PingPong-v0"), scale=0.3)
        for seed in seeds:
            o, _ = plain.reset(seed=seed)
            *_, info_a = plain.step(ctl.act(o))
            o2, _ = wrapped.reset(seed=seed)
            *_, info_b = wrapped.step(action(o2))
            assert info_b["outcome"] == info_a["outcome"]
            assert info_b["landing_error_m"] == info_a["landing_error_m"] or (
                math.isnan(info_a["landing_error_m"]) and math.isnan(info_b["landing_error_m"])
            )


def test_residual_scripted_with_zero_action_is_the_scripted_controller():
    from agents.wrappers import ResidualScripted

    _residual_replays_scripted(lambda obs: np.zeros(6, np.float32))
    with pytest.raises(ValueError, match=r"scale must be in \(0, 2\]"):
        ResidualScripted(gym.make("PingPong-v0"), scale=0.0)


def test_residual_with_zero_action_replays_the_replanning_scripted_controller():
    """In a re-planning env the residual's base is the scripted controller's answer to each new observation: zero
    corrections give exactly the controller's episode."""
    import gymnasium as gym
    import numpy as np

    import pingpong_env  # noqa: F401
    from agents.wrappers import ResidualScripted
    from pingpong_env.replan import ReplanConfig
    from policies.scripted import ScriptedController

    kw = dict(serve="mixed", obs_mode="oracle", replan=ReplanConfig(every=4))
    wrapped = ResidualScripted(gym.make("PingPongReplan-v0", **kw))
    plain = gym.make("PingPongReplan-v0", **kw)
    ctl = ScriptedController(plain)
    for seed in range(2):
        wrapped.reset(seed=seed)
        obs, _ = plain.reset(seed=seed)
        done = False
        while not done:
            _, r1, done, _, i1 = wrapped.step(np.zeros(6, np.float32))
            obs, r2, done2, _, i2 = plain.step(ctl.act(obs))
            assert done == done2 and r1 == r2
        assert i1["outcome"] == i2["outcome"] and i1["decisions"] == i2["decisions"] > 3


def test_zero_init_actor_starts_a_residual_policy_at_exactly_its_base(tmp_path):
    """``zero_init_actor``: a residual SAC run that has not updated its actor acts as the scripted controller, seed
    by seed; without it the initial actor's residual moves the stroke. TD3 (and its target actor) and PPO too."""
    import torch
    from stable_baselines3 import PPO, TD3

    from agents.config import TrainConfig, load_hyperparams
    from agents.models import load_model
    from agents.training import train, zero_action_head

    wrapper = [{"agents.wrappers.ResidualScripted": {"scale": 0.3}}]
    models = {}
    for zero in (True, False):
        hp = load_hyperparams("sac", "PingPong-v0")
        hp.update(
            {
                "learning_starts": 1000,
                "batch_size": 16,
                "policy_kwargs": {"net_arch": [16, 16]},
                "env_wrapper": wrapper,
                "zero_init_actor": zero,
            }
        )
        cfg = TrainConfig(
            env_id="PingPong-v0",
            algo="sac",
            seed=3,
            timesteps=4,
            out=str(tmp_path / str(zero)),
            hyperparams=hp,
            eval_episodes=0,
            progress=False,
        )
        models[zero] = load_model(Path(train(cfg).run_dir) / "model.zip")

    def act(obs):
        a = models[True].predict(obs, deterministic=True)[0]
        assert np.array_equal(a, np.zeros(6, np.float32))
        assert np.abs(models[False].predict(obs, deterministic=True)[0]).max() > 1e-3
        return a

    _residual_replays_scripted(act)
    env = gym.make("PingPong-v0")
    obs = np.stack([env.observation_space.sample() for _ in range(8)])
    for cls in (TD3, PPO):
        model = cls("MlpPolicy", env, seed=0, policy_kwargs={"net_arch": [16, 16]})
        assert np.abs(model.predict(obs, deterministic=True)[0]).max() > 1e-3
        zero_action_head(model)
        assert np.array_equal(model.predict(obs, deterministic=True)[0], np.zeros((8, 6), np.float32))
        if cls is TD3:
            with torch.no_grad():
                assert torch.count_nonzero(model.actor_target(torch.as_tensor(obs))) == 0
    with pytest.raises(ValueError, match="key 'zero_init_actor' must be bool"):
        validate_hyperparams("sac", {"n_timesteps": 1, "policy": "MlpPolicy", "zero_init_actor": 1})


def test_actor_burn_in_holds_the_actor_while_the_critic_learns(tmp_path):
    """``actor_burn_in_steps``: until the run has that many env steps the SAC actor is the initial one, weight for
    weight, while the critic learns; past it the actor learns. PPO and a negative count are refused."""
    import torch

    from agents.config import TrainConfig, load_hyperparams
    from agents.models import load_model
    from agents.training import train

    def run(name: str, steps: int, burn_in: int):
        hp = load_hyperparams("sac", "PingPong-v0")
        hp.update(
            {
                "learning_starts": 10,
                "batch_size": 8,
                "policy_kwargs": {"net_arch": [16, 16]},
                "actor_burn_in_steps": burn_in,
                "env_wrapper": [{"agents.wrappers.ResidualScripted": {}}],
            }
        )
        cfg = TrainConfig(
            env_id="PingPong-v0",
            algo="sac",
            seed=5,
            timesteps=steps,
            out=str(tmp_path / name),
            hyperparams=hp,
            eval_episodes=0,
            progress=False,
        )
        return load_model(Path(train(cfg).run_dir) / "model.zip")

    def params(module: torch.nn.Module) -> torch.Tensor:
        return torch.cat([p.detach().flatten() for p in module.parameters()])

    start, held, released = run("start", 10, 0), run("held", 40, 1000), run("released", 40, 25)
    assert torch.equal(params(held.actor), params(start.actor))
    assert not torch.equal(params(held.critic), params(start.critic))
    assert not torch.equal(params(released.actor), params(start.actor))
    with pytest.raises(ValueError, match="'actor_burn_in_steps' is for off-policy algorithms"):
        validate_hyperparams("ppo", {"n_timesteps": 1, "policy": "MlpPolicy", "actor_burn_in_steps": 5})
    with pytest.raises(ValueError, match="'actor_burn_in_steps' must be >= 0"):
        validate_hyperparams("sac", {"n_timesteps": 1, "policy": "MlpPolicy", "actor_burn_in_steps": -1})


def test_residual_scale_per_channel_reaches_the_env_channel_by_channel():
    """A per-channel ``scale``: the env receives the scripted action plus scale_k times the agent's action on
    channel k (recorded below the wrapper, in the real env), clipped to [-1, 1]; a wrong count is refused."""
    from agents.wrappers import ResidualScripted
    from policies.scripted import ScriptedController

    class Record(gym.Wrapper):
        def step(self, action):
            self.last = np.asarray(action, np.float64).copy()
            return self.env.step(action)

    scale = np.array([0.1, 0.2, 0.05, 0.01, 0.02, 0.03])
    inner = Record(gym.make("PingPong-v0"))
    env = ResidualScripted(inner, scale=scale.tolist())
    ctl = ScriptedController(gym.make("PingPong-v0"))
    act = np.array([1.0, -1.0, 0.5, -0.5, 1.0, 0.25])
    obs, _ = env.reset(seed=4)
    base = np.asarray(ctl.act(obs), np.float64)
    env.step(act)
    assert np.allclose(inner.last, np.clip(base + scale * act, -1.0, 1.0), atol=1e-6)
    assert not np.allclose(inner.last, np.clip(base + 0.1 * act, -1.0, 1.0), atol=1e-4)
    with pytest.raises(ValueError, match=r"scale must be in \(0, 2\], one number or 6"):
        ResidualScripted(gym.make("PingPong-v0"), scale=[0.1] * 5)
