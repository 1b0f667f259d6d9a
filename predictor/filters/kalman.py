"""State estimation (section 5.1): a per-axis 2-state Kalman filter on the flight model, driven by timestamps.

For each axis the state is (s, v) with v in m/s. Over a frame interval dt the transition is the discrete
model (13)-(18) rebuilt for that dt:

    [s]      [1  (p'-1)/p] [s]   [ q (p'-1-p dt)/p^2 ]
    [v]  <-  [0     p'   ] [v] + [   q (p'-1)/p      ] + W,      p' = e^{p dt}          (21)-(22)

which is eqs (21)-(22) written with v in m/s instead of displacement per frame (the two are the same
state up to the scaling v_d = v (p'-1)/p + ..., see :func:`predictor.flight.to_discrete_velocity`). The
observation is s_meas = s + R (23). x and y use (p_x, q = 0), z uses (p_z, q_z).

The filter is written as plain float math (no numpy, no filterpy objects on the hot path); :mod:`predictor.identify`
uses filterpy's KalmanFilter and RTS smoother for the offline identification with the same transition.

Bounce handling: when the prior estimate reaches the table (eq 24) before the new frame and the contact
point lies over the table, the filter weighs the "bounced" hypothesis (flight to t_col, rebound (20), flight
with the after-bounce parameters) against the "not bounced" one by the frame's innovation and keeps the
better; after a bounce it uses (p_x2, p_z2, q_z2).

Two extensions beyond the paper's filter (see :class:`FilterConfig`): before the bounce p_x, p_z scale with the
estimated speed (``speed_drag``, on by default), and z can carry a q_z offset state for the unmodelled Magnus
acceleration (``z_accel_sigma`` > 0: off by default, on in the ``spin`` preset of :data:`FILTER_PRESETS`).
``FilterConfig(speed_drag=False)`` is the paper's (21)-(23).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from ..constants import BALL_RADIUS, TABLE_HALF_LENGTH, TABLE_HALF_WIDTH
from ..flight import ModelParams, collision_time_scalar, contact_now


@dataclass
class FilterConfig:
    """Noise and gating settings of :class:`BallFilter`.

    meas_sigma: camera position noise (1 sigma) per axis [m]. accel_psd: white-acceleration process noise
    density [m^2/s^3] (model error of the flight model). init_vel_sigma: prior velocity spread [m/s].
    gate_chi2: innovation gate on the 3-D normalised innovation squared (3 dof; 25 ~ 5 sigma).
    max_outliers: consecutive gated frames after which the track restarts from the measurement.
    bounce_accel_psd: extra process noise density for the frame containing a bounce [m^2/s^3].
    z_accel_sigma [m/s^2]: > 0 turns on an extension beyond the paper, a third z state, a constant offset b of
    q_z (unmodelled vertical acceleration, mostly Magnus from unknown spin), with prior spread z_accel_sigma and
    random-walk density z_accel_psd [m^2/s^5]; it restarts at the bounce. 0 (the default): the offset stays
    exactly 0 and the filter is the paper's (21)-(23).
    speed_drag: before the bounce scale p_x and p_z by |v| / v_ref, where v_ref [m/s] is the speed at which the
    parameters hold (the virtual-plane speed the maps were queried at, or the training median for fixed
    parameters; :meth:`BallFilter.set_drag_ref`): physically p ~ -k_d |v| (eqs 3-4, 8), and the frames before the
    virtual plane are faster than the segment the parameters were identified on. False: the paper's constant p.
    """

    meas_sigma: float = 0.003
    accel_psd: float = 0.001
    init_vel_sigma: float = 10.0
    gate_chi2: float = 25.0
    max_outliers: int = 4
    bounce_accel_psd: float = 50.0
    z_accel_sigma: float = 0.0
    z_accel_psd: float = 0.01
    speed_drag: bool = True

    def __post_init__(self) -> None:
        for name in ("z_accel_sigma", "z_accel_psd"):
            v = getattr(self, name)
            if not (isinstance(v, (int, float)) and math.isfinite(v) and v >= 0):
                raise ValueError(f"FilterConfig.{name} must be a finite number >= 0, got {v!r}")
        for name in ("meas_sigma", "accel_psd", "init_vel_sigma", "gate_chi2", "bounce_accel_psd"):
            v = getattr(self, name)
            if not (isinstance(v, (int, float)) and math.isfinite(v) and v > 0):
                raise ValueError(f"FilterConfig.{name} must be a finite number > 0, got {v!r}")
        if int(self.max_outliers) < 1:
            raise ValueError(f"FilterConfig.max_outliers must be >= 1, got {self.max_outliers!r}")


def _transition(p: float, dt: float) -> tuple[float, float, float]:
    """Coefficients of (9)-(12) over dt: e = e^{p dt} (18), phi = (e - 1)/p, psi = (phi - dt)/p, so that
    s' = s + phi v + psi q and v' = e v + phi q (the drag-free limits as p -> 0)."""
    if abs(p) < 1e-9:
        return 1.0, dt, 0.5 * dt * dt
    e = math.exp(p * dt)
    phi = (e - 1.0) / p
    return e, phi, (phi - dt) / p


def _axis_predict(s, v, P00, P01, P11, p, q, dt, qa):
    """One axis of (21)-(22) over dt, plus process noise of white acceleration qa. Returns s, v, P00, P01, P11."""
    e, phi, psi = _transition(p, dt)
    s2 = s + phi * v + q * psi
    v2 = e * v + q * phi
    # P <- F P F^T + Q, F = [[1, phi], [0, e]]
    a00 = P00 + 2.0 * phi * P01 + phi * phi * P11
    a01 = e * (P01 + phi * P11)
    a11 = e * e * P11
    dt2 = dt * dt
    return s2, v2, a00 + qa * dt2 * dt / 3.0, a01 + qa * dt2 / 2.0, a11 + qa * dt


def _z_predict(s, v, b, P, p, q, dt, qa, qb):
    """The z axis with the offset state b: (s, v, b) over dt, F = [[1, phi, psi], [0, e, phi], [0, 0, 1]].
    P is [P00, P01, P02, P11, P12, P22]. Returns s, v, P (b is constant)."""
    e, phi, psi = _transition(p, dt)
    a, c01, c02, d, f, g = P
    r00 = a + phi * c01 + psi * c02
    r01 = c01 + phi * d + psi * f
    r02 = c02 + phi * f + psi * g
    r11 = e * d + phi * f
    r12 = e * f + phi * g
    dt2 = dt * dt
    return (
        s + phi * v + psi * (q + b),
        e * v + phi * (q + b),
        [
            r00 + phi * r01 + psi * r02 + qa * dt2 * dt / 3.0,
            e * r01 + phi * r02 + qa * dt2 / 2.0,
            r02,
            e * r11 + phi * r12 + qa * dt,
            r12,
            g + qb * dt,
        ],
    )


#: Named filter settings. "default": for the shipped model's conditions (spin-free launcher serves, the paper's
#: ranges). "spin": for balls with unknown spin (real launcher balls, the spin presets): the q_z offset state on
#: and a softer model.
FILTER_PRESETS: dict[str, FilterConfig] = {
    "default": FilterConfig(),
    "spin": FilterConfig(accel_psd=0.02, z_accel_sigma=0.2),
}


class BallFilter:
    """Per-axis Kalman filter on the flight model with timestamps, bounce detection and outlier gating."""

    def __init__(self, params: ModelParams, config: FilterConfig | None = None) -> None:
        self.config = config or FilterConfig()
        self._qb = self.config.z_accel_psd if self.config.z_accel_sigma > 0 else 0.0  # offset off: stays 0
        self._inv_vref = 0.0
        self.set_params(params)
        self.reset()

    def set_params(self, params: ModelParams) -> None:
        """Use new model parameters from the next frame on (online adaptation, section 5.2)."""
        self._params_obj = params
        b, a = params.before, params.after
        self._pb = (b.p_x, b.p_z, b.q_z)
        self._pa = (a.p_x, a.p_z, a.q_z)
        self._eta = (params.eta_x, params.eta_z)

    def set_drag_ref(self, speed: float) -> None:
        """Speed [m/s] at which the before-bounce p_x, p_z hold (see ``FilterConfig.speed_drag``); <= 0: off."""
        self._inv_vref = 1.0 / speed if (self.config.speed_drag and speed > 0.0) else 0.0

    def set_param_list(self, p: list[float]) -> None:
        """Fast path of :meth:`set_params` from the 8 values in ModelParams.NAMES order (hot loop)."""
        self._pb = (p[0], p[1], p[2])
        self._pa = (p[3], p[4], p[5])
        self._eta = (p[6], p[7])
        self._params_obj = None

    @property
    def params(self) -> ModelParams:
        if self._params_obj is None:
            self._params_obj = ModelParams.from_array([*self._pb, *self._pa, *self._eta])
        return self._params_obj

    def reset(self) -> None:
        self.t: float | None = None
        self.x = [0.0] * 7  # s_x, s_y, s_z, v_x, v_y, v_z, b (offset of q_z, extension; 0 in the paper's filter)
        # x, y: [P00, P01, P11]; z: [P00, P01, P02, P11, P12, P22] (state s, v, b)
        self.P = [[0.0, 0.0, 0.0], [0.0, 0.0, 0.0], [0.0] * 6]
        self.bounced = False
        self.bounce_t: float | None = None
        self.n_frames = 0  # accepted frames
        self.n_outliers = 0
        self.n_dropped = 0
        self._consecutive_outliers = 0
        self.loglik = 0.0  # log-likelihood of the accepted frames' innovations (from the fourth frame on)

    @property
    def initialised(self) -> bool:
        return self.t is not None

    def _init(self, t: float, z: tuple[float, float, float]) -> None:
        self.t = t
        self.x = [z[0], z[1], z[2], 0.0, 0.0, 0.0, 0.0]
        self.P = self._fresh_P()

    def _fresh_P(self) -> list[list[float]]:
        r2 = self.config.meas_sigma**2
        vv = self.config.init_vel_sigma**2
        return [[r2, 0.0, vv], [r2, 0.0, vv], [r2, 0.0, 0.0, vv, 0.0, self.config.z_accel_sigma**2]]

    def _propagate(self, x, P, t0, t1, after: bool, qa: float):
        px, pz, qz = self._pa if after else self._pb
        if not after and self._inv_vref:  # p ~ -k_d |v| (FilterConfig.speed_drag)
            sc = math.sqrt(x[3] * x[3] + x[4] * x[4] + x[5] * x[5]) * self._inv_vref
            if sc > 0.0:
                sc = 0.5 if sc < 0.5 else (2.0 if sc > 2.0 else sc)  # an early, poor velocity estimate
                px, pz = px * sc, pz * sc
        dt = t1 - t0
        xs, Ps = list(x), [list(pp) for pp in P]
        for k in (0, 1):
            s, v, a, b, c = _axis_predict(x[k], x[k + 3], P[k][0], P[k][1], P[k][2], px, 0.0, dt, qa)
            xs[k], xs[k + 3] = s, v
            Ps[k] = [a, b, c]
        xs[2], xs[5], Ps[2] = _z_predict(x[2], x[5], x[6], P[2], pz, qz, dt, qa, self._qb)
        return xs, Ps

    def _predict_to(self, t: float):
        """Prior at time t; returns (x, P, bounced_now, t_col) choosing the bounce hypothesis if applicable."""
        cfg = self.config
        x, P = self._propagate(self.x, self.P, self.t, t, self.bounced, cfg.accel_psd)
        if self.bounced:
            return x, P, False, None, None
        px, pz, qz = self._pb
        # cheap test first: can the ball reach the contact height before t at all? (free fall bound)
        dt = t - self.t
        if self.x[2] - BALL_RADIUS > max(-self.x[5], 0.0) * dt + 0.5 * (abs(qz) + 5.0) * dt * dt + 0.01:
            return x, P, False, None, None
        tc = collision_time_scalar(self.x[2], self.x[5], pz, qz, BALL_RADIUS)
        if math.isnan(tc) and contact_now(self.x[2], self.x[5]):
            tc = 0.0
        if math.isnan(tc) or self.t + tc > t:
            return x, P, False, None, None
        # contact before this frame: propagate to the contact, rebound (20), fly on with the after-bounce model
        xc, Pc = self._propagate(self.x, self.P, self.t, self.t + tc, False, cfg.accel_psd)
        if abs(xc[0]) > TABLE_HALF_LENGTH or abs(xc[1]) > TABLE_HALF_WIDTH:
            return x, P, False, None, None  # misses the table: falls on
        ex, ez = self._eta
        xc[3] *= ex
        xc[4] *= ex
        xc[5] *= ez
        z = Pc[2]
        # the offset restarts at the bounce (the spin, and so the Magnus force, changes there)
        xc[6] = 0.0
        Pc = [
            [Pc[0][0], Pc[0][1] * ex, Pc[0][2] * ex * ex],
            [Pc[1][0], Pc[1][1] * ex, Pc[1][2] * ex * ex],
            [z[0], z[1] * ez, 0.0, z[3] * ez * ez, 0.0, cfg.z_accel_sigma**2],
        ]
        xb, Pb = self._propagate(xc, Pc, self.t + tc, t, True, cfg.accel_psd + cfg.bounce_accel_psd)
        return x, P, True, (xb, Pb), self.t + tc

    @staticmethod
    def _nis(x, P, z, r2):
        d = 0.0
        for k in range(3):
            nu = z[k] - x[k]
            d += nu * nu / (P[k][0] + r2)
        return d

    def update(self, t: float, z: tuple[float, float, float]) -> bool:
        """Fold in one measurement at time t [s]. Returns False if the frame was gated as an outlier.

        The caller guarantees t > self.t and finite z (see :class:`predictor.methods.paper.ModelPredictor`).
        """
        if self.t is None:
            self._init(t, z)
            self.n_frames = 1
            return True
        cfg = self.config
        r2 = cfg.meas_sigma**2
        x, P, can_bounce, alt, tc = self._predict_to(t)
        nis = self._nis(x, P, z, r2)
        bounced_now = False
        if can_bounce:
            nis_b = self._nis(alt[0], alt[1], z, r2)
            if nis_b < nis or x[2] < BALL_RADIUS - 3.0 * math.sqrt(P[2][0] + r2):
                x, P, nis, bounced_now = alt[0], alt[1], nis_b, True
        if self.n_frames >= 3 and nis > cfg.gate_chi2:
            self.n_outliers += 1
            self._consecutive_outliers += 1
            if self._consecutive_outliers >= cfg.max_outliers:
                # the track is lost: restart position from this frame, keep the velocity estimate loosely
                self.x, self.t = list(x), t
                self.P = self._fresh_P()
                self.x[0], self.x[1], self.x[2] = z
                self.x[6] = 0.0
                self._consecutive_outliers = 0
                if bounced_now:
                    self.bounced, self.bounce_t = True, tc
            # otherwise the frame is ignored like a dropped one (the next frame's prior spans the gap)
            return False
        self._consecutive_outliers = 0
        if self.n_frames >= 3:  # log-likelihood of the innovation (model comparison, predictor.methods.adaptive)
            self.loglik += -0.5 * (
                nis + math.log((P[0][0] + r2) * (P[1][0] + r2) * (P[2][0] + r2)) + 3.0 * math.log(2.0 * math.pi)
            )
        for k in (0, 1):  # (23): H = [1 0]
            P00, P01, P11 = P[k]
            S = P00 + r2
            k0, k1 = P00 / S, P01 / S
            nu = z[k] - x[k]
            x[k] += k0 * nu
            x[k + 3] += k1 * nu
            P[k] = [(1.0 - k0) * P00, (1.0 - k0) * P01, P11 - k1 * P01]
        a, c01, c02, d, f, g = P[2]  # z: H = [1 0 0]
        S = a + r2
        k0, k1, k2 = a / S, c01 / S, c02 / S
        nu = z[2] - x[2]
        x[2] += k0 * nu
        x[5] += k1 * nu
        x[6] += k2 * nu
        P[2] = [a - k0 * a, c01 - k0 * c01, c02 - k0 * c02, d - k1 * c01, f - k1 * c02, g - k2 * c02]
        self.x, self.P, self.t = x, P, t
        if bounced_now:
            self.bounced, self.bounce_t = True, tc
        self.n_frames += 1
        return True

    def state(self) -> tuple[float, list[float], list[float]]:
        """(t, position [m], velocity [m/s]) of the current estimate."""
        return self.t, self.x[:3], self.x[3:6]

    @property
    def qz_offset(self) -> float:
        """Estimated offset of q_z [m/s^2] (the extension's third z state; 0 for the paper's filter)."""
        return self.x[6]
