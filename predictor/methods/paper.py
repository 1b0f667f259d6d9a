"""The three predictors behind :class:`predictor.interface.TrajectoryPredictor` (update / predict / reset).

- :class:`ModelPredictor` with ``adaptive=True``: the paper's method (sections 5.1-5.2): Kalman filter on the
  flight model, closed-form prediction of the bounce (24) and of the hit-plane crossing, and online
  adaptation of the eight parameters through the neural maps at the virtual plane.
- :class:`ModelPredictor` with ``adaptive=False``: the same with constant parameters ("without adapting").
- :class:`PolyPredictor`: the paper's baseline [14] (Zhang Z. et al. 2010): polynomial fit of the recent
  frames (first order in x, y, second order in z), prediction by stepping a quadratic-drag discrete model with
  its linear rebound v+ = K_r v- + b.

Bad input: a timestamp that does not increase raises ValueError; a NaN/inf position is a dropped frame
(counted in ``n_dropped``, the estimate coasts); a position that is not 3 numbers raises ValueError; gross
outliers are gated by the filter's innovation test (counted in ``n_outliers``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .flight import (
    BALL_RADIUS,
    BOUNCE_EDGE_MARGIN,
    FLOOR_Z,
    ModelParams,
    collision_time_scalar,
    contact_now,
    over_table,
)
from .interface import DEFAULT_HIT_PLANE_X, BouncePrediction, HitPrediction, Prediction
from .kalman import BallFilter, FilterConfig
from .model import PredictorModel, stack_maps


def _check_frame(t: float, xyz, last_t: float | None) -> tuple[float, tuple[float, float, float] | None]:
    """Validate one frame; returns (t, xyz or None for a dropped frame)."""
    try:
        t = float(t)
    except (TypeError, ValueError) as exc:
        raise ValueError(f"frame time must be a number [s], got {t!r}") from exc
    if not math.isfinite(t):
        raise ValueError(f"frame time must be finite [s], got {t}")
    if last_t is not None and not t > last_t:
        raise ValueError(f"frame timestamps must strictly increase: got t={t!r} s after t={last_t!r} s")
    try:
        if isinstance(xyz, np.ndarray):
            vals = xyz.astype(float).ravel().tolist()
        else:
            vals = [float(v) for v in xyz]
    except (TypeError, ValueError) as exc:
        raise ValueError(f"frame position must be 3 numbers (x, y, z) [m], got {xyz!r}") from exc
    if len(vals) != 3:
        raise ValueError(f"frame position must be 3 numbers (x, y, z) [m], got {len(vals)} values")
    x, y, z = vals
    if not (math.isfinite(x) and math.isfinite(y) and math.isfinite(z)):
        return t, None
    return t, (x, y, z)


class _FrameInput:
    """The frame bookkeeping every predictor shares: validation, strictly increasing time, dropped frames; and
    the checks of the hit plane and the frames a prediction needs."""

    @staticmethod
    def _checked_hit_plane(hit_plane_x: float) -> float:
        """hit_plane_x as a float; ValueError unless it is in (0, 4] m."""
        x = float(hit_plane_x)
        if not (math.isfinite(x) and 0.0 < x <= 4.0):
            raise ValueError(f"hit_plane_x must be in (0, 4] m (robot's end line at x=+1.37), got {x}")
        return x

    @staticmethod
    def _checked_min_frames(min_frames: int) -> int:
        """min_frames as an int; ValueError unless it is >= 3."""
        if int(min_frames) < 3:
            raise ValueError(f"min_frames must be >= 3, got {min_frames}")
        return int(min_frames)

    def _reset_frames(self) -> None:
        self._last_t: float | None = None
        self.n_dropped = 0

    def _accept(self, t: float, xyz) -> tuple[float, tuple[float, float, float] | None]:
        """(t, xyz), or (t, None) for a dropped frame (counted); ValueError for bad time or shape."""
        t, z = _check_frame(t, xyz, self._last_t)
        self._last_t = t
        if z is None:
            self.n_dropped += 1
        return t, z

    def _reset_buffer(self) -> None:
        """Forget the kept frames (for the predictors that fit the frames themselves) and the time check."""
        self._t: list[float] = []
        self._p: list[tuple[float, float, float]] = []
        self._reset_frames()

    def _keep(self, t: float, xyz) -> bool:
        """:meth:`_accept` a frame and keep it in ``_t``, ``_p``; False for a dropped frame."""
        t, z = self._accept(t, xyz)
        if z is None:
            return False
        self._t.append(t)
        self._p.append(z)
        return True


class _ModelInput(_FrameInput):
    """What the predictors on a learned model share (the paper's and the spin-aware one): the model, the checks of
    its arguments, its parameter bounds and stacked maps, and the filter's outlier count."""

    def _init_model(self, model: PredictorModel, adaptive: bool, hit_plane_x: float, min_frames: int) -> None:
        if adaptive and not model.adaptive:
            raise ValueError(
                "adaptive prediction needs a model with trained maps; this model has none "
                "(train one with `pingpong fit-predictor`, or use method='fixed')"
            )
        self.hit_plane_x = self._checked_hit_plane(hit_plane_x)
        self.min_frames = self._checked_min_frames(min_frames)
        self.model = model
        self.adaptive = bool(adaptive)
        self.virtual_plane_x = float(model.virtual_plane_x)
        if model.param_lo is not None:
            self._lo, self._hi = model.param_lo.tolist(), model.param_hi.tolist()
        else:
            self._lo, self._hi = None, None
        self._stack = stack_maps(model.maps) if model.maps is not None else None

    @property
    def n_outliers(self) -> int:
        return self.filter.n_outliers

    def _clip(self, v: list[float]) -> list[float]:
        """Parameters clipped to the model's bounds (unchanged without bounds)."""
        if self._lo is None:
            return v
        return [min(max(x, lo), hi) for x, lo, hi in zip(v, self._lo, self._hi)]


def _prop(pos, vel, fp: tuple[float, float, float], t: float):
    """Scalar closed-form flight (9)-(12) over t [s]; pos, vel are 3-sequences."""
    px, pz, qz = fp
    if abs(px) < 1e-9:
        ex, phx = 1.0, t
    else:
        ex = math.exp(px * t)
        phx = (ex - 1.0) / px
    if abs(pz) < 1e-9:
        ez, phz, psz = 1.0, t, 0.5 * t * t
    else:
        ez = math.exp(pz * t)
        phz = (ez - 1.0) / pz
        psz = (phz - t) / pz
    return (
        [pos[0] + vel[0] * phx, pos[1] + vel[1] * phx, pos[2] + vel[2] * phz + qz * psz],
        [vel[0] * ex, vel[1] * ex, vel[2] * ez + qz * phz],
    )


def stacked_map_step(stack: tuple, cur: list[float], sv: list[float], vv: list[float]) -> list[float] | None:
    """One Jacobi step of section 4's steps 1-5 with the maps stacked block-diagonally (one numpy pass): from the
    state (sv, vv) at the virtual plane to the bounce with the current parameters ``cur`` (ModelParams.NAMES
    order), then all three maps at once. None when that flight does not reach the table."""
    tc = collision_time_scalar(sv[2], vv[2], cur[1], cur[2], BALL_RADIUS)
    if not tc == tc:
        return None
    _, vin = _prop(sv, vv, (cur[0], cur[1], cur[2]), tc)
    vout = [vin[0] * cur[6], vin[1] * cur[6], vin[2] * cur[7]]  # (20)
    x = np.array([sv[1], sv[2], vv[0], vv[1], vv[2], *vin, *vout])
    return (np.tanh(x @ stack[0] + stack[1]) @ stack[2] + stack[3]).tolist()


def _cross_x(s0: float, v0: float, p: float, x_plane: float) -> float:
    """Scalar exact inverse of (11): time to reach x = x_plane [s] (may be < 0), NaN if never."""
    if v0 == 0.0:
        return math.nan
    d = x_plane - s0
    if abs(p) < 1e-9:
        return d / v0
    arg = p * d / v0
    if arg <= -1.0:
        return math.nan
    return math.log1p(arg) / p


def predict_from_state(
    t: float,
    pos,
    vel,
    params: ModelParams | list[float],
    hit_plane_x: float,
    bounced: bool,
    param_dict: dict[str, float] | None = None,
) -> Prediction:
    """Section 5.2: bounce time/point/velocities (24), (20) and the hit-plane state from one estimate (t, pos, vel)."""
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
        if not tc == tc and contact_now(pos[2], vel[2]):
            tc = 0.0
        if not tc == tc:
            return Prediction(True, None, None, pd, "no bounce: the ball does not reach the table height")
        pc, vin = _prop(pos, vel, b, tc)
        if not over_table(pc[0], pc[1], BOUNCE_EDGE_MARGIN):
            return Prediction(
                True,
                None,
                None,
                pd,
                f"no bounce: the ball misses the table (reaches table height at x={pc[0]:.3f}, "
                f"y={pc[1]:.3f} m, over {BOUNCE_EDGE_MARGIN} m beyond an edge); no hit",
            )
        ex, ez = pl[6], pl[7]
        vout = [vin[0] * ex, vin[1] * ex, vin[2] * ez]  # (20)
        bounce = BouncePrediction(t + tc, np.array(pc), np.array(vin), np.array(vout))
        t0, p0, v0 = t + tc, pc, vout
    else:
        t0, p0, v0 = t, pos, vel
    th = _cross_x(p0[0], v0[0], a[0], hit_plane_x)
    if not th == th or th < 0.0:
        why = "is past" if th == th else "does not reach"
        return Prediction(True, bounce, None, pd, f"no hit: the ball {why} the hit plane x={hit_plane_x} m")
    ph, vh = _prop(p0, v0, a, th)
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


class ModelPredictor(_ModelInput):
    """The paper's predictor (adaptive) or its fixed-parameter variant, one ball at a time."""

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
                tv = _cross_x(pos[0], vel[0], cur[0], self.virtual_plane_x)
                if not tv == tv:
                    break
                fb = (cur[0], cur[1], cur[2])
                sv, vv = _prop(pos, vel, fb, tv)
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
                    if tc == tc:
                        _, vin = _prop(sv, vv, tuple(fl), tc)
                        eta = maps["bounce"](np.array(vin)).tolist()  # step 3
                        new[6:8] = eta
                        vout = [vin[0] * eta[0], vin[1] * eta[0], vin[2] * eta[1]]  # step 4, (20)
                        new[3:6] = maps["after"](np.array(vout)).tolist()  # step 5
            else:
                back = f.bounce_t - f.t
                _, vout = _prop(pos, vel, (cur[3], cur[4], cur[5]), back)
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


class PolyPredictor(_FrameInput):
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
