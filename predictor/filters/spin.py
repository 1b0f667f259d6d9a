"""State estimation with the ball's spin and drag adapted from the frames (extension of section 5.1).

An extended Kalman filter on the flight model of :mod:`predictor.spin`, dv/dt = (P + d I) v + q + m x v, with the
state x = (s, v, m, d): position [m], velocity [m/s], the Magnus rate m = k_m w [1/s] of the spin w, and an offset d
[1/s] of the drag rates (isotropic, added to p_x and p_z: real balls decelerate by more or less than the maps say;
measured on the MPI-IS launcher balls: effective C_D 0.31-0.53 from set to set). The maps' (p, q) are the prior
model; m starts at 0 with spread ``spin_sigma`` k_m, d at 0 with ``drag_sigma``; both then follow the frames as
random walks (``spin_psd``, ``drag_psd``). This is how the parameters are "estimated from the observed frames as
they arrive, with the neural maps' output as the prior": the Magnus rate shows in the curvature of the track
across the velocity, the drag offset in the deceleration along it.

Per frame of interval dt the mean moves by the third-order Taylor expansion of the linear flow (error below
1e-6 m for dt <= 10 ms and |m| <= 5 1/s), the covariance by its Jacobian F = I + J dt + J^2 dt^2 / 2. When the
prior reaches the table before the frame, the bounce hypothesis (flight to the contact, the spin-aware rebound
:func:`predictor.spin.table_rebound`, flight on with the after-bounce parameters) is weighed against the
unbounced one by the frame's innovation, as in :class:`predictor.filters.kalman.BallFilter`.
"""

from __future__ import annotations

import copy
import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from ..constants import (
    BALL_RADIUS,
    K_MAGNUS,
    TABLE_FRICTION,
    TABLE_HALF_LENGTH,
    TABLE_HALF_WIDTH,
    TABLE_RESTITUTION,
    TABLE_TANGENTIAL_RESTITUTION,
)
from ..flight import collision_time_scalar, contact_now
from ..spin import collision_time_spin, table_rebound

N_STATE = 10


@dataclass
class SpinFilterConfig:
    """Noise, gating and priors of :class:`SpinFilter`.

    meas_sigma: camera position noise (1 sigma) per axis [m]; accel_psd: white-acceleration process noise density
    [m^2/s^3]; init_vel_sigma: prior velocity spread [m/s]; spin_sigma: prior spread of each spin component
    [rad/s]; spin_along_sigma: the prior spread [rad/s] of the corkscrew spin, the component about the horizontal
    direction of flight (the third frame's velocity projected on the table), in the nested models that narrow it
    (:meth:`SpinFilter.along_null`; a filter with ``shape_prior`` narrows its own prior): along a near-horizontal
    flight it bends nothing before the bounce and would only soak up model error, yet ``mixed`` serves carry it;
    along_log_prior: the log prior odds of those narrow models against the wide ones; spin_psd: the spin's
    random-walk density [(rad/s)^2/s]; drag_sigma, drag_psd: the same for the drag-rate offset [1/s], [1/s^3];
    gate_chi2: innovation gate (3 dof); max_outliers: consecutive gated frames before the track restarts;
    bounce_accel_psd: extra process noise over a frame with a bounce [m^2/s^3] (the rebound's own error: 0.5 gives
    about 0.05 m/s); k_magnus: k_m [-] (the Magnus rate of a spin, m = k_m w); friction, tangential_restitution:
    the table's mu and e_t for the rebound [-]; paper_log_prior: the log prior odds of the paper's spin- and
    offset-free model against each of the others in
    :meth:`predictor.methods.adaptive.SpinPredictor.model_weights`; shape_prior: at the third frame narrow the
    filter's own spin prior about the flight axis to ``spin_along_sigma`` (for a filter used alone, without
    nested models weighing the corkscrew spin); None: the filter's kind decides (:class:`SpinFilter` False,
    :class:`predictor.filters.physics.PhysicsFilter` True).
    """

    meas_sigma: float = 0.003
    accel_psd: float = 0.001
    init_vel_sigma: float = 10.0
    spin_sigma: float = 200.0
    spin_along_sigma: float = 20.0
    spin_psd: float = 100.0
    drag_sigma: float = 0.1
    drag_psd: float = 0.001
    gate_chi2: float = 25.0
    max_outliers: int = 4
    bounce_accel_psd: float = 0.5
    paper_log_prior: float = 5.0
    along_log_prior: float = 2.0
    k_magnus: float = K_MAGNUS
    friction: float = TABLE_FRICTION
    tangential_restitution: float = TABLE_TANGENTIAL_RESTITUTION
    shape_prior: bool | None = None

    def __post_init__(self) -> None:
        for name in (
            "meas_sigma",
            "accel_psd",
            "init_vel_sigma",
            "spin_sigma",
            "spin_along_sigma",
            "drag_sigma",
            "gate_chi2",
            "bounce_accel_psd",
            "k_magnus",
        ):
            v = getattr(self, name)
            if not (isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v) and v > 0):
                raise ValueError(f"SpinFilterConfig.{name} must be a finite number > 0, got {v!r}")
        for name in ("paper_log_prior", "along_log_prior"):
            v = getattr(self, name)
            if not (isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v)):
                raise ValueError(f"SpinFilterConfig.{name} must be a finite number, got {v!r}")
        for name in ("spin_psd", "drag_psd", "friction"):
            v = getattr(self, name)
            if not (isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v) and v >= 0):
                raise ValueError(f"SpinFilterConfig.{name} must be a finite number >= 0, got {v!r}")
        if not (0.0 <= self.tangential_restitution <= 1.0):
            raise ValueError(
                f"SpinFilterConfig.tangential_restitution must be in [0, 1], got {self.tangential_restitution!r}"
            )
        if self.shape_prior not in (None, True, False):
            raise ValueError(f"SpinFilterConfig.shape_prior must be True, False or None, got {self.shape_prior!r}")
        if not (isinstance(self.max_outliers, int) and self.max_outliers >= 1):
            raise ValueError(f"SpinFilterConfig.max_outliers must be an integer >= 1, got {self.max_outliers!r}")


def _adj3(M: Sequence[Sequence[float]]) -> tuple[list[list[float]], float]:
    """Adjugate and determinant of a 3 x 3 matrix (explicit cofactors, plain floats): M^-1 = adj / det."""
    (a, b, c), (d, e, f), (g, h, i) = M
    A, B, C = e * i - f * h, f * g - d * i, d * h - e * g
    return [
        [A, c * h - b * i, b * f - c * e],
        [B, a * i - c * g, c * d - a * f],
        [C, b * g - a * h, a * e - b * d],
    ], a * A + b * B + c * C


def _inv3(M: Sequence[Sequence[float]]) -> tuple[list[list[float]], float]:
    """Inverse and determinant of a 3 x 3 matrix (plain floats)."""
    adj, det = _adj3(M)
    r = 1.0 / det
    return [[v * r for v in row] for row in adj], det


def _innovation(
    x: np.ndarray, P: np.ndarray, z: Sequence[float], r: float
) -> tuple[list[float], list[list[float]], float, float]:
    """(nu, S^-1, det S, nu^T S^-1 nu) of a position frame z against the prediction (x, P), S = P[:3, :3] + r I
    (plain floats)."""
    M = P[0:3, 0:3].tolist()
    M[0][0] += r
    M[1][1] += r
    M[2][2] += r
    Si, det = _inv3(M)
    x0, x1, x2 = x[0:3].tolist()
    n0, n1, n2 = z[0] - x0, z[1] - x1, z[2] - x2
    s0, s1, s2 = Si
    nis = (
        n0 * (s0[0] * n0 + s0[1] * n1 + s0[2] * n2)
        + n1 * (s1[0] * n0 + s1[1] * n1 + s1[2] * n2)
        + n2 * (s2[0] * n0 + s2[1] * n1 + s2[2] * n2)
    )
    return [n0, n1, n2], Si, det, nis


def skew(a: np.ndarray) -> np.ndarray:
    """The cross-product matrix [a]x of a 3-vector a: skew(a) @ b = a x b."""
    return np.array([[0.0, -a[2], a[1]], [a[2], 0.0, -a[0]], [-a[1], a[0], 0.0]])


class SpinFilter:
    """The EKF of the module docstring. ``set_params(before, after, eta_z)``: the maps' (p_x, p_z, q_z) before and
    after the bounce and the normal rebound eta_z; ``update(t, z)`` folds in a frame; ``state()`` gives the
    estimate and its covariance."""

    #: the default of :attr:`shape_prior` where the config leaves it None: this filter's nested models weigh the
    #: corkscrew spin, so its own prior stays wide
    default_shape_prior = False

    def __init__(self, config: SpinFilterConfig | None = None) -> None:
        self.config = config or SpinFilterConfig()
        c = self.config
        #: narrow the own spin prior about the flight axis at the third frame (SpinFilterConfig.shape_prior)
        self.shape_prior = self.default_shape_prior if c.shape_prior is None else bool(c.shape_prior)
        self._R = c.meas_sigma**2
        self._km = c.k_magnus
        self._m0 = (c.spin_sigma * c.k_magnus) ** 2
        self.before = (-0.7, -0.7, -9.7)
        self.after = (-0.7, -0.7, -9.7)
        self.eta_z = -TABLE_RESTITUTION
        self._inv_vref = 0.0
        self._I = np.eye(N_STATE)
        self._J = np.zeros((N_STATE, N_STATE))
        self._J[0:3, 3:6] = np.eye(3)
        # the process noise over dt is (qa dt^3 / 3, qa dt^2 / 2, qa dt, dt) times these patterns of P.flat: the
        # position diagonal, the position-velocity cross terms, the velocity diagonal, the spin and drag densities
        qb = np.zeros((4, N_STATE, N_STATE))
        for i in range(3):
            qb[0, i, i] = 1.0
            qb[1, i, i + 3] = qb[1, i + 3, i] = 1.0
            qb[2, i + 3, i + 3] = 1.0
            qb[3, i + 6, i + 6] = c.spin_psd * c.k_magnus**2  # the Magnus rate's random-walk density
        qb[3, 9, 9] = c.drag_psd
        self._qbasis = qb.reshape(4, -1)
        self.reset()

    def set_params(self, before: tuple[float, float, float], after: tuple[float, float, float], eta_z: float) -> None:
        self.before, self.after, self.eta_z = tuple(before), tuple(after), float(eta_z)

    def reset(self) -> None:
        self.t: float | None = None
        self.x = np.zeros(N_STATE)
        self.P = np.zeros((N_STATE, N_STATE))
        self.bounced = False
        self.bounce_t: float | None = None
        self.n_frames = 0
        self.n_outliers = 0
        self._consecutive = 0
        self.loglik = 0.0  # log-likelihood of the accepted frames' innovations (from the fourth frame on)
        self.loglik_gated = 0.0  # the same of the frames gated as outliers (they count when branches are weighed)
        self.corkscrew: str | None = None  # the bounce's corkscrew model: None decides (Bayes factor), or forced
        self.prior_m = np.eye(3)
        self.along_axis: np.ndarray | None = None  # the flight axis the spin prior was shaped about (third frame)
        self._bf_cache: dict = {}
        self._prior_ld: dict[str, float] = {}

    # -- model ----------------------------------------------------------------------------------------
    def set_drag_ref(self, speed: float) -> None:
        """Speed [m/s] at which the before-bounce p_x, p_z hold (the virtual-plane speed the maps were queried at);
        the filter scales them by |v| / speed (drag ~ -k_d |v|: the frames before the plane are faster, as in
        :class:`predictor.filters.kalman.FilterConfig`'s ``speed_drag``); <= 0 keeps them constant."""
        self._inv_vref = 1.0 / speed if speed > 0.0 else 0.0

    def _accel(self, x: np.ndarray, after: bool) -> tuple[list[float], list[list[float]], list[float]]:
        """The flight model at state x: acceleration a [m/s^2], its Jacobian in v (3 x 3) and in the drag offset
        (3,), as plain floats. Here the maps' linear model (module docstring);
        :class:`predictor.filters.physics.PhysicsFilter` overrides it."""
        px, pz, qz = self.after if after else self.before
        vx, vy, vz, mx, my, mz, d = x[3:10].tolist()
        jac_sc = 0.0
        if not after and self._inv_vref:  # p ~ -k_d |v|: p = p_map |v| / v_ref, a nonlinear drag
            sp = math.sqrt(vx * vx + vy * vy + vz * vz)
            r = sp * self._inv_vref
            sc = 0.5 if r < 0.5 else (2.0 if r > 2.0 else r)
            px, pz = px * sc, pz * sc
            if 0.5 < r < 2.0 and sp > 0.0:
                jac_sc = 1.0 / (sp * sp)
        ax, ay, az = px + d, px + d, pz + d
        a = [ax * vx + my * vz - mz * vy, ay * vy + mz * vx - mx * vz, az * vz + mx * vy - my * vx + qz]
        if jac_sc:  # d(p(|v|) v)/dv = p I + (p / |v|^2) v v^T
            p0, p1, p2 = px * vx, px * vy, pz * vz
            A = [
                [ax + p0 * vx * jac_sc, -mz + p0 * vy * jac_sc, my + p0 * vz * jac_sc],
                [mz + p1 * vx * jac_sc, ay + p1 * vy * jac_sc, -mx + p1 * vz * jac_sc],
                [-my + p2 * vx * jac_sc, mx + p2 * vy * jac_sc, az + p2 * vz * jac_sc],
            ]
        else:
            A = [[ax, -mz, my], [mz, ay, -mx], [-my, mx, az]]
        return a, A, [vx, vy, vz]

    def linear_params(self, x: np.ndarray, after: bool) -> tuple[float, float, float]:
        """(p_x, p_z, q_z) of the linear flight at state x, the drag offset (and, before the bounce, the speed
        scaling) included: for the bounce search."""
        px, pz, qz = self.after if after else self.before
        sc = 1.0
        if not after and self._inv_vref:
            sc = min(max(math.sqrt(float(x[3:6] @ x[3:6])) * self._inv_vref, 0.5), 2.0)
        return px * sc + x[9], pz * sc + x[9], qz

    def _propagate(self, x: np.ndarray, P: np.ndarray, dt: float, after: bool, qa: float):
        """Mean and covariance over dt [s] (see the module docstring)."""
        a, A, ad = self._accel(x, after)
        x0, x1, x2, vx, vy, vz = x[0:6].tolist()
        a0, a1, a2 = a
        A0, A1, A2 = A  # the velocity rows: d/dv (A), d/dm (d(m x v)/dm = -[v]x), d/dd
        j0, j1, j2 = (
            A0[0] * a0 + A0[1] * a1 + A0[2] * a2,
            A1[0] * a0 + A1[1] * a1 + A1[2] * a2,
            A2[0] * a0 + A2[1] * a1 + A2[2] * a2,
        )  # the jerk A a
        dt2 = dt * dt
        h2, h3 = 0.5 * dt2, dt2 * dt / 6.0
        xn = x.copy()
        xn[0:6] = (
            x0 + vx * dt + a0 * h2 + j0 * h3,
            x1 + vy * dt + a1 * h2 + j1 * h3,
            x2 + vz * dt + a2 * h2 + j2 * h3,
            vx + a0 * dt + j0 * h2,
            vy + a1 * dt + j1 * h2,
            vz + a2 * dt + j2 * h2,
        )
        J = self._J
        J[3:6, 3:10] = ((*A0, 0.0, vz, -vy, ad[0]), (*A1, -vz, 0.0, vx, ad[1]), (*A2, vy, -vx, 0.0, ad[2]))
        F = J @ (J * h2 + dt * self._I)
        F += self._I
        Pn = F @ P @ F.T
        flat = Pn.reshape(-1)  # a view
        flat += np.dot((qa * dt2 * dt / 3.0, qa * dt2 / 2.0, qa * dt, dt), self._qbasis)
        return xn, Pn

    def _bounce(self, x: np.ndarray, P: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """The state and covariance just after the spin-aware rebound (linearised by finite differences)."""
        c = self.config
        km = self._km

        def reb(y: np.ndarray) -> np.ndarray:
            v, w = table_rebound(y[0:3], y[3:6] / km, self.eta_z, c.friction, c.tangential_restitution)
            return np.array([*v, *(np.asarray(w) * km)])

        y0 = x[3:9]
        f0 = reb(y0)
        G = np.zeros((6, 6))
        for i in range(6):
            h = 1e-6 * max(1.0, abs(y0[i]))
            dy = y0.copy()
            dy[i] += h
            G[:, i] = (reb(dy) - f0) / h
        T = np.eye(N_STATE)
        T[3:9, 3:9] = G
        xb = x.copy()
        xb[3:9] = f0
        return xb, T @ P @ T.T

    # -- filter ----------------------------------------------------------------------------------------
    def _init(self, t: float, z: tuple[float, float, float]) -> None:
        c = self.config
        self.t = t
        self.x = np.zeros(N_STATE)
        self.x[0:3] = z
        self.P = np.diag([self._R] * 3 + [c.init_vel_sigma**2] * 3 + [self._m0] * 3 + [c.drag_sigma**2])
        self.prior_m = self.P[6:9, 6:9].copy()
        self._bf_cache = {}
        self._prior_ld = {}

    def update(self, t: float, z: tuple[float, float, float]) -> bool:
        """Fold in one frame at time t [s] (> the last one; finite z). False if gated as an outlier."""
        if self.t is None:
            self._init(t, z)
            self.n_frames = 1
            return True
        c = self.config
        dt = t - self.t
        x, P = self._propagate(self.x, self.P, dt, self.bounced, c.accel_psd)
        alt = None
        if not self.bounced and x[2] < BALL_RADIUS + 0.05:
            lin = self.linear_params(self.x, False)
            tc = collision_time_scalar(self.x[2], self.x[5], lin[1], lin[2], BALL_RADIUS)
            if self.x[6:9].any():
                tc = collision_time_spin(
                    self.x[0:3], self.x[3:6], lin, self.x[6:9], BALL_RADIUS, t_max=dt + 0.02, guess=tc
                )
            if math.isnan(tc) and contact_now(self.x[2], self.x[5]):
                tc = 0.0
            if not math.isnan(tc) and tc <= dt:
                xs, Ps = self._corkscrew_decided()
                xc, Pc = self._propagate(xs, Ps, tc, False, c.accel_psd)
                if abs(xc[0]) <= TABLE_HALF_LENGTH and abs(xc[1]) <= TABLE_HALF_WIDTH:
                    xb, Pb = self._bounce(xc, Pc)
                    xb, Pb = self._propagate(xb, Pb, dt - tc, True, c.accel_psd + c.bounce_accel_psd)
                    alt = (xb, Pb, self.t + tc)
        nu, Si, det, nis = _innovation(x, P, z, self._R)
        bounced_now = False
        if alt is not None:
            nu_b, Si_b, det_b, nis_b = _innovation(alt[0], alt[1], z, self._R)
            if nis_b < nis or x[2] < BALL_RADIUS - 3.0 * math.sqrt(P[2, 2] + self._R):
                x, P, nu, Si, det, nis, bounced_now = alt[0], alt[1], nu_b, Si_b, det_b, nis_b, True
        if self.n_frames >= 3 and nis > c.gate_chi2:
            self.loglik_gated += -0.5 * (nis + math.log(det) + 3.0 * math.log(2.0 * math.pi))
            self.n_outliers += 1
            self._consecutive += 1
            if self._consecutive >= c.max_outliers:  # the track is lost: restart from this frame
                keep_v = x[3:6].copy()
                self._init(t, z)
                self.x[3:6] = keep_v
                self._consecutive = 0
                if bounced_now:
                    self.bounced, self.bounce_t = True, alt[2]
            return False
        self._consecutive = 0
        if self.n_frames >= 3:
            self.loglik += -0.5 * (nis + math.log(det) + 3.0 * math.log(2.0 * math.pi))
        K = P[:, 0:3] @ np.array(Si)
        self.x = x + K @ np.array(nu)
        Pn = P - K @ P[0:3, :]
        Pn = Pn + Pn.T
        Pn *= 0.5
        self.P = Pn
        self._bf_cache = {}
        self.t = t
        self.n_frames += 1
        if self.n_frames == 3 and not self.bounced:
            self._shape_spin_prior()
        if bounced_now:
            self.bounced, self.bounce_t = True, alt[2]
        return True

    def _shape_spin_prior(self) -> None:
        """Once the direction of flight is known (third frame): the axis of the corkscrew spin, the horizontal
        direction of flight (:meth:`flight_axis`), for the nested models of :meth:`along_null`. This filter's own
        prior stays ``spin_sigma`` about every axis, unless :attr:`shape_prior`: then its spread about that axis becomes
        ``spin_along_sigma`` (the spin has not been seen yet: its cross-covariances are still 0)."""
        u = self.flight_axis()
        self.along_axis = u
        self._bf_cache = {}
        self._prior_ld = {}
        if not self.shape_prior or u is None:
            return
        c = self.config
        km = self._km
        cov = (c.spin_sigma * km) ** 2 * np.eye(3) + (
            (c.spin_along_sigma * km) ** 2 - (c.spin_sigma * km) ** 2
        ) * np.outer(u, u)
        self.P[6:9, :] = 0.0
        self.P[:, 6:9] = 0.0
        self.P[6:9, 6:9] = cov
        self.prior_m = cov.copy()

    def observe_spin(self, axis: np.ndarray, spin: float, sd: float) -> None:
        """Fold in a known spin component, the spin along ``axis`` (a nonzero 3-vector, world frame) being ``spin``
        +- ``sd`` [rad/s], as a Kalman measurement of the Magnus rate (the correlated components move too)."""
        u = np.asarray(axis, float).reshape(3)
        n = float(np.linalg.norm(u))
        h = np.zeros(self.x.shape[0])
        h[6:9] = u / (n * self.config.k_magnus)
        ph = self.P @ h
        k = ph / (float(h @ ph) + float(sd) ** 2)
        self.x = self.x + k * (float(spin) - float(h @ self.x))
        self.P = self.P - np.outer(k, ph)
        self.P = 0.5 * (self.P + self.P.T)
        self._bf_cache = {}

    def flight_axis(self) -> np.ndarray | None:
        """The unit horizontal direction of flight (the velocity estimate projected on the table), the axis of the
        spin the flight before the bounce hardly reveals; None while the ball moves slower than 0.5 m/s across it."""
        vx, vy = float(self.x[3]), float(self.x[4])
        sp = math.hypot(vx, vy)
        return None if sp < 0.5 else np.array([vx / sp, vy / sp, 0.0])

    def copy(self) -> SpinFilter:
        """An independent copy (its estimate, covariance, caches and counters), for branching hypotheses."""
        g = copy.copy(self)
        g.x, g.P, g.prior_m = self.x.copy(), self.P.copy(), self.prior_m.copy()
        g._J = self._J.copy()
        g._bf_cache, g._prior_ld = dict(self._bf_cache), dict(self._prior_ld)
        return g

    def state(self) -> tuple[float | None, np.ndarray, np.ndarray, np.ndarray, float, np.ndarray]:
        """(t [s], position [m], velocity [m/s], Magnus rate m [1/s], drag offset d [1/s], covariance (10, 10))."""
        x = self.x
        return self.t, x[0:3].copy(), x[3:6].copy(), x[6:9].copy(), float(x[9]), self.P.copy()

    # The nested models: spin (the Magnus rate m, indices 6-8) and the drag offset d (index 9) each free or 0.
    # For a model that fixes a block of the state at 0, the Savage-Dickey ratio of the block's posterior and prior
    # densities at 0 is its Bayes factor against this filter's model, and its estimate is the Gaussian's
    # conditional mean given the block = 0. Every nested model's estimate is x - P[:, 6:10] c for a 4-vector c
    # (its held block then set to 0): :meth:`nested` gives the Bayes factors and those c from the 4 x 4 block of
    # (m, d) alone, in plain floats (it runs every frame).
    #: the state entries each nested model holds at 0 (the "along" models narrow the corkscrew spin, hold nothing)
    HELD = {"spin": (6, 7, 8), "drag": (9,), "both": (6, 7, 8, 9), "along": (), "along_drag": (9,)}

    def _prior_terms(self, key: str) -> float:
        """The prior's constants: the log det of a block's prior covariance (``key`` "spin", shaped at the third
        frame, "drag" or "both") or "s_w", the prior variance of the corkscrew Magnus rate (NaN before the axis is
        set). Cached until the prior changes."""
        cache = self._prior_ld
        if key not in cache:
            ld_m = float(np.linalg.slogdet(self.prior_m)[1])
            ld_d = 2.0 * math.log(self.config.drag_sigma)
            u = self.along_axis
            s_w = float(u @ self.prior_m @ u) if u is not None else math.nan
            cache.update({"spin": ld_m, "drag": ld_d, "both": ld_m + ld_d, "s_w": s_w})
        return cache[key]

    def log_bayes_zero(self, block: str) -> float:
        """log Bayes factor of the model with ``block`` ("spin", "drag" or "both") held at 0 against this filter's
        model, given the frames so far (Savage-Dickey; > 0: the frames favour the smaller model). Cached until the
        next frame."""
        return self.nested()[block][0]

    def _along_terms(self, S: float, mu: float) -> tuple[float, float, float] | None:
        """The corkscrew prior's pseudo-measurement (:meth:`along_null`) for the posterior N(mu, S) of the
        corkscrew Magnus rate: (lam, g = 1 + lam S, log sqrt(s_w / s_n)); None where the prior would not narrow."""
        s_w = self._prior_terms("s_w")
        s_n = (self.config.spin_along_sigma * self._km) ** 2
        if not (S > 0.0 and s_w > s_n):
            return None
        lam = 1.0 / s_n - 1.0 / s_w
        return lam, 1.0 + lam * S, 0.5 * math.log(s_w / s_n)

    def nested(self) -> dict[str, tuple[float, tuple[float, float, float, float] | None]]:
        """Each nested model ("spin", "drag", "both": :meth:`log_bayes_zero`; "along", "along_drag":
        :meth:`along_null`): (log Bayes factor against this filter's model, c), its estimate being
        x - P[:, 6:10] c with :attr:`HELD` entries then 0 (c None: x itself; the factor is then -inf). The spin
        block by explicit 3 x 3 cofactors, the joint block by its Schur complement on the drag offset. Cached until
        the next frame."""
        cache = self._bf_cache
        if "nested" in cache:
            return cache["nested"]
        B = self.P[6:10, 6:10].tolist()
        m0, m1, m2, d = self.x[6:10].tolist()
        out: dict[str, tuple[float, tuple[float, float, float, float] | None]] = {}
        ld_d = self._prior_terms("drag")
        c = B[3][3]
        out["drag"] = (
            (-0.5 * d * d / c - 0.5 * (math.log(c) - ld_d), (0.0, 0.0, 0.0, d / c)) if c > 0.0 else (-math.inf, None)
        )
        adj, det = _adj3((B[0][0:3], B[1][0:3], B[2][0:3]))
        if not det > 0.0:
            out["spin"] = out["both"] = (-math.inf, None)
        else:
            Ai = [[v / det for v in row] for row in adj]
            y = [r[0] * m0 + r[1] * m1 + r[2] * m2 for r in Ai]  # S^-1 mu of the spin block
            q = m0 * y[0] + m1 * y[1] + m2 * y[2]
            ld = math.log(det)
            out["spin"] = (-0.5 * q - 0.5 * (ld - self._prior_terms("spin")), (y[0], y[1], y[2], 0.0))
            bv = B[3][0:3]
            Aib = [r[0] * bv[0] + r[1] * bv[1] + r[2] * bv[2] for r in Ai]
            sc = c - (bv[0] * Aib[0] + bv[1] * Aib[1] + bv[2] * Aib[2])  # Schur complement of the spin block
            if not sc > 0.0:
                out["both"] = (-math.inf, None)
            else:
                r = (d - (bv[0] * y[0] + bv[1] * y[1] + bv[2] * y[2])) / sc
                out["both"] = (
                    -0.5 * (q + r * r * sc) - 0.5 * (ld + math.log(sc) - self._prior_terms("both")),
                    (y[0] - Aib[0] * r, y[1] - Aib[1] * r, y[2] - Aib[2] * r, r),
                )
        out["along"] = out["along_drag"] = (-math.inf, None)
        u = self.along_axis
        if u is not None:
            u0, u1, u2 = u.tolist()
            Bu = [B[k][0] * u0 + B[k][1] * u1 + B[k][2] * u2 for k in range(4)]  # (P h^T)[6:10]
            S = u0 * Bu[0] + u1 * Bu[1] + u2 * Bu[2]
            mu = u0 * m0 + u1 * m1 + u2 * m2
            terms = self._along_terms(S, mu)
            if terms is not None:
                lam, gg, half_log_ratio = terms
                lbf = half_log_ratio - 0.5 * math.log(gg) - 0.5 * lam * mu * mu / gg
                kk = lam / gg  # the gain P h^T lam / g
                out["along"] = (lbf, (u0 * kk * mu, u1 * kk * mu, u2 * kk * mu, 0.0))
                # and the drag offset held at 0 under that prior (Savage-Dickey on the updated Gaussian)
                c2 = c - kk * Bu[3] * Bu[3]
                if c2 > 0.0:
                    d2 = d - kk * Bu[3] * mu
                    e2 = d2 / c2
                    s = kk * (mu - Bu[3] * e2)
                    out["along_drag"] = (
                        lbf - 0.5 * d2 * d2 / c2 - 0.5 * (math.log(c2) - ld_d),
                        (u0 * s, u1 * s, u2 * s, e2),
                    )
        cache["nested"] = out
        return out

    def zero_state(self, block: str) -> np.ndarray:
        """The estimate of the nested model ``block`` (:meth:`nested`): for "spin", "drag", "both" the state given
        the block = 0 (the Gaussian's conditional mean), for "along", "along_drag" :meth:`along_null`'s."""
        cv = self.nested()[block][1]
        x = self.x.copy() if cv is None else self.x - self.P[:, 6:10] @ np.array(cv)
        for k in self.HELD[block]:
            x[k] = 0.0
        return x

    def corkscrew_log_odds(self) -> float:
        """Log posterior odds of the corkscrew spin's narrow prior against the wide one given the frames so far
        (:meth:`along_null`'s Bayes factor plus ``along_log_prior``); -inf before the axis is set, or for a filter
        used alone (:attr:`shape_prior`: its own prior is the narrow one)."""
        if self.shape_prior or self.along_axis is None:
            return -math.inf
        return self.along_null("along")[0] + self.config.along_log_prior

    def _corkscrew_decided(self) -> tuple[np.ndarray, np.ndarray]:
        """The state and covariance a bounce starts from: at the rebound the corkscrew spin mixes into the others,
        so its model is decided there (:attr:`corkscrew`: "narrow", "wide", or None: by
        :meth:`corkscrew_log_odds`, narrow if favoured): narrow, the state and covariance that prior gives; wide,
        as they are. :class:`predictor.methods.adaptive.SpinPredictor` carries the other decision on as a second
        branch."""
        if self.shape_prior or self.along_axis is None:
            return self.x, self.P
        narrow = self.corkscrew_log_odds() > 0.0 if self.corkscrew is None else self.corkscrew == "narrow"
        if not narrow:
            return self.x, self.P
        xs = self.along_null("along")[1]
        ph, k = self._corkscrew_update()[0:2]
        Ps = self.P - np.outer(k, ph)
        return xs, 0.5 * (Ps + Ps.T)

    def _corkscrew_update(self) -> tuple[np.ndarray, np.ndarray] | None:
        """The narrow corkscrew prior as a pseudo-measurement 0 = h.x of variance 1/lam (:meth:`along_null`):
        (P h^T, its Kalman gain P h^T lam / g); None before the axis is set or where the prior would not narrow."""
        u = self.along_axis
        if u is None:
            return None
        ph = self.P[:, 6:9] @ u  # P h^T of the corkscrew row h = (0, .., 0, u, 0)
        terms = self._along_terms(float(u @ ph[6:9]), float(u @ self.x[6:9]))
        if terms is None:
            return None
        return ph, ph * (terms[0] / terms[1])

    def along_null(self, block: str) -> tuple[float, np.ndarray]:
        """The nested models whose prior holds the corkscrew spin, the component about :attr:`along_axis`, to
        ``spin_along_sigma`` instead of this filter's ``spin_sigma``, alone (``block`` "along") or with the drag
        offset held at 0 as well ("along_drag"): (log Bayes factor against this filter's model, the state estimate
        under that prior). -inf and the filter's state before the axis is set (third frame).

        The narrower prior N(0, s_n) on a = h.x in place of N(0, s_w) multiplies the posterior N(mu, S) of a by
        exp(-a^2 lam / 2), lam = 1/s_n - 1/s_w: a pseudo-measurement a = 0 of variance 1/lam (its Kalman update gives
        the state), and the Bayes factor is the integral of the prior ratio over the posterior,
        sqrt(s_w / s_n) / sqrt(1 + lam S) exp(-lam mu^2 / (2 (1 + lam S))) (Savage-Dickey's point null as s_n -> 0).
        The drag offset then as in :meth:`log_bayes_zero`, on the updated Gaussian (:meth:`nested`)."""
        return self.nested()[block][0], self.zero_state(block)

    def spin_reported(self) -> tuple[np.ndarray, np.ndarray]:
        """(spin [rad/s], sd [rad/s]) per world axis as a prediction reports them: the sd is NaN for a component
        the frames do not reveal. The spin about the horizontal direction of flight bends nothing while the flight
        stays near-horizontal: while its posterior spread is over half its prior spread, or over
        ``spin_along_sigma`` (the narrow models' prior: the frames tell no more than that prior assumes), the
        world axis closest to that direction gets a NaN sd; an axis whose own spread the
        frames have not halved gets one too."""
        km = self._km
        w = self.x[6:9] / km
        Pl = self.P[6:9, 6:9].tolist()
        pm = self.prior_m.tolist()
        sd_list = []
        for k in range(3):  # plain floats: this runs every frame
            s = math.sqrt(max(Pl[k][k], 0.0)) / km
            sd_list.append(s if s < 0.5 * (math.sqrt(max(pm[k][k], 0.0)) / km) else math.nan)
        vx, vy = self.x[3:5].tolist()
        sp = math.hypot(vx, vy)
        if sp >= 0.5:  # the flight axis (:meth:`flight_axis`) is set
            u0, u1 = vx / sp, vy / sp

            def quad(M: list[list[float]]) -> float:  # u^T M u for u = (u0, u1, 0)
                return u0 * u0 * M[0][0] + u0 * u1 * (M[0][1] + M[1][0]) + u1 * u1 * M[1][1]

            post = math.sqrt(max(quad(Pl), 0.0)) / km
            prior = math.sqrt(max(quad(pm), 0.0)) / km
            if post > min(0.5 * prior, self.config.spin_along_sigma):  # not narrowed enough along the flight
                sd_list[0 if abs(u0) >= abs(u1) else 1] = math.nan
        return w, np.array(sd_list)

    def least_revealed_spin_axis(self) -> np.ndarray:
        """The unit vector (world frame) along which the frames have told least about the spin: the principal axis
        of the largest spread of its covariance (before the bounce, close to the direction of flight)."""
        vals, vecs = np.linalg.eigh(self.P[6:9, 6:9])
        return vecs[:, int(np.argmax(vals))].copy()

    def spin(self) -> tuple[np.ndarray, np.ndarray]:
        """The spin estimate w = m / k_m [rad/s] (world frame) and its standard deviation per component."""
        km = self._km
        return self.x[6:9] / km, np.sqrt(np.maximum(np.diag(self.P)[6:9], 0.0)) / km
