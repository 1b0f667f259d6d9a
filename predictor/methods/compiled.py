"""Method ``adaptive`` with its per-frame work compiled (:mod:`predictor.kernels`): :class:`CompiledSpinPredictor`.

The same predictor as :class:`predictor.methods.adaptive.SpinPredictor` (its plain-Python reference) with its state
in one float64 array: a frame is one compiled call, a prediction another. The filters stay readable and usable
through the reference's classes (:class:`ArraySpinFilter` is a :class:`predictor.filters.spin.SpinFilter` whose
state lives in that array; its methods are the reference's own).
"""

from __future__ import annotations

import math

import numpy as np

import predictor.kernels as K

from ..constants import FLOOR_Z
from ..filters.kalman import FilterConfig
from ..filters.spin import N_STATE, SpinFilter, SpinFilterConfig
from ..flight import BOUNCE_EDGE_MARGIN, ModelParams
from ..interface import DEFAULT_HIT_PLANE_X, BouncePrediction, HitPrediction, Prediction
from ..model import PredictorModel
from .adaptive import SpinPredictor
from .base import NO_BOUNCE_REASON, off_table_reason
from .paper import AdaptConfig, ModelPredictor

_CORK = {0.0: None, 1.0: "narrow", 2.0: "wide"}
_CORK_CODE = {None: 0.0, "narrow": 1.0, "wide": 2.0}


def _packed(stack: tuple | None, consts: np.ndarray) -> np.ndarray:
    """The stacked maps as the kernels' flat array (:func:`predictor.kernels.pack_maps`), their hidden units into
    ``consts``; one zero hidden unit without maps."""
    if stack is None:
        stack = (np.zeros((11, 1)), np.zeros(1), np.zeros((1, 8)), np.zeros(8))
    consts[K.C_H] = stack[0].shape[1]
    return K.pack_maps(*stack)


def _scalar(i: int, kind: type = float, none_nan: bool = False):
    """A property reading / writing entry i of the filter's state array as a float, int or bool (NaN <-> None)."""

    def get(self):
        v = float(self._F[i])
        if none_nan and math.isnan(v):
            return None
        return kind(v)

    def set_(self, v):
        self._F[i] = math.nan if v is None else float(v)

    return property(get, set_)


def _triple(i: int):
    def get(self):
        return tuple(self._F[i : i + 3].tolist())

    def set_(self, v):
        self._F[i : i + 3] = v

    return property(get, set_)


class ArraySpinFilter(SpinFilter):
    """A :class:`SpinFilter` whose estimate, covariance, counters and parameters live in a slice of a float64
    array (``state``, :data:`predictor.kernels.FS` entries, layout in :mod:`predictor.kernels`); ``update`` is the
    compiled :func:`predictor.kernels.spin_update`, every other method the reference's."""

    t = _scalar(K.F_T, float, none_nan=True)
    bounced = _scalar(K.F_BOUNCED, bool)
    bounce_t = _scalar(K.F_BOUNCE_T, float, none_nan=True)
    n_frames = _scalar(K.F_NFRAMES, int)
    n_outliers = _scalar(K.F_NOUT, int)
    _consecutive = _scalar(K.F_CONSEC, int)
    loglik = _scalar(K.F_LOGLIK)
    loglik_gated = _scalar(K.F_LOGLIK_G)
    _inv_vref = _scalar(K.F_INV_VREF)
    eta_z = _scalar(K.F_ETA_Z)
    before = _triple(K.F_BEFORE)
    after = _triple(K.F_AFTER)

    def __init__(self, config: SpinFilterConfig | None, state: np.ndarray, consts: np.ndarray) -> None:
        self._C = consts
        self._bind(state)
        super().__init__(config)

    @property
    def x(self) -> np.ndarray:
        return self._xv

    @x.setter
    def x(self, v) -> None:
        self._xv[:] = v

    @property
    def P(self) -> np.ndarray:
        return self._Pv

    @P.setter
    def P(self, v) -> None:
        self._Pv[:] = v

    @property
    def prior_m(self) -> np.ndarray:
        return self._pmv

    @prior_m.setter
    def prior_m(self, v) -> None:
        self._pmv[:] = v
        self._F[K.F_PLD_OK] = 0.0

    @property
    def along_axis(self) -> np.ndarray | None:
        return self._F[K.F_AX : K.F_AX + 3].copy() if self._F[K.F_ALONG_SET] else None

    @along_axis.setter
    def along_axis(self, u) -> None:
        self._F[K.F_ALONG_SET] = 0.0 if u is None else 1.0
        if u is not None:
            self._F[K.F_AX : K.F_AX + 3] = u
        self._F[K.F_PLD_OK] = 0.0

    @property
    def corkscrew(self) -> str | None:
        return _CORK[float(self._F[K.F_CORK])]

    @corkscrew.setter
    def corkscrew(self, v: str | None) -> None:
        self._F[K.F_CORK] = _CORK_CODE[v]

    def reset(self) -> None:
        super().reset()
        self._F[K.F_PLD_OK] = 0.0

    def update(self, t: float, z: tuple[float, float, float]) -> bool:
        """:meth:`SpinFilter.update`, compiled."""
        ok = bool(K.spin_update(self._F, self._C, float(t), float(z[0]), float(z[1]), float(z[2])))
        self._bf_cache, self._prior_ld = {}, {}
        return ok

    def _bind(self, state: np.ndarray) -> None:
        """Keep the state in ``state`` (the views of x, P and the spin prior into it)."""
        self._F = state
        self._xv = state[K.F_X : K.F_X + N_STATE]
        self._Pv = state[K.F_P : K.F_P + N_STATE * N_STATE].reshape(N_STATE, N_STATE)
        self._pmv = state[K.F_PRIOR_M : K.F_PRIOR_M + 9].reshape(3, 3)

    def copy(self) -> ArraySpinFilter:
        """An independent copy with its own state array."""
        g = object.__new__(type(self))
        g.__dict__.update(self.__dict__)
        g._bind(self._F.copy())
        g._J = self._J.copy()
        g._bf_cache, g._prior_ld = dict(self._bf_cache), dict(self._prior_ld)
        return g


class BallView:
    """The per-axis filter of a :class:`CompiledSpinPredictor`, read from its state array: ``config``, ``t``,
    ``x`` (7 floats), ``loglik``, ``n_frames``, ``n_outliers``, ``bounced``, ``state()``
    (as :class:`predictor.filters.kalman.BallFilter`'s)."""

    def __init__(self, config: FilterConfig, state: np.ndarray) -> None:
        self.config = config
        self._B = state

    @property
    def t(self) -> float | None:
        v = float(self._B[K.B_T])
        return None if math.isnan(v) else v

    @property
    def x(self) -> list[float]:
        return self._B[K.B_X : K.B_X + 7].tolist()

    @property
    def loglik(self) -> float:
        return float(self._B[K.B_LOGLIK])

    @property
    def n_frames(self) -> int:
        return int(self._B[K.B_NFRAMES])

    @property
    def n_outliers(self) -> int:
        return int(self._B[K.B_NOUT])

    @property
    def bounced(self) -> bool:
        return bool(self._B[K.B_BOUNCED])

    @property
    def qz_offset(self) -> float:
        return float(self._B[K.B_X + 6])

    def state(self) -> tuple[float | None, list[float], list[float]]:
        x = self.x
        return self.t, x[:3], x[3:6]


class CompiledSpinPredictor(SpinPredictor):
    """:class:`predictor.methods.adaptive.SpinPredictor` (same arguments, same predictions to rounding) with the
    per-frame update and the prediction's numbers compiled (:mod:`predictor.kernels`). Needs a model whose maps
    stack (:func:`predictor.model.stack_maps`); ValueError otherwise."""

    def __init__(
        self,
        model: PredictorModel,
        adaptive: bool = True,
        hit_plane_x: float = DEFAULT_HIT_PLANE_X,
        filter_config: SpinFilterConfig | None = None,
        min_frames: int = 5,
        branch: bool = True,
    ) -> None:
        self._init_model(model, adaptive, hit_plane_x, min_frames)
        if self.adaptive and self._stack is None:
            raise ValueError("the compiled adaptive predictor needs maps that stack (one hidden layer each)")
        self.branch = bool(branch)
        cfg = filter_config or SpinFilterConfig(**model.spin_filter_settings())
        S = np.zeros(K.S_SIZE)
        S[K.OFF_F + K.F_T] = S[K.OFF_G + K.F_T] = S[K.OFF_B + K.B_T] = math.nan
        self._S = S
        self._C = np.zeros(K.C_SIZE)
        self.filter = ArraySpinFilter(cfg, S[K.OFF_F : K.OFF_G], self._C)
        self._gview = ArraySpinFilter(cfg, S[K.OFF_G : K.OFF_B], self._C)
        bcfg = FilterConfig(
            meas_sigma=cfg.meas_sigma, accel_psd=cfg.accel_psd, gate_chi2=cfg.gate_chi2, max_outliers=cfg.max_outliers
        )
        self.ball = BallView(bcfg, S[K.OFF_B : K.OFF_P])
        self._Q = S[K.OFF_P :]
        self._fill_consts(cfg, bcfg)
        self._W = _packed(self._stack, self._C)
        self._out = np.zeros(30)
        self.reset()

    def _bind(self) -> None:
        """Point the filters' and the predictor's views at their parts of the state array ``_S``."""
        S = self._S
        self.filter._bind(S[K.OFF_F : K.OFF_G])
        self._gview._bind(S[K.OFF_G : K.OFF_B])
        self.filter._C = self._gview._C = self._C
        self.ball._B = S[K.OFF_B : K.OFF_P]
        self._Q = S[K.OFF_P :]

    def __setstate__(self, state: dict) -> None:
        """(pickle, copy.deepcopy: the views are bound again to the copied state array)"""
        self.__dict__.update(state)
        self._bind()

    def _fill_consts(self, c: SpinFilterConfig, b: FilterConfig) -> None:
        C = self._C
        f = self.filter
        C[K.C_R] = c.meas_sigma**2
        C[K.C_KM] = c.k_magnus
        C[K.C_M0] = (c.spin_sigma * c.k_magnus) ** 2
        C[K.C_VV0] = c.init_vel_sigma**2
        C[K.C_DD0] = c.drag_sigma**2
        C[K.C_QA] = c.accel_psd
        C[K.C_QBOUNCE] = c.bounce_accel_psd
        C[K.C_GATE] = c.gate_chi2
        C[K.C_MAXOUT] = c.max_outliers
        C[K.C_MU] = c.friction
        C[K.C_ET] = c.tangential_restitution
        C[K.C_SPIN_ALONG] = c.spin_along_sigma
        C[K.C_ALONG_LP] = c.along_log_prior
        C[K.C_PAPER_LP] = c.paper_log_prior
        C[K.C_SHAPE] = 1.0 if f.shape_prior else 0.0
        C[K.C_LD_D] = 2.0 * math.log(c.drag_sigma)
        C[K.C_SPIN_Q] = c.spin_psd * c.k_magnus**2
        C[K.C_DRAG_Q] = c.drag_psd
        C[K.C_BRANCH] = 1.0 if self.branch else 0.0
        C[K.C_ADAPTIVE] = 1.0 if self.adaptive else 0.0
        C[K.C_MIN_FRAMES] = self.min_frames
        C[K.C_VPLANE] = self.virtual_plane_x
        C[K.C_SPIN_SIGMA] = c.spin_sigma
        C[K.CB_R2] = b.meas_sigma**2
        C[K.CB_VV] = b.init_vel_sigma**2
        C[K.CB_ZA2] = b.z_accel_sigma**2
        C[K.CB_QA] = b.accel_psd
        C[K.CB_QBOUNCE] = b.bounce_accel_psd
        C[K.CB_GATE] = b.gate_chi2
        C[K.CB_MAXOUT] = b.max_outliers
        C[K.CB_QB] = b.z_accel_psd if b.z_accel_sigma > 0 else 0.0
        C[K.CB_SPEED_DRAG] = 1.0 if b.speed_drag else 0.0
        lo = self._lo if self._lo is not None else [-math.inf] * 8
        hi = self._hi if self._hi is not None else [math.inf] * 8
        C[K.C_LO : K.C_LO + 8] = lo
        C[K.C_HI : K.C_HI + 8] = hi

    # the reference's attributes, kept in the state array
    @property
    def _pl(self) -> list[float]:
        return self._Q[K.P_PL : K.P_PL + 8].tolist()

    @_pl.setter
    def _pl(self, v) -> None:
        self._Q[K.P_PL : K.P_PL + 8] = v

    @property
    def _branch(self) -> tuple[SpinFilter, float, float, float] | None:
        Q = self._Q
        if not Q[K.P_HAS_BRANCH]:
            return None
        return self._gview, float(Q[K.P_LP_F]), float(Q[K.P_LP_G]), float(Q[K.P_BASE])

    @_branch.setter
    def _branch(self, v) -> None:
        if v is not None:
            raise ValueError("the compiled predictor's branch is set by its update")
        self._Q[K.P_HAS_BRANCH] = 0.0

    def reset(self) -> None:
        S = self._S
        S[K.OFF_B : K.OFF_P] = 0.0
        S[K.OFF_B + K.B_T] = S[K.OFF_B + K.B_BOUNCE_T] = math.nan
        self._Q[:] = 0.0
        self._Q[K.P_GUESS_TC] = self._Q[K.P_GUESS_HIT] = math.nan
        self._pl = self.model.fixed.as_array().tolist()
        self._apply()
        self.filter.reset()
        self.filter.set_drag_ref(self.model.ref_speed)
        self._gview.reset()
        r = self.model.ref_speed
        S[K.OFF_B + K.B_INV_VREF] = 1.0 / r if (self.ball.config.speed_drag and r > 0.0) else 0.0
        self._reset_frames()
        self._weights = None
        self._cached = None
        K.adaptive_state(S, self._C)

    def _apply(self) -> None:
        K._apply_params(self._S)

    def update(self, t: float, xyz) -> None:
        """Feed one frame (t [s] strictly increasing, xyz [m]; NaN/inf -> dropped frame)."""
        t, z = self._accept(t, xyz)
        if z is None:
            return
        K.adaptive_update(self._S, self._C, self._W, t, z[0], z[1], z[2])
        f, g = self.filter, self._gview
        f._bf_cache, f._prior_ld, g._bf_cache, g._prior_ld = {}, {}, {}, {}

    def observe_spin(self, axis, spin: float, sd: float = 1.0) -> None:
        super().observe_spin(axis, spin, sd)
        K.adaptive_state(self._S, self._C)

    def model_weights(self) -> dict[str, float]:
        w = self._Q[K.P_W : K.P_W + 7].tolist()
        return dict(zip(("full", "spin0", "drag0", "both0", "along0", "along_drag0", "paper"), w))

    def _state(self) -> tuple[float | None, list[float], list[float], list[float], float]:
        Q = self._Q
        t0 = float(Q[K.P_T0])
        x = Q[K.P_XMIX : K.P_XMIX + 10].tolist()
        return (None if math.isnan(t0) else t0), x[0:3], x[3:6], x[6:9], x[9]

    def predict(self) -> Prediction:
        pl = self._pl
        pd = dict(zip(ModelParams.NAMES, pl))
        n = int(self._S[K.OFF_F + K.F_NFRAMES])
        if n < self.min_frames:
            return Prediction(False, None, None, pd, f"not ready: {n} of {self.min_frames} frames")
        out = self._out
        K.adaptive_predict(self._S, self._C, self.hit_plane_x, FLOOR_Z, out)
        a = out.copy()  # the result's arrays are views of this copy (one allocation)
        v = out.tolist()
        pd["drag_offset"] = v[2]
        pd["p_spinning"] = v[3]
        w, sd = a[4:7], a[7:10]
        code = int(v[0])
        if code == K.R_NO_BOUNCE:
            return Prediction(True, None, None, pd, NO_BOUNCE_REASON, spin=w, spin_sd=sd)
        if code == K.R_OFF_TABLE:
            reason = off_table_reason(v[11], v[12], BOUNCE_EDGE_MARGIN)
            return Prediction(True, None, None, pd, reason, spin=w, spin_sd=sd)
        bounce = None
        if v[1]:
            bounce = BouncePrediction(v[10], a[11:14], a[14:17], a[17:20])
        if code == K.R_OK:
            hit = HitPrediction(v[20], a[21:24], a[24:27], spin=a[27:30])
            return Prediction(True, bounce, hit, pd, "", spin=w, spin_sd=sd)
        x = self.hit_plane_x
        reason = {
            K.R_PAST: f"no hit: the ball is past the hit plane x={x} m",
            K.R_NO_REACH: f"no hit: the ball does not reach the hit plane x={x} m",
            K.R_FLOOR: f"no hit: the ball reaches the floor before the hit plane x={x} m",
        }[code]
        return Prediction(True, bounce, None, pd, reason, spin=w, spin_sd=sd)


class CompiledModelPredictor(ModelPredictor):
    """:class:`predictor.methods.paper.ModelPredictor` (methods ``paper`` and ``fixed``; same arguments, same
    predictions to rounding) with the filter's frame, the adaptation and the prediction's numbers compiled
    (:func:`predictor.kernels.paper_update`, :func:`predictor.kernels.paper_predict`); ``filter`` is a read-only
    :class:`BallView` of its state. Needs maps that stack when adaptive (ValueError otherwise)."""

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
        if self.adaptive and self._stack is None:
            raise ValueError("the compiled paper predictor needs maps that stack (one hidden layer each)")
        self.adapt_config = adapt_config or AdaptConfig()
        cfg = filter_config or FilterConfig()
        self._M = np.zeros(K.M_SIZE)
        self.filter = BallView(cfg, self._M)
        C = np.zeros(K.C_SIZE)
        C[K.CB_R2] = cfg.meas_sigma**2
        C[K.CB_VV] = cfg.init_vel_sigma**2
        C[K.CB_ZA2] = cfg.z_accel_sigma**2
        C[K.CB_QA] = cfg.accel_psd
        C[K.CB_QBOUNCE] = cfg.bounce_accel_psd
        C[K.CB_GATE] = cfg.gate_chi2
        C[K.CB_MAXOUT] = cfg.max_outliers
        C[K.CB_QB] = cfg.z_accel_psd if cfg.z_accel_sigma > 0 else 0.0
        C[K.CB_SPEED_DRAG] = 1.0 if cfg.speed_drag else 0.0
        C[K.C_ADAPTIVE] = 1.0 if self.adaptive else 0.0
        C[K.C_MIN_FRAMES] = self.min_frames
        C[K.C_VPLANE] = self.virtual_plane_x
        C[K.C_MAXITER] = int(self.adapt_config.max_iter)
        C[K.C_TOL] = self.adapt_config.tol
        C[K.C_LO : K.C_LO + 8] = self._lo if self._lo is not None else [-math.inf] * 8
        C[K.C_HI : K.C_HI + 8] = self._hi if self._hi is not None else [math.inf] * 8
        self._C = C
        self._W = _packed(self._stack, self._C)
        self._out = np.zeros(21)
        self.reset()

    @property
    def _pl(self) -> list[float]:
        return self._M[K.M_PL : K.M_PL + 8].tolist()

    @_pl.setter
    def _pl(self, v) -> None:
        self._M[K.M_PL : K.M_PL + 8] = v

    @property
    def _pd(self) -> dict[str, float]:
        return dict(zip(ModelParams.NAMES, self._pl))

    @_pd.setter
    def _pd(self, v) -> None:  # (kept with the parameters)
        pass

    @property
    def n_adapt_iters(self) -> int:
        return int(self._M[K.M_NITER])

    @n_adapt_iters.setter
    def n_adapt_iters(self, v: int) -> None:
        self._M[K.M_NITER] = v

    def reset(self) -> None:
        M = self._M
        M[:] = 0.0
        M[K.B_T] = M[K.B_BOUNCE_T] = math.nan
        pl = self.model.fixed.as_array().tolist()
        self._pl = pl
        M[K.B_PB : K.B_PB + 3] = pl[0:3]
        M[K.B_PA : K.B_PA + 3] = pl[3:6]
        M[K.B_ETA : K.B_ETA + 2] = pl[6:8]
        r = self.model.ref_speed
        M[K.B_INV_VREF] = 1.0 / r if (self.filter.config.speed_drag and r > 0.0) else 0.0
        self._reset_frames()

    def update(self, t: float, xyz) -> None:
        """Feed one frame (t [s] strictly increasing, xyz [m]; NaN/inf -> dropped frame)."""
        t, z = self._accept(t, xyz)
        if z is None:
            return
        K.paper_update(self._M, self._C, self._W, t, z[0], z[1], z[2])

    def predict(self) -> Prediction:
        M = self._M
        pd = dict(zip(ModelParams.NAMES, M[K.M_PL : K.M_PL + 8].tolist()))
        n = int(M[K.B_NFRAMES])
        if n < self.min_frames:
            return Prediction(False, None, None, pd, f"not ready: {n} of {self.min_frames} frames")
        out = self._out
        K.paper_predict(M, self.hit_plane_x, FLOOR_Z, out)
        v = out.tolist()
        code = int(v[0])
        if code == K.R_NO_BOUNCE:
            return Prediction(True, None, None, pd, NO_BOUNCE_REASON)
        a = out.copy()  # the result's arrays are views of this copy (one allocation)
        if code == K.R_OFF_TABLE:
            return Prediction(True, None, None, pd, off_table_reason(v[3], v[4], BOUNCE_EDGE_MARGIN))
        bounce = None
        if v[1]:
            bounce = BouncePrediction(v[2], a[3:6], a[6:9], a[9:12])
        if code == K.R_OK:
            return Prediction(True, bounce, HitPrediction(v[12], a[13:16], a[16:19]), pd, "")
        x = self.hit_plane_x
        reason = {
            K.R_PAST: f"no hit: the ball is past the hit plane x={x} m",
            K.R_NO_REACH: f"no hit: the ball does not reach the hit plane x={x} m",
            K.R_FLOOR: f"no hit: the ball reaches the floor before the hit plane x={x} m",
        }[code]
        return Prediction(True, bounce, None, pd, reason)

    def state(self) -> tuple[float | None, np.ndarray, np.ndarray]:
        """Current filtered (t [s], position [m], velocity [m/s])."""
        t, p, v = self.filter.state()
        return t, np.array(p), np.array(v)


__all__ = ["ArraySpinFilter", "BallView", "CompiledModelPredictor", "CompiledSpinPredictor"]
