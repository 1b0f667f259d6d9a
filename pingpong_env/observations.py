"""Observation modes and the action <-> paddle-command mapping of the hitting environments.

Observation modes (``obs_mode``):

* ``adaptive`` | ``paper`` | ``fixed`` | ``poly`` | ``learned`` -- the answer at the decision time of the
  predictor method of that name (:func:`predictor.make_predictor`; predictor modes);
* ``oracle`` -- the true future of the ball (from the simulator), in the same layout;
* ``raw`` -- the last K camera frames that arrived by the decision time, no predictor.

Predictor / oracle layout (18 values, each ``(value - offset) / scale``; times relative to the decision time
t_d):

====  ==============================  =======  ======
idx   quantity                        offset   scale
====  ==============================  =======  ======
0     bounce x [m]                    0.7      0.7
1     bounce y [m]                    0        0.76
2     bounce time - t_d [s]           0.15     0.15
3     hit-plane y [m]                 0        0.76
4     hit-plane z [m]                 0.15     0.3
5     hit-plane vx [m/s]              4        3
6     hit-plane vy [m/s]              0        2
7     hit-plane vz [m/s]              0        3
8     hit time - t_d [s]              0.35     0.2
9     valid (1: a hit is predicted)   0        1
10    spin at the hit plane wx        0        300
11    ... wy [rad/s]                  0        300
12    ... wz                          0        300
13    spin sd x [rad/s]               0        300
14    ... sd y                        0        300
15    ... sd z                        0        300
16    landing target x [m]            -0.7     0.7
17    landing target y [m]            0        0.76
====  ==============================  =======  ======

No bounce ahead: entries 0-2 are 0; no hit predicted (valid = 0): entries 3-8 are 0. The spin (10-12) is the
predictor's estimate carried through its predicted bounce to the hit plane (``oracle``: the true spin there);
its sd (13-15) is the estimate's standard deviation, :data:`SPIN_SD_UNKNOWN` (600 rad/s, entry 2.0) for a
component the frames do not reveal and for the predictors without a spin model (``fixed``, ``poly``, ``learned``:
spin 0);
``oracle``'s sd is 0. The target (16-17) is the episode's landing target on the opponent's half.

Raw layout (K x 5 + 2 values, oldest frame first): per frame (t - t_d) / 0.25 s, x / 1.5 m, y / 0.76 m,
(z - 0.15) / 0.3 m, valid (1 if a frame fills the slot), t the capture time. Missing slots (fewer than K frames
seen) are zeros and come first, so the newest frame always fills the last slot. The last two values are the
landing target, scaled as entries 16-17 above.

Re-planning environments (:mod:`pingpong_env.replan`) append the arm's current plan (5 values) to either
layout: time from the decision to the planned contact (offset 0.2 s, scale 0.2 s), the planned contact y
(scale 0.76 m) and z (offset 0.15 m, scale 0.3 m), the planned paddle speed (offset 2, scale 2 m/s) and valid (1
once a stroke is planned; all five 0 before). Their times (bounce, hit, frames) count from the current decision.

All observations are clipped to [-10, 10] (the Box bounds).

Action (6 values in [-1, 1]), the paddle command:

====  =====================================  ======================  =========================
idx   meaning                                predictor / oracle      raw (and no-hit fallback)
====  =====================================  ======================  =========================
0     contact time                           t_hit_pred + 0.05 a     t_d + 0.35 + 0.25 a  [s]
1     contact y                              y_hit_pred + 0.20 a     0.0 + 0.75 a         [m]
2     contact z                              z_hit_pred + 0.15 a     0.15 + 0.35 a        [m]
3     face pitch (+ opens the face upward)   60 deg * a              same
4     face yaw (+ turns the face to +y)      60 deg * a              same
5     paddle speed along the normal          2 (a + 1) m/s           same
====  =====================================  ======================  =========================

The contact x is always the hit plane. In predictor modes the command is relative to the predicted hit point,
in raw mode relative to a fixed nominal point whose range covers the whole band where legal serves cross the hit
plane; the angle and speed channels are identical in all modes, so the comparison is between what the agent
knows, not what it may command. The face normal is n = (-cos p cos y, sin y cos p, sin p) for pitch p, yaw y.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from gymnasium import spaces

OBS_MODES = ("adaptive", "paper", "fixed", "poly", "learned", "oracle", "raw")
PREDICTOR_MODES = ("adaptive", "paper", "fixed", "poly", "learned")
OBS_BOUND = 10.0
ACTION_DIM = 6

PRED_OFFSET = np.array([0.7, 0.0, 0.15, 0.0, 0.15, 4.0, 0.0, 0.0, 0.35, 0.0] + [0.0] * 6 + [-0.7, 0.0])
PRED_SCALE = np.array([0.7, 0.76, 0.15, 0.76, 0.3, 3.0, 2.0, 3.0, 0.2, 1.0] + [300.0] * 6 + [0.7, 0.76])
SPIN_SLICE = slice(10, 13)  # spin at the hit plane [rad/s] in the predictor / oracle layout
SPIN_SD_SLICE = slice(13, 16)
TARGET_SLICE = slice(16, 18)
SPIN_SD_UNKNOWN = 600.0  # [rad/s]: the sd entry of a spin component nobody estimates (NaN sd, no spin model)
TARGET_OFFSET, TARGET_SCALE = PRED_OFFSET[TARGET_SLICE], PRED_SCALE[TARGET_SLICE]
RAW_OFFSET = np.array([0.0, 0.0, 0.0, 0.15, 0.0])
RAW_SCALE = np.array([0.25, 1.5, 0.76, 0.3, 1.0])


@dataclass(frozen=True)
class ActionScale:
    """Spans of the action channels (see the module docstring) [s, m, rad, m/s]."""

    dt_pred: float = 0.05
    dy_pred: float = 0.20
    dz_pred: float = 0.15
    t_nominal: float = 0.35
    dt_raw: float = 0.25
    y_nominal: float = 0.0
    dy_raw: float = 0.75
    z_nominal: float = 0.15
    dz_raw: float = 0.35
    max_angle: float = float(np.radians(60.0))
    max_speed: float = 4.0


@dataclass(frozen=True)
class HitEstimate:
    """What the observation says about the ball at the decision time t_d (all None-able)."""

    bounce_pos: np.ndarray | None
    bounce_t: float | None
    hit_pos: np.ndarray | None
    hit_vel: np.ndarray | None
    hit_t: float | None
    hit_spin: np.ndarray | None = None  # spin at the hit plane [rad/s] (None: no spin model)
    spin_sd: np.ndarray | None = None  # its sd per world axis [rad/s], NaN where unrevealed (oracle: zeros)

    def hit_error(self, truth: HitEstimate) -> float:
        """Distance [m] of this hit-plane point from ``truth``'s; NaN where either has none."""
        if self.hit_pos is None or truth.hit_pos is None:
            return float("nan")
        return float(np.linalg.norm(np.asarray(self.hit_pos) - truth.hit_pos))

    def bounce_error(self, truth: HitEstimate) -> float:
        """Distance [m] of this bounce point from ``truth``'s; NaN where either has none."""
        if self.bounce_pos is None or truth.bounce_pos is None:
            return float("nan")
        return float(np.linalg.norm(np.asarray(self.bounce_pos) - truth.bounce_pos))


def observation_space(mode: str, raw_frames: int) -> spaces.Box:
    """Box of the given observation mode."""
    if mode not in OBS_MODES:
        raise ValueError(f"unknown obs_mode {mode!r}; accepted: {', '.join(OBS_MODES)}")
    n = raw_frames * 5 + 2 if mode == "raw" else len(PRED_SCALE)
    return spaces.Box(-OBS_BOUND, OBS_BOUND, shape=(n,), dtype=np.float32)


def action_space() -> spaces.Box:
    return spaces.Box(-1.0, 1.0, shape=(ACTION_DIM,), dtype=np.float32)


PLAN_OFFSET = np.array([0.2, 0.0, 0.15, 2.0, 0.0])
PLAN_SCALE = np.array([0.2, 0.76, 0.3, 2.0, 1.0])


def plan_obs(t_c: float | None, pos: np.ndarray | None, speed: float | None, t_now: float) -> np.ndarray:
    """The re-planning environments' plan entries: planned contact time t_c [s] (from t_now), contact point [m]
    and paddle speed [m/s], all zeros without a plan (float64, unclipped)."""
    if t_c is None or pos is None or speed is None:
        return np.zeros(len(PLAN_SCALE))
    raw = np.array([t_c - t_now, pos[1], pos[2], speed, 1.0])
    return (raw - PLAN_OFFSET) / PLAN_SCALE


def target_obs(target: tuple[float, float]) -> np.ndarray:
    """The landing target (x, y) [m] scaled as the observation's last two entries."""
    return (np.asarray(target, float) - TARGET_OFFSET) / TARGET_SCALE


def estimate_obs(est: HitEstimate, t_d: float, target: tuple[float, float]) -> np.ndarray:
    """Predictor/oracle observation vector (float32) from a hit estimate and the landing target (x, y) [m]."""
    n = len(PRED_SCALE)
    v = np.zeros(n)
    raw = np.zeros(n)
    if est.bounce_pos is not None and est.bounce_t is not None:
        raw[0:3] = (est.bounce_pos[0], est.bounce_pos[1], est.bounce_t - t_d)
        v[0:3] = (raw[0:3] - PRED_OFFSET[0:3]) / PRED_SCALE[0:3]
    if est.hit_pos is not None and est.hit_t is not None and est.hit_vel is not None:
        raw[3:9] = (est.hit_pos[1], est.hit_pos[2], *est.hit_vel, est.hit_t - t_d)
        raw[9] = 1.0
        v[3:10] = (raw[3:10] - PRED_OFFSET[3:10]) / PRED_SCALE[3:10]
    if est.hit_spin is not None:
        v[SPIN_SLICE] = np.asarray(est.hit_spin, float) / PRED_SCALE[SPIN_SLICE]
    sd = np.full(3, SPIN_SD_UNKNOWN) if est.spin_sd is None else np.asarray(est.spin_sd, float)
    v[SPIN_SD_SLICE] = (
        np.where(np.isfinite(sd), np.minimum(sd, SPIN_SD_UNKNOWN), SPIN_SD_UNKNOWN) / PRED_SCALE[SPIN_SD_SLICE]
    )
    v[TARGET_SLICE] = target_obs(target)
    return np.clip(v, -OBS_BOUND, OBS_BOUND).astype(np.float32)


def raw_obs(t: np.ndarray, pos: np.ndarray, t_d: float, k: int, target: tuple[float, float]) -> np.ndarray:
    """Raw observation: the last k frames (times t, positions pos) that arrived by t_d, then the target [m]."""
    out = np.zeros((k, 5))
    n = min(k, len(t))
    if n:
        tt, pp = t[-n:], pos[-n:]
        block = np.column_stack([tt - t_d, pp, np.ones(n)])
        out[k - n :] = (block - RAW_OFFSET) / RAW_SCALE
    v = np.concatenate([out.ravel(), target_obs(target)])
    return np.clip(v, -OBS_BOUND, OBS_BOUND).astype(np.float32)


def decode_target(obs: np.ndarray) -> tuple[float, float]:
    """The landing target (x, y) [m] from any mode's observation (its last two entries)."""
    o = np.asarray(obs, float)
    x, y = o[-2:] * TARGET_SCALE + TARGET_OFFSET
    return float(x), float(y)


def face_normal(pitch: float, yaw: float) -> np.ndarray:
    """Unit face normal for pitch (+ up) and yaw (+ towards +y) [rad]; (0, 0) faces the opponent (-x)."""
    cp = np.cos(pitch)
    return np.array([-cp * np.cos(yaw), cp * np.sin(yaw), np.sin(pitch)])


def normal_angles(n: np.ndarray) -> tuple[float, float]:
    """Inverse of :func:`face_normal`: (pitch, yaw) [rad] of a unit normal."""
    n = np.asarray(n, dtype=float) / np.linalg.norm(n)
    return float(np.arcsin(np.clip(n[2], -1, 1))), float(np.arctan2(n[1], -n[0]))


def check_action(action: np.ndarray) -> tuple[np.ndarray, bool]:
    """Validate an action: ValueError for a wrong shape or NaN/inf; returns (clipped, was_clipped)."""
    a = np.asarray(action, dtype=float)
    if a.shape != (ACTION_DIM,):
        raise ValueError(f"action must have shape ({ACTION_DIM},) with values in [-1, 1], got shape {a.shape}")
    if not np.all(np.isfinite(a)):
        raise ValueError(f"action must be finite (no NaN/inf), values in [-1, 1]; got {a.tolist()}")
    c = np.clip(a, -1.0, 1.0)
    return c, bool(np.any(c != a))


def action_to_command(
    a: np.ndarray, est: HitEstimate | None, t_d: float, hit_plane_x: float, scale: ActionScale
) -> tuple[float, np.ndarray, np.ndarray, float]:
    """(contact time [s], contact point [m], face normal, paddle speed [m/s]) for a checked action.

    ``est`` with a hit: relative to the predicted hit point; ``est`` None or without a hit: the nominal point.
    """
    if est is not None and est.hit_pos is not None and est.hit_t is not None:
        t = est.hit_t + scale.dt_pred * a[0]
        y = est.hit_pos[1] + scale.dy_pred * a[1]
        z = est.hit_pos[2] + scale.dz_pred * a[2]
    else:
        t = t_d + scale.t_nominal + scale.dt_raw * a[0]
        y = scale.y_nominal + scale.dy_raw * a[1]
        z = scale.z_nominal + scale.dz_raw * a[2]
    n = face_normal(scale.max_angle * a[3], scale.max_angle * a[4])
    speed = 0.5 * (a[5] + 1.0) * scale.max_speed
    return float(t), np.array([hit_plane_x, y, z]), n, float(speed)
