"""Scripted controller (no learning): hit at the predicted point with a mirror-law stroke.

``ScriptedController(env).act(obs) -> action``. It reads the hit estimate that the observation encodes (the
predicted, or in oracle mode the true, hit-plane position, velocity and time: entries 3-9 of the observation,
see :mod:`pingpong_env.observations`) and

1. meets the ball at the predicted hit point and time (action channels 0-2 = 0);
2. picks the outgoing velocity v_out that carries the ball from the hit point to the landing target in a
   drag-free parabola with flight time ``flight_time`` (Miyazaki's "mirror" construction);
3. faces the paddle along n ~ v_out - v_in (an impulse along the normal turns v_in into v_out) and moves it along
   n at the speed u with (v_out - u n).n = -e (v_in - u n).n, i.e. u = (v_out.n + e v_in.n) / (1 + e), with the
   rubber's restitution e.

The stroke is fixed (no tuning per serve beyond this geometry); it is the floor any learned policy must beat.
In raw mode there is no estimate: the controller then feeds the seen frames to its own adaptive predictor
(``fallback_predictor``), so it is still a fair, non-learning baseline.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from pingpong_env.observations import PRED_OFFSET, PRED_SCALE, normal_angles

GRAVITY = 9.81


@dataclass(frozen=True)
class ScriptedConfig:
    """flight_time [s] from hit to landing; restitution of the rubber assumed by the mirror law;
    drag_factor multiplies the drag-free v_out to make up for air drag."""

    flight_time: float = 0.50
    restitution: float = 0.90
    drag_factor: float = 1.0


class ScriptedController:
    """``ScriptedController(env).act(obs)``: a deterministic paddle command from an observation."""

    def __init__(self, env, config: ScriptedConfig | None = None) -> None:
        base = env.unwrapped
        self.env = base
        self.config = config or ScriptedConfig()
        self.obs_mode = base.obs_mode
        self.target = np.array([*base.config.target, 0.0])
        self.scale = base.scale
        self.hit_plane_x = base.config.hit_plane_x
        self._pred = None

    def _estimate_from_raw(self):
        if self._pred is None:
            from predictor import make_predictor

            self._pred = make_predictor("adaptive", hit_plane_x=self.hit_plane_x)
        ep = self.env._episode
        p = self._pred
        p.reset()
        for t, xyz in zip(ep.seen_t, ep.seen_pos):
            p.update(float(t), xyz)
        pr = p.predict()
        if not pr.ready or pr.hit is None:
            return None
        return np.asarray(pr.hit.pos, float), np.asarray(pr.hit.vel, float), float(pr.hit.t) - ep.t_d

    def act(self, obs: np.ndarray) -> np.ndarray:
        obs = np.asarray(obs, dtype=float)
        a = np.zeros(6, dtype=np.float32)
        if self.obs_mode == "raw":
            est = self._estimate_from_raw()
            if est is None:
                return a
            pos, v_in, dt_hit = est
            sc = self.scale
            t_nom = sc.t_nominal
            a[0] = np.clip((dt_hit - t_nom) / sc.dt_raw, -1, 1)
            a[1] = np.clip((pos[1] - sc.y_nominal) / sc.dy_raw, -1, 1)
            a[2] = np.clip((pos[2] - sc.z_nominal) / sc.dz_raw, -1, 1)
        else:
            phys = obs[:10] * PRED_SCALE + PRED_OFFSET
            if phys[9] < 0.5:
                return a
            pos = np.array([self.hit_plane_x, phys[3], phys[4]])
            v_in = phys[5:8]
        c = self.config
        T = c.flight_time
        d = self.target - pos
        d[2] = self.target[2] + 0.02 - pos[2]
        v_out = np.array([d[0] / T, d[1] / T, (d[2] + 0.5 * GRAVITY * T * T) / T]) * np.array(
            [c.drag_factor, c.drag_factor, 1.0]
        )
        n = v_out - v_in
        n /= np.linalg.norm(n)
        e = c.restitution
        u = (v_out @ n + e * (v_in @ n)) / (1.0 + e)
        pitch, yaw = normal_angles(n)
        sc = self.scale
        a[3] = np.clip(pitch / sc.max_angle, -1, 1)
        a[4] = np.clip(yaw / sc.max_angle, -1, 1)
        a[5] = np.clip(2.0 * u / sc.max_speed - 1.0, -1, 1)
        return a
