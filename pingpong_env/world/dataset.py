"""Collection of recorded serve datasets from the simulated world (``pingpong collect``).

The file format, :class:`Dataset`, :func:`save_dataset` and :func:`load_dataset` live in :mod:`predictor.data`
(re-exported here) so that the predictor can read recordings without importing the simulator.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import Any

import numpy as np

from predictor.data import (  # noqa: F401  (re-exported)
    DATASET_FORMAT,
    DATASET_VERSION,
    EVENT_KINDS,
    SCALAR_KEYS,
    VEC_KEYS,
    Dataset,
    TrajectoryRecord,
    load_dataset,
    save_dataset,
)


def crossing_after(traj, x_plane: float, t_from: float) -> tuple[float, np.ndarray, np.ndarray] | None:
    """First time after t_from the true flight crosses x = x_plane moving +x (bisection on Trajectory.at)."""
    t, p = traj.t, traj.pos
    m = np.nonzero((t >= t_from) & (p[:, 0] >= x_plane))[0]
    if len(m) == 0:
        return None
    k = int(m[0])
    if k == 0 or t[k - 1] < t_from:
        if p[k, 0] == x_plane:
            return float(t[k]), p[k].copy(), traj.vel[k].copy()
        return None
    a, b = float(t[k - 1]), float(t[k])
    for _ in range(50):
        c = 0.5 * (a + b)
        if traj.at(c)[0][0, 0] < x_plane:
            a = c
        else:
            b = c
    pos, vel, _ = traj.at(b)
    return b, pos[0], vel[0]


def collect(
    n: int,
    preset: str = "mixed",
    seed: int = 0,
    camera_config: Any = None,
    virtual_plane_x: float | None = None,
    hit_plane_x: float | None = None,
    true_rate: float = 240.0,
    progress: Callable[[int], None] | None = None,
    spin_scale: float = 1.0,
) -> Dataset:
    """Simulate ``n`` legal serves of ``preset`` in the world and record them (seeded by ``seed``).

    ``spin_scale`` multiplies each sampled spin (0: spinless serves, for diagnostics); a scaled serve that is
    no longer legal is redrawn.
    """
    from pingpong_env.world.camera import Camera, CameraConfig
    from pingpong_env.world.flight import BallWorld
    from pingpong_env.world.serves import PRESETS, ServeSampler
    from predictor import DEFAULT_HIT_PLANE_X, VIRTUAL_PLANE_X

    if not (math.isfinite(spin_scale) and 0.0 <= spin_scale <= 10.0):
        raise ValueError(f"spin_scale must be in [0, 10], got {spin_scale}")
    if not (isinstance(n, int) and 1 <= n <= 100_000):
        raise ValueError(f"n must be an integer in [1, 100000], got {n!r}")
    if preset not in PRESETS:
        raise ValueError(f"unknown serve preset {preset!r}; accepted: {list(PRESETS)}")
    vpx = VIRTUAL_PLANE_X if virtual_plane_x is None else float(virtual_plane_x)
    hpx = DEFAULT_HIT_PLANE_X if hit_plane_x is None else float(hit_plane_x)
    cam_cfg = camera_config or CameraConfig()
    ss = np.random.SeedSequence(seed)
    r_serve, r_cam = (np.random.default_rng(s) for s in ss.spawn(2))
    sampler = ServeSampler(preset, r_serve)
    camera = Camera(cam_cfg, r_cam)
    world = BallWorld()
    cols: dict[str, list] = {
        k: []
        for k in (
            "serve_pos",
            "serve_vel",
            "serve_spin",
            "serve_preset",
            "true_t",
            "true_pos",
            "true_vel",
            "true_spin",
            "frame_t",
            "frame_pos",
            "frame_true",
            "event_kind",
            "event_t",
            "event_pos",
            "event_vel_in",
            "event_vel_out",
            "event_spin_in",
            "event_spin_out",
            *VEC_KEYS[3:],
            *SCALAR_KEYS,
        )
    }
    try:
        for i in range(n):
            serve = sampler.sample()
            if spin_scale != 1.0:
                from pingpong_env.world.serves import Serve

                serve = Serve(serve.pos, serve.vel, serve.spin * spin_scale)
                while not sampler.check(serve):
                    s2 = sampler.sample()
                    serve = Serve(s2.pos, s2.vel, s2.spin * spin_scale)
            traj = world.simulate(serve, stop="floor")
            frames = camera.observe(traj)
            tr = traj.resample(true_rate)
            cols["serve_pos"].append(serve.pos)
            cols["serve_vel"].append(serve.vel)
            cols["serve_spin"].append(serve.spin)
            cols["serve_preset"].append(preset)
            cols["true_t"].append(tr.t)
            cols["true_pos"].append(tr.pos)
            cols["true_vel"].append(tr.vel)
            cols["true_spin"].append(tr.spin)
            cols["frame_t"].append(np.asarray(frames.t, float))
            cols["frame_pos"].append(np.asarray(frames.pos, float))
            cols["frame_true"].append(traj.at(frames.t)[0] if len(frames.t) else np.zeros((0, 3)))
            ev = traj.events
            cols["event_kind"].append(np.array([EVENT_KINDS.index(e.kind) for e in ev], dtype=np.int64))
            cols["event_t"].append(np.array([e.t for e in ev], dtype=float))
            for k, attr in (
                ("event_pos", "pos"),
                ("event_vel_in", "vel_in"),
                ("event_vel_out", "vel_out"),
                ("event_spin_in", "spin_in"),
                ("event_spin_out", "spin_out"),
            ):
                cols[k].append(np.array([getattr(e, attr) for e in ev], dtype=float).reshape(-1, 3))
            nan3 = np.full(3, np.nan)
            bounce = next((e for e in ev if e.kind == "table"), None)
            cv = crossing_after(traj, vpx, 0.0)
            if cv is not None and bounce is not None and cv[0] > bounce.t:
                cv = None
            cols["v_t"].append(cv[0] if cv else math.nan)
            cols["v_pos"].append(cv[1] if cv else nan3)
            cols["v_vel"].append(cv[2] if cv else nan3)
            cols["r_t"].append(bounce.t if bounce else math.nan)
            cols["r_pos"].append(np.asarray(bounce.pos, float) if bounce else nan3)
            cols["r_vel_in"].append(np.asarray(bounce.vel_in, float) if bounce else nan3)
            cols["r_vel_out"].append(np.asarray(bounce.vel_out, float) if bounce else nan3)
            ch = crossing_after(traj, hpx, bounce.t) if bounce else None
            cols["h_t"].append(ch[0] if ch else math.nan)
            cols["h_pos"].append(ch[1] if ch else nan3)
            cols["h_vel"].append(ch[2] if ch else nan3)
            if progress:
                progress(i)
    finally:
        world.close()
    arrays: dict[str, np.ndarray] = {}
    for k in ("serve_pos", "serve_vel", "serve_spin", *VEC_KEYS[3:]):
        arrays[k] = np.array(cols[k], dtype=float).reshape(n, 3)
    for k in SCALAR_KEYS:
        arrays[k] = np.array(cols[k], dtype=float)
    arrays["serve_preset"] = np.array(cols["serve_preset"])
    for name, keys in (
        ("true", ("true_t", "true_pos", "true_vel", "true_spin")),
        ("frame", ("frame_t", "frame_pos", "frame_true")),
        (
            "event",
            ("event_kind", "event_t", "event_pos", "event_vel_in", "event_vel_out", "event_spin_in", "event_spin_out"),
        ),
    ):
        arrays[f"{name}_off"] = np.concatenate([[0], np.cumsum([len(x) for x in cols[keys[0]]])]).astype(np.int64)
        for k in keys:
            arrays[k] = np.concatenate(cols[k]) if cols[k] else np.zeros(0)
    meta = {
        "seed": seed,
        "preset": preset,
        "n": n,
        "virtual_plane_x": vpx,
        "hit_plane_x": hpx,
        "true_rate": true_rate,
        "camera": {k: (list(v) if isinstance(v, tuple) else v) for k, v in vars(cam_cfg).items()},
        "world_dt": world.config.dt if hasattr(world, "config") else None,
        "acceptance_rate": sampler.acceptance_rate,
        "spin_scale": spin_scale,
    }
    return Dataset(arrays, meta)
