"""Throughput of the ball world (``pingpong bench``): physics steps/s, bare PyBullet steps/s, serves/s."""

from __future__ import annotations

import time

import numpy as np


def bench(quick: bool = False) -> dict[str, float]:
    """Measure on one core. Keys: ``physics_steps_per_s`` (the ball world with aerodynamics and contacts,
    fast path), ``lockstep_steps_per_s`` (the same with PyBullet stepped and the ball synced every step, as the
    envs run it), ``bare_steps_per_s`` (PyBullet stepping the same scene, no aerodynamics), their ratio
    ``physics_to_bare_ratio``, ``serves_per_s`` (simulating sampled 'paper' serves, launch to second contact),
    and per preset the legal serves sampled per second (draw + aim + legality flights) and acceptance rate."""
    from pingpong_env.serves import ServeSampler
    from pingpong_env.world import BallState, BallWorld

    n_serves = 40 if quick else 200
    n_bare = 50_000 if quick else 300_000
    with BallWorld() as world:
        serves = ServeSampler("paper", np.random.default_rng(0)).sample_many(n_serves)
        t = time.perf_counter()
        steps = 0
        for s in serves:
            traj = world.simulate(s)
            steps += len(traj) - 1
        el = time.perf_counter() - t
        serves_per_s = n_serves / el
        physics = steps / el
        st = BallState(serves[0].pos, serves[0].vel, serves[0].spin)
        n_lock = 2_000 if quick else 10_000
        t = time.perf_counter()
        done = 0
        while done < n_lock:
            traj, _ = world.fly(st, 0.0, 3.0, ("second_bounce",), on_step=lambda *a: None)
            done += len(traj) - 1
        lock = done / (time.perf_counter() - t)
        world.set_ball(BallState([0.0, 0.0, 0.5], [0.0, 0.0, 0.0]))
        t = time.perf_counter()
        world.step_bare(n_bare)
        bare = n_bare / (time.perf_counter() - t)
    sampling: dict[str, float] = {}
    from pingpong_env.serves import PRESETS

    for preset in PRESETS:
        sampler = ServeSampler(preset, np.random.default_rng(0))
        t = time.perf_counter()
        sampler.sample_many(10 if quick else 100)
        sampling[f"serve_sampling_per_s_{preset}"] = (10 if quick else 100) / (time.perf_counter() - t)
        sampling[f"serve_acceptance_{preset}"] = sampler.acceptance_rate
    return {
        "physics_steps_per_s": physics,
        "lockstep_steps_per_s": lock,
        "bare_steps_per_s": bare,
        "physics_to_bare_ratio": physics / bare,
        "serves_per_s": serves_per_s,
        "serve_steps_mean": steps / n_serves,
        **sampling,
    }
