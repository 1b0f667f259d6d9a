"""Batched prediction: many ball states at once (numpy, no Python loop over states).

``predict_batch(pos, vel, params)`` gives, for N states (N, 3) [m, m/s] at time 0, the bounce time (24),
point and velocities (20), and the hit-plane crossing, exactly as :func:`predictor.methods.paper.predict_from_state`
does for one state. ``adapt_batch`` runs the online adaptation (section 5.2) for N states through the maps.
Times are relative to the states' time.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .flight import (
    BALL_RADIUS,
    BOUNCE_EDGE_MARGIN,
    FLOOR_Z,
    ModelParams,
    collision_time,
    crossing_time_x,
    over_table,
    propagate,
)
from .interface import DEFAULT_HIT_PLANE_X
from .model import PredictorModel, stack_maps


@dataclass
class BatchPrediction:
    """Per state: has_bounce/has_hit (N,) bool; bounce_t, hit_t (N,) [s from the state's time]; positions and
    velocities (N, 3). Entries without a bounce/hit are NaN."""

    has_bounce: np.ndarray
    bounce_t: np.ndarray
    bounce_pos: np.ndarray
    bounce_vel_in: np.ndarray
    bounce_vel_out: np.ndarray
    has_hit: np.ndarray
    hit_t: np.ndarray
    hit_pos: np.ndarray
    hit_vel: np.ndarray


def _params_array(params, n: int) -> np.ndarray:
    if isinstance(params, ModelParams):
        return np.broadcast_to(params.as_array(), (n, 8))
    p = np.asarray(params, dtype=float)
    if p.shape == (8,):
        return np.broadcast_to(p, (n, 8))
    if p.shape != (n, 8):
        raise ValueError(f"params must be ModelParams, (8,) or (N, 8) = ({n}, 8), got shape {p.shape}")
    return p


def predict_batch(
    pos,
    vel,
    params: ModelParams | np.ndarray,
    hit_plane_x: float = DEFAULT_HIT_PLANE_X,
    bounced: np.ndarray | None = None,
) -> BatchPrediction:
    """Bounce and hit-plane prediction for N states; ``bounced`` (N,) marks states already after the bounce."""
    pos = np.asarray(pos, dtype=float)
    vel = np.asarray(vel, dtype=float)
    if pos.ndim != 2 or pos.shape[1] != 3 or vel.shape != pos.shape:
        raise ValueError(f"pos and vel must both be (N, 3), got {pos.shape} and {vel.shape}")
    n = len(pos)
    P = _params_array(params, n)
    b = (P[:, 0], P[:, 1], P[:, 2])
    a = (P[:, 3], P[:, 4], P[:, 5])
    done = np.zeros(n, bool) if bounced is None else np.asarray(bounced, bool)
    tc = collision_time(pos[:, 2], vel[:, 2], P[:, 1], P[:, 2], BALL_RADIUS)  # (24)
    tc = np.where(done, np.nan, tc)
    pc, vin = propagate(pos, vel, b, np.nan_to_num(tc))
    has_b = np.isfinite(tc) & over_table(pc[:, 0], pc[:, 1], BOUNCE_EDGE_MARGIN)
    vout = vin * np.stack([P[:, 6], P[:, 6], P[:, 7]], axis=1)  # (20)
    nan3 = np.full((n, 3), np.nan)
    bt = np.where(has_b, tc, np.nan)
    bp = np.where(has_b[:, None], pc, nan3)
    bvi = np.where(has_b[:, None], vin, nan3)
    bvo = np.where(has_b[:, None], vout, nan3)
    # hit plane from the rebound state (or from the state itself when already bounced)
    s0 = np.where(done[:, None], pos, pc)
    v0 = np.where(done[:, None], vel, vout)
    t0 = np.where(done, 0.0, np.nan_to_num(tc))
    th = crossing_time_x(s0[:, 0], v0[:, 0], a[0], hit_plane_x)
    ph, vh = propagate(s0, v0, a, np.nan_to_num(th))
    has_h = (has_b | done) & np.isfinite(th) & (th >= 0) & (ph[:, 2] >= FLOOR_Z + BALL_RADIUS)
    return BatchPrediction(
        has_b,
        bt,
        bp,
        bvi,
        bvo,
        has_h,
        np.where(has_h, t0 + th, np.nan),
        np.where(has_h[:, None], ph, nan3),
        np.where(has_h[:, None], vh, nan3),
    )


def adapt_batch(
    pos, vel, model: PredictorModel, iters: int = 1, params: np.ndarray | None = None, fast: bool = True
) -> np.ndarray:
    """Section 5.2 for N pre-bounce states: trace to the virtual plane, query the maps (section 4 steps 1-5),
    ``iters`` fixed-point iterations from ``params`` (default: the fixed ones); returns (N, 8) parameters
    (states that never reach the plane keep theirs). ``fast`` evaluates the maps in float32."""
    if model.maps is None:
        raise ValueError("adapt_batch needs a model with trained maps")
    pos = np.asarray(pos, dtype=float)
    vel = np.asarray(vel, dtype=float)
    n = len(pos)
    P = np.array(_params_array(model.fixed if params is None else params, n))
    lo = model.param_lo if model.param_lo is not None else np.full(8, -np.inf)
    hi = model.param_hi if model.param_hi is not None else np.full(8, np.inf)
    st = stack_maps(model.maps)
    if st is not None:  # Jacobi steps with the three maps stacked into one MLP (see stack_maps)
        dt_ = np.float32 if fast else np.float64
        W0, b0, W1, b1 = (a.astype(dt_) for a in st)
        for _ in range(iters):
            fb = (P[:, 0], P[:, 1], P[:, 2])
            tv = crossing_time_x(pos[:, 0], vel[:, 0], P[:, 0], model.virtual_plane_x)
            sv, vv = propagate(pos, vel, fb, np.nan_to_num(tv))
            tc = collision_time(sv[:, 2], vv[:, 2], P[:, 1], P[:, 2], BALL_RADIUS)
            _, vin = propagate(sv, vv, fb, np.nan_to_num(tc))
            vout = vin * np.stack([P[:, 6], P[:, 6], P[:, 7]], axis=1)
            X = np.concatenate([sv[:, 1:3], vv, vin, vout], axis=1).astype(dt_)
            out = (np.tanh(X @ W0 + b0) @ W1 + b1).astype(np.float64)
            out = np.clip(out, lo, hi)
            ok = np.isfinite(tv) & np.isfinite(tc)
            P[ok] = out[ok]
        return P
    m = {k: (v.call32 if fast else v) for k, v in model.maps.items()}
    for _ in range(iters):
        tv = crossing_time_x(pos[:, 0], vel[:, 0], P[:, 0], model.virtual_plane_x)
        ok = np.isfinite(tv)
        sv, vv = propagate(pos, vel, (P[:, 0], P[:, 1], P[:, 2]), np.nan_to_num(tv))
        fl = m["flight"](np.column_stack([sv[:, 1], sv[:, 2], vv]))
        fl = np.clip(fl, lo[:3], hi[:3])
        tc = collision_time(sv[:, 2], vv[:, 2], fl[:, 1], fl[:, 2], BALL_RADIUS)
        okc = ok & np.isfinite(tc)
        _, vin = propagate(sv, vv, (fl[:, 0], fl[:, 1], fl[:, 2]), np.nan_to_num(tc))
        eta = np.clip(m["bounce"](vin), lo[6:], hi[6:])
        vout = vin * np.stack([eta[:, 0], eta[:, 0], eta[:, 1]], axis=1)
        af = np.clip(m["after"](vout), lo[3:6], hi[3:6])
        P[ok, 0:3] = fl[ok]
        P[okc, 6:8] = eta[okc]
        P[okc, 3:6] = af[okc]
    return P
