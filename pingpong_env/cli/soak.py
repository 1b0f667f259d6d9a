"""A soak test of the environments (a benchmark, not a test): many seeded episodes of every id with random actions.

:func:`soak_env` runs ``episodes`` episodes of one id in one env (reset with seed i, one random action from a
Generator seeded with ``seed``), and records at every ``every`` episodes the process's resident memory [MB] and
the number of PyBullet physics clients connected in the process; every exception an episode raises is recorded
with its episode and type (the soak goes on). At the end the env is closed and the clients are counted again.
:func:`soak` runs the ids in parallel worker processes (one env per process, ``jobs`` at a time), so that one
id's memory is not mixed with another's. ``scripts/soak.py`` is the command line.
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


def soak_env(env_id: str, episodes: int, every: int = 1000, seed: int = 0) -> dict[str, Any]:
    """Soak one id in this process; see the module docstring. Returns the samples, the exceptions and totals."""
    import gymnasium as gym

    import pingpong_env  # noqa: F401  (registers the ids)

    warnings.simplefilter("ignore", RuntimeWarning)
    rng = np.random.default_rng(seed)
    t0 = time.perf_counter()
    env = gym.make(env_id)
    samples = [{"episode": 0, "rss_mb": rss_mb(), "clients": clients_connected()}]
    errors: list[dict[str, Any]] = []
    outcomes: dict[str, int] = {}
    for i in range(episodes):
        try:
            env.reset(seed=i)
            _, _, _, _, info = env.step(rng.uniform(-1.0, 1.0, env.action_space.shape).astype(np.float32))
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


def _job(args: tuple[str, int, int, int]) -> dict[str, Any]:
    return soak_env(*args)


def soak(env_ids: list[str], episodes: int, every: int = 1000, seed: int = 0, jobs: int = 2) -> dict[str, Any]:
    """Soak every id (one worker process each, ``jobs`` at a time); the per-id results and a summary."""
    if not (1 <= episodes <= 10_000_000):
        raise ValueError(f"episodes must be in [1, 10000000], got {episodes}")
    if not (1 <= every <= episodes):
        raise ValueError(f"every must be in [1, episodes], got {every}")
    if not (1 <= jobs <= 64):
        raise ValueError(f"jobs must be in [1, 64], got {jobs}")
    from pingpong_env.registration import ENV_IDS

    bad = [e for e in env_ids if e not in ENV_IDS]
    if bad:
        raise ValueError(f"unknown env id(s) {bad}; accepted: {', '.join(ENV_IDS)}")
    t0 = time.perf_counter()
    with ProcessPoolExecutor(max_workers=jobs, mp_context=get_context("spawn")) as pool:
        per_id = list(pool.map(_job, [(e, episodes, every, seed) for e in env_ids]))
    return {
        "episodes_per_id": episodes,
        "every": every,
        "seed": seed,
        "per_id": per_id,
        "exceptions": sum(len(r["errors"]) for r in per_id),
        "clients_max": max(r["clients_max"] for r in per_id),
        "clients_after_close": max(r["clients_after_close"] for r in per_id),
        "rss_growth_after_first_mb_max": max(r["rss_growth_after_first_mb"] for r in per_id),
        "wall_s": time.perf_counter() - t0,
    }
