"""The paper's method, one ball at a time: :class:`ModelPredictor` (methods ``paper`` and ``fixed``).

- adaptive (method ``paper``, sections 5.1-5.2): the per-axis Kalman filter on the flight model
  (:class:`predictor.filters.kalman.BallFilter`, eqs (21)-(23)), the closed-form prediction of the bounce (24), the
  rebound (20) and the hit-plane crossing (11), and the online adaptation of the eight parameters through the
  neural maps queried at the virtual plane (section 4, steps 1-5).
- fixed (method ``fixed``): the same with the model's constant parameters ("without adapting").

Bad input: a timestamp that does not increase raises ValueError; a NaN/inf position is a dropped frame
(counted in ``n_dropped``, the estimate coasts); a position that is not 3 numbers raises ValueError; gross
outliers are gated by the filter's innovation test (counted in ``n_outliers``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..constants import BALL_RADIUS, FLOOR_Z
from ..filters.kalman import BallFilter, FilterConfig
from ..flight import (
    BOUNCE_EDGE_MARGIN,
    ModelParams,
    collision_time_scalar,
    contact_now,
    crossing_time_x_scalar,
    over_table,
    propagate_scalar,
)
from ..interface import DEFAULT_HIT_PLANE_X, BouncePrediction, HitPrediction, Prediction
from ..model import PredictorModel
from .base import NO_BOUNCE_REASON, ModelBasedPredictor, off_table_reason, stacked_map_step


def predict_from_state(
    t: float,
    pos,
    vel,
    params: ModelParams | list[float],
    hit_plane_x: float,
    bounced: bool,
    param_dict: dict[str, float] | None = None,
) -> Prediction:
    """Section 5.2: the prediction from one estimate, time t [s], position pos [m], velocity vel [m/s]: the bounce
    time and point (24), the velocities before and after it (11)-(12), (20), and the hit-plane crossing (11) with
    its state. params: the eight parameters (ModelParams, or a list in ModelParams.NAMES order); bounced: the
    estimate is after the bounce (the after-bounce flight only)."""
    if isinstance(params, ModelParams):
        pl = params.as_array().tolist()
    else:
        pl = params  # the 8 values in ModelParams.NAMES order
    b = (pl[0], pl[1], pl[2])
    a = (pl[3], pl[4], pl[5])
    pd = param_dict if param_dict is not None else dict(zip(ModelParams.NAMES, pl))
    bounce = None
    if not bounced:
        tc = collision_time_scalar(pos[2], vel[2], b[1], b[2], BALL_RADIUS)
        if math.isnan(tc) and contact_now(pos[2], vel[2]):
            tc = 0.0
        if math.isnan(tc):
            return Prediction(True, None, None, pd, NO_BOUNCE_REASON)
        pc, vin = propagate_scalar(pos, vel, b, tc)
        if not over_table(pc[0], pc[1], BOUNCE_EDGE_MARGIN):
            return Prediction(True, None, None, pd, off_table_reason(pc[0], pc[1], BOUNCE_EDGE_MARGIN))
        ex, ez = pl[6], pl[7]
        vout = [vin[0] * ex, vin[1] * ex, vin[2] * ez]  # (20)
        bounce = BouncePrediction(t + tc, np.array(pc), np.array(vin), np.array(vout))
        t0, p0, v0 = t + tc, pc, vout
    else:
        t0, p0, v0 = t, pos, vel
    th = crossing_time_x_scalar(p0[0], v0[0], a[0], hit_plane_x)
    if math.isnan(th) or th < 0.0:
        why = "does not reach" if math.isnan(th) else "is past"
        return Prediction(True, bounce, None, pd, f"no hit: the ball {why} the hit plane x={hit_plane_x} m")
    ph, vh = propagate_scalar(p0, v0, a, th)
    if ph[2] < FLOOR_Z + BALL_RADIUS:
        return Prediction(
            True, bounce, None, pd, f"no hit: the ball reaches the floor before the hit plane x={hit_plane_x} m"
        )
    return Prediction(True, bounce, HitPrediction(t0 + th, np.array(ph), np.array(vh)), pd, "")


@dataclass
class AdaptConfig:
    """Online adaptation (section 5.2): at most ``max_iter`` fixed-point iterations per frame, stop when every
    parameter moves less than ``tol`` (relative). Each frame starts from the previous frame's parameters, so
    the fixed-point iteration carries on across frames; one iteration per frame (the default, for the 50 us
    budget) tracks the fixed point as the estimate sharpens."""

    max_iter: int = 1
    tol: float = 1e-4

    def __post_init__(self) -> None:
        if int(self.max_iter) < 1:
            raise ValueError(f"AdaptConfig.max_iter must be >= 1, got {self.max_iter!r}")
        if not (self.tol > 0):
            raise ValueError(f"AdaptConfig.tol must be > 0, got {self.tol!r}")


class ModelPredictor(ModelBasedPredictor):
    """Methods ``paper`` (adaptive=True) and ``fixed`` (adaptive=False): the per-axis filter, the closed-form
    prediction (:func:`predict_from_state`) and, adaptive, the parameters adapted each frame through the maps.

    model: the fitted model; hit_plane_x [m]; filter_config: the filter's settings (None: FilterConfig());
    adapt_config: the adaptation's iterations (None: AdaptConfig()); min_frames: frames before the first prediction.
    """

    def __init__(
        self,
        model: PredictorModel,
        adaptive: bool = True,
        hit_plane_x: float = DEFAULT_HIT_PLANE_X,
        filter_config: FilterConfig | None = None,
        adapt_config: AdaptConfig | None = None,
        min_frames: int = 5,
    ) -> None:
        self._init_model(model, adaptive, hit_plane_x, min_frames)
        self.adapt_config = adapt_config or AdaptConfig()
        self.filter = BallFilter(model.fixed, filter_config)
        self.reset()

    def reset(self) -> None:
        self._pl = self.model.fixed.as_array().tolist()  # current parameters, ModelParams.NAMES order
        self._pd = dict(zip(ModelParams.NAMES, self._pl))
        self.filter.set_params(self.model.fixed)
        self.filter.set_drag_ref(self.model.ref_speed)
        self.filter.reset()
        self._reset_frames()
        self.n_adapt_iters = 0

    def update(self, t: float, xyz) -> None:
        """Feed one frame (t [s] strictly increasing, xyz [m]; NaN/inf -> dropped frame)."""
        t, z = self._accept(t, xyz)
        if z is None:
            return
        accepted = self.filter.update(t, z)
        if accepted and self.adaptive and self.filter.n_frames >= self.min_frames:
            self._adapt()

    def _adapt(self) -> None:
        """Section 5.2: trace the estimate to the virtual plane, query the maps (section 4 steps 1-5), iterate."""
        maps = self.model.maps
        f = self.filter
        _, pos, vel = f.state()
        cur = self._pl
        st = self._stack
        vref = 0.0
        for _ in range(self.adapt_config.max_iter):
            new = list(cur)
            if not f.bounced:
                # trace the estimate to the virtual plane with the current parameters
                tv = crossing_time_x_scalar(pos[0], vel[0], cur[0], self.virtual_plane_x)
                if math.isnan(tv):
                    break
                fb = (cur[0], cur[1], cur[2])
                sv, vv = propagate_scalar(pos, vel, fb, tv)
                vref = math.sqrt(vv[0] * vv[0] + vv[1] * vv[1] + vv[2] * vv[2])  # the maps' p hold at |V_v|
                if st is not None:
                    step = stacked_map_step(st, cur, sv, vv)
                    if step is not None:
                        new = step
                    else:
                        new[0:3] = maps["flight"](np.array([sv[1], sv[2], vv[0], vv[1], vv[2]])).tolist()
                else:
                    fl = maps["flight"](np.array([sv[1], sv[2], vv[0], vv[1], vv[2]])).tolist()  # step 1
                    fl = self._clip(fl + cur[3:])[:3]
                    new[0:3] = fl
                    tc = collision_time_scalar(sv[2], vv[2], fl[1], fl[2], BALL_RADIUS)  # step 2
                    if not math.isnan(tc):
                        _, vin = propagate_scalar(sv, vv, tuple(fl), tc)
                        eta = maps["bounce"](np.array(vin)).tolist()  # step 3
                        new[6:8] = eta
                        vout = [vin[0] * eta[0], vin[1] * eta[0], vin[2] * eta[1]]  # step 4, (20)
                        new[3:6] = maps["after"](np.array(vout)).tolist()  # step 5
            else:
                back = f.bounce_t - f.t
                _, vout = propagate_scalar(pos, vel, (cur[3], cur[4], cur[5]), back)
                new[3:6] = maps["after"](np.array(vout)).tolist()
            new = self._clip(new)
            self.n_adapt_iters += 1
            done = all(abs(a - b) <= self.adapt_config.tol * (abs(b) + 1e-3) for a, b in zip(new, cur))
            cur = new
            if done:
                break
        self._pl = cur
        self._pd = dict(zip(ModelParams.NAMES, cur))
        f.set_param_list(cur)
        if vref > 0.0:
            f.set_drag_ref(vref)

    def predict(self) -> Prediction:
        f = self.filter
        if f.n_frames < self.min_frames:
            return Prediction(False, None, None, dict(self._pd), f"not ready: {f.n_frames} of {self.min_frames} frames")
        t, pos, vel = f.state()
        pl = self._pl
        b = f.x[6]
        if b != 0.0:  # the filter's q_z offset (extension, FilterConfig.z_accel_sigma > 0)
            pl = list(pl)
            pl[5 if f.bounced else 2] += b
        return predict_from_state(t, pos, vel, pl, self.hit_plane_x, f.bounced, dict(self._pd))

    @property
    def params(self) -> ModelParams:
        """The parameters in use (adapted, or the model's fixed ones)."""
        return ModelParams.from_array(self._pl)

    def state(self) -> tuple[float | None, np.ndarray, np.ndarray]:
        """Current filtered (t [s], position [m], velocity [m/s])."""
        t, p, v = self.filter.state()
        return t, np.array(p), np.array(v)
