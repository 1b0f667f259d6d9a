"""The paper's baseline [14] (Zhang Z. et al. 2010), method ``poly``: a polynomial fit of the recent frames (first
order in x, y, second order in z) gives the state; the prediction steps a quadratic-drag discrete model with its
linear rebound v+ = K_r v- + b to the bounce and the hit plane.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..constants import BALL_RADIUS, FLOOR_Z
from ..flight import BOUNCE_EDGE_MARGIN, over_table
from ..interface import DEFAULT_HIT_PLANE_X, BouncePrediction, HitPrediction, Prediction, TrajectoryPredictor
from ..model import PredictorModel


@dataclass
class PolyConfig:
    """[14] baseline: fit ``window`` most recent frames of the current segment; step the model at ``step`` [s]."""

    window: int = 12
    step: float = 0.001
    bounce_rise: float = 0.01  # [m] rise above the lowest frame near the table that marks a bounce

    def __post_init__(self) -> None:
        if int(self.window) < 4:
            raise ValueError(f"PolyConfig.window must be >= 4 frames, got {self.window}")
        if not (0 < self.step <= 0.01):
            raise ValueError(f"PolyConfig.step must be in (0, 0.01] s, got {self.step}")


class PolyPredictor(TrajectoryPredictor):
    """The baseline [14]: polynomial state fit + quadratic-drag discrete model with linear rebound."""

    def __init__(
        self,
        model: PredictorModel,
        hit_plane_x: float = DEFAULT_HIT_PLANE_X,
        config: PolyConfig | None = None,
        min_frames: int = 5,
    ) -> None:
        self.config = config or PolyConfig()
        self.hit_plane_x = self._checked_hit_plane(hit_plane_x)
        self.min_frames = max(int(min_frames), 4)
        k = [float(v) for v in model.poly]
        self.K_m, self.g = k[0], k[1]
        self.K_r, self.b = k[2:5], k[5:8]
        self.reset()

    def reset(self) -> None:
        self._reset_buffer()
        self._seg0 = 0  # index of the first frame of the current segment (after a detected bounce)
        self.bounced = False
        self.n_outliers = 0

    def update(self, t: float, xyz) -> None:
        if not self._keep(t, xyz):
            return
        if not self.bounced and len(self._t) >= 3:
            zs = [p[2] for p in self._p]
            i = int(np.argmin(zs))
            # a bounce: the lowest frame so far is near the table, the ball came down into it and rose since
            if (
                2 <= i < len(zs) - 1
                and zs[i] < 0.15
                and zs[-1] > zs[i] + self.config.bounce_rise
                and zs[i - 2] > zs[i - 1] > zs[i]
            ):
                self.bounced = True
                self._seg0 = i + 1

    def params(self) -> dict[str, float]:
        return {
            "K_m": self.K_m,
            "g": self.g,
            "K_rx": self.K_r[0],
            "K_ry": self.K_r[1],
            "K_rz": self.K_r[2],
            "b_x": self.b[0],
            "b_y": self.b[1],
            "b_z": self.b[2],
        }

    def _fit(self):
        n = len(self._t) - self._seg0
        k = min(n, self.config.window)
        t = np.array(self._t[-k:])
        p = np.array(self._p[-k:])
        tc = t - t[-1]
        A1 = np.stack([np.ones_like(tc), tc], axis=1)
        cx, *_ = np.linalg.lstsq(A1, p[:, :2], rcond=None)
        A2 = np.stack([np.ones_like(tc), tc, tc * tc], axis=1)
        cz, *_ = np.linalg.lstsq(A2, p[:, 2], rcond=None)
        pos = [cx[0, 0], cx[0, 1], cz[0]]
        vel = [cx[1, 0], cx[1, 1], cz[1]]
        return float(t[-1]), [float(v) for v in pos], [float(v) for v in vel]

    def predict(self) -> Prediction:
        n = len(self._t) - self._seg0
        if n < self.min_frames:
            return Prediction(False, None, None, self.params(), f"not ready: {n} of {self.min_frames} frames")
        t, s, v = self._fit()
        h, km, g = self.config.step, self.K_m, self.g
        bounced = self.bounced
        bounce = None
        X = self.hit_plane_x
        for _ in range(int(3.0 / h)):
            sp = math.sqrt(v[0] * v[0] + v[1] * v[1] + v[2] * v[2])
            a = (-km * sp * v[0], -km * sp * v[1], -km * sp * v[2] - g)
            s_new = [s[0] + v[0] * h, s[1] + v[1] * h, s[2] + v[2] * h]
            v_new = [v[0] + a[0] * h, v[1] + a[1] * h, v[2] + a[2] * h]
            if not bounced and s_new[2] <= BALL_RADIUS < s[2]:
                w = (s[2] - BALL_RADIUS) / (s[2] - s_new[2])
                pc = [s[k] + w * (s_new[k] - s[k]) for k in range(3)]
                vin = [v[k] + w * (v_new[k] - v[k]) for k in range(3)]
                tcol = t + w * h
                if not over_table(pc[0], pc[1], BOUNCE_EDGE_MARGIN):
                    return Prediction(True, None, None, self.params(), "no bounce: the ball misses the table; no hit")
                vout = [self.K_r[k] * vin[k] + self.b[k] for k in range(3)]
                bounce = BouncePrediction(tcol, np.array(pc), np.array(vin), np.array(vout))
                s, v, t, bounced = pc, vout, tcol, True
                continue
            if s_new[0] >= X > s[0]:
                w = (X - s[0]) / (s_new[0] - s[0])
                ph = [s[k] + w * (s_new[k] - s[k]) for k in range(3)]
                vh = [v[k] + w * (v_new[k] - v[k]) for k in range(3)]
                if not bounced:
                    return Prediction(True, None, None, self.params(), "no bounce: the ball misses the table; no hit")
                return Prediction(True, bounce, HitPrediction(t + w * h, np.array(ph), np.array(vh)), self.params())
            if s_new[2] < FLOOR_Z + BALL_RADIUS:
                break
            s, v, t = s_new, v_new, t + h
        return Prediction(True, bounce, None, self.params(), f"no hit: the ball does not reach the hit plane x={X} m")
