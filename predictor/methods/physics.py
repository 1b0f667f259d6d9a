"""A physics baseline: an extended Kalman filter on drag + Magnus with the spin in its state (the usual method in
the literature, e.g. the MPI-IS group's), and its prediction by numerical integration.

The flight model is the aerodynamic one, dv/dt = -k_d (1 + d) |v| v + k_m (w x v) - g_eff z (quadratic drag with a
relative offset d adapted from the frames, Magnus, gravity less buoyancy; MPI-IS constants C_D 0.47, C_L 1.47,
rho 1.18, :mod:`predictor.constants`). Its filter is :class:`predictor.filters.physics.PhysicsFilter`
(:class:`predictor.filters.spin.SpinFilter` with this model: same state layout s, v, m = k_m w, d; the same bounce
handling). :class:`PhysicsPredictor` integrates the estimate with RK4
(2 ms steps) to the table, applies the spin-aware rebound (:func:`predictor.spin.table_rebound`, the calibrated
table: eta_z = -0.946, mu 0.26, e_t 0.25) and integrates on to the hit plane. No maps, no closed forms.
"""

from __future__ import annotations

import math

import numpy as np

from ..constants import BALL_RADIUS, FLOOR_Z, G_EFF, K_DRAG  # noqa: F401  (K_DRAG, G_EFF: kept importable here)
from ..filters.physics import TABLE_ETA_Z, PhysicsFilter  # noqa: F401  (kept importable here)
from ..filters.spin import SpinFilterConfig
from ..flight import BOUNCE_EDGE_MARGIN, over_table
from ..interface import DEFAULT_HIT_PLANE_X, BouncePrediction, HitPrediction, Prediction, TrajectoryPredictor
from ..spin import table_rebound

STEP = 0.002  # RK4 step of the prediction [s]


def rk4_step(x: np.ndarray, h: float, k: float, g: float) -> np.ndarray:
    """One RK4 step of (s, v) (6,) under quadratic drag k [1/m], Magnus rate m (x[6:9]) and gravity g (plain floats:
    the prediction takes hundreds of steps)."""
    mx, my, mz = float(x[6]), float(x[7]), float(x[8])

    def acc(vx: float, vy: float, vz: float) -> tuple[float, float, float]:
        ks = k * math.sqrt(vx * vx + vy * vy + vz * vz)
        return (-ks * vx + my * vz - mz * vy, -ks * vy + mz * vx - mx * vz, -ks * vz + mx * vy - my * vx - g)

    sx, sy, sz, vx, vy, vz = (float(v) for v in x[0:6])
    a1 = acc(vx, vy, vz)
    v2 = (vx + 0.5 * h * a1[0], vy + 0.5 * h * a1[1], vz + 0.5 * h * a1[2])
    a2 = acc(*v2)
    v3 = (vx + 0.5 * h * a2[0], vy + 0.5 * h * a2[1], vz + 0.5 * h * a2[2])
    a3 = acc(*v3)
    v4 = (vx + h * a3[0], vy + h * a3[1], vz + h * a3[2])
    a4 = acc(*v4)
    out = x.copy()
    out[0:3] = (
        sx + h / 6.0 * (vx + 2.0 * v2[0] + 2.0 * v3[0] + v4[0]),
        sy + h / 6.0 * (vy + 2.0 * v2[1] + 2.0 * v3[1] + v4[1]),
        sz + h / 6.0 * (vz + 2.0 * v2[2] + 2.0 * v3[2] + v4[2]),
    )
    out[3:6] = (
        vx + h / 6.0 * (a1[0] + 2.0 * a2[0] + 2.0 * a3[0] + a4[0]),
        vy + h / 6.0 * (a1[1] + 2.0 * a2[1] + 2.0 * a3[1] + a4[1]),
        vz + h / 6.0 * (a1[2] + 2.0 * a2[2] + 2.0 * a3[2] + a4[2]),
    )
    return out


class PhysicsPredictor(TrajectoryPredictor):
    """``make_predictor("physics")``: the filter and prediction of the module docstring."""

    def __init__(
        self,
        hit_plane_x: float = DEFAULT_HIT_PLANE_X,
        filter_config: SpinFilterConfig | None = None,
        min_frames: int = 5,
    ) -> None:
        self.hit_plane_x = self._checked_hit_plane(hit_plane_x)
        self.min_frames = self._checked_min_frames(min_frames)
        self.filter = PhysicsFilter(filter_config)
        self.reset()

    def reset(self) -> None:
        self.filter.reset()
        self._reset_frames()

    @property
    def n_outliers(self) -> int:
        """Frames the filter gated as outliers since the last reset."""
        return self.filter.n_outliers

    def update(self, t: float, xyz) -> None:
        t, z = self._accept(t, xyz)
        if z is not None:
            self.filter.update(t, z)

    def predict(self) -> Prediction:
        f = self.filter
        c = f.config
        params = {"drag_offset": float(f.x[9])}
        if f.n_frames < self.min_frames:
            return Prediction(False, None, None, params, f"not ready: {f.n_frames} of {self.min_frames} frames")
        w, sd = f.spin_reported()
        k, g = f.k_drag * (1.0 + f.x[9]), f.g_eff
        x, t = f.x.copy(), float(f.t)
        bounced = f.bounced
        bounce = None
        X = self.hit_plane_x
        for _ in range(int(2.0 / STEP)):
            xn = rk4_step(x, STEP, k, g)
            if not bounced and xn[2] <= BALL_RADIUS < x[2]:
                u = (x[2] - BALL_RADIUS) / (x[2] - xn[2])  # then one Newton step on the RK4 sub-step
                h = u * STEP
                xc = rk4_step(x, h, k, g)
                h -= (xc[2] - BALL_RADIUS) / xc[5]
                xc = rk4_step(x, h, k, g)
                if not over_table(xc[0], xc[1], BOUNCE_EDGE_MARGIN):
                    return Prediction(
                        True, None, None, params, "no bounce: the ball misses the table; no hit", spin=w, spin_sd=sd
                    )
                vout, wout = table_rebound(xc[3:6], xc[6:9] / c.k_magnus, f.eta_z, c.friction, c.tangential_restitution)
                bounce = BouncePrediction(t + h, xc[0:3].copy(), xc[3:6].copy(), np.array(vout))
                x = xc.copy()
                x[3:6], x[6:9] = vout, np.asarray(wout) * c.k_magnus
                t += h
                bounced = True
                continue
            if bounced and xn[0] >= X > x[0]:
                h = (X - x[0]) / (xn[0] - x[0]) * STEP
                xh = rk4_step(x, h, k, g)
                h -= (xh[0] - X) / xh[3]
                xh = rk4_step(x, h, k, g)
                return Prediction(
                    True, bounce, HitPrediction(t + h, xh[0:3].copy(), xh[3:6].copy()), params, "", spin=w, spin_sd=sd
                )
            if xn[2] < FLOOR_Z + BALL_RADIUS:
                break
            x, t = xn, t + STEP
        return Prediction(
            True, bounce, None, params, f"no hit: the ball does not reach the hit plane x={X} m", spin=w, spin_sd=sd
        )
