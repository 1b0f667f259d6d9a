"""The paper's flight model with the Magnus force of a spinning ball, in closed form, and a spin-aware table bounce.

The paper's model (eqs (6)-(8)) is linear per axis: dv/dt = p v + q, with p = (p_x, p_x, p_z) and q = (0, 0, q_z).
A spinning ball also feels the Magnus acceleration k_m (w x v) (physics.md: F_M = 1/2 rho C_L A r (w x v)), which
couples the axes. Writing m = k_m w (the *Magnus rate* [1/s]), the extended model is

    dv/dt = P v + q + m x v,        P = diag(p_x, p_x, p_z).

For an isotropic P = p I it has an exact closed form: m x v turns the velocity about m at the rate |m|, so with
lambda = p + i|m|, the unit axis n = m/|m|, and for any vector a its part across the axis a_perp = a - (a.n) n and
the complex vector a~ = a_perp - i n x a,

    v(t) = e^{pt} v0_par + Re[e^{lambda t} v0~] + phi(p,t) q_par + Re[phi(lambda,t) q~],
    s(t) = s0 + phi(p,t) v0_par + Re[phi(lambda,t) v0~] + psi(p,t) q_par + Re[psi(lambda,t) q~],

with phi(l,t) = (e^{lt} - 1)/l and psi(l,t) = (e^{lt} - 1 - lt)/l^2 (the paper's (9)-(12) functions, for a complex
argument). :func:`magnus_correction` is this solution minus the same solution without spin; added to the paper's own
per-axis solution (:func:`predictor.flight.propagate`) it gives the exact solution when p_z = p_x (physical drag,
rate -k_d |v| on every axis) and reduces to the paper's model exactly when m = 0. With p_z != p_x it is exact in
the spin-free part and treats the spin's part with p_x (measured against an integration: 0.3 mm after 0.2 s for
m = 0.4 1/s and p_z - p_x = 0.1 1/s).

The bounce (:func:`table_rebound`) is the sliding / gripping rebound of a thin shell on the table (normal +z): the
normal velocity is scaled by eta_z (eq 20's normal part), the contact point's slip s = v_t - r (w x z) is removed by
friction up to mu (1 + |eta_z|) |v_z| of tangential impulse; a gripping ball leaves with its slip reversed and
scaled by the tangential restitution e_t. It returns the spin after the bounce, which drives the Magnus force of
the flight after it.
"""

from __future__ import annotations

import cmath
import math
from collections.abc import Sequence

import numpy as np

from .constants import BALL_RADIUS, K_MAGNUS, SHELL_INERTIA  # noqa: F401  (K_MAGNUS: kept importable here)
from .flight import FlightParams, propagate

_W_EPS = 1e-9  # |m| [1/s] below this: no spin


def _rphi(p: float, t: float) -> float:
    """(e^{pt} - 1)/p for a real p (the p -> 0 limit t), plain floats."""
    return t if abs(p) < 1e-12 else math.expm1(p * t) / p


def _rpsi(p: float, t: float) -> float:
    """(e^{pt} - 1 - pt)/p^2 for a real p (the p -> 0 limit t^2/2), plain floats."""
    return 0.5 * t * t if abs(p) < 1e-6 else (math.expm1(p * t) - p * t) / (p * p)


class MagnusTerms:
    """The per-prediction constants of :func:`magnus_correction` for one launch (v0, q_z, m, p): computing them
    once lets a root search evaluate the correction at many times cheaply (plain floats)."""

    __slots__ = ("active", "p", "lam", "u", "g", "vp", "gp")

    def __init__(self, v0: Sequence[float], p: float, q_z: float, m: Sequence[float]) -> None:
        m0, m1, m2 = m
        w = math.sqrt(m0 * m0 + m1 * m1 + m2 * m2)
        self.active = w > _W_EPS
        self.p = float(p)
        if not self.active:
            return
        n0, n1, n2 = m0 / w, m1 / w, m2 / w
        a0, a1, a2 = v0
        gz = float(q_z)  # g = (0, 0, q_z)
        vpar = a0 * n0 + a1 * n1 + a2 * n2
        gpar = gz * n2
        vp = [a0 - vpar * n0, a1 - vpar * n1, a2 - vpar * n2]
        gp = [-gpar * n0, -gpar * n1, gz - gpar * n2]
        # a~ = a_perp - i n x a
        self.lam = complex(p, w)
        self.u = [
            complex(vp[0], n2 * a1 - n1 * a2),
            complex(vp[1], n0 * a2 - n2 * a0),
            complex(vp[2], n1 * a0 - n0 * a1),
        ]
        self.g = [complex(gp[0], -n1 * gz), complex(gp[1], n0 * gz), complex(gp[2], 0.0)]
        self.vp, self.gp = vp, gp

    def _scalars(self, t: float) -> tuple[complex, complex, complex, float, float, float]:
        """(e^{lambda t}, phi(lambda, t), psi(lambda, t), e^{pt}, phi(p, t), psi(p, t)) of the module docstring."""
        lam, p = self.lam, self.p
        e = cmath.exp(lam * t)
        cphi = (e - 1.0) / lam
        ep = math.exp(p * t)
        if abs(p) < 1e-6:
            return e, cphi, (cphi - t) / lam, ep, t, 0.5 * t * t
        rphi = (ep - 1.0) / p
        return e, cphi, (cphi - t) / lam, ep, rphi, (rphi - t) / p

    def both(self, t: float, axis: int) -> tuple[float, float]:
        """(position [m], velocity [m/s]) corrections of one axis at time t [s] (one complex exponential)."""
        if not self.active:
            return 0.0, 0.0
        e, cphi, cpsi, ep, rphi, rpsi = self._scalars(t)
        u, g, vp, gp = self.u[axis], self.g[axis], self.vp[axis], self.gp[axis]
        return (
            (cphi * u).real - rphi * vp + (cpsi * g).real - rpsi * gp,
            (e * u).real - ep * vp + (cphi * g).real - rphi * gp,
        )

    def all(self, t: float) -> tuple[list[float], list[float]]:
        """(position [m], velocity [m/s]) corrections of the three axes at time t [s] (:meth:`both`, sharing its
        exponentials)."""
        if not self.active:
            return [0.0, 0.0, 0.0], [0.0, 0.0, 0.0]
        e, cphi, cpsi, ep, rphi, rpsi = self._scalars(t)
        ds, dv = [], []
        for u, g, vp, gp in zip(self.u, self.g, self.vp, self.gp):
            ds.append((cphi * u).real - rphi * vp + (cpsi * g).real - rpsi * gp)
            dv.append((e * u).real - ep * vp + (cphi * g).real - rphi * gp)
        return ds, dv


def magnus_correction(
    v0: Sequence[float], p: float, q_z: float, m: Sequence[float], t: float
) -> tuple[np.ndarray, np.ndarray]:
    """(ds, dv) at time t [s]: what the Magnus rate m [1/s] adds to the paper's closed form for a launch with
    velocity v0 [m/s], drag rate p [1/s] and q_z [m/s^2] (see the module docstring)."""
    mt = MagnusTerms(v0, p, q_z, m)
    ds, dv = zip(*(mt.both(t, i) for i in range(3)))
    return np.array(ds), np.array(dv)


def propagate_spin(
    pos: Sequence[float],
    vel: Sequence[float],
    fp: FlightParams | tuple[float, float, float],
    m: Sequence[float],
    t: float,
) -> tuple[np.ndarray, np.ndarray]:
    """Position and velocity at time t [s] of the extended model (paper + Magnus) from (pos, vel) at 0."""
    p_x, p_z, q_z = fp.as_tuple() if isinstance(fp, FlightParams) else fp
    s, v = propagate(np.asarray(pos, float), np.asarray(vel, float), (p_x, p_z, q_z), t)
    ds, dv = magnus_correction(vel, p_x, q_z, m, t)
    return s + ds, v + dv


def propagate_spin_scalar(
    pos: Sequence[float],
    vel: Sequence[float],
    fp: tuple[float, float, float],
    m: Sequence[float],
    t: float,
    terms: MagnusTerms | None = None,
) -> tuple[list[float], list[float]]:
    """:func:`propagate_spin` in plain floats (the predictor's hot path): position and velocity lists. ``terms``:
    the launch's :class:`MagnusTerms` if already made (``MagnusTerms(vel, p_x, q_z, m)``)."""
    p_x, p_z, q_z = fp
    ex, ez = math.exp(p_x * t), math.exp(p_z * t)
    fx, fz = _rphi(p_x, t), _rphi(p_z, t)
    s = [pos[0] + vel[0] * fx, pos[1] + vel[1] * fx, pos[2] + vel[2] * fz + q_z * _rpsi(p_z, t)]
    v = [vel[0] * ex, vel[1] * ex, vel[2] * ez + q_z * fz]
    mt = MagnusTerms(vel, p_x, q_z, m) if terms is None else terms
    if mt.active:
        ds, dv = mt.all(t)
        s = [s[0] + ds[0], s[1] + ds[1], s[2] + ds[2]]
        v = [v[0] + dv[0], v[1] + dv[1], v[2] + dv[2]]
    return s, v


def _root(fdf, t0: float, t_max: float, step: float = 0.02, f0: float | None = None) -> float:
    """First t in (0, t_max] [s] where f falls through 0, given ``fdf(t) -> (f, df/dt)`` with f(0) > 0 (``f0``:
    f(0) when the caller knows it). From the guess t0 (e.g. the last frame's root): the bracket [0, t0] when
    f(t0) <= 0, else Newton steps on from t0 while f > 0 and each step is under ``step`` (from the left of the
    root of a convex f, as the distance to a plane, they converge without passing it) until f <= 0 brackets the
    root; failing that, a bracket found by stepping ``step`` on (from 0 if t0 is NaN). Then Newton, kept inside
    the bracket by bisection, until a step is under ``_NEWTON_TOL``. NaN if f does not reach 0 by t_max. Each f
    is evaluated once (the bracket's end is the first Newton point)."""
    if not (fdf(0.0)[0] if f0 is None else f0) > 0.0:
        return math.nan
    a, b = 0.0, math.nan
    fb = None  # fdf at b, once known
    if not math.isnan(t0) and 0.0 < t0 <= t_max:
        t, ft = t0, fdf(t0)
        for _ in range(50):
            if ft[0] <= 0.0:
                b, fb = t, ft
                break
            a = t
            if not ft[1] < 0.0:
                break
            tn = t - ft[0] / ft[1]
            if tn - t < _NEWTON_TOL:
                return tn
            if tn - t > step or tn > t_max:
                break
            t, ft = tn, fdf(tn)
    if math.isnan(b):
        t = a
        while True:
            if t >= t_max:
                return math.nan
            tn = min(t + step, t_max)
            ft = fdf(tn)
            if ft[0] <= 0.0:
                a, b, fb = t, tn, ft
                break
            t = tn
    t = b
    for _ in range(50):
        f, d = fdf(t) if fb is None else fb
        fb = None
        if f > 0.0:
            a = t
        else:
            b = t
        tn = t - f / d if d != 0.0 else 0.5 * (a + b)
        if not (a < tn < b):
            tn = 0.5 * (a + b)
        elif abs(tn - t) < _NEWTON_TOL:  # a Newton step this small leaves an error of its square's order
            return tn
        if b - a < 1e-12:
            return tn
        t = tn
    return t


# Newton's error after a step h is about |f'' / (2 f')| h^2: under 1e-12 s for h = 1e-8 s while |f'' / f'| < 2e4 1/s
# (a falling ball at the table: about 3 1/s)
_NEWTON_TOL = 1e-8


def collision_time_spin(
    pos: Sequence[float],
    vel: Sequence[float],
    fp: tuple[float, float, float],
    m: Sequence[float],
    r: float = BALL_RADIUS,
    t_max: float = 1.5,
    guess: float = math.nan,
    terms: MagnusTerms | None = None,
) -> float:
    """Eq (24) for the extended model: the first t > 0 [s] with s_z(t) = r on the way down; NaN if none.
    ``terms``: as in :func:`propagate_spin_scalar`."""
    p_x, p_z, q_z = fp
    mt = MagnusTerms(vel, p_x, q_z, m) if terms is None else terms
    s0, v0 = float(pos[2]), float(vel[2])

    def fdf(t: float) -> tuple[float, float]:  # eqs (12) and (10) plus the Magnus part
        ds, dv = mt.both(t, 2)
        ph = _rphi(p_z, t)
        return (s0 + v0 * ph + q_z * _rpsi(p_z, t) + ds - r, v0 * math.exp(p_z * t) + q_z * ph + dv)

    return _root(fdf, guess, t_max, f0=s0 - r)  # every term but s0 is 0 at t = 0


def crossing_time_spin(
    pos: Sequence[float],
    vel: Sequence[float],
    fp: tuple[float, float, float],
    m: Sequence[float],
    x_plane: float,
    t_max: float = 1.5,
    guess: float = math.nan,
    terms: MagnusTerms | None = None,
) -> float:
    """First t > 0 [s] at which the extended model's s_x(t) reaches x_plane moving +x; NaN if it does not.
    ``terms``: as in :func:`propagate_spin_scalar`."""
    p_x, _, q_z = fp
    mt = MagnusTerms(vel, p_x, q_z, m) if terms is None else terms
    s0, v0 = float(pos[0]), float(vel[0])

    def fdf(t: float) -> tuple[float, float]:  # eq (11) plus the Magnus part, as a distance still to go
        ds, dv = mt.both(t, 0)
        return x_plane - (s0 + v0 * _rphi(p_x, t) + ds), -(v0 * math.exp(p_x * t) + dv)

    return _root(fdf, guess, t_max, f0=x_plane - s0)


def table_rebound(
    v_in: Sequence[float],
    w_in: Sequence[float],
    eta_z: float,
    mu: float,
    e_t: float,
    r: float = BALL_RADIUS,
    alpha: float = SHELL_INERTIA,
) -> tuple[list[float], list[float]]:
    """Velocity [m/s] and spin [rad/s] after a bounce on the table (normal +z; see the module docstring):
    v_z' = eta_z v_z (eta_z < 0), the tangential impulse min(mu (1 + |eta_z|) |v_z|, (1 + e_t) alpha/(1 + alpha) |s|)
    against the contact point's slip s = (v_x - r w_y, v_y + r w_x)."""
    vx, vy, vz = (float(v) for v in v_in)
    wx, wy, wz = (float(w) for w in w_in)
    sx, sy = vx - r * wy, vy + r * wx
    s = math.hypot(sx, sy)
    jn = (1.0 - eta_z) * abs(vz)  # normal impulse per unit mass, (1 + e) |v_z|
    px = py = 0.0
    if s > 0.0:
        k = min(mu * jn, (1.0 + e_t) * alpha / (1.0 + alpha) * s) / s
        px, py = -k * sx, -k * sy
    # the impulse acts at -r z: the spin changes by ((-r z) x P) / (alpha r^2) = (P_y, -P_x, 0) / (alpha r)
    return [vx + px, vy + py, eta_z * vz], [wx + py / (alpha * r), wy - px / (alpha * r), wz]


def fit_table_rebound(
    vel_in: np.ndarray, spin_in: np.ndarray, vel_out: np.ndarray, eta_z: float, r: float = BALL_RADIUS
) -> tuple[float, float, float]:
    """The table's friction mu and tangential restitution e_t that make :func:`table_rebound` reproduce recorded
    bounces (N, 3) (velocity and spin before, velocity after) with the normal rebound eta_z: least squares of the
    outgoing tangential velocity, robust (soft-L1, 5 cm/s). Returns (mu, e_t, rms residual [m/s])."""
    from scipy.optimize import least_squares

    vel_in, spin_in, vel_out = (np.asarray(a, float).reshape(-1, 3) for a in (vel_in, spin_in, vel_out))

    def resid(q: np.ndarray) -> np.ndarray:
        out = [table_rebound(vi, wi, eta_z, q[0], q[1], r)[0][0:2] for vi, wi in zip(vel_in, spin_in)]
        return (np.array(out) - vel_out[:, 0:2]).ravel()

    sol = least_squares(resid, [0.25, 0.1], bounds=([0.0, 0.0], [2.0, 1.0]), loss="soft_l1", f_scale=0.05)
    return float(sol.x[0]), float(sol.x[1]), float(np.sqrt(np.mean(sol.fun**2)))
