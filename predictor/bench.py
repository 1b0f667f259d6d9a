"""Predictor speed for ``pingpong bench``: per-frame update + full prediction, and the batched API."""

from __future__ import annotations

import time

import numpy as np


def _frames(n: int = 60, seed: int = 0) -> tuple[np.ndarray, np.ndarray]:
    """A noisy ballistic flight at 120 Hz from behind the opponent's end (closed form, fixed parameters)."""
    from .flight import PAPER_TABLE1, propagate

    rng = np.random.default_rng(seed)
    t = np.arange(n) / 120.0
    p, _ = propagate(np.array([-1.5, 0.1, 0.25]), np.array([6.0, -0.3, 1.2]), PAPER_TABLE1.before, t)
    return t, p.reshape(n, 3) + rng.normal(0, 0.003, (n, 3))


def update_us(method: str = "adaptive", reps: int = 5) -> tuple[float, float]:
    """(median wall time [us] of one update(t, xyz) plus a predict() (bounce + hit), this process's CPU time per
    frame over all of them [us], the mean: less moved by other load on the machine), on one core."""
    from . import make_predictor

    t, p = _frames(30)
    pred = make_predictor(method)
    rows = [tuple(r) for r in p.tolist()]
    times = []
    c0 = time.process_time()
    for _ in range(reps):
        pred.reset()
        for tt, xyz in zip(t.tolist(), rows):
            a = time.perf_counter()
            pred.update(tt, xyz)
            pred.predict()
            times.append(time.perf_counter() - a)
    cpu = (time.process_time() - c0) / len(times)
    # the first frames (not ready, filter start-up) are included: they are part of a real episode
    return float(np.median(times) * 1e6), float(cpu * 1e6)


def kf10_us(reps: int = 5, n: int = 2000) -> float:
    """The yardstick [us]: one predict + update of filterpy's linear ``KalmanFilter`` with 10 states and 3
    measurements (the size of the spin filter's state and of a camera frame; constant matrices, no model, no
    prediction), the fastest of ``reps`` runs of ``n`` steps. The predictor's frame divided by it is less moved by the
    machine than either (here 5.0-6.5 on the idle machine while both swung 2x; 3 with two other processes on its
    two cores), a rough way to compare machines."""
    from filterpy.kalman import KalmanFilter

    kf = KalmanFilter(dim_x=10, dim_z=3)
    kf.F[0:3, 3:6] = np.eye(3) / 120.0
    kf.H[:, 0:3] = np.eye(3)
    kf.R *= 0.003**2
    kf.Q *= 1e-6
    z = np.zeros(3)
    best = np.inf
    for _ in range(reps):
        a = time.perf_counter()
        for _ in range(n):
            kf.predict()
            kf.update(z)
        best = min(best, time.perf_counter() - a)
    return float(best / n * 1e6)


def batch_us_per_traj(n: int = 10_000, reps: int = 5, adaptive: bool = True) -> float:
    """Wall time [us] per state of predict_batch (with adapt_batch when ``adaptive``) over n states."""
    from .batch import adapt_batch, predict_batch
    from .model import load_model

    model = load_model()
    rng = np.random.default_rng(1)
    pos = np.column_stack([rng.uniform(-1.0, -0.4, n), rng.uniform(-0.3, 0.3, n), rng.uniform(0.15, 0.35, n)])
    vel = np.column_stack([rng.uniform(4.0, 8.0, n), rng.uniform(-0.5, 0.5, n), rng.uniform(-0.5, 1.5, n)])
    best = np.inf
    for _ in range(reps):
        a = time.perf_counter()
        params = adapt_batch(pos, vel, model) if adaptive and model.adaptive else model.fixed
        predict_batch(pos, vel, params)
        best = min(best, time.perf_counter() - a)
    return float(best / n * 1e6)


def bench(quick: bool = False) -> dict[str, float]:
    """{"predictor_update_us": median us per frame (adaptive), "predictor_update_cpu_us": its CPU us per frame
    (mean), "predictor_batch_us_per_traj": us per state, "kf10_us": the yardstick (:func:`kf10_us`),
    "predictor_update_per_kf10": the frame's median in those steps}."""
    reps = 2 if quick else 8
    kf_runs = (2, 500) if quick else (5, 2000)
    k0 = kf10_us(*kf_runs)
    wall_us, cpu_us = update_us("adaptive", reps)
    k = min(k0, kf10_us(*kf_runs))  # measured on both sides of the predictor's run
    return {
        "predictor_update_us": round(wall_us, 2),
        "predictor_update_cpu_us": round(cpu_us, 2),
        "predictor_batch_us_per_traj": round(batch_us_per_traj(10_000, 2 if quick else 5), 3),
        "kf10_us": round(k, 2),
        "predictor_update_per_kf10": round(wall_us / k, 2),
    }
