"""Gymnasium ids of the hitting environments, one per observation mode (loop-registered).

``PingPong-v0`` (adaptive predictor), ``PingPongFixed-v0``, ``PingPongPoly-v0``, ``PingPongLearned-v0`` (the
neural-network predictor), ``PingPongOracle-v0``, ``PingPongRaw-v0``, the goal-conditioned ``PingPongGoal-v0`` (dict
observation for HER) and the re-planning ``PingPongReplan-v0`` (adaptive), ``PingPongReplanFixed-v0``,
``PingPongReplanPoly-v0``, ``PingPongReplanLearned-v0``, ``PingPongReplanOracle-v0``, ``PingPongReplanRaw-v0``
(:mod:`pingpong_env.replan`). All accept the keyword arguments of :class:`pingpong_env.envs.PingPongEnv`
(``obs_mode=``, ``serve=``, ``render_mode=``, ...). Registering imports nothing heavy.
"""

from __future__ import annotations

ENV_IDS: dict[str, str] = {
    "PingPong-v0": "adaptive",
    "PingPongFixed-v0": "fixed",
    "PingPongPoly-v0": "poly",
    "PingPongLearned-v0": "learned",
    "PingPongOracle-v0": "oracle",
    "PingPongRaw-v0": "raw",
}
_CLASSES = {
    "adaptive": "PingPongAdaptiveEnv",
    "fixed": "PingPongFixedEnv",
    "poly": "PingPongPolyEnv",
    "learned": "PingPongLearnedEnv",
    "oracle": "PingPongOracleEnv",
    "raw": "PingPongRawEnv",
}


GOAL_ENV_IDS: dict[str, str] = {"PingPongGoal-v0": "PingPongGoalEnv"}  # goal-conditioned (HER), any obs_mode
# re-planning (pingpong_env.replan): one decision per camera frame until the stroke is committed
REPLAN_ENV_IDS: dict[str, str] = {
    "PingPongReplan-v0": "adaptive",
    "PingPongReplanFixed-v0": "fixed",
    "PingPongReplanPoly-v0": "poly",
    "PingPongReplanLearned-v0": "learned",
    "PingPongReplanOracle-v0": "oracle",
    "PingPongReplanRaw-v0": "raw",
}


def register_envs() -> None:
    """Register every id with gymnasium (idempotent)."""
    from gymnasium.envs.registration import register, registry

    for env_id, mode in ENV_IDS.items():
        if env_id in registry:
            continue
        register(id=env_id, entry_point=f"pingpong_env.envs:{_CLASSES[mode]}")
    for env_id, cls in GOAL_ENV_IDS.items():
        if env_id not in registry:
            register(id=env_id, entry_point=f"pingpong_env.envs:{cls}")
    for env_id, mode in REPLAN_ENV_IDS.items():
        if env_id not in registry:
            register(id=env_id, entry_point="pingpong_env.replan:PingPongReplanEnv", kwargs={"obs_mode": mode})
