"""Throughput of the ball world (``pingpong bench``): physics steps/s, bare PyBullet steps/s, serves/s.

Each figure is the best of ``repeats`` interleaved rounds (timeit's convention: the least disturbed round),
on one core (this process).
"""

from __future__ import annotations

import time

import numpy as np


def bench(quick: bool = False) -> dict[str, float]:
    """Measure. Keys: ``physics_steps_per_s`` (the ball world with aerodynamics and contacts, fast path:
    simulating 'paper' serves launch to second contact), ``serves_per_s`` (the same serves per second),
    ``lockstep_steps_per_s`` (PyBullet stepped and the ball synced every step, as the envs run it),
    ``bare_steps_per_s`` (PyBullet stepping the same scene, no aerodynamics), ``physics_to_bare_ratio``, and per
    preset the legal serves sampled per second (draw + aim + legality flights) and the acceptance rate."""
    from pingpong_env.world.flight import BallState, BallWorld
    from pingpong_env.world.serves import PRESETS, ServeSampler

    repeats = 2 if quick else 3
    n_serves = 20 if quick else 100
    n_bare = 20_000 if quick else 200_000
    n_lock = 2_000 if quick else 10_000
    best = {"physics": 0.0, "serves": 0.0, "lock": 0.0, "bare": 0.0}
    with BallWorld() as world:
        serves = ServeSampler("paper", np.random.default_rng(0)).sample_many(n_serves)
        steps = 0
        for _ in range(repeats):
            t = time.perf_counter()
            steps = 0
            for s in serves:
                steps += len(world.simulate(s)) - 1
            el = time.perf_counter() - t
            best["physics"] = max(best["physics"], steps / el)
            best["serves"] = max(best["serves"], n_serves / el)

            st = BallState(serves[0].pos, serves[0].vel, serves[0].spin)
            t = time.perf_counter()
            done = 0
            while done < n_lock:
                traj, _ = world.fly(st, 0.0, 3.0, ("second_bounce",), on_step=lambda *a: None)
                done += len(traj) - 1
            best["lock"] = max(best["lock"], done / (time.perf_counter() - t))

            world.set_ball(BallState([0.0, 0.0, 0.5], [0.0, 0.0, 0.0]))
            t = time.perf_counter()
            world.step_bare(n_bare)
            best["bare"] = max(best["bare"], n_bare / (time.perf_counter() - t))
    sampling: dict[str, float] = {}
    n_sample = 10 if quick else 100
    for preset in PRESETS:
        sampler = ServeSampler(preset, np.random.default_rng(0))
        t = time.perf_counter()
        sampler.sample_many(n_sample)
        sampling[f"serve_sampling_per_s_{preset}"] = n_sample / (time.perf_counter() - t)
        sampling[f"serve_acceptance_{preset}"] = sampler.acceptance_rate
    return {
        "physics_steps_per_s": best["physics"],
        "lockstep_steps_per_s": best["lock"],
        "bare_steps_per_s": best["bare"],
        "physics_to_bare_ratio": best["physics"] / best["bare"],
        "serves_per_s": best["serves"],
        "serve_steps_mean": steps / n_serves,
        **sampling,
    }
