"""A soak test of the environments (a benchmark, not a test): many seeded episodes with random actions.

:func:`soak_env` runs ``episodes`` episodes of one id and observation mode in one env (reset with seed i, one random
action per decision from a Generator seeded with ``seed``), and records at every ``every`` episodes the process's
resident memory [MB] and the number of PyBullet physics clients connected in the process; every exception an episode
raises is recorded with its episode and type (the soak goes on). At the end the env is closed and the clients are
counted again. :func:`soak` runs every (id, observation mode) pair in parallel worker processes (one env per
process, ``jobs`` at a time), so that one env's memory is not mixed with another's. ``scripts/soak.py`` is the
command line.
"""

from __future__ import annotations

import resource
import time
import traceback
import warnings
from concurrent.futures import ProcessPoolExecutor
from multiprocessing import get_context
from typing import Any

import numpy as np

MAX_CLIENT_ID = 256  # client ids PyBullet hands out in one process are small integers, reused after disconnect


def rss_mb() -> float:
    """Resident memory of this process [MB] (VmRSS; peak RSS where /proc is missing)."""
    try:
        with open("/proc/self/status") as f:
            for line in f:
                if line.startswith("VmRSS:"):
                    return int(line.split()[1]) / 1024.0
    except OSError:  # pragma: no cover - not Linux
        pass
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0


def clients_connected() -> int:
    """How many PyBullet physics clients are connected in this process."""
    from pingpong_env.world.client import pybullet

    return sum(bool(pybullet.isConnected(physicsClientId=i)) for i in range(MAX_CLIENT_ID))


def soak_env(
    env_id: str,
    episodes: int,
    every: int = 1000,
    seed: int = 0,
    obs_mode: str | None = None,
    settings: dict[str, Any] | None = None,
) -> dict[str, Any]:
    """Soak one id (with ``obs_mode``, None: its default, and the task ``settings``, ``config=`` of the env) in this
    process; see the module docstring. Returns the samples, the exceptions and totals."""
    import gymnasium as gym

    import pingpong_env  # noqa: F401  (registers the ids)

    warnings.simplefilter("ignore", RuntimeWarning)
    rng = np.random.default_rng(seed)
    t0 = time.perf_counter()
    kw: dict[str, Any] = {} if obs_mode is None else {"obs_mode": obs_mode}
    env = gym.make(env_id, **kw, **({"config": settings} if settings else {}))
    samples = [{"episode": 0, "rss_mb": rss_mb(), "clients": clients_connected()}]
    errors: list[dict[str, Any]] = []
    outcomes: dict[str, int] = {}
    for i in range(episodes):
        try:
            env.reset(seed=i)
            done = False
            while not done:  # one step, or one per decision of a re-planning env
                a = rng.uniform(-1.0, 1.0, env.action_space.shape).astype(np.float32)
                _, _, done, _, info = env.step(a)
            outcomes[info["outcome"]] = outcomes.get(info["outcome"], 0) + 1
        except Exception as exc:  # recorded; the soak goes on
            errors.append(
                {
                    "episode": i,
                    "type": type(exc).__name__,
                    "message": str(exc)[:500],
                    "where": traceback.format_exc(limit=3)[-800:],
                }
            )
        if (i + 1) % every == 0 or i + 1 == episodes:
            samples.append({"episode": i + 1, "rss_mb": rss_mb(), "clients": clients_connected()})
    env.close()
    rss = [s["rss_mb"] for s in samples[1:]]
    return {
        "env_id": env_id,
        "obs_mode": env.unwrapped.obs_mode,
        "episodes": episodes,
        "samples": samples,
        "errors": errors,
        "outcomes": outcomes,
        "clients_max": max(s["clients"] for s in samples),
        "clients_after_close": clients_connected(),
        "rss_first_mb": rss[0],
        "rss_last_mb": rss[-1],
        "rss_growth_after_first_mb": rss[-1] - rss[0],
        "wall_s": time.perf_counter() - t0,
    }


def _job(args: tuple) -> dict[str, Any]:
    return soak_env(*args)


def soak(
    env_ids: list[str],
    episodes: int,
    every: int = 1000,
    seed: int = 0,
    jobs: int = 2,
    obs_modes: list[str] | None = None,
    settings: dict[str, Any] | None = None,
) -> dict[str, Any]:
    """Soak every id with every observation mode of ``obs_modes`` (None: each id's default) and the task
    ``settings`` (``--set`` items parsed, :func:`pingpong_env.task.parse_task_settings`), one worker process per
    pair, ``jobs`` at a time; the per-pair results (``per_id``) and a summary. A deprecated id is its new one with
    its mode (FutureWarning); ValueError listing the accepted ids or modes for an unknown one."""
    if not (1 <= episodes <= 10_000_000):
        raise ValueError(f"episodes must be in [1, 10000000], got {episodes}")
    if not (1 <= every <= episodes):
        raise ValueError(f"every must be in [1, episodes], got {every}")
    if not (1 <= jobs <= 64):
        raise ValueError(f"jobs must be in [1, 64], got {jobs}")
    from pingpong_env.observations import OBS_MODES
    from pingpong_env.registration import resolve_id

    bad = [m for m in obs_modes or [] if m not in OBS_MODES]
    if bad:
        raise ValueError(f"unknown obs_mode(s) {bad}; accepted: {', '.join(OBS_MODES)}")
    pairs = []
    for env_id in env_ids:
        new, mode = resolve_id(env_id)
        for m in obs_modes or [mode]:
            if (new, m) not in pairs:
                pairs.append((new, m))
    t0 = time.perf_counter()
    with ProcessPoolExecutor(max_workers=jobs, mp_context=get_context("spawn")) as pool:
        per_id = list(pool.map(_job, [(e, episodes, every, seed, m, settings) for e, m in pairs]))
    return {
        "episodes_per_id": episodes,
        "every": every,
        "seed": seed,
        "settings": settings or {},
        "per_id": per_id,
        "exceptions": sum(len(r["errors"]) for r in per_id),
        "clients_max": max(r["clients_max"] for r in per_id),
        "clients_after_close": max(r["clients_after_close"] for r in per_id),
        "rss_growth_after_first_mb_max": max(r["rss_growth_after_first_mb"] for r in per_id),
        "wall_s": time.perf_counter() - t0,
    }
