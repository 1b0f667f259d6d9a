"""Hyperparameter files and the resolved training configuration.

Hyperparameters live in ``agents/configs/<algo>.yaml`` in the rl-baselines3-zoo layout: one top-level key per
environment id (``PingPong-v0``), or per id and observation mode where a mode needs its own
(``PingPongReplan-v0 obs_mode=raw``, :func:`load_hyperparams`). Each mapping holds the zoo's harness keys
(``n_timesteps``, ``policy``, ``n_envs``, ``noise_type``, ``noise_std``, ``env_wrapper``, ``env_kwargs``: keyword
arguments of the environment, such as ``{serve: mixed}``, which ``--serve``, ``--obs-mode`` and ``--set`` on the
command line override), ``zero_init_actor`` (true: the actor's output layer starts at zero, so the untrained
policy's deterministic action is 0, a residual policy's base stroke exactly), ``actor_burn_in_steps`` (SAC, TD3:
the actor is held fixed, only the critic learns, until the run has collected that many env steps) and the
algorithm's constructor arguments (``learning_rate``, ``batch_size``, ...).
Every key is checked against the algorithm's constructor: an unknown key, a missing key or a value of the wrong
type raises :class:`ValueError` naming the file, the environment id and the key (and the accepted keys).
"""

from __future__ import annotations

import inspect
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

import yaml

CONFIG_DIR = Path(__file__).resolve().parent / "configs"

#: Algorithms the harness trains, by their lower-case names.
ALGOS: tuple[str, ...] = ("sac", "td3", "ppo")

#: Zoo keys the harness interprets itself (not passed to the algorithm), with their accepted types.
HARNESS_KEYS: dict[str, tuple[type, ...]] = {
    "n_timesteps": (int, float),
    "policy": (str,),
    "n_envs": (int,),
    "noise_type": (str,),
    "noise_std": (int, float),
    "env_wrapper": (str, list, dict),
    "env_kwargs": (dict,),
    "zero_init_actor": (bool,),
    "actor_burn_in_steps": (int,),
}
REQUIRED_KEYS: tuple[str, ...] = ("n_timesteps", "policy")
NOISE_TYPES: tuple[str, ...] = ("normal", "ornstein-uhlenbeck")
# Constructor arguments the harness sets itself: never taken from a YAML file.
_RESERVED = {
    "self",
    "env",
    "policy",
    "tensorboard_log",
    "verbose",
    "seed",
    "device",
    "_init_setup_model",
    "action_noise",
}


def algo_class(algo: str) -> type:
    """The stable-baselines3 class for ``algo`` (one of :data:`ALGOS`, case-insensitive)."""
    name = str(algo).lower()
    if name not in ALGOS:
        raise ValueError(f"unknown algorithm {algo!r}: accepted {', '.join(ALGOS)}")
    import stable_baselines3 as sb3

    return {"sac": sb3.SAC, "td3": sb3.TD3, "ppo": sb3.PPO}[name]


def _type_names(types: tuple[type, ...]) -> str:
    return " or ".join(t.__name__ for t in types)


def _check_value(where: str, key: str, value: Any, default: Any) -> None:
    """Type-check one constructor argument against its default value's type."""
    if key == "learning_rate" or key in ("clip_range", "clip_range_vf"):
        ok = (isinstance(value, (int, float)) and not isinstance(value, bool)) or (
            isinstance(value, str) and value.startswith("lin_")
        )
        if key == "clip_range_vf" and value is None:
            ok = True
        if not ok:
            raise ValueError(f"{where}: key {key!r} must be a number or 'lin_<number>', got {value!r}")
        if isinstance(value, str):
            try:
                float(value[4:])
            except ValueError:
                raise ValueError(f"{where}: key {key!r}: bad schedule {value!r}, expected 'lin_<number>'") from None
        return
    if key == "train_freq":
        ok = (isinstance(value, int) and not isinstance(value, bool) and value >= 1) or (
            isinstance(value, (list, tuple))
            and len(value) == 2
            and isinstance(value[0], int)
            and value[1] in ("step", "episode")
        )
        if not ok:
            raise ValueError(f"{where}: key 'train_freq' must be an int >= 1 or [int, 'step'|'episode'], got {value!r}")
        return
    if key in ("policy_kwargs", "replay_buffer_kwargs"):
        if value is not None and not isinstance(value, dict):
            raise ValueError(f"{where}: key {key!r} must be a mapping, got {type(value).__name__}")
        return
    if key in ("ent_coef", "target_entropy"):
        if isinstance(value, bool) or not isinstance(value, (int, float, str)):
            raise ValueError(f"{where}: key {key!r} must be a number or a string such as 'auto', got {value!r}")
        return
    if default is inspect.Parameter.empty or default is None:
        return
    if isinstance(default, bool):
        if not isinstance(value, bool):
            raise ValueError(f"{where}: key {key!r} must be a bool, got {value!r}")
    elif isinstance(default, int):
        if isinstance(value, bool) or not isinstance(value, int):
            raise ValueError(f"{where}: key {key!r} must be an int, got {value!r}")
    elif isinstance(default, float):
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise ValueError(f"{where}: key {key!r} must be a number, got {value!r}")
    elif isinstance(default, str) and not isinstance(value, str):
        raise ValueError(f"{where}: key {key!r} must be a string, got {value!r}")


def validate_hyperparams(algo: str, hp: dict[str, Any], where: str = "hyperparameters") -> dict[str, Any]:
    """Check ``hp`` for ``algo``: required keys present, no unknown key, each value of the right type.

    Returns a copy with ``n_timesteps`` as an int. Raises :class:`ValueError` naming the offending key.
    """
    if not isinstance(hp, dict):
        raise ValueError(f"{where}: expected a mapping of hyperparameters, got {type(hp).__name__}")
    cls = algo_class(algo)
    params = inspect.signature(cls.__init__).parameters
    accepted = sorted(set(HARNESS_KEYS) | (set(params) - _RESERVED))
    for key in REQUIRED_KEYS:
        if key not in hp:
            raise ValueError(f"{where}: missing key {key!r}")
    out = dict(hp)
    for key, value in hp.items():
        if key in HARNESS_KEYS:
            types = HARNESS_KEYS[key]
            if (isinstance(value, bool) and bool not in types) or not isinstance(value, types):
                raise ValueError(f"{where}: key {key!r} must be {_type_names(types)}, got {value!r}")
            continue
        if key not in params or key in _RESERVED:
            raise ValueError(f"{where}: unknown key {key!r} for {algo.upper()}; accepted: {', '.join(accepted)}")
        _check_value(where, key, value, params[key].default)
    if float(out["n_timesteps"]) < 1:
        raise ValueError(f"{where}: key 'n_timesteps' must be >= 1, got {out['n_timesteps']!r}")
    out["n_timesteps"] = int(out["n_timesteps"])
    if out.get("n_envs", 1) < 1:
        raise ValueError(f"{where}: key 'n_envs' must be >= 1, got {out['n_envs']!r}")
    if "noise_type" in out and out["noise_type"] not in NOISE_TYPES:
        raise ValueError(
            f"{where}: key 'noise_type' must be one of {', '.join(NOISE_TYPES)}, got {out['noise_type']!r}"
        )
    if "env_kwargs" in out:
        bad = [k for k in out["env_kwargs"] if not isinstance(k, str) or not k.isidentifier()]
        if bad:
            raise ValueError(f"{where}: key 'env_kwargs' must map keyword names to values, got keys {bad!r}")
    if "env_wrapper" in out:
        from agents.wrappers import parse_wrapper_spec

        parse_wrapper_spec(out["env_wrapper"], where=f"{where}: key 'env_wrapper'")
    if "noise_type" in out and algo.lower() == "ppo":
        raise ValueError(f"{where}: key 'noise_type' is for off-policy algorithms (sac, td3), not ppo")
    if "actor_burn_in_steps" in out:
        if algo.lower() == "ppo":
            raise ValueError(f"{where}: key 'actor_burn_in_steps' is for off-policy algorithms (sac, td3), not ppo")
        if out["actor_burn_in_steps"] < 0:
            raise ValueError(
                f"{where}: key 'actor_burn_in_steps' must be >= 0 env steps, got {out['actor_burn_in_steps']!r}"
            )
    return out


def read_yaml_mapping(path: Path, what: str, expected: str = "a mapping") -> dict[str, Any]:
    """The YAML mapping in ``path``; ValueError naming ``what`` if missing, not YAML, or not a mapping."""
    if not path.is_file():
        raise ValueError(f"{what} {path} does not exist")
    try:
        doc = yaml.safe_load(path.read_text())
    except yaml.YAMLError as exc:
        raise ValueError(f"{what} {path} is not valid YAML: {exc}") from None
    if not isinstance(doc, dict):
        raise ValueError(f"{what} {path}: expected {expected}")
    return doc


def legacy_env_id(env_id: str, obs_mode: str | None) -> str | None:
    """The deprecated per-mode id of ``env_id`` with ``obs_mode`` (``PingPong-v0``, ``oracle`` ->
    ``PingPongOracle-v0``; :data:`pingpong_env.registration.DEPRECATED_IDS`), None where there is none."""
    from pingpong_env.registration import DEPRECATED_IDS

    return next((old for old, new in DEPRECATED_IDS.items() if new == (env_id, obs_mode)), None)


def split_env_id(env_id: str) -> tuple[str, str | None]:
    """(id, obs_mode) of a deprecated per-mode id (``PingPongOracle-v0`` -> ``("PingPong-v0", "oracle")``); any
    other id as it is, with None."""
    from pingpong_env.registration import DEPRECATED_IDS

    return DEPRECATED_IDS.get(env_id, (env_id, None))


def hyperparam_key(env_id: str, obs_mode: str | None = None) -> str:
    """The top-level key of a hyperparameter file for ``env_id`` with ``obs_mode``: ``PingPong-v0 obs_mode=raw``
    (the id alone without a mode)."""
    return env_id if obs_mode is None else f"{env_id} obs_mode={obs_mode}"


def load_hyperparams(
    algo: str, env_id: str, path: str | Path | None = None, obs_mode: str | None = None
) -> dict[str, Any]:
    """The validated hyperparameters for ``env_id`` with ``obs_mode`` from ``path`` (default
    ``agents/configs/<algo>.yaml``).

    The file's keys tried, first found wins: ``"<env_id> obs_mode=<mode>"``, the old per-mode id
    (``PingPongOracle-v0``, with a FutureWarning naming the new key), ``<env_id>``. A key whose value is null says
    that the file has no hyperparameters for that env and mode (ValueError)."""
    from predictor.compat import warn_renamed

    algo_class(algo)  # unknown algorithm -> ValueError first
    path = Path(path) if path is not None else CONFIG_DIR / f"{algo.lower()}.yaml"
    doc = read_yaml_mapping(path, "hyperparameter file", "one mapping per environment id at the top level")
    base, id_mode = split_env_id(env_id)
    mode = obs_mode if obs_mode is not None else id_mode
    new_key = hyperparam_key(base, mode)
    old_key = legacy_env_id(base, mode)
    key = next((k for k in (new_key, old_key, base) if k is not None and k in doc), None)
    if key is None:
        raise ValueError(
            f"hyperparameter file {path}: missing key {base!r} (the env id"
            + (f"; or {new_key!r} for that observation mode" if mode is not None else "")
            + f"); present: {', '.join(map(str, doc))}"
        )
    if key == old_key:
        warn_renamed("hyperparameter file key", old_key, new_key)
    if doc[key] is None:
        raise ValueError(f"hyperparameter file {path}: {key!r} is null: the file has no hyperparameters for it")
    return validate_hyperparams(algo, doc[key], where=f"{path.name}[{key}]")


def env_keywords(env_id: str) -> list[str] | None:
    """The keyword arguments the registered env ``env_id`` takes (its entry point's ``__init__`` and, where that
    passes ``**kwargs`` on, its base classes'), sorted; None when they cannot be known (a function entry point, or
    ``**kwargs`` to the end, or an id not registered)."""
    import gymnasium as gym

    try:
        spec = gym.spec(env_id)
    except gym.error.Error:
        return None
    entry = spec.entry_point
    if isinstance(entry, str):
        mod_name, _, attr = entry.partition(":")
        try:
            import importlib

            entry = getattr(importlib.import_module(mod_name), attr)
        except (ImportError, AttributeError):
            return None
    if not isinstance(entry, type):
        return None
    names: set[str] = set()
    for cls in entry.__mro__:
        if "__init__" not in cls.__dict__:
            continue
        params = inspect.signature(cls.__init__).parameters.values()
        names |= {p.name for p in params if p.name != "self" and p.kind not in (p.VAR_POSITIONAL, p.VAR_KEYWORD)}
        if not any(p.kind == p.VAR_KEYWORD for p in params):
            make = inspect.signature(gym.make).parameters.values()  # gymnasium.make's own: max_episode_steps, ...
            names |= {p.name for p in make if p.name != "id" and p.kind != p.VAR_KEYWORD}
            return sorted(names | {"render_mode"})
    return None


def check_env_kwargs(env_id: str, kwargs: dict[str, Any], where: str = "env_kwargs") -> None:
    """ValueError naming the unknown keys and the accepted ones when ``kwargs`` has a key the env ``env_id`` does
    not take (:func:`env_keywords`; nothing is checked where those cannot be known)."""
    accepted = env_keywords(env_id)
    if accepted is None:
        return
    unknown = sorted(set(kwargs) - set(accepted))
    if unknown:
        raise ValueError(
            f"{where}: unknown keyword(s) {', '.join(map(repr, unknown))} for {env_id}; accepted: {', '.join(accepted)}"
        )


def parse_overrides(items: list[str] | None) -> dict[str, Any]:
    """``["key=value", ...]`` from the command line, each value parsed as YAML (``1e-3``, ``[64, 64]``, ``true``)."""
    from pingpong_env.task import parse_setting_value  # lazily: the task module costs ~0.5 s to import

    out: dict[str, Any] = {}
    for item in items or []:
        if "=" not in item:
            raise ValueError(f"hyperparameter override {item!r}: expected KEY=VALUE")
        key, text = item.split("=", 1)
        key = key.strip()
        if not key:
            raise ValueError(f"hyperparameter override {item!r}: empty key")
        out[key] = parse_setting_value(text)
    return out


@dataclass
class TrainConfig:
    """Everything one training run needs; written beside the model as ``config.yaml``.

    Budget: ``episodes`` (if set) stops training after that many finished episodes, otherwise ``timesteps``
    (default: the YAML file's ``n_timesteps``). ``eval_every`` is in environment steps (all envs together), or
    ``eval_every_episodes`` in finished training episodes (it takes precedence: a re-planning env's episode is
    many steps);
    evaluation uses seeds ``eval_seed .. eval_seed + eval_episodes - 1``. For off-policy algorithms with
    ``train_freq: 1`` the YAML's ``gradient_steps`` is per environment (multiplied by ``n_envs``), so the
    update-to-data ratio does not change with ``n_envs``.
    """

    env_id: str
    algo: str = "sac"
    obs_mode: str | None = None
    serve: str | None = None
    seed: int = 0
    n_envs: int = 1
    timesteps: int | None = None
    episodes: int | None = None
    out: str = "runs/default"
    hyperparams: dict[str, Any] = field(default_factory=dict)
    eval_every: int | None = None
    eval_every_episodes: int | None = None
    eval_episodes: int = 100
    eval_seed: int = 1_000_000
    checkpoint_every: int | None = None
    progress: bool = True
    torch_threads: int = 1
    device: str = "cpu"
    gym_packages: list[str] = field(default_factory=list)
    env_kwargs: dict[str, Any] = field(default_factory=dict)

    def make_env_kwargs(self) -> dict[str, Any]:
        """The kwargs for ``gymnasium.make``: the YAML's ``env_kwargs`` (e.g. ``{serve: mixed}``), then this
        config's ``env_kwargs``, then ``obs_mode``/``serve`` when set (the command line wins)."""
        kw = dict(self.hyperparams.get("env_kwargs") or {})
        kw.update(self.env_kwargs)
        if self.obs_mode is not None:
            kw["obs_mode"] = self.obs_mode
        if self.serve is not None:
            kw["serve"] = self.serve
        return kw

    def budget_steps(self) -> int:
        """Upper bound on environment steps for ``learn`` (an episode budget stops earlier via a callback)."""
        if self.timesteps is not None:
            return int(self.timesteps)
        return int(self.hyperparams["n_timesteps"])

    def to_dict(self) -> dict[str, Any]:
        """The fields as a plain mapping (what ``config.yaml`` holds)."""
        return asdict(self)

    @classmethod
    def from_dict(cls, d: dict[str, Any]) -> TrainConfig:
        """The config of a ``config.yaml`` mapping; ValueError for an unknown key (listing the accepted ones) or a
        missing ``env_id``."""
        names = {f for f in cls.__dataclass_fields__}
        unknown = set(d) - names
        if unknown:
            raise ValueError(
                f"run config: unknown key(s) {', '.join(sorted(unknown))}; accepted: {', '.join(sorted(names))}"
            )
        if "env_id" not in d:
            raise ValueError("run config: missing key 'env_id'")
        return cls(**d)

    def validate(self) -> None:
        """Range checks; raises :class:`ValueError` naming the field and the accepted range."""
        algo_class(self.algo)
        if self.n_envs < 1 or self.n_envs > 64:
            raise ValueError(f"n_envs must be in 1..64, got {self.n_envs}")
        if self.timesteps is not None and self.timesteps < 1:
            raise ValueError(f"timesteps must be >= 1, got {self.timesteps}")
        if self.episodes is not None and self.episodes < 1:
            raise ValueError(f"episodes must be >= 1, got {self.episodes}")
        if self.eval_episodes < 0:
            raise ValueError(f"eval_episodes must be >= 0, got {self.eval_episodes}")
        if self.eval_every is not None and self.eval_every < 1:
            raise ValueError(f"eval_every must be >= 1 step, got {self.eval_every}")
        if self.eval_every_episodes is not None and self.eval_every_episodes < 1:
            raise ValueError(f"eval_every_episodes must be >= 1 episode, got {self.eval_every_episodes}")
        if self.checkpoint_every is not None and self.checkpoint_every < 1:
            raise ValueError(f"checkpoint_every must be >= 1 step, got {self.checkpoint_every}")
        if not 0 <= self.seed < 2**31:
            raise ValueError(f"seed must be in 0..2**31-1, got {self.seed}")
        validate_hyperparams(self.algo, self.hyperparams, where=f"{self.algo} hyperparameters for {self.env_id}")
        tf = self.hyperparams.get("train_freq")
        if self.n_envs > 1 and isinstance(tf, (list, tuple)) and len(tf) == 2 and tf[1] == "episode":
            raise ValueError(
                f"train_freq {list(tf)} counts episodes, which stable-baselines3 trains on one env only: "
                f"use --n-envs 1 (got {self.n_envs}) or a train_freq in steps"
            )
