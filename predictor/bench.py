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


def update_us(method: str = "adaptive", reps: int = 5, **settings) -> tuple[float, float]:
    """(median wall time [us] of one update(t, xyz) plus a predict() (bounce + hit), this process's CPU time per
    frame over all of them [us], the mean: less moved by other load on the machine), on one core. settings: the
    method's settings (e.g. ``compiled=False``); a compiled predictor is warmed up (compiled) first."""
    from . import make_predictor

    t, p = _frames(30)
    pred = make_predictor(method, **settings)
    rows = [tuple(r) for r in p.tolist()]
    for tt, xyz in zip(t.tolist(), rows):  # compile outside the timing (or load the compiled code from its cache)
        pred.update(tt, xyz)
        pred.predict()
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


_START_SCRIPT = """
import time
t0 = time.perf_counter()
from predictor import make_predictor
p = make_predictor("adaptive")
for i in range(8):
    p.update(i / 120.0, (-1.5 + 0.05 * i, 0.1, 0.3 - 0.002 * i))
    p.predict()
print(time.perf_counter() - t0)
"""


def start_s() -> tuple[float, float, float, float]:
    """(first start, second start) [s] wall time, then the same in CPU time (user + system) [s]: in a fresh Python
    process, importing the predictor, building the default ``adaptive`` predictor and running its first 8 frames,
    with an empty numba cache (``NUMBA_CACHE_DIR`` a new temporary folder: the compile) and then again with the
    cache that run left (a later start's load). The CPU times include the interpreter's own start."""
    import os
    import resource
    import subprocess
    import sys
    import tempfile
    from pathlib import Path

    root = str(Path(__file__).resolve().parents[1])
    out: list[float] = []
    cpu: list[float] = []
    with tempfile.TemporaryDirectory(prefix="pingpong-numba-") as cache:
        env = {
            **os.environ,
            "NUMBA_CACHE_DIR": cache,
            "PYTHONPATH": os.pathsep.join([root, os.environ.get("PYTHONPATH", "")]),
        }
        env.pop("PINGPONG_COMPILED", None)
        for _ in range(2):
            c0 = resource.getrusage(resource.RUSAGE_CHILDREN)
            r = subprocess.run(
                [sys.executable, "-c", _START_SCRIPT], env=env, capture_output=True, text=True, check=True
            )
            c1 = resource.getrusage(resource.RUSAGE_CHILDREN)
            out.append(float(r.stdout.strip().splitlines()[-1]))
            cpu.append(c1.ru_utime - c0.ru_utime + c1.ru_stime - c0.ru_stime)
    return out[0], out[1], cpu[0], cpu[1]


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
    """The predictor's speed beside its yardstick measured in the same run:

    "predictor_update_us": median us per frame of the default ``adaptive`` predictor (update + predict; compiled
    unless ``PINGPONG_COMPILED=0``), "predictor_update_cpu_us": its CPU us per frame (mean);
    "predictor_update_compiled_us", "predictor_update_python_us": the same frame compiled and in the plain-Python
    reference (``compiled=False``), "predictor_compiled_speedup": their ratio; "predictor_paper_update_us": a frame
    of the paper's filter (method ``paper``); "predictor_batch_us_per_traj": us per state of the batched API;
    "kf10_us": the yardstick (:func:`kf10_us`, the fastest of runs on both sides of the frames);
    "predictor_update_per_kf10", "predictor_update_python_per_kf10", "predictor_paper_per_kf10": those frames in
    yardstick steps; "predictor_compile_s", "predictor_cached_start_s": :func:`start_s` (the first start with an
    empty numba cache, and the next one), "predictor_compile_cpu_s", "predictor_cached_start_cpu_s" their CPU
    time (less moved by other load): these four in the full run only (not ``quick``)."""
    reps = 2 if quick else 8
    kf_runs = (2, 500) if quick else (5, 2000)
    k0 = kf10_us(*kf_runs)
    wall_us, cpu_us = update_us("adaptive", reps)
    comp_us, _ = update_us("adaptive", reps, compiled=True)
    py_us, _ = update_us("adaptive", reps, compiled=False)
    paper_us, _ = update_us("paper", reps)
    k = min(k0, kf10_us(*kf_runs))  # measured on both sides of the predictor's runs
    out = {
        "predictor_update_us": round(wall_us, 2),
        "predictor_update_cpu_us": round(cpu_us, 2),
        "predictor_update_compiled_us": round(comp_us, 2),
        "predictor_update_python_us": round(py_us, 2),
        "predictor_compiled_speedup": round(py_us / comp_us, 2),
        "predictor_paper_update_us": round(paper_us, 2),
        "predictor_batch_us_per_traj": round(batch_us_per_traj(10_000, 2 if quick else 5), 3),
        "kf10_us": round(k, 2),
        "predictor_update_per_kf10": round(wall_us / k, 2),
        "predictor_update_python_per_kf10": round(py_us / k, 2),
        "predictor_paper_per_kf10": round(paper_us / k, 3),
    }
    if not quick:  # two fresh processes, one compiling from scratch: ~20 s of CPU
        cold, warm, cold_cpu, warm_cpu = start_s()
        out["predictor_compile_s"] = round(cold, 2)
        out["predictor_cached_start_s"] = round(warm, 2)
        out["predictor_compile_cpu_s"] = round(cold_cpu, 2)
        out["predictor_cached_start_cpu_s"] = round(warm_cpu, 2)
    return out
