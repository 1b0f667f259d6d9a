"""Seeding: identical episodes for identical seeds (one process, two processes, Dummy vs Subproc VecEnv)."""

import json
import os
import subprocess
import sys
import warnings

import gymnasium as gym
import numpy as np
import pytest

import pingpong_env  # noqa: F401

warnings.filterwarnings("ignore", category=RuntimeWarning)

ACTION = np.array([0.1, -0.2, 0.05, 0.3, -0.1, 0.2], dtype=np.float32)
SCRIPT = """
import json, sys, warnings
warnings.simplefilter("ignore")
import gymnasium as gym, numpy as np
import pingpong_env
env = gym.make("PingPong-v0")
out = []
for seed in (11, 12):
    obs, _ = env.reset(seed=seed)
    _, r, _, _, info = env.step(np.array(%s, dtype=np.float32))
    out.append({"obs": [float(x).hex() for x in obs], "r": float(r).hex(),
                "outcome": info["outcome"]})
print(json.dumps(out))
"""


def _episode(env, seed):
    obs, _ = env.reset(seed=seed)
    _, r, _, _, info = env.step(ACTION)
    return obs, r, info


def test_same_seed_same_episode_different_seed_differs():
    env = gym.make("PingPong-v0")
    o1, r1, i1 = _episode(env, 5)
    _episode(env, 9)  # something in between must not leak into the next episode
    o2, r2, i2 = _episode(env, 5)
    assert o1.tobytes() == o2.tobytes() and r1 == r2 and i1 == i2
    o3, r3, i3 = _episode(env, 6)
    assert o3.tobytes() != o1.tobytes()
    assert i3["decision_time"] != i1["decision_time"] or i3["serve"] != i1["serve"]
    env.close()


def test_bit_identical_across_two_processes():
    code = SCRIPT % ACTION.tolist()
    runs = [
        subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True, timeout=120)
        for _ in range(2)
    ]
    a, b = (json.loads(r.stdout.strip().splitlines()[-1]) for r in runs)
    assert a == b
    env = gym.make("PingPong-v0")  # and this process agrees with them
    obs, r, info = _episode(env, 11)
    assert [float(x).hex() for x in obs] == a[0]["obs"] and float(r).hex() == a[0]["r"]
    env.close()


def test_dummy_and_subproc_vec_envs_agree():
    from stable_baselines3.common.vec_env import DummyVecEnv, SubprocVecEnv

    def make():
        import warnings as w

        import pingpong_env  # noqa: F401,F811  (registers the ids in the worker)

        w.simplefilter("ignore")
        return gym.make("PingPong-v0", obs_mode="oracle")

    results = []
    for cls in (DummyVecEnv, SubprocVecEnv):
        vec = cls([make, make])
        vec.seed(21)
        obs = vec.reset()
        rows = [obs.copy()]
        for _ in range(2):
            obs, rew, done, infos = vec.step(np.stack([ACTION, -ACTION]))
            rows.append(obs.copy())
            rows.append(rew.copy())
            assert done.all()
        results.append(rows)
        vec.close()
    for a, b in zip(*results):  # (Dummy keeps rewards in float32, Subproc in float64)
        np.testing.assert_array_equal(np.asarray(a, np.float32), np.asarray(b, np.float32))


@pytest.mark.skipif(not hasattr(os, "sched_setaffinity"), reason="no CPU affinity control on this platform")
def test_pin_worker_pins_to_the_ranks_allowed_cpu_cyclically():
    from pingpong_env.vec import pin_worker

    allowed = sorted(os.sched_getaffinity(0))
    try:
        for rank in range(len(allowed) + 1):
            os.sched_setaffinity(0, set(allowed))  # a fresh worker inherits the parent's set
            cpu = pin_worker(rank)
            assert cpu == allowed[rank % len(allowed)] and os.sched_getaffinity(0) == {cpu}
    finally:
        os.sched_setaffinity(0, set(allowed))
