"""Gymnasium ids of the hitting environments: three ids, the variants chosen by keyword arguments.

- ``PingPong-v0``: one decision per episode (:class:`pingpong_env.envs.PingPongEnv`);
- ``PingPongReplan-v0``: a decision at every camera frame until the stroke is committed
  (:class:`pingpong_env.replan.PingPongReplanEnv`);
- ``PingPongGoal-v0``: the one-step task with a goal-conditioned dict observation for HER
  (:class:`pingpong_env.envs.PingPongGoalEnv`).

Each takes ``obs_mode=`` (:data:`pingpong_env.observations.OBS_MODES`, default ``adaptive``) and the other keyword
arguments of :class:`~pingpong_env.envs.PingPongEnv` (``serve=``, ``config=``, ``render_mode=``, ...):
``gym.make("PingPong-v0", obs_mode="oracle")``. The per-mode ids of version 0.1 (``PingPongOracle-v0``,
``PingPongReplanRaw-v0``, ...; :data:`DEPRECATED_IDS`) stay registered until 0.3.0: they make the same
environment as the new id with that ``obs_mode`` and warn (FutureWarning) naming it. Registering imports nothing
heavy.
"""

from __future__ import annotations

import importlib
from typing import Any

#: the ids and their environment classes (``module:Class``)
ENTRY_POINTS: dict[str, str] = {
    "PingPong-v0": "pingpong_env.envs:PingPongEnv",
    "PingPongReplan-v0": "pingpong_env.replan:PingPongReplanEnv",
    "PingPongGoal-v0": "pingpong_env.envs:PingPongGoalEnv",
}
#: the observation modes that had an id of their own: the old id is the family's name with the mode's in it
_RENAMED_MODES = {"Fixed": "fixed", "Poly": "poly", "Learned": "learned", "Oracle": "oracle", "Raw": "raw"}
#: deprecated per-mode ids: old id -> (new id, obs_mode); each makes the new id's env with that obs_mode and warns
DEPRECATED_IDS: dict[str, tuple[str, str]] = {
    f"PingPong{family}{name}-v0": (f"PingPong{family}-v0", mode)
    for family in ("", "Replan")
    for name, mode in _RENAMED_MODES.items()
}
#: every id ``gym.make`` accepts: the three ids, then the deprecated ones
ACCEPTED_IDS: tuple[str, ...] = (*ENTRY_POINTS, *DEPRECATED_IDS)

#: one-step ids -> the obs_mode each makes by default (``PingPong-v0`` and its deprecated per-mode aliases)
ENV_IDS: dict[str, str] = {
    "PingPong-v0": "adaptive",
    **{old: mode for old, (new, mode) in DEPRECATED_IDS.items() if new == "PingPong-v0"},
}
#: re-planning ids -> the obs_mode each makes by default (``PingPongReplan-v0`` and its deprecated aliases)
REPLAN_ENV_IDS: dict[str, str] = {
    "PingPongReplan-v0": "adaptive",
    **{old: mode for old, (new, mode) in DEPRECATED_IDS.items() if new == "PingPongReplan-v0"},
}
#: the goal-conditioned id -> its class in :mod:`pingpong_env.envs`
GOAL_ENV_IDS: dict[str, str] = {"PingPongGoal-v0": "PingPongGoalEnv"}


def resolve_id(env_id: str, obs_mode: str | None = None) -> tuple[str, str | None]:
    """(id, obs_mode) that ``env_id`` (with ``obs_mode``, None: the id's default) stands for: a deprecated id is
    its new id with its mode (``obs_mode`` wins where given), after a FutureWarning naming the new one; ValueError
    listing :data:`ACCEPTED_IDS` for an unknown id."""
    if env_id in ENTRY_POINTS:
        return env_id, obs_mode
    if env_id in DEPRECATED_IDS:
        from predictor.compat import warn_renamed

        new, mode = DEPRECATED_IDS[env_id]
        warn_renamed("env id", env_id, f"{new} with obs_mode={mode!r}")
        return new, mode if obs_mode is None else obs_mode
    raise ValueError(f"unknown env id {env_id!r}; accepted: {', '.join(ACCEPTED_IDS)}")


def make_renamed(renamed_from: str, **kwargs: Any) -> Any:
    """Entry point of the deprecated ids: the new id's environment made with ``kwargs`` (``obs_mode`` among
    them, the old id's unless given), after a FutureWarning naming the new id and ``obs_mode``."""
    from predictor.compat import warn_renamed

    new, mode = DEPRECATED_IDS[renamed_from]
    warn_renamed("env id", renamed_from, f"{new} with obs_mode={mode!r}", stacklevel=4)
    module, _, cls = ENTRY_POINTS[new].partition(":")
    return getattr(importlib.import_module(module), cls)(**kwargs)


def register_envs() -> None:
    """Register every id with gymnasium (idempotent)."""
    from gymnasium.envs.registration import register, registry

    for env_id, entry_point in ENTRY_POINTS.items():
        if env_id not in registry:
            register(id=env_id, entry_point=entry_point)
    for old, (_, mode) in DEPRECATED_IDS.items():
        if old not in registry:
            register(
                id=old,
                entry_point="pingpong_env.registration:make_renamed",
                kwargs={"renamed_from": old, "obs_mode": mode},
            )
