"""Long runs: no memory growth, one physics client per environment, clients released on close."""

import resource
import warnings

import gymnasium as gym
import numpy as np
import pybullet as pb
import pytest

import pingpong_env  # noqa: F401

warnings.filterwarnings("ignore", category=RuntimeWarning)


def _rss_mb() -> float:
    with open("/proc/self/status") as f:
        for line in f:
            if line.startswith("VmRSS:"):
                return int(line.split()[1]) / 1024.0
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0


@pytest.mark.slow
def test_thousand_episodes_no_memory_or_client_growth():
    env = gym.make("PingPong-v0", obs_mode="oracle")
    cid = env.unwrapped.task.world.client.id
    rng = np.random.default_rng(0)
    rss = []
    for i in range(1000):
        env.reset(seed=i)
        env.step(rng.uniform(-1, 1, 6).astype(np.float32))
        if i in (200, 999):
            rss.append(_rss_mb())
    assert env.unwrapped.task.world.client.id == cid  # the same client all along
    n_bodies = pb.getNumBodies(physicsClientId=cid)
    assert n_bodies == 7  # floor, table, net, 2 posts, ball, arm: nothing accumulates
    assert rss[1] - rss[0] < 20.0, rss
    env.close()
    assert not pb.isConnected(physicsClientId=cid)


def test_environments_release_their_clients():
    ids = []
    for _ in range(5):
        e = gym.make("PingPong-v0", obs_mode="raw")
        e.reset(seed=0)
        e.step(np.zeros(6, np.float32))
        ids.append(e.unwrapped.task.world.client.id)
        e.close()
    assert not any(pb.isConnected(physicsClientId=i) for i in ids)
    assert len(set(ids)) == 1  # the id is freed and reused: clients do not pile up


def test_soak_runs_each_id_and_mode_and_refuses_unknown_names():
    from pingpong_env.cli.soak import soak

    with pytest.warns(FutureWarning, match="PingPongReplan-v0 with obs_mode='raw'"):
        r = soak(
            ["PingPongReplanRaw-v0", "PingPongGoal-v0"], episodes=2, every=1, jobs=1, settings={"arm.rail_limit": 1.2}
        )
    assert [(e["env_id"], e["obs_mode"]) for e in r["per_id"]] == [
        ("PingPongReplan-v0", "raw"),
        ("PingPongGoal-v0", "adaptive"),
    ]
    assert r["exceptions"] == 0 and r["clients_after_close"] == 0 and r["settings"] == {"arm.rail_limit": 1.2}
    assert all(sum(e["outcomes"].values()) == 2 for e in r["per_id"])  # every episode played to its end
    with pytest.raises(ValueError, match="unknown env id 'PingPongBogus-v0'; accepted: PingPong-v0, PingPongReplan"):
        soak(["PingPongBogus-v0"], episodes=1, every=1)
    with pytest.raises(ValueError, match="unknown obs_mode.*'bogus'.*accepted: adaptive"):
        soak(["PingPong-v0"], episodes=1, every=1, obs_modes=["bogus"])
