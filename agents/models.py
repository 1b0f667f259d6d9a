"""Loading trained models and runs, and turning them (or the scripted controller) into evaluation policies."""

from __future__ import annotations

import json
import zipfile
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from agents.config import ALGOS, algo_class


def detect_algo(path: str | Path) -> str:
    """The algorithm (``sac``/``td3``/``ppo``) that saved the SB3 zip at ``path``; ValueError if not an SB3 zip."""
    path = Path(path)
    if not path.is_file():
        raise ValueError(f"model file {path} does not exist")
    try:
        with zipfile.ZipFile(path) as zf:
            data = json.loads(zf.read("data").decode())
    except (zipfile.BadZipFile, KeyError, json.JSONDecodeError, UnicodeDecodeError, OSError) as exc:
        raise ValueError(f"checkpoint {path} is corrupt or not a stable-baselines3 model ({exc})") from None
    policy_class = data.get("policy_class") if isinstance(data, dict) else None
    module = str(policy_class.get("__module__", "")) if isinstance(policy_class, dict) else ""
    for algo in ALGOS:
        if f".{algo}." in module:
            return algo
    # PPO's policies (ActorCriticPolicy, ...) live in stable_baselines3.common.policies, shared with A2C: PPO is
    # the one that records a clipping range and epochs per rollout
    if module == "stable_baselines3.common.policies" and "clip_range" in data and "n_epochs" in data:
        return "ppo"
    raise ValueError(
        f"checkpoint {path}: cannot tell the algorithm from policy class module {module!r}; accepted {', '.join(ALGOS)}"
    )


def saved_spaces(path: str | Path) -> tuple[Any, Any]:
    """The (observation, action) spaces recorded in the SB3 zip at ``path``, read without loading the weights;
    ValueError naming the file if it is missing, corrupt or records no spaces."""
    from stable_baselines3.common.save_util import json_to_data

    path = Path(path)
    if not path.is_file():
        raise ValueError(f"model file {path} does not exist")
    try:
        with zipfile.ZipFile(path) as zf:
            data = json.loads(zf.read("data").decode())
        keys = ("observation_space", "action_space")
        spaces = json_to_data(json.dumps({k: data[k] for k in keys}))
        return spaces["observation_space"], spaces["action_space"]
    except (
        zipfile.BadZipFile,
        KeyError,
        json.JSONDecodeError,
        UnicodeDecodeError,
        OSError,
        ValueError,
        TypeError,
        AttributeError,
    ) as exc:
        raise ValueError(
            f"checkpoint {path} is corrupt or not a stable-baselines3 model "
            f"(no readable observation/action space: {type(exc).__name__}: {exc})"
        ) from None


def describe_env(env_id: str | None, env_kwargs: dict[str, Any] | None = None) -> str:
    """``PingPong-v0 obs_mode=raw with raw_frames=4`` (render settings left out); for messages."""
    name = env_id if env_id else "an unknown env (no run config beside the model)"
    kw = {k: v for k, v in (env_kwargs or {}).items() if not k.startswith("render")}
    if "obs_mode" in kw:
        name += f" obs_mode={kw.pop('obs_mode')}"
    return name + (" with " + ", ".join(f"{k}={v!r}" for k, v in sorted(kw.items())) if kw else "")


def check_model_spaces(
    model_path: str | Path,
    model_obs_space: Any,
    model_action_space: Any,
    trained_on: str,
    env_id: str,
    env_kwargs: dict[str, Any] | None,
    env: Any,
    hint: str,
) -> None:
    """ValueError unless ``env`` has the observation and action spaces the model at ``model_path`` was trained
    with; the message names the env the model was trained on (``trained_on``, e.g. from :func:`describe_env`)
    with its space, the env asked for (``env_id``, ``env_kwargs``) with its space, and ``hint`` (what to do)."""
    for what, mine, theirs in (
        ("observation", model_obs_space, env.observation_space),
        ("action", model_action_space, env.action_space),
    ):
        if mine != theirs:
            raise ValueError(
                f"model {model_path} was trained on {trained_on} with {what} space {mine}, but "
                f"{describe_env(env_id, env_kwargs)} has {what} space {theirs}: {hint}"
            )


def load_model(path: str | Path, algo: str | None = None, env: Any | None = None, device: str = "cpu") -> Any:
    """Load an SB3 model zip; a corrupt or truncated file raises ValueError naming the file."""
    path = Path(path)
    algo = algo or detect_algo(path)
    cls = algo_class(algo)
    try:
        return cls.load(path, env=env, device=device)
    except Exception as exc:  # BadZipFile, EOFError, AssertionError, RuntimeError from torch.load, ...
        raise ValueError(f"checkpoint {path} is corrupt or unreadable ({type(exc).__name__}: {exc})") from None


@dataclass
class ModelPolicy:
    """Deterministic action of an SB3 model for one observation."""

    model: Any

    def __call__(self, obs: Any) -> np.ndarray:
        action, _ = self.model.predict(obs, deterministic=True)
        return action


@dataclass
class ResolvedModel:
    """A model file plus the run configuration found beside it (env id, obs mode, serve, algo)."""

    model_path: Path
    algo: str
    env_id: str | None
    obs_mode: str | None
    serve: str | None
    env_kwargs: dict[str, Any]
    run_dir: Path | None
    env_wrapper: Any = None


def resolve_model(run_or_model: str | Path, which: str = "best") -> ResolvedModel:
    """Find the model to evaluate in a run folder (``best_model.zip``, else ``model.zip``) or take a zip file.

    The env id / obs mode / serve preset come from the run's ``config.yaml`` or, for a bare zip, from a
    ``<name>.yaml`` sidecar (as written by :mod:`scripts.train_small_policy`) when one exists.
    """
    if which not in ("best", "final"):
        raise ValueError(f"which must be 'best' or 'final', got {which!r}")
    p = Path(run_or_model)
    run_dir: Path | None = None
    cfg: dict[str, Any] = {}
    if p.is_dir():
        run_dir = p
        order = ("best_model.zip", "model.zip") if which == "best" else ("model.zip", "best_model.zip")
        found = [p / name for name in order if (p / name).is_file()]
        if not found:
            raise ValueError(f"run folder {p} holds no model.zip or best_model.zip (is training finished?)")
        model_path = found[0]
        cfg_path = p / "config.yaml"
    elif p.is_file() or p.with_suffix(".zip").is_file():
        model_path = p if p.is_file() else p.with_suffix(".zip")
        cfg_path = model_path.with_suffix(".yaml")
        if not cfg_path.is_file() and (model_path.parent / "config.yaml").is_file():
            cfg_path = model_path.parent / "config.yaml"
    else:
        raise ValueError(f"{p} is neither a run folder nor a model file")
    if cfg_path.is_file():
        try:
            cfg = yaml.safe_load(cfg_path.read_text()) or {}
        except yaml.YAMLError as exc:
            raise ValueError(f"run config {cfg_path} is not valid YAML: {exc}") from None
    algo = cfg.get("algo") or detect_algo(model_path)
    return ResolvedModel(
        model_path=model_path,
        algo=str(algo),
        env_id=cfg.get("env_id"),
        obs_mode=cfg.get("obs_mode"),
        serve=cfg.get("serve"),
        env_kwargs={**((cfg.get("hyperparams") or {}).get("env_kwargs") or {}), **(cfg.get("env_kwargs") or {})},
        run_dir=run_dir,
        env_wrapper=(cfg.get("hyperparams") or {}).get("env_wrapper"),
    )
