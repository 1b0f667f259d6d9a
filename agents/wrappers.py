"""Training-side wrappers, named in a YAML file's ``env_wrapper`` key (the rl-baselines3-zoo convention)::

    env_wrapper: agents.wrappers.LandingShaping                       # default arguments
    env_wrapper:
      - agents.wrappers.LandingShaping: {weight: 1.0, scale_m: 0.15}   # with arguments

They change only what the learner is rewarded for; evaluation always scores the unwrapped environment's
``info`` (outcome, hit, landing error).
"""

from __future__ import annotations

import importlib
import math
from collections.abc import Sequence
from typing import Any

import gymnasium as gym
import numpy as np


class LandingShaping(gym.Wrapper):
    """Adds ``weight * exp(-(d / scale_m)^2)`` to the reward when a hit ball landed, d = ``info["landing_error_m"]``.

    The environment's own landing term is broad (0.5 m); a narrower bell rewards precision near the target
    (weight in reward units, scale_m in metres). ``info["shaping"]`` holds the added amount.
    """

    def __init__(self, env: gym.Env, weight: float = 1.0, scale_m: float = 0.15):
        super().__init__(env)
        if not 0.0 <= weight <= 100.0:
            raise ValueError(f"LandingShaping weight must be in [0, 100], got {weight}")
        if not 0.0 < scale_m <= 10.0:
            raise ValueError(f"LandingShaping scale_m must be in (0, 10] m, got {scale_m}")
        self.weight, self.scale_m = float(weight), float(scale_m)

    def step(self, action):
        obs, reward, terminated, truncated, info = self.env.step(action)
        d = info.get("landing_error_m")
        extra = 0.0
        if info.get("hit", False) and d is not None and math.isfinite(d):
            extra = self.weight * math.exp(-((d / self.scale_m) ** 2))
        info = dict(info, shaping=extra)
        return obs, float(reward) + extra, terminated, truncated, info


def parse_wrapper_spec(spec: Any, where: str = "env_wrapper") -> list[tuple[str, dict[str, Any]]]:
    """Normalise a zoo ``env_wrapper`` value to ``[(dotted.name, kwargs), ...]``; ValueError if malformed."""
    if spec is None:
        return []
    items = spec if isinstance(spec, list) else [spec]
    out: list[tuple[str, dict[str, Any]]] = []
    for item in items:
        if isinstance(item, str):
            out.append((item, {}))
        elif isinstance(item, dict) and len(item) == 1:
            ((name, kw),) = item.items()
            if kw is not None and not isinstance(kw, dict):
                raise ValueError(f"{where}: arguments of {name!r} must be a mapping, got {kw!r}")
            out.append((str(name), dict(kw or {})))
        else:
            raise ValueError(f"{where}: expected 'module.Class' or {{'module.Class': {{kwargs}}}}, got {item!r}")
    for name, _ in out:
        resolve(name, where)
    return out


def resolve(name: str, where: str = "env_wrapper"):
    """Import ``module.Class``; ValueError naming it if that fails."""
    mod, _, attr = name.rpartition(".")
    if not mod:
        raise ValueError(f"{where}: {name!r} is not a dotted 'module.Class' name")
    try:
        return getattr(importlib.import_module(mod), attr)
    except (ImportError, AttributeError) as exc:
        raise ValueError(f"{where}: cannot import {name!r} ({exc})") from None


def apply_wrappers(env: gym.Env, spec: Any) -> gym.Env:
    """Wrap ``env`` with every wrapper of ``spec`` (outermost last)."""
    for name, kw in parse_wrapper_spec(spec):
        env = resolve(name)(env, **kw)
    return env


class ResidualScripted(gym.Wrapper):
    """Residual policy learning (Silver et al. 2018): the agent's action is a correction to the scripted controller.

    The environment receives ``clip(scripted(obs) + scale * a, -1, 1)`` at every decision (one per episode, or
    each re-plan of :mod:`pingpong_env.replan`), so a zero action is the scripted stroke and learning starts from the
    controller's return rate instead of from a random stroke. The
    controller reads only the observation (in ``raw`` mode it runs its own predictor on the frames, so do not use
    this wrapper to compare observation modes). ``scale`` in action units, (0, 2]: one number for every channel, or
    one per channel (the face's pitch and yaw move the landing most: 0.02 units of either moves a return's
    landing ~7 cm, of the paddle speed ~3.5 cm, of the contact point ~0.1 cm).
    """

    def __init__(self, env: gym.Env, scale: float | Sequence[float] = 0.3):
        super().__init__(env)
        n = int(np.prod(env.action_space.shape))
        try:
            arr = np.asarray(scale, dtype=np.float64)
        except (TypeError, ValueError):
            arr = np.full(1, np.nan)
        if arr.ndim == 0:
            arr = np.full(n, float(arr))
        if arr.shape != (n,) or not np.all((arr > 0.0) & (arr <= 2.0)):
            raise ValueError(
                f"ResidualScripted scale must be in (0, 2], one number or {n} (one per action channel), got {scale!r}"
            )
        from policies.scripted import ScriptedController

        self.scale = arr
        self.controller = ScriptedController(env)
        self._base_action = None

    def reset(self, **kwargs):
        obs, info = self.env.reset(**kwargs)
        self._base_action = np.asarray(self.controller.act(obs), dtype=np.float64)
        return obs, info

    def step(self, action):
        if self._base_action is None:
            raise RuntimeError("ResidualScripted.step() before reset()")
        a = np.clip(self._base_action + self.scale * np.asarray(action, dtype=np.float64), -1.0, 1.0)
        obs, reward, terminated, truncated, info = self.env.step(a.astype(np.float32))
        if not (terminated or truncated):  # a re-planning env decides again: the controller answers the new obs
            self._base_action = np.asarray(self.controller.act(obs), dtype=np.float64)
        return obs, reward, terminated, truncated, info
