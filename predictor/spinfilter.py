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
unbounced one by the frame's innovation, as in :class:`predictor.kalman.BallFilter`.
"""

from __future__ import annotations

import copy
import math
from dataclasses import dataclass
from typing import Sequence

import numpy as np

from .flight import BALL_RADIUS, TABLE_HALF_LENGTH, TABLE_HALF_WIDTH, collision_time_scalar, contact_now
from .spin import K_MAGNUS, collision_time_spin, table_rebound

N_STATE = 10


@dataclass
class SpinFilterConfig:
    """Noise and gating of :class:`SpinFilter`.

    meas_sigma: camera position noise (1 sigma) per axis [m]; accel_psd: white-acceleration process noise density
    [m^2/s^3]; init_vel_sigma [m/s]; spin_sigma: prior spread of each spin component [rad/s];
    spin_along_sigma: the prior spread of the corkscrew spin, the component about the horizontal direction of flight
    (the third frame's velocity projected on the table), in the nested models that narrow it
    (:meth:`SpinFilter.along_null`; a filter used alone, ``SHAPE_PRIOR``, narrows its own prior): along a
    near-horizontal flight it bends nothing before the bounce and would only soak up model error, yet ``mixed``
    serves carry it. (Narrowed about the 3-D velocity instead, as before, a ball launched upward at 30-40 deg
    had most of a sidespin's vertical axis held to this spread: 41.8 mm mean bounce y error on 100 simulated
    sidespin serves.) along_log_prior: the log prior odds of those narrow models against the wide ones (tried
    0, 2, 4, 8 on 100 serves each of seed 777, not the evaluation's 4242: the sum of the mean bounce x and y errors
    over mixed, sidespin and topspin 94.1, 86.2, 90.2, 98.3 mm; 2 taken); spin_psd: the spin's
    random-walk density [(rad/s)^2/s]; drag_sigma, drag_psd: the same for the drag-rate offset [1/s], [1/s^3];
    gate_chi2: innovation gate (3 dof); max_outliers: consecutive gated frames before the track restarts;
    bounce_accel_psd: extra process noise over a frame with a bounce [m^2/s^3] (the rebound's own error: 0.5 gives
    about 0.05 m/s; on simulated serves the hit re-predicted 30 ms after the bounce is best near 0.1-0.5, and 50
    doubled its error); k_magnus: k_m [-] (the Magnus rate of
    a spin, m = k_m w); friction, tangential_restitution: the table's mu and e_t for the rebound;
    paper_log_prior: the log prior odds of the paper's spin- and offset-free model against each of the others in
    :meth:`predictor.spinpredictor.SpinPredictor.model_weights` (tried 0, 2, 5, 8, 12, 20: on 200 simulated paper
    serves the bounce-x error falls from 4.17 mm at 0 to 3.47 at 5 and 3.42 from 8 on, the topspin and backspin
    presets unchanged; on the MPI balls' protocol the median stays 7.5 mm up to 5 and rises to 8.2 at 8, so 5 was
    picked looking at both).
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
    friction: float = 0.26
    tangential_restitution: float = 0.25

    def __post_init__(self) -> None:
        for name in ("meas_sigma", "accel_psd", "init_vel_sigma", "spin_sigma", "spin_along_sigma", "drag_sigma", "gate_chi2",
                     "bounce_accel_psd", "k_magnus"):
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
            raise ValueError(f"SpinFilterConfig.tangential_restitution must be in [0, 1], got "
                             f"{self.tangential_restitution!r}")
        if not (isinstance(self.max_outliers, int) and self.max_outliers >= 1):
            raise ValueError(f"SpinFilterConfig.max_outliers must be an integer >= 1, got {self.max_outliers!r}")


def _inv3m(M: Sequence[Sequence[float]]) -> tuple[np.ndarray, float]:
    """Inverse and determinant of a 3 x 3 matrix (explicit cofactors, plain floats)."""
    (a, b, c), (d, e, f), (g, h, i) = M
    A, B, C = e * i - f * h, f * g - d * i, d * h - e * g
    det = a * A + b * B + c * C
    inv = np.array([[A, c * h - b * i, b * f - c * e], [B, a * i - c * g, c * d - a * f],
                    [C, b * g - a * h, a * e - b * d]]) / det
    return inv, det


def _inv3(P: np.ndarray, r: float) -> tuple[np.ndarray, float]:
    """The inverse and the determinant of the innovation covariance S = P[:3, :3] + r I."""
    M = P[0:3, 0:3].tolist()
    for k in range(3):
        M[k][k] += r
    return _inv3m(M)


def _skew(a: np.ndarray) -> np.ndarray:
    return np.array([[0.0, -a[2], a[1]], [a[2], 0.0, -a[0]], [-a[1], a[0], 0.0]])


class SpinFilter:
    """The EKF of the module docstring. ``set_params(before, after, eta_z)``: the maps' (p_x, p_z, q_z) before and
    after the bounce and the normal rebound eta_z; ``update(t, z)`` folds in a frame; ``state()`` gives the
    estimate and its covariance."""

    def __init__(self, config: SpinFilterConfig | None = None) -> None:
        self.config = config or SpinFilterConfig()
        c = self.config
        self._R = c.meas_sigma**2
        self._km = c.k_magnus
        self._qm = (c.spin_psd * c.k_magnus**2)
        self._m0 = (c.spin_sigma * c.k_magnus) ** 2
        self.before = (-0.7, -0.7, -9.7)
        self.after = (-0.7, -0.7, -9.7)
        self.eta_z = -0.946
        self._inv_vref = 0.0
        self._I = np.eye(N_STATE)
        self._J = np.zeros((N_STATE, N_STATE))
        self._J[0:3, 3:6] = np.eye(3)
        # the process noise's entries in P.flat: the diagonal (s, v, m, d) and the s-v / v-s cross terms
        self._qdiag = np.arange(N_STATE) * (N_STATE + 1)
        i3 = np.arange(3)
        self._qcross = np.concatenate([i3 * N_STATE + i3 + 3, (i3 + 3) * N_STATE + i3])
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
        :class:`predictor.kalman.FilterConfig`'s ``speed_drag``); <= 0 keeps them constant."""
        self._inv_vref = 1.0 / speed if speed > 0.0 else 0.0

    def _accel(self, x: np.ndarray, after: bool) -> tuple[list[float], list[list[float]], list[float]]:
        """The flight model at state x: acceleration a [m/s^2], its Jacobian in v (3 x 3) and in the drag offset
        (3,), as plain floats. Here the maps' linear model (module docstring); :class:`predictor.physics.PhysicsFilter`
        overrides it."""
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
        A = [[ax, -mz, my], [mz, ay, -mx], [-my, mx, az]]
        if jac_sc:  # d(p(|v|) v)/dv = p I + (p / |v|^2) v v^T
            pv = (px * vx, px * vy, pz * vz)
            vv = (vx, vy, vz)
            for i in range(3):
                for k in range(3):
                    A[i][k] += pv[i] * vv[k] * jac_sc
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
        j = [A[i][0] * a[0] + A[i][1] * a[1] + A[i][2] * a[2] for i in range(3)]
        dt2 = dt * dt
        h2, h3 = 0.5 * dt2, dt2 * dt / 6.0
        xn = x.copy()
        xn[0:6] = (x0 + vx * dt + a[0] * h2 + j[0] * h3, x1 + vy * dt + a[1] * h2 + j[1] * h3,
                   x2 + vz * dt + a[2] * h2 + j[2] * h3,
                   vx + a[0] * dt + j[0] * h2, vy + a[1] * dt + j[1] * h2, vz + a[2] * dt + j[2] * h2)
        J = self._J
        A0, A1, A2 = A  # the velocity rows: d/dv (A), d/dm (d(m x v)/dm = -[v]x), d/dd
        J[3:6, 3:10] = ((*A0, 0.0, vz, -vy, ad[0]), (*A1, -vz, 0.0, vx, ad[1]), (*A2, vy, -vx, 0.0, ad[2]))
        F = self._I + J * dt + (J @ J) * h2
        Pn = F @ P @ F.T
        q3, q2, qv, qm = qa * dt2 * dt / 3.0, qa * dt2 / 2.0, qa * dt, self._qm * dt
        Pn.flat[self._qdiag] += (q3, q3, q3, qv, qv, qv, qm, qm, qm, self.config.drag_psd * dt)
        Pn.flat[self._qcross] += q2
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
                tc = collision_time_spin(self.x[0:3], self.x[3:6], lin, self.x[6:9], BALL_RADIUS, t_max=dt + 0.02,
                                         guess=tc)
            if not tc == tc and contact_now(self.x[2], self.x[5]):
                tc = 0.0
            if tc == tc and tc <= dt:
                xs, Ps = self._corkscrew_decided()
                xc, Pc = self._propagate(xs, Ps, tc, False, c.accel_psd)
                if abs(xc[0]) <= TABLE_HALF_LENGTH and abs(xc[1]) <= TABLE_HALF_WIDTH:
                    xb, Pb = self._bounce(xc, Pc)
                    xb, Pb = self._propagate(xb, Pb, dt - tc, True, c.accel_psd + c.bounce_accel_psd)
                    alt = (xb, Pb, self.t + tc)
        zz = np.asarray(z, float)
        nu = zz - x[0:3]
        Si, det = _inv3(P, self._R)
        nis = float(nu @ Si @ nu)
        bounced_now = False
        if alt is not None:
            nu_b = zz - alt[0][0:3]
            Si_b, det_b = _inv3(alt[1], self._R)
            nis_b = float(nu_b @ Si_b @ nu_b)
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
        K = P[:, 0:3] @ Si
        self.x = x + K @ nu
        self.P = P - K @ P[0:3, :]
        self.P = 0.5 * (self.P + self.P.T)
        self._bf_cache = {}
        self.t = t
        self.n_frames += 1
        if self.n_frames == 3 and not self.bounced:
            self._shape_spin_prior()
        if bounced_now:
            self.bounced, self.bounce_t = True, alt[2]
        return True

    #: a filter used alone (no nested models weighing the corkscrew spin) narrows its own prior about the flight
    #: axis to ``spin_along_sigma`` at the third frame (:class:`predictor.physics.PhysicsFilter`)
    SHAPE_PRIOR = False

    def _shape_spin_prior(self) -> None:
        """Once the direction of flight is known (third frame): the axis of the corkscrew spin, the horizontal
        direction of flight (:meth:`flight_axis`), for the nested models of :meth:`along_null`. This filter's own
        prior stays ``spin_sigma`` about every axis, unless ``SHAPE_PRIOR``: then its spread about that axis becomes
        ``spin_along_sigma`` (the spin has not been seen yet: its cross-covariances are still 0)."""
        u = self.flight_axis()
        self.along_axis = u
        self._bf_cache = {}
        if not self.SHAPE_PRIOR or u is None:
            return
        c = self.config
        km = self._km
        cov = (c.spin_sigma * km) ** 2 * np.eye(3) + ((c.spin_along_sigma * km) ** 2 - (c.spin_sigma * km) ** 2) * np.outer(u, u)
        self.P[6:9, :] = 0.0
        self.P[:, 6:9] = 0.0
        self.P[6:9, 6:9] = cov
        self.prior_m = cov.copy()
        self._prior_ld = {}

    def flight_axis(self) -> np.ndarray | None:
        """The unit horizontal direction of flight (the velocity estimate projected on the table), the axis of the
        spin the flight before the bounce hardly reveals; None while the ball moves slower than 0.5 m/s across it."""
        vx, vy = float(self.x[3]), float(self.x[4])
        sp = math.hypot(vx, vy)
        return None if sp < 0.5 else np.array([vx / sp, vy / sp, 0.0])

    def copy(self) -> "SpinFilter":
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
    # conditional mean given the block = 0.
    _BLOCKS = {"spin": slice(6, 9), "drag": slice(9, 10), "both": slice(6, 10)}

    def _prior_logdet(self, block: str) -> float:
        """log det of the block's prior covariance (the spin's, shaped at the third frame, and the drag offset's)."""
        cache = self._prior_ld
        if block not in cache:
            ld_m = float(np.linalg.slogdet(self.prior_m)[1])
            ld_d = 2.0 * math.log(self.config.drag_sigma)
            cache.update({"spin": ld_m, "drag": ld_d, "both": ld_m + ld_d})
        return cache[block]

    def log_bayes_zero(self, block: str) -> float:
        """log Bayes factor of the model with ``block`` ("spin", "drag" or "both") held at 0 against this filter's
        model, given the frames so far (Savage-Dickey; > 0: the frames favour the smaller model). Cached until the
        next frame."""
        cache = self._bf_cache
        if block not in cache:
            cache.update(self._savage_dickey())
        return cache[block][0]

    def _savage_dickey(self) -> dict[str, tuple[float, np.ndarray | None]]:
        """For each block: (log Bayes factor, S^-1 mu) with mu, S the block's posterior mean and covariance. The
        spin block by explicit 3 x 3 cofactors, the joint block by its Schur complement on the drag offset (plain
        floats: this runs every frame)."""
        x, P = self.x, self.P
        out: dict[str, tuple[float, np.ndarray | None]] = {}
        mu_m = x[6:9]
        mu_d = float(x[9])
        c = float(P[9, 9])
        out["drag"] = ((-0.5 * mu_d * mu_d / c - 0.5 * (math.log(c) - self._prior_logdet("drag")), np.array([mu_d / c]))
                       if c > 0.0 else (-math.inf, None))
        Ai, det = _inv3m(P[6:9, 6:9].tolist())
        if not det > 0.0:
            out["spin"] = out["both"] = (-math.inf, None)
            return out
        y = Ai @ mu_m
        q = float(mu_m @ y)
        ld = math.log(det)
        out["spin"] = (-0.5 * q - 0.5 * (ld - self._prior_logdet("spin")), y)
        b = P[6:9, 9]
        Aib = Ai @ b
        sc = c - float(b @ Aib)  # Schur complement of the spin block
        if not sc > 0.0:
            out["both"] = (-math.inf, None)
            return out
        r = (mu_d - float(b @ y)) / sc
        Si_mu = np.empty(4)
        Si_mu[0:3] = y - Aib * r
        Si_mu[3] = r
        out["both"] = (-0.5 * (q + r * r * sc) - 0.5 * (ld + math.log(sc) - self._prior_logdet("both")), Si_mu)
        return out

    def zero_state(self, block: str) -> np.ndarray:
        """The state estimate given ``block`` = 0 (the Gaussian's conditional mean: the smaller model's estimate)."""
        if block in ("along", "along_drag"):
            return self.along_null(block)[1]
        self.log_bayes_zero(block)
        Si_mu = self._bf_cache[block][1]
        sl = self._BLOCKS[block]
        x = self.x.copy() if Si_mu is None else self.x - self.P[:, sl] @ Si_mu
        x[sl] = 0.0
        return x

    def corkscrew_log_odds(self) -> float:
        """Log posterior odds of the corkscrew spin's narrow prior against the wide one given the frames so far
        (:meth:`along_null`'s Bayes factor plus ``along_log_prior``); -inf before the axis is set, or for a filter
        used alone (``SHAPE_PRIOR``: its own prior is the narrow one)."""
        if self.SHAPE_PRIOR or self.along_axis is None:
            return -math.inf
        return self.along_null("along")[0] + self.config.along_log_prior

    def _corkscrew_decided(self) -> tuple[np.ndarray, np.ndarray]:
        """The state and covariance a bounce starts from: at the rebound the corkscrew spin mixes into the others,
        so its model is decided there (:attr:`corkscrew`: "narrow", "wide", or None: by
        :meth:`corkscrew_log_odds`, narrow if favoured): narrow, the state and covariance that prior gives; wide,
        as they are. :class:`predictor.spinpredictor.SpinPredictor` carries the other decision on as a second
        branch."""
        if self.SHAPE_PRIOR or self.along_axis is None:
            return self.x, self.P
        narrow = self.corkscrew_log_odds() > 0.0 if self.corkscrew is None else self.corkscrew == "narrow"
        if not narrow:
            return self.x, self.P
        xs = self.along_null("along")[1]
        ph, k = self._corkscrew_update()[0:2]
        Ps = self.P - np.outer(k, ph)
        return xs, 0.5 * (Ps + Ps.T)

    def _corkscrew_update(self) -> tuple[np.ndarray, np.ndarray, float, float, float, float] | None:
        """The narrow corkscrew prior as a pseudo-measurement 0 = h.x of variance 1/lam (:meth:`along_null`):
        (P h^T, its Kalman gain, mu = h.x, lam, g = 1 + lam h P h^T, log sqrt(s_w / s_n)); None before the axis is set or where the
        prior would not narrow. Cached until the next frame."""
        cache = self._bf_cache
        if "corkscrew" not in cache:
            u = self.along_axis
            out = None
            if u is not None:
                s_w = float(u @ self.prior_m @ u)
                s_n = (self.config.spin_along_sigma * self._km) ** 2
                ph = self.P[:, 6:9] @ u  # P h^T of the corkscrew row h = (0, .., 0, u, 0)
                S = float(u @ ph[6:9])
                if S > 0.0 and s_w > s_n:
                    lam = 1.0 / s_n - 1.0 / s_w
                    g = 1.0 + lam * S
                    # the gain P h^T / (S + 1/lam); the Bayes factor's log sqrt(s_w / s_n) kept with lam
                    out = (ph, ph * (lam / g), float(u @ self.x[6:9]), lam, g, 0.5 * math.log(s_w / s_n))
            cache["corkscrew"] = out
        return cache["corkscrew"]

    def along_null(self, block: str) -> tuple[float, np.ndarray]:
        """The nested models whose prior holds the corkscrew spin, the component about :attr:`along_axis`, to
        ``spin_along_sigma`` instead of this filter's ``spin_sigma``, alone (``block`` "along") or with the drag
        offset held at 0 as well ("along_drag"): (log Bayes factor against this filter's model, the state estimate
        under that prior). -inf and the filter's state before the axis is set (third frame).

        The narrower prior N(0, s_n) on a = h.x in place of N(0, s_w) multiplies the posterior N(mu, S) of a by
        exp(-a^2 lam / 2), lam = 1/s_n - 1/s_w: a pseudo-measurement a = 0 of variance 1/lam (its Kalman update gives
        the state), and the Bayes factor is the integral of the prior ratio over the posterior,
        sqrt(s_w / s_n) / sqrt(1 + lam S) exp(-lam mu^2 / (2 (1 + lam S))) (Savage-Dickey's point null as s_n -> 0).
        The drag offset then as in :meth:`log_bayes_zero`. Cached until the next frame."""
        key = "x_" + block
        cache = self._bf_cache
        if key in cache:
            return cache[key]
        x, P = self.x, self.P
        cu = self._corkscrew_update()
        if cu is None:
            cache[key] = (-math.inf, x.copy())
            return cache[key]
        ph, k, mu, lam, g, half_log_ratio = cu
        lbf = half_log_ratio - 0.5 * math.log(g) - 0.5 * lam * mu * mu / g
        xs = x - k * mu
        if block == "along_drag":  # and the drag offset held at 0 under that prior (Savage-Dickey)
            c = float(P[9, 9] - k[9] * ph[9])
            d = float(xs[9])
            if not c > 0.0:
                cache[key] = (-math.inf, x.copy())
                return cache[key]
            ps9 = P[:, 9] - k * ph[9]
            lbf += -0.5 * d * d / c - 0.5 * (math.log(c) - 2.0 * math.log(self.config.drag_sigma))
            xs = xs - ps9 * (d / c)
            xs[9] = 0.0
        cache[key] = (lbf, xs)
        return cache[key]

    def spin_reported(self) -> tuple[np.ndarray, np.ndarray]:
        """(spin [rad/s], sd [rad/s]) per world axis as a prediction reports them: the sd is NaN for a component
        the frames do not reveal. The spin about the horizontal direction of flight bends nothing while the flight
        stays near-horizontal: while its posterior spread is over half its prior spread, or over
        ``spin_along_sigma`` (the narrow models' prior: the frames tell no more than that prior assumes), the
        world axis closest to that direction gets a NaN sd; an axis whose own spread the
        frames have not halved gets one too."""
        km = self._km
        w = self.x[6:9] / km
        post_var, prior_var = self.P.diagonal()[6:9].tolist(), self.prior_m.diagonal().tolist()
        sd_list = []
        for v, pv in zip(post_var, prior_var):  # plain floats: this runs every frame
            s = math.sqrt(max(v, 0.0)) / km
            sd_list.append(s if s < 0.5 * (math.sqrt(max(pv, 0.0)) / km) else math.nan)
        sd = np.array(sd_list)
        u = self.flight_axis()
        if u is not None:
            post = math.sqrt(max(float(u @ self.P[6:9, 6:9] @ u), 0.0)) / km
            prior = math.sqrt(max(float(u @ self.prior_m @ u), 0.0)) / km
            if post > min(0.5 * prior, self.config.spin_along_sigma):  # not narrowed enough along the flight
                sd[int(np.argmax(np.abs(u)))] = np.nan
        return w, sd

    def least_revealed_spin_axis(self) -> np.ndarray:
        """The unit vector (world frame) along which the frames have told least about the spin: the principal axis
        of the largest spread of its covariance (before the bounce, close to the direction of flight)."""
        vals, vecs = np.linalg.eigh(self.P[6:9, 6:9])
        return vecs[:, int(np.argmax(vals))].copy()

    def spin(self) -> tuple[np.ndarray, np.ndarray]:
        """The spin estimate w = m / k_m [rad/s] (world frame) and its standard deviation per component."""
        km = self._km
        return self.x[6:9] / km, np.sqrt(np.maximum(np.diag(self.P)[6:9], 0.0)) / km

