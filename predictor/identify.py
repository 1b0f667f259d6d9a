"""Identification of the eight parameters of one recorded trajectory (section 4).

For each trajectory (timestamped camera positions): split the frames at the bounce, run a Kalman filter and
RTS smoother (filterpy) per axis and segment on the flight model (21)-(23) rebuilt for every frame's dt, read
off the states at the events (v: virtual plane, r: bounce, h: hit plane), then solve (9)-(12) for the flight
parameters of each segment and (20) for the rebound:

- (p_x, p_z, q_z): least squares of the closed-form flight (11)-(12) launched at (S_v, V_v) against the
  smoothed positions between events v and r (x and y share p_x), i.e. the parameters that make the
  prediction made at the virtual plane reproduce the flight;
- (p_x2, p_z2, q_z2): the same from (S_r, V_r+) over the segment r -> h;
- eta_x = v_x+/v_x-, eta_z = v_z+/v_z- (20), with t_r from (24) on the first segment.

Residuals (rms of the smoothed positions minus the fitted closed-form flight, per segment) are returned with
the parameters. filterpy's rts_smoother ignores control inputs, so the gravity term q_z is handled by
smoothing z minus its exactly known forced response q_z psi(p_z, t - t0) and adding it back.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
from filterpy.kalman import KalmanFilter
from scipy.optimize import least_squares

from .constants import BALL_RADIUS, G_EFF
from .flight import (
    PAPER_TABLE1,
    FlightParams,
    ModelParams,
    collision_time,
    crossing_time_x,
    phi,
    position_z,
    propagate,
    psi,
)

NAN3 = np.full(3, np.nan)
# Prior of the identification: the smoother's model, and the centre of the weak prior of the after-bounce fit
# (and of the before-bounce fit when SmootherConfig.physical_prior is off): the paper's Table 1.
IDENT_PRIOR = PAPER_TABLE1
PRIOR_SIGMA = (0.5, 0.5, 0.5)  # spread of the weak prior on (p_x, p_z, q_z) [1/s, 1/s, m/s^2]
#: q_z of gravity less buoyancy (eq 3's F_g + F_b over m), signed [m/s^2]
Q_Z_BUOYANT = -G_EFF


@dataclass
class SmootherConfig:
    """Noise of the identification smoother: meas_sigma [m], accel_psd [m^2/s^3]; passes: smooth-identify rounds.
    fit_before_v [s]: how far before the virtual-plane crossing the (p_x, p_z, q_z) fit reaches back (the
    closed form (11)-(12) runs backwards in time as well; the paper's assumption is that the parameters are
    constant along one trajectory, section 4): 0 fits the segment v -> r only. The filter uses the parameters on
    the frames before v too (a segment v -> r alone, 0.15 s, cannot separate p_z from q_z). physical_prior,
    prior_sigma_z: see :func:`fit_flight`."""

    meas_sigma: float = 0.003
    accel_psd: float = 0.02
    passes: int = 2
    fit_before_v: float = 0.15
    physical_prior: bool = True
    prior_sigma_z: tuple[float, float] = PRIOR_SIGMA[1:]


@dataclass
class Identified:
    """Result for one trajectory: event states, the eight parameters (NaN where not identifiable) and residuals."""

    ok: bool
    params: np.ndarray  # (8,) ModelParams.NAMES order
    t_v: float = math.nan
    S_v: np.ndarray = field(default_factory=lambda: NAN3.copy())
    V_v: np.ndarray = field(default_factory=lambda: NAN3.copy())
    t_r: float = math.nan
    S_r: np.ndarray = field(default_factory=lambda: NAN3.copy())
    V_r_in: np.ndarray = field(default_factory=lambda: NAN3.copy())
    V_r_out: np.ndarray = field(default_factory=lambda: NAN3.copy())
    t_h: float = math.nan
    S_h: np.ndarray = field(default_factory=lambda: NAN3.copy())
    V_h: np.ndarray = field(default_factory=lambda: NAN3.copy())
    resid_before_mm: float = math.nan  # rms position residual of segment v -> r
    resid_after_mm: float = math.nan  # rms position residual of segment r -> h
    reason: str = ""


def smooth_axis(
    t: np.ndarray, z: np.ndarray, p: float, q: float, meas_sigma: float, accel_psd: float, vel0: float = 0.0
) -> tuple[np.ndarray, np.ndarray]:
    """Filter + RTS-smooth one axis of one segment with filterpy; returns (positions, velocities) at t."""
    t0 = t[0]
    forced_s = q * psi(p, t - t0)  # response to q from rest at t0 (exact)
    forced_v = q * phi(p, t - t0)
    zs = z - forced_s
    n = len(t)
    kf = KalmanFilter(dim_x=2, dim_z=1)
    kf.x = np.array([zs[0], vel0])
    kf.P = np.diag([meas_sigma**2, 10.0**2])
    kf.H = np.array([[1.0, 0.0]])
    kf.R = np.array([[meas_sigma**2]])
    Fs, Qs = [np.eye(2)], [np.zeros((2, 2))]
    for k in range(1, n):
        dt = t[k] - t[k - 1]
        e = math.exp(p * dt)
        ph = float(phi(p, dt))
        Fs.append(np.array([[1.0, ph], [0.0, e]]))  # (21)
        Qs.append(accel_psd * np.array([[dt**3 / 3, dt**2 / 2], [dt**2 / 2, dt]]))
    mu, cov, _, _ = kf.batch_filter(zs.reshape(-1, 1), Fs=Fs, Qs=Qs)
    xs, _, _, _ = kf.rts_smoother(mu, cov, Fs=Fs, Qs=Qs)
    return xs[:, 0] + forced_s, xs[:, 1] + forced_v


def smooth_segment(t, pos, fp: FlightParams, cfg: SmootherConfig) -> tuple[np.ndarray, np.ndarray]:
    """Smoothed positions and velocities (n, 3) of one flight segment."""
    P = np.empty_like(pos)
    V = np.empty_like(pos)
    dt0 = t[min(3, len(t) - 1)] - t[0]
    for k, (p, q) in enumerate(((fp.p_x, 0.0), (fp.p_x, 0.0), (fp.p_z, fp.q_z))):
        v0 = (pos[min(3, len(t) - 1), k] - pos[0, k]) / dt0 if dt0 > 0 else 0.0
        P[:, k], V[:, k] = smooth_axis(t, pos[:, k], p, q, cfg.meas_sigma, cfg.accel_psd, v0)
    return P, V


def fit_flight(
    t0: float,
    s0: np.ndarray,
    v0: np.ndarray,
    t: np.ndarray,
    pos: np.ndarray,
    guess: FlightParams,
    sigma: float = 0.001,
    physical_prior: bool = False,
    prior_sigma_z: tuple[float, float] = PRIOR_SIGMA[1:],
    magnus: np.ndarray | None = None,
) -> tuple[FlightParams, float]:
    """(9)-(12) fit: the (p_x, p_z, q_z) whose flight from (s0, v0) at t0 best matches pos(t); rms resid [m].

    Position residuals are scaled by ``sigma`` [m]; a weak prior (``PRIOR_SIGMA`` around ``guess``) keeps
    (p_z, q_z) determined on short, nearly ballistic segments where (12) barely separates them. With
    ``physical_prior`` the z prior is the drag-and-gravity ball instead of ``guess``: p_z = the fitted p_x (drag
    acts along the velocity, eqs 3-4) and q_z = Q_Z_BUOYANT (gravity less buoyancy), so what the segment cannot
    separate falls back on the spin-free physics rather than on another setup's constants. ``magnus`` (3,) [1/s]:
    the segment's known Magnus rate k_m w (a simulated ball's true spin); its displacement
    (:func:`predictor.spin.magnus_correction`) is taken off the positions first (twice, with the parameters
    fitted the first time), so that (p, q) are the flight without the Magnus force.
    """
    if magnus is not None and np.any(np.asarray(magnus) != 0.0):
        from .spin import magnus_correction

        fp = guess
        for _ in range(2):
            ds = np.array([magnus_correction(v0, fp.p_x, fp.q_z, magnus, float(tt - t0))[0] for tt in t])
            fp, res = fit_flight(t0, s0, v0, t, pos - ds, guess, sigma, physical_prior, prior_sigma_z)
        return fp, res
    dt = t - t0
    g = np.array(guess.as_tuple())
    sx = lambda p: s0[:2][None, :] + v0[:2][None, :] * phi(p, dt)[:, None]  # noqa: E731  (11), x and y
    rx = least_squares(
        lambda a: np.append((sx(a[0]) - pos[:, :2]).ravel() / sigma, (a[0] - g[0]) / PRIOR_SIGMA[0]),
        [guess.p_x],
        bounds=([-5.0], [1.0]),
    )
    if physical_prior:
        g = np.array([g[0], float(rx.x[0]), Q_Z_BUOYANT])
    rz = least_squares(
        lambda a: np.append(
            (position_z(s0[2], v0[2], a[0], a[1], dt) - pos[:, 2]) / sigma,  # (12)
            (a - g[1:]) / np.array(prior_sigma_z),
        ),
        g[1:],
        bounds=([-5.0, -20.0], [2.0, 0.0]),
    )
    res = np.concatenate([rx.fun[:-1].reshape(-1, 2), rz.fun[:-2, None]], axis=1) * sigma
    return FlightParams(float(rx.x[0]), float(rz.x[0]), float(rz.x[1])), float(np.sqrt(np.mean(res**2)))


def split_at_bounce(t: np.ndarray, pos: np.ndarray, table_z: float = 0.08) -> int | None:
    """Index of the first frame after the table bounce (a z minimum below ``table_z`` [m], reached descending
    over two frames and left rising over two), or None."""
    z = pos[:, 2]
    for i in range(2, len(z) - 2):
        if z[i] < table_z and z[i - 2] > z[i - 1] >= z[i] and z[i + 1] > z[i] and z[i + 2] > z[i]:
            # the contact lies between i and its neighbour: decide the side by the slopes
            before = z[i - 1] - z[i]
            after = z[i + 1] - z[i]
            return i + 1 if before >= after else i
    return None


def identify(
    t: np.ndarray,
    pos: np.ndarray,
    virtual_plane_x: float,
    hit_plane_x: float,
    cfg: SmootherConfig | None = None,
    prior: ModelParams = IDENT_PRIOR,
    min_frames: int = 6,
) -> Identified:
    """Identify one trajectory from its frames (t (n,), pos (n, 3), finite; a flight towards +x with one bounce)."""
    cfg = cfg or SmootherConfig()
    t = np.asarray(t, dtype=float)
    pos = np.asarray(pos, dtype=float)
    good = np.all(np.isfinite(pos), axis=1)
    t, pos = t[good], pos[good]
    nan8 = np.full(8, np.nan)
    k = split_at_bounce(t, pos)
    if k is None:
        return Identified(False, nan8, reason="no bounce in the frames")
    t1, p1, t2, p2 = t[:k], pos[:k], t[k:], pos[k:]
    # the after-bounce segment ends at the hit plane (beyond it the ball is the robot's, or falls to the floor)
    n2 = int(np.searchsorted(p2[:, 0] > hit_plane_x + 0.05, True))
    t2, p2 = t2[: max(n2, min(len(t2), min_frames))], p2[: max(n2, min(len(t2), min_frames))]
    if len(t1) < min_frames or len(t2) < min_frames:
        return Identified(False, nan8, reason=f"too few frames around the bounce ({len(t1)} before, {len(t2)} after)")
    before, after = prior.before, prior.after
    eta = (prior.eta_x, prior.eta_z)
    out = None
    for _ in range(max(1, cfg.passes)):
        S1, V1 = smooth_segment(t1, p1, before, cfg)
        S2, V2 = smooth_segment(t2, p2, after, cfg)
        # event v: the virtual-plane crossing, from the smoothed frame nearest to it (exact (11) inverse)
        i = int(np.argmin(np.abs(S1[:, 0] - virtual_plane_x)))
        if not (S1[0, 0] - 0.15 <= virtual_plane_x <= S1[-1, 0]):
            return Identified(False, nan8, reason="the frames do not cover the virtual plane before the bounce")
        dv = float(crossing_time_x(S1[i, 0], V1[i, 0], before.p_x, virtual_plane_x))
        sv, vv = propagate(S1[i], V1[i], before, dv)
        t_v = t1[i] + dv
        # event r: contact time (24) from the last smoothed state before the bounce
        # (from the last smoothed frame still above the contact height: noise can put the last one below it)
        for last in range(len(t1) - 1, max(len(t1) - 4, 0), -1):
            tc = float(collision_time(S1[last, 2], V1[last, 2], before.p_z, before.q_z, BALL_RADIUS))
            if math.isfinite(tc):
                break
        if not math.isfinite(tc):
            return Identified(False, nan8, reason="the smoothed flight does not reach the table")
        t_r = t1[last] + tc
        sr, vin = propagate(S1[last], V1[last], before, tc)
        _, vout = propagate(S2[0], V2[0], after, t_r - t2[0])
        # event h: the hit-plane crossing of the second segment
        j = int(np.argmin(np.abs(S2[:, 0] - hit_plane_x)))
        dh = float(crossing_time_x(S2[j, 0], V2[j, 0], after.p_x, hit_plane_x))
        sh, vh = propagate(S2[j], V2[j], after, dh) if math.isfinite(dh) and abs(dh) < 0.1 else (NAN3, NAN3)
        # parameters: (9)-(12) on each segment, (20) at the bounce
        m1 = t1 >= t_v - cfg.fit_before_v - 1e-9
        if (t1 >= t_v - 1e-9).sum() < 3:
            return Identified(False, nan8, reason="too few frames between the virtual plane and the bounce")
        tt = np.append(t1[m1], t_r)
        pp = np.vstack([S1[m1], sr[None, :]])
        before, r1 = fit_flight(
            t_v, sv, vv, tt, pp, prior.before, physical_prior=cfg.physical_prior, prior_sigma_z=cfg.prior_sigma_z
        )
        sr2 = sr.copy()
        sr2[2] = BALL_RADIUS
        after, r2 = fit_flight(t_r, sr2, vout, np.append(t_r, t2), np.vstack([sr2[None, :], S2]), prior.after)
        eta = (float(vout[0] / vin[0]), float(vout[2] / vin[2]))
        out = Identified(
            True,
            np.array([*before.as_tuple(), *after.as_tuple(), *eta]),
            float(t_v),
            sv,
            vv,
            float(t_r),
            sr,
            vin,
            vout,
            float(t2[j] + dh) if np.isfinite(sh[0]) else math.nan,
            sh,
            vh,
            1000 * r1,
            1000 * r2,
        )
    return out


def identify_true(
    true_t: np.ndarray,
    true_pos: np.ndarray,
    events: dict,
    guess: ModelParams = IDENT_PRIOR,
    cfg: SmootherConfig | None = None,
    true_spin: np.ndarray | None = None,
    k_magnus: float | None = None,
) -> Identified:
    """Identify one SIMULATED trajectory from its true states instead of smoothed camera frames.

    ``events`` holds the dataset's true event states (``v_t``, ``v_pos``, ``v_vel``, ``r_t``, ``r_pos``,
    ``r_vel_in``, ``r_vel_out``, ``h_t``, ``h_pos``, ``h_vel``; see :mod:`predictor.data`); (9)-(12) are fitted
    to the true positions between the events exactly as :func:`identify` fits the smoothed ones, and (20) is
    read off the true contact velocities. The paper used a Kalman smoother because a real recording has no
    ground truth; with a simulator the targets of the maps need not carry the smoother's errors. With
    ``true_spin`` (the samples' spin [rad/s]) and ``k_magnus`` the Magnus force of the true spin (at the virtual
    plane, and just after the bounce) is taken out of each segment's fit (:func:`fit_flight`'s ``magnus``): the
    parameters are then the drag and gravity a spin-aware predictor adds the Magnus force to.
    """
    cfg = cfg or SmootherConfig()
    nan8 = np.full(8, np.nan)
    ev = {k: np.asarray(v, dtype=float) for k, v in events.items()}
    t_v, t_r, t_h = float(ev["v_t"]), float(ev["r_t"]), float(ev["h_t"])
    if not (math.isfinite(t_v) and math.isfinite(t_r) and math.isfinite(t_h) and t_v < t_r < t_h):
        return Identified(False, nan8, reason="missing virtual-plane, bounce or hit-plane event")
    m1 = (true_t > t_v - cfg.fit_before_v) & (true_t < t_r) & (true_t != t_v)
    m2 = (true_t > t_r) & (true_t <= t_h)
    if ((true_t > t_v) & (true_t < t_r)).sum() < 3 or m2.sum() < 3:
        return Identified(False, nan8, reason="too few true samples between the events")
    sr = ev["r_pos"].copy()
    tt1 = np.concatenate([[t_v], true_t[m1], [t_r]])
    pp1 = np.vstack([ev["v_pos"][None], true_pos[m1], sr[None]])
    m1 = m2_ = None
    if true_spin is not None and k_magnus is not None:
        m1 = k_magnus * np.array([np.interp(t_v, true_t, true_spin[:, i]) for i in range(3)])
        after_r = np.nonzero(true_t > t_r)[0]
        m2_ = k_magnus * true_spin[after_r[0]] if len(after_r) else None
    before, r1 = fit_flight(
        t_v,
        ev["v_pos"],
        ev["v_vel"],
        tt1,
        pp1,
        guess.before,
        physical_prior=cfg.physical_prior,
        prior_sigma_z=cfg.prior_sigma_z,
        magnus=m1,
    )
    sr2 = sr.copy()
    sr2[2] = BALL_RADIUS
    tt2 = np.concatenate([[t_r], true_t[m2]])
    pp2 = np.vstack([sr2[None], true_pos[m2]])
    after, r2 = fit_flight(t_r, sr2, ev["r_vel_out"], tt2, pp2, guess.after, magnus=m2_)
    vin, vout = ev["r_vel_in"], ev["r_vel_out"]
    eta = (float(vout[0] / vin[0]), float(vout[2] / vin[2]))
    return Identified(
        True,
        np.array([*before.as_tuple(), *after.as_tuple(), *eta]),
        t_v,
        ev["v_pos"],
        ev["v_vel"],
        t_r,
        sr,
        vin,
        vout,
        t_h,
        ev["h_pos"],
        ev["h_vel"],
        1000 * r1,
        1000 * r2,
    )
