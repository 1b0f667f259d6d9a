"""The paper's flight and bounce models (sections 3.2-3.3), continuous and discrete, with exact event times.

Sign convention (one, used everywhere in this package): along each axis the ball obeys

    dv/dt = p v + q                                                     (6)-(8)

with ``p`` negative for drag and ``q_z`` negative for gravity less buoyancy (about -9.7 m/s^2); ``q_x = q_y
= 0``. The paper's Tables 1 and 3 print the magnitudes (p_x = 0.657 there is -0.657 here, q_z = 10.54 is
-10.54). y is treated like x (same p_x, same eta_x), as the paper assumes.

Every function broadcasts over numpy arrays (the batched API) and also accepts Python floats.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy.special import lambertw

from .constants import BALL_RADIUS, FLOOR_Z, TABLE_HALF_LENGTH, TABLE_HALF_WIDTH  # noqa: F401  (re-exported)

# A predicted contact counts as a bounce when the ball centre comes down to table height over the playing surface
# or up to one ball radius beyond an edge (where the ball still touches the table's edge). A robot must not give
# up a ball that may bounce (near an edge the prediction's error decides), and one that then misses is a fault.
BOUNCE_EDGE_MARGIN = BALL_RADIUS  # [m]
_P_EPS = 1e-9  # |p| below this is treated as p = 0 (drag-free limit)


@dataclass(frozen=True)
class FlightParams:
    """Flight parameters of one trajectory segment (eq 8), signed: p_x, p_z [1/s] < 0, q_z [m/s^2] < 0."""

    p_x: float
    p_z: float
    q_z: float

    def as_tuple(self) -> tuple[float, float, float]:
        return (self.p_x, self.p_z, self.q_z)


@dataclass(frozen=True)
class ModelParams:
    """The eight parameters of section 4: before-bounce and after-bounce flight, and the rebound (20)."""

    before: FlightParams
    after: FlightParams
    eta_x: float  # v_x+ = eta_x v_x-, also for y
    eta_z: float  # v_z+ = eta_z v_z-, negative

    NAMES = ("p_x", "p_z", "q_z", "p_x2", "p_z2", "q_z2", "eta_x", "eta_z")

    def as_array(self) -> np.ndarray:
        return np.array([*self.before.as_tuple(), *self.after.as_tuple(), self.eta_x, self.eta_z])

    @classmethod
    def from_array(cls, a: np.ndarray | list[float]) -> ModelParams:
        a = [float(v) for v in np.asarray(a, dtype=float).reshape(8)]
        return cls(FlightParams(a[0], a[1], a[2]), FlightParams(a[3], a[4], a[5]), a[6], a[7])

    def as_dict(self) -> dict[str, float]:
        return dict(zip(self.NAMES, (float(v) for v in self.as_array())))


# Paper's Table 1 ("method proposed"), in this package's sign convention: a physically sensible fallback.
PAPER_TABLE1 = ModelParams(FlightParams(-0.657, -0.218, -10.540), FlightParams(-0.789, -0.311, -10.535), 0.736, -0.912)


def phi(p, t):
    """(e^{pt} - 1)/p [s], with the p -> 0 limit t (p [1/s], t [s]; broadcasts)."""
    p = np.asarray(p, dtype=float)
    small = np.abs(p) < _P_EPS
    ps = np.where(small, 1.0, p)
    return np.where(small, t, np.expm1(ps * t) / ps)


def psi(p, t):
    """(e^{pt} - 1 - pt)/p^2 [s^2], with the p -> 0 limit t^2/2 (p [1/s], t [s]; broadcasts)."""
    p = np.asarray(p, dtype=float)
    small = np.abs(p) < _P_EPS
    ps = np.where(small, 1.0, p)
    return np.where(small, 0.5 * np.asarray(t) ** 2, (np.expm1(ps * t) - ps * t) / ps**2)


# ---- continuous form, eqs (9)-(12) ----------------------------------------------------------------------------
def velocity_x(v0, p, t):
    """Eq (9): v_x(t) = v_x0 e^{p_x t}  [m/s]."""
    return v0 * np.exp(np.multiply(p, t))


def velocity_z(v0, p, q, t):
    """Eq (10) with the exponent corrected to p_z: v_z(t) = v_z0 e^{p_z t} + (q_z/p_z)(e^{p_z t} - 1)."""
    return v0 * np.exp(np.multiply(p, t)) + q * phi(p, t)


def position_x(s0, v0, p, t):
    """Eq (11): s_x(t) = s_x0 + (v_x0/p_x)(e^{p_x t} - 1)  [m]."""
    return s0 + v0 * phi(p, t)


def position_z(s0, v0, p, q, t):
    """Eq (12): s_z(t) = s_z0 + ((v_z0 + q_z/p_z)/p_z)(e^{p_z t} - 1) - (q_z/p_z) t  [m] (p -> 0 safe form)."""
    return s0 + v0 * phi(p, t) + q * psi(p, t)


def propagate(pos, vel, fp: FlightParams | tuple[float, float, float], t):
    """Closed-form flight (9)-(12) of states ``pos``, ``vel`` (..., 3) over time ``t`` [s] (broadcast, may be <0).

    ``fp`` is a FlightParams or a tuple of arrays (p_x, p_z, q_z) broadcasting against the leading shape.
    """
    p_x, p_z, q_z = fp.as_tuple() if isinstance(fp, FlightParams) else fp
    pos = np.asarray(pos, dtype=float)
    vel = np.asarray(vel, dtype=float)
    t = np.asarray(t, dtype=float)
    phx = phi(p_x, t)
    ex = np.exp(np.multiply(p_x, t))
    out_p = np.empty(np.broadcast_shapes(pos.shape, t.shape + (3,)) if t.ndim else pos.shape)
    out_v = np.empty_like(out_p)
    out_p[..., 0] = pos[..., 0] + vel[..., 0] * phx
    out_p[..., 1] = pos[..., 1] + vel[..., 1] * phx
    out_p[..., 2] = position_z(pos[..., 2], vel[..., 2], p_z, q_z, t)
    out_v[..., 0] = vel[..., 0] * ex
    out_v[..., 1] = vel[..., 1] * ex
    out_v[..., 2] = velocity_z(vel[..., 2], p_z, q_z, t)
    return out_p, out_v


def propagate_scalar(pos, vel, fp: tuple[float, float, float], t: float) -> tuple[list[float], list[float]]:
    """Scalar fast path of :func:`propagate`: the closed-form flight (9)-(12) of pos, vel (3-sequences [m], [m/s])
    over t [s] with fp = (p_x, p_z, q_z); plain floats, returns (position, velocity) as lists."""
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


def rebound(vel_in, eta_x, eta_z):
    """Eq (20): v+ = (eta_x v_x-, eta_x v_y-, eta_z v_z-)."""
    vel_in = np.asarray(vel_in, dtype=float)
    out = vel_in * np.stack(np.broadcast_arrays(eta_x, eta_x, eta_z), axis=-1)
    return out


# ---- discrete form, eqs (13)-(18) -----------------------------------------------------------------------------
def discrete_params(p, q, dt):
    """Eq (18) and the additive term of (15): returns (p' = e^{p dt}, u = (q/p)dt (p' - 1)) for frame period dt.

    The discrete velocity is the displacement over the next frame (eq 13), so q/p [m/s] becomes (q/p) dt [m].
    """
    pp = np.exp(np.multiply(p, dt))
    return pp, q * dt * phi(p, dt)  # (q/p)(p' - 1) dt = q dt phi(p, dt)


def discrete_from_params(pp, u, dt):
    """Inverse of :func:`discrete_params`: (p', u) -> continuous (p, q) for frame period dt."""
    p = np.log(pp) / dt
    q = u / (dt * phi(p, dt))
    return p, q


def to_discrete_velocity(v, p, q, dt):
    """Continuous velocity [m/s] -> discrete velocity (displacement over the next frame, eq 13) [m]."""
    return v * phi(p, dt) + q * psi(p, dt)


def from_discrete_velocity(vd, p, q, dt):
    """Discrete velocity [m per frame] -> continuous velocity [m/s] (inverse of :func:`to_discrete_velocity`)."""
    return (vd - q * psi(p, dt)) / phi(p, dt)


def discrete_step(s, vd, p, q, dt):
    """One frame of eqs (13)-(17): s(i+1) = s(i) + v(i); v(i+1) = p' v(i) + (q/p)(p'-1) dt (q = 0 for x, y).

    Exact (not an approximation) when ``vd`` is the displacement over the next frame, which is what makes
    the discrete and continuous forms equivalent with shared parameters.
    """
    pp = np.exp(np.multiply(p, dt))
    return s + vd, pp * vd + q * dt * phi(p, dt)


# ---- event times: collision (24) and hit-plane crossing ---------------------------------------------------------
def crossing_time_x(s0, v0, p, x_plane):
    """Time [s] at which s_x(t) = x_plane, exact inverse of (11): t = ln(1 + p (X - s0)/v0)/p.

    NaN where the plane is never reached (moving away, or drag stops the ball first). May be negative
    (the plane lies behind: back-tracing).
    """
    s0, v0, p = np.broadcast_arrays(*(np.asarray(a, dtype=float) for a in (s0, v0, p)))
    d = x_plane - s0
    with np.errstate(divide="ignore", invalid="ignore"):
        arg = p * d / v0
        small = np.abs(p) < _P_EPS
        t_lin = d / v0
        t = np.where(small, t_lin, np.log1p(arg) / np.where(small, 1.0, p))
    ok = np.isfinite(t) & (np.where(small, True, arg > -1.0)) & (v0 != 0)
    return np.where(ok, t, np.nan)


def crossing_time_x_scalar(s0: float, v0: float, p: float, x_plane: float) -> float:
    """Scalar fast path of :func:`crossing_time_x`, the exact inverse of (11): the time [s] to reach x = x_plane
    from s0 [m] at v0 [m/s] with p_x = p [1/s] (may be < 0); NaN if never."""
    if v0 == 0.0:
        return math.nan
    d = x_plane - s0
    if abs(p) < 1e-9:
        return d / v0
    arg = p * d / v0
    if arg <= -1.0:
        return math.nan
    return math.log1p(arg) / p


def collision_time(s_z0, v_z0, p, q, r: float = BALL_RADIUS, iters: int = 30, tol: float = 1e-12):
    """Eq (24): the first future time t > 0 with s_z(t) = r on the descending branch [s]; NaN if none.

    Newton's method from the right of the root. Convergence guarantee: while v_z > q/(-p)... i.e. the ball is
    slower than the linear model's terminal speed |q/p| (always, in play), s_z is strictly concave
    (s_z'' = p v_z + q < 0), so Newton started at any t0 beyond the root (s_z(t0) < r) decreases
    monotonically to the root without overshoot. t0 is the drag-free root, pushed right until s_z(t0) < r.
    Vectorised: all elements take the same number of steps (converged ones stay put).
    """
    s0, v0, p, q = np.broadcast_arrays(*(np.asarray(a, dtype=float) for a in (s_z0, v_z0, p, q)))
    g = np.where(q < 0, -q, np.nan)  # positive gravity
    h = s0 - r
    disc = v0 * v0 + 2.0 * g * h
    with np.errstate(invalid="ignore"):
        t = (v0 + np.sqrt(np.maximum(disc, 0.0))) / g  # drag-free root (later one)
    t = np.where(disc >= 0, t, np.nan)
    t = np.maximum(t, 1e-3)
    # push right until below the contact height (at most 8 doublings)
    for _ in range(8):
        f = position_z(s0, v0, p, q, t) - r
        if not np.any(f > 0):
            break
        t = np.where(f > 0, 2.0 * t, t)
    else:
        f = position_z(s0, v0, p, q, t) - r
    t = np.where(f <= 0, t, np.nan)
    for k in range(iters):
        if k:
            f = position_z(s0, v0, p, q, t) - r
        fp = velocity_z(v0, p, q, t)
        step = np.where(fp < 0, f / np.where(fp < 0, fp, -1.0), np.nan)
        t = t - step
        if np.all(~np.isfinite(step) | (np.abs(step) < tol)):
            break
    # a ball already below the contact height (h < 0) and moving down has no future contact
    bad = ~np.isfinite(t) | (t <= 0) | ((h < 0) & (v0 <= 0))
    return np.where(bad, np.nan, t)


#: A filtered state this far [m] under the contact height, moving down, is taken to be at the contact now: the
#: frames' noise pulled the estimate under the table top (eq (24) itself has no root there).
UNDER_CONTACT_TOL = 0.02


def contact_now(z: float, v_z: float, r: float = BALL_RADIUS) -> bool:
    """True if the ball centre at height z [m] moving at v_z [m/s] is just under the contact height r (within
    :data:`UNDER_CONTACT_TOL`) and descending: its bounce is now, not never."""
    return r - UNDER_CONTACT_TOL < z < r and v_z < 0.0


def collision_time_scalar(s_z0: float, v_z0: float, p: float, q: float, r: float = BALL_RADIUS) -> float:
    """Scalar fast path of :func:`collision_time` (plain floats, same algorithm); NaN if no contact ahead."""
    if q >= 0.0:
        return math.nan
    g = -q
    h = s_z0 - r
    if h < 0.0 and v_z0 <= 0.0:
        return math.nan
    disc = v_z0 * v_z0 + 2.0 * g * h
    if disc < 0.0:
        return math.nan
    t = (v_z0 + math.sqrt(disc)) / g
    if t < 1e-3:
        t = 1e-3
    if abs(p) < _P_EPS:
        return t  # drag-free: the root is exact
    exp = math.exp
    c = q / p
    newton = False
    doublings = 0
    for _ in range(40):  # <= 8 doublings to get right of the root, then Newton (monotone, see collision_time)
        if p * t > 700.0:  # e^{pt} overflows a float: no contact within reach (collision_time gives NaN there too)
            return math.nan
        e = exp(p * t)
        phi = (e - 1.0) / p
        f = s_z0 + v_z0 * phi + c * (phi - t) - r
        if not newton:
            if f > 0.0:
                doublings += 1
                if doublings > 8:
                    return math.nan
                t *= 2.0
                continue
            newton = True
        df = v_z0 * e + q * phi
        if df >= 0.0:
            return math.nan
        step = f / df
        t -= step
        if -1e-11 < step < 1e-11:
            break
    return t if t > 0.0 else math.nan


def collision_time_lambertw(s_z0, v_z0, p, q, r: float = BALL_RADIUS):
    """Eq (24) in closed form through the Lambert W function (p != 0); NaN if no descending root ahead.

    With a = (v0 + q/p)/p, c = q/p and d = s0 - a - r, (24) reads a e^{pt} = c t - d; substituting
    u = c t - d gives -(p u/c) e^{-p u/c} = -(p a/c) e^{p d/c}, so t = (d - (c/p) W(.))/c. The descending
    root is on the branch giving the larger t; both real branches are tried.
    """
    s0, v0, p, q = np.broadcast_arrays(*(np.asarray(a, dtype=float) for a in (s_z0, v_z0, p, q)))
    a = (v0 + q / p) / p
    c = q / p
    d = s0 - a - r
    z = -(p * a / c) * np.exp(p * d / c)
    best = np.full(s0.shape, np.nan)
    for k in (0, -1):
        w = lambertw(z, k)
        wr = np.where(np.abs(w.imag) < 1e-9, w.real, np.nan)
        t = (d - (c / p) * wr) / c
        vz = velocity_z(v0, p, q, t)
        ok = np.isfinite(t) & (t > 0) & (vz < 0)
        best = np.where(ok & ~(best > t), t, best)
    return best


def over_table(x, y, margin: float = 0.0):
    """True where the ball centre (x, y) lies over the playing surface (edges widened by ``margin`` [m])."""
    return (np.abs(x) <= TABLE_HALF_LENGTH + margin) & (np.abs(y) <= TABLE_HALF_WIDTH + margin)
