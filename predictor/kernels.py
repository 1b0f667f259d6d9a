"""The adaptive predictor's per-frame work compiled with numba (nopython, ``cache=True``, no ``fastmath``).

The same arithmetic as the plain-Python reference (:class:`predictor.filters.spin.SpinFilter`,
:class:`predictor.filters.kalman.BallFilter`, :class:`predictor.methods.adaptive.SpinPredictor`, the closed forms
of :mod:`predictor.flight` and :mod:`predictor.spin`), on state kept in one float64 array, so that a camera frame
is one call (:func:`adaptive_update`) and a prediction another (:func:`adaptive_predict`). The matrix products are
written as loops (the reference uses numpy's BLAS): the sums' order may differ, so results agree to rounding, not
bit for bit. Nothing is compiled at import: each kernel compiles on its first call and is cached in
``__pycache__`` (numba's ``cache=True``; ``NUMBA_CACHE_DIR`` moves that cache).

State layout (offsets in the array): a spin filter (:data:`FS` entries: scalars, x (10), P (10 x 10)), its
corkscrew branch (another spin filter), the per-axis filter (:data:`BS`), the predictor's own (:data:`PS`).
"""

from __future__ import annotations

import cmath
import math

import numpy as np
from numba import njit

from .constants import BALL_RADIUS, SHELL_INERTIA, TABLE_HALF_LENGTH, TABLE_HALF_WIDTH

# ---- the spin filter's entries ----------------------------------------------------------------------------------
F_T, F_BOUNCED, F_BOUNCE_T, F_NFRAMES, F_NOUT, F_CONSEC, F_LOGLIK, F_LOGLIK_G, F_CORK = range(9)
F_ALONG_SET, F_AX = 9, 10  # along axis set (0/1), the axis (3)
F_PRIOR_M = 13  # prior_m (3 x 3)
F_INV_VREF = 22
F_BEFORE, F_AFTER, F_ETA_Z = 23, 26, 29
F_PLD_OK, F_PLD_M, F_PLD_SW = 30, 31, 32  # the prior terms' cache (valid, log det prior_m, s_w)
F_X, F_P = 34, 44
FS = 144
# ---- the per-axis filter's ----------------------------------------------------------------------------------------
B_T, B_BOUNCED, B_BOUNCE_T, B_NFRAMES, B_NOUT, B_CONSEC, B_LOGLIK, B_INV_VREF = range(8)
B_PB, B_PA, B_ETA, B_X, B_P = 8, 11, 14, 16, 23  # P: x (3), y (3), z (6)
BS = 35
# ---- the predictor's -------------------------------------------------------------------------------------------
P_HAS_BRANCH, P_LP_F, P_LP_G, P_BASE = 0, 1, 2, 3
P_PL = 4  # the 8 parameters
P_GUESS_TC, P_GUESS_FROM, P_GUESS_HIT = 12, 13, 14
P_W = 15  # the 7 model weights (full, spin0, drag0, both0, along0, along_drag0, paper)
P_T0, P_XMIX = 22, 23  # the mixture's time and state (10)
P_BW_OK, P_BW = 33, 34  # branch weights valid, (filter, branch)
PS = 36
OFF_F, OFF_G, OFF_B, OFF_P = 0, FS, 2 * FS, 2 * FS + BS
S_SIZE = OFF_P + PS

# ---- the constants' entries (one float64 array) ------------------------------------------------------------------
(
    C_R,
    C_KM,
    C_M0,
    C_VV0,
    C_DD0,
    C_QA,
    C_QBOUNCE,
    C_GATE,
    C_MAXOUT,
    C_MU,
    C_ET,
    C_SPIN_ALONG,
    C_ALONG_LP,
    C_PAPER_LP,
    C_SHAPE,
    C_LD_D,
    C_SPIN_Q,
    C_DRAG_Q,
    C_BRANCH,
    C_ADAPTIVE,
    C_MIN_FRAMES,
    C_VPLANE,
    C_SPIN_SIGMA,
) = range(23)
(CB_R2, CB_VV, CB_ZA2, CB_QA, CB_QBOUNCE, CB_GATE, CB_MAXOUT, CB_QB, CB_SPEED_DRAG) = range(23, 32)
C_LO, C_HI = 32, 40  # the parameter bounds (8 each; +-inf without bounds)
C_SIZE = 48

_LOG2PI3 = 3.0 * math.log(2.0 * math.pi)
_NAN = math.nan
_R = BALL_RADIUS
_HL, _HW = TABLE_HALF_LENGTH, TABLE_HALF_WIDTH


# ---- closed forms (predictor.flight) ------------------------------------------------------------------------------
@njit(cache=True)
def collision_time_scalar(s_z0, v_z0, p, q, r):
    """:func:`predictor.flight.collision_time_scalar`."""
    if q >= 0.0:
        return _NAN
    g = -q
    h = s_z0 - r
    if h < 0.0 and v_z0 <= 0.0:
        return _NAN
    disc = v_z0 * v_z0 + 2.0 * g * h
    if disc < 0.0:
        return _NAN
    t = (v_z0 + math.sqrt(disc)) / g
    if t < 1e-3:
        t = 1e-3
    if abs(p) < 1e-9:
        return t
    c = q / p
    newton = False
    doublings = 0
    for _ in range(40):
        if p * t > 700.0:
            return _NAN
        e = math.exp(p * t)
        phi = (e - 1.0) / p
        f = s_z0 + v_z0 * phi + c * (phi - t) - r
        if not newton:
            if f > 0.0:
                doublings += 1
                if doublings > 8:
                    return _NAN
                t *= 2.0
                continue
            newton = True
        df = v_z0 * e + q * phi
        if df >= 0.0:
            return _NAN
        step = f / df
        t -= step
        if -1e-11 < step < 1e-11:
            break
    return t if t > 0.0 else _NAN


@njit(cache=True)
def contact_now(z, v_z, r):
    """:func:`predictor.flight.contact_now` (UNDER_CONTACT_TOL 0.02 m)."""
    return r - 0.02 < z < r and v_z < 0.0


@njit(cache=True)
def crossing_time_x_scalar(s0, v0, p, x_plane):
    """:func:`predictor.flight.crossing_time_x_scalar`."""
    if v0 == 0.0:
        return _NAN
    d = x_plane - s0
    if abs(p) < 1e-9:
        return d / v0
    arg = p * d / v0
    if arg <= -1.0:
        return _NAN
    return math.log1p(arg) / p


@njit(cache=True)
def propagate_scalar(pos, vel, px, pz, qz, t, out_s, out_v):
    """:func:`predictor.flight.propagate_scalar` into out_s, out_v (3,)."""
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
    s0 = pos[0] + vel[0] * phx
    s1 = pos[1] + vel[1] * phx
    s2 = pos[2] + vel[2] * phz + qz * psz
    v0 = vel[0] * ex
    v1 = vel[1] * ex
    v2 = vel[2] * ez + qz * phz
    out_s[0], out_s[1], out_s[2] = s0, s1, s2
    out_v[0], out_v[1], out_v[2] = v0, v1, v2


# ---- the Magnus closed form (predictor.spin) ---------------------------------------------------------------------
@njit(cache=True)
def _rphi(p, t):
    return t if abs(p) < 1e-12 else math.expm1(p * t) / p


@njit(cache=True)
def _rpsi(p, t):
    return 0.5 * t * t if abs(p) < 1e-6 else (math.expm1(p * t) - p * t) / (p * p)


@njit(cache=True)
def magnus_terms(v0, p, q_z, m, mt):
    """:class:`predictor.spin.MagnusTerms` into the complex array mt (10,): [active, p, lam, u (3), g (3), 0],
    with vp, gp (the real parts' companions) in mt[10:16] as complex numbers with 0 imaginary parts."""
    m0, m1, m2 = m[0], m[1], m[2]
    w = math.sqrt(m0 * m0 + m1 * m1 + m2 * m2)
    active = w > 1e-9
    mt[0] = 1.0 if active else 0.0
    mt[1] = p
    if not active:
        return
    n0, n1, n2 = m0 / w, m1 / w, m2 / w
    a0, a1, a2 = v0[0], v0[1], v0[2]
    gz = q_z
    vpar = a0 * n0 + a1 * n1 + a2 * n2
    gpar = gz * n2
    vp0, vp1, vp2 = a0 - vpar * n0, a1 - vpar * n1, a2 - vpar * n2
    gp0, gp1, gp2 = -gpar * n0, -gpar * n1, gz - gpar * n2
    mt[2] = complex(p, w)
    mt[3] = complex(vp0, n2 * a1 - n1 * a2)
    mt[4] = complex(vp1, n0 * a2 - n2 * a0)
    mt[5] = complex(vp2, n1 * a0 - n0 * a1)
    mt[6] = complex(gp0, -n1 * gz)
    mt[7] = complex(gp1, n0 * gz)
    mt[8] = complex(gp2, 0.0)
    mt[10], mt[11], mt[12] = vp0, vp1, vp2
    mt[13], mt[14], mt[15] = gp0, gp1, gp2


@njit(cache=True)
def _mt_scalars(mt, t):
    lam = mt[2]
    p = mt[1].real
    e = cmath.exp(lam * t)
    cphi = (e - 1.0) / lam
    ep = math.exp(p * t)
    if abs(p) < 1e-6:
        return e, cphi, (cphi - t) / lam, ep, t, 0.5 * t * t
    rphi = (ep - 1.0) / p
    return e, cphi, (cphi - t) / lam, ep, rphi, (rphi - t) / p


@njit(cache=True)
def mt_both(mt, t, axis):
    """:meth:`predictor.spin.MagnusTerms.both`."""
    if mt[0].real == 0.0:
        return 0.0, 0.0
    e, cphi, cpsi, ep, rphi, rpsi = _mt_scalars(mt, t)
    u, g, vp, gp = mt[3 + axis], mt[6 + axis], mt[10 + axis].real, mt[13 + axis].real
    return (
        (cphi * u).real - rphi * vp + (cpsi * g).real - rpsi * gp,
        (e * u).real - ep * vp + (cphi * g).real - rphi * gp,
    )


@njit(cache=True)
def propagate_spin_scalar(pos, vel, px, pz, qz, mt, t, out_s, out_v):
    """:func:`predictor.spin.propagate_spin_scalar` with the launch's terms mt (:func:`magnus_terms`)."""
    ex, ez = math.exp(px * t), math.exp(pz * t)
    fx, fz = _rphi(px, t), _rphi(pz, t)
    s0 = pos[0] + vel[0] * fx
    s1 = pos[1] + vel[1] * fx
    s2 = pos[2] + vel[2] * fz + qz * _rpsi(pz, t)
    v0 = vel[0] * ex
    v1 = vel[1] * ex
    v2 = vel[2] * ez + qz * fz
    if mt[0].real != 0.0:
        e, cphi, cpsi, ep, rphi, rpsi = _mt_scalars(mt, t)
        ds = np.empty(3)
        dv = np.empty(3)
        for k in range(3):
            u, g, vp, gp = mt[3 + k], mt[6 + k], mt[10 + k].real, mt[13 + k].real
            ds[k] = (cphi * u).real - rphi * vp + (cpsi * g).real - rpsi * gp
            dv[k] = (e * u).real - ep * vp + (cphi * g).real - rphi * gp
        s0, s1, s2 = s0 + ds[0], s1 + ds[1], s2 + ds[2]
        v0, v1, v2 = v0 + dv[0], v1 + dv[1], v2 + dv[2]
    out_s[0], out_s[1], out_s[2] = s0, s1, s2
    out_v[0], out_v[1], out_v[2] = v0, v1, v2


@njit(cache=True)
def _fdf(kind, mt, s0, v0, pp, qz, target, t):
    """The root searches' f and df/dt: kind 0 the height above the contact (collision_time_spin's), 1 the distance
    still to go to the plane x = target (crossing_time_spin's)."""
    if kind == 0:
        ds, dv = mt_both(mt, t, 2)
        ph = _rphi(pp, t)
        return s0 + v0 * ph + qz * _rpsi(pp, t) + ds - target, v0 * math.exp(pp * t) + qz * ph + dv
    ds, dv = mt_both(mt, t, 0)
    return target - (s0 + v0 * _rphi(pp, t) + ds), -(v0 * math.exp(pp * t) + dv)


@njit(cache=True)
def _root(kind, mt, s0, v0, pp, qz, target, t0, t_max, f0):
    """:func:`predictor.spin._root` (step 0.02 s, Newton tolerance 1e-8 s) for the f of :func:`_fdf`."""
    step = 0.02
    tol = 1e-8
    if not f0 > 0.0:
        return _NAN
    a, b = 0.0, _NAN
    have_fb = False
    fb0, fb1 = 0.0, 0.0
    if not math.isnan(t0) and 0.0 < t0 <= t_max:
        t = t0
        ft0, ft1 = _fdf(kind, mt, s0, v0, pp, qz, target, t0)
        for _ in range(50):
            if ft0 <= 0.0:
                b, fb0, fb1, have_fb = t, ft0, ft1, True
                break
            a = t
            if not ft1 < 0.0:
                break
            tn = t - ft0 / ft1
            if tn - t < tol:
                return tn
            if tn - t > step or tn > t_max:
                break
            t = tn
            ft0, ft1 = _fdf(kind, mt, s0, v0, pp, qz, target, tn)
    if math.isnan(b):
        t = a
        while True:
            if t >= t_max:
                return _NAN
            tn = min(t + step, t_max)
            ft0, ft1 = _fdf(kind, mt, s0, v0, pp, qz, target, tn)
            if ft0 <= 0.0:
                a, b, fb0, fb1, have_fb = t, tn, ft0, ft1, True
                break
            t = tn
    t = b
    for _ in range(50):
        if have_fb:
            f, d = fb0, fb1
            have_fb = False
        else:
            f, d = _fdf(kind, mt, s0, v0, pp, qz, target, t)
        if f > 0.0:
            a = t
        else:
            b = t
        tn = t - f / d if d != 0.0 else 0.5 * (a + b)
        if not (a < tn < b):
            tn = 0.5 * (a + b)
        elif abs(tn - t) < tol:
            return tn
        if b - a < 1e-12:
            return tn
        t = tn
    return t


@njit(cache=True)
def collision_time_spin(pos, vel, px, pz, qz, mt, r, t_max, guess):
    """:func:`predictor.spin.collision_time_spin` with the launch's terms mt."""
    return _root(0, mt, pos[2], vel[2], pz, qz, r, guess, t_max, pos[2] - r)


@njit(cache=True)
def crossing_time_spin(pos, vel, px, qz, mt, x_plane, t_max, guess):
    """:func:`predictor.spin.crossing_time_spin` with the launch's terms mt."""
    return _root(1, mt, pos[0], vel[0], px, qz, x_plane, guess, t_max, x_plane - pos[0])


@njit(cache=True)
def table_rebound(vx, vy, vz, wx, wy, wz, eta_z, mu, e_t, out):
    """:func:`predictor.spin.table_rebound` into out (6,): velocity [m/s], spin [rad/s]."""
    r = _R
    alpha = SHELL_INERTIA
    sx, sy = vx - r * wy, vy + r * wx
    s = math.hypot(sx, sy)
    jn = (1.0 - eta_z) * abs(vz)
    px = py = 0.0
    if s > 0.0:
        k = min(mu * jn, (1.0 + e_t) * alpha / (1.0 + alpha) * s) / s
        px, py = -k * sx, -k * sy
    out[0], out[1], out[2] = vx + px, vy + py, eta_z * vz
    out[3], out[4], out[5] = wx + py / (alpha * r), wy - px / (alpha * r), wz


# ---- small linear algebra ------------------------------------------------------------------------------------------
@njit(cache=True)
def _matmul(A, B):
    n, k = A.shape
    m = B.shape[1]
    C = np.zeros((n, m))
    for i in range(n):
        for j in range(m):
            acc = 0.0
            for q in range(k):
                acc += A[i, q] * B[q, j]
            C[i, j] = acc
    return C


@njit(cache=True)
def _fpft(F, P):
    """F P F^T."""
    return _matmul(_matmul(F, P), F.T.copy())


@njit(cache=True)
def _adj3(M):
    a, b, c = M[0, 0], M[0, 1], M[0, 2]
    d, e, f = M[1, 0], M[1, 1], M[1, 2]
    g, h, i = M[2, 0], M[2, 1], M[2, 2]
    A, B, C = e * i - f * h, f * g - d * i, d * h - e * g
    adj = np.empty((3, 3))
    adj[0, 0], adj[0, 1], adj[0, 2] = A, c * h - b * i, b * f - c * e
    adj[1, 0], adj[1, 1], adj[1, 2] = B, a * i - c * g, c * d - a * f
    adj[2, 0], adj[2, 1], adj[2, 2] = C, b * g - a * h, a * e - b * d
    return adj, a * A + b * B + c * C


@njit(cache=True)
def _innovation(x, P, z0, z1, z2, r):
    """(nu (3,), S^-1 (3, 3), det S, nis): :func:`predictor.filters.spin._innovation`."""
    M = P[0:3, 0:3].copy()
    M[0, 0] += r
    M[1, 1] += r
    M[2, 2] += r
    adj, det = _adj3(M)
    rr = 1.0 / det
    Si = adj * rr
    n0, n1, n2 = z0 - x[0], z1 - x[1], z2 - x[2]
    nis = (
        n0 * (Si[0, 0] * n0 + Si[0, 1] * n1 + Si[0, 2] * n2)
        + n1 * (Si[1, 0] * n0 + Si[1, 1] * n1 + Si[1, 2] * n2)
        + n2 * (Si[2, 0] * n0 + Si[2, 1] * n1 + Si[2, 2] * n2)
    )
    nu = np.empty(3)
    nu[0], nu[1], nu[2] = n0, n1, n2
    return nu, Si, det, nis


# ---- the spin filter (predictor.filters.spin.SpinFilter) ---------------------------------------------------------
@njit(cache=True)
def spin_propagate(F, C, x, P, dt, after, qa):
    """SpinFilter._propagate (with _accel, the maps' linear model): (x, P) over dt."""
    if after:
        px, pz, qz = F[F_AFTER], F[F_AFTER + 1], F[F_AFTER + 2]
    else:
        px, pz, qz = F[F_BEFORE], F[F_BEFORE + 1], F[F_BEFORE + 2]
    vx, vy, vz, mx, my, mz, d = x[3], x[4], x[5], x[6], x[7], x[8], x[9]
    jac_sc = 0.0
    inv_vref = F[F_INV_VREF]
    if not after and inv_vref != 0.0:
        sp = math.sqrt(vx * vx + vy * vy + vz * vz)
        r = sp * inv_vref
        sc = 0.5 if r < 0.5 else (2.0 if r > 2.0 else r)
        px, pz = px * sc, pz * sc
        if 0.5 < r < 2.0 and sp > 0.0:
            jac_sc = 1.0 / (sp * sp)
    ax, ay, az = px + d, px + d, pz + d
    a0 = ax * vx + my * vz - mz * vy
    a1 = ay * vy + mz * vx - mx * vz
    a2 = az * vz + mx * vy - my * vx + qz
    A = np.empty((3, 3))
    if jac_sc != 0.0:
        p0, p1, p2 = px * vx, px * vy, pz * vz
        A[0, 0], A[0, 1], A[0, 2] = ax + p0 * vx * jac_sc, -mz + p0 * vy * jac_sc, my + p0 * vz * jac_sc
        A[1, 0], A[1, 1], A[1, 2] = mz + p1 * vx * jac_sc, ay + p1 * vy * jac_sc, -mx + p1 * vz * jac_sc
        A[2, 0], A[2, 1], A[2, 2] = -my + p2 * vx * jac_sc, mx + p2 * vy * jac_sc, az + p2 * vz * jac_sc
    else:
        A[0, 0], A[0, 1], A[0, 2] = ax, -mz, my
        A[1, 0], A[1, 1], A[1, 2] = mz, ay, -mx
        A[2, 0], A[2, 1], A[2, 2] = -my, mx, az
    j0 = A[0, 0] * a0 + A[0, 1] * a1 + A[0, 2] * a2
    j1 = A[1, 0] * a0 + A[1, 1] * a1 + A[1, 2] * a2
    j2 = A[2, 0] * a0 + A[2, 1] * a1 + A[2, 2] * a2
    dt2 = dt * dt
    h2, h3 = 0.5 * dt2, dt2 * dt / 6.0
    xn = x.copy()
    xn[0] = x[0] + vx * dt + a0 * h2 + j0 * h3
    xn[1] = x[1] + vy * dt + a1 * h2 + j1 * h3
    xn[2] = x[2] + vz * dt + a2 * h2 + j2 * h3
    xn[3] = vx + a0 * dt + j0 * h2
    xn[4] = vy + a1 * dt + j1 * h2
    xn[5] = vz + a2 * dt + j2 * h2
    J = np.zeros((10, 10))
    for i in range(3):
        J[i, i + 3] = 1.0
        for k in range(3):
            J[3 + i, 3 + k] = A[i, k]
    J[3, 6], J[3, 7], J[3, 8], J[3, 9] = 0.0, vz, -vy, vx
    J[4, 6], J[4, 7], J[4, 8], J[4, 9] = -vz, 0.0, vx, vy
    J[5, 6], J[5, 7], J[5, 8], J[5, 9] = vy, -vx, 0.0, vz
    M = J * h2
    for i in range(10):
        M[i, i] += dt
    Fm = _matmul(J, M)
    for i in range(10):
        Fm[i, i] += 1.0
    Pn = _fpft(Fm, P)
    c0, c1, c2 = qa * dt2 * dt / 3.0, qa * dt2 / 2.0, qa * dt
    for i in range(3):
        Pn[i, i] += c0
        Pn[i, i + 3] += c1
        Pn[i + 3, i] += c1
        Pn[i + 3, i + 3] += c2
        Pn[i + 6, i + 6] += dt * C[C_SPIN_Q]
    Pn[9, 9] += dt * C[C_DRAG_Q]
    return xn, Pn


@njit(cache=True)
def spin_bounce(F, C, x, P):
    """SpinFilter._bounce: the state and covariance just after the rebound (finite-difference Jacobian)."""
    km = C[C_KM]
    eta_z, mu, e_t = F[F_ETA_Z], C[C_MU], C[C_ET]
    y0 = x[3:9].copy()
    f0 = np.empty(6)
    table_rebound(y0[0], y0[1], y0[2], y0[3] / km, y0[4] / km, y0[5] / km, eta_z, mu, e_t, f0)
    for k in range(3, 6):
        f0[k] = f0[k] * km
    G = np.zeros((6, 6))
    fd = np.empty(6)
    for i in range(6):
        h = 1e-6 * max(1.0, abs(y0[i]))
        dy = y0.copy()
        dy[i] += h
        table_rebound(dy[0], dy[1], dy[2], dy[3] / km, dy[4] / km, dy[5] / km, eta_z, mu, e_t, fd)
        for k in range(3, 6):
            fd[k] = fd[k] * km
        for k in range(6):
            G[k, i] = (fd[k] - f0[k]) / h
    T = np.eye(10)
    T[3:9, 3:9] = G
    xb = x.copy()
    xb[3:9] = f0
    return xb, _fpft(T, P)


@njit(cache=True)
def _prior_terms(F, C):
    """(log det prior_m, s_w) of SpinFilter._prior_terms, cached in F."""
    if F[F_PLD_OK] == 0.0:
        pm = F[F_PRIOR_M : F_PRIOR_M + 9].copy().reshape(3, 3)
        F[F_PLD_M] = np.linalg.slogdet(pm)[1]
        if F[F_ALONG_SET] != 0.0:
            u = F[F_AX : F_AX + 3]
            acc = 0.0
            for j in range(3):  # (u @ prior_m) @ u
                col = 0.0
                for i in range(3):
                    col += u[i] * pm[i, j]
                acc += col * u[j]
            F[F_PLD_SW] = acc
        else:
            F[F_PLD_SW] = _NAN
        F[F_PLD_OK] = 1.0
    return F[F_PLD_M], F[F_PLD_SW]


@njit(cache=True)
def spin_nested(F, C, lbf, cs, okc):
    """SpinFilter.nested: for the blocks (spin, drag, both, along, along_drag) the log Bayes factors into lbf (5,),
    the c vectors into cs (5, 4), okc (5,) 1 where c exists."""
    x = F[F_X : F_X + 10]
    P = F[F_P : F_P + 100].reshape(10, 10)
    b00, b01, b02, b03 = P[6, 6], P[6, 7], P[6, 8], P[6, 9]
    b10, b11, b12, b13 = P[7, 6], P[7, 7], P[7, 8], P[7, 9]
    b20, b21, b22, b23 = P[8, 6], P[8, 7], P[8, 8], P[8, 9]
    b30, b31, b32, c = P[9, 6], P[9, 7], P[9, 8], P[9, 9]
    m0, m1, m2, d = x[6], x[7], x[8], x[9]
    ld_d = C[C_LD_D]
    for k in range(5):
        lbf[k] = -math.inf
        okc[k] = 0.0
        for j in range(4):
            cs[k, j] = 0.0
    if c > 0.0:
        lbf[1] = -0.5 * d * d / c - 0.5 * (math.log(c) - ld_d)
        cs[1, 3] = d / c
        okc[1] = 1.0
    M = np.empty((3, 3))
    M[0, 0], M[0, 1], M[0, 2] = b00, b01, b02
    M[1, 0], M[1, 1], M[1, 2] = b10, b11, b12
    M[2, 0], M[2, 1], M[2, 2] = b20, b21, b22
    adj, det = _adj3(M)
    if det > 0.0:
        Ai = adj / det
        y0 = Ai[0, 0] * m0 + Ai[0, 1] * m1 + Ai[0, 2] * m2
        y1 = Ai[1, 0] * m0 + Ai[1, 1] * m1 + Ai[1, 2] * m2
        y2 = Ai[2, 0] * m0 + Ai[2, 1] * m1 + Ai[2, 2] * m2
        q = m0 * y0 + m1 * y1 + m2 * y2
        ld = math.log(det)
        ld_m, _ = _prior_terms(F, C)
        lbf[0] = -0.5 * q - 0.5 * (ld - ld_m)
        cs[0, 0], cs[0, 1], cs[0, 2] = y0, y1, y2
        okc[0] = 1.0
        bv0, bv1, bv2 = b30, b31, b32
        A0 = Ai[0, 0] * bv0 + Ai[0, 1] * bv1 + Ai[0, 2] * bv2
        A1 = Ai[1, 0] * bv0 + Ai[1, 1] * bv1 + Ai[1, 2] * bv2
        A2 = Ai[2, 0] * bv0 + Ai[2, 1] * bv1 + Ai[2, 2] * bv2
        sc = c - (bv0 * A0 + bv1 * A1 + bv2 * A2)
        if sc > 0.0:
            rr = (d - (bv0 * y0 + bv1 * y1 + bv2 * y2)) / sc
            lbf[2] = -0.5 * (q + rr * rr * sc) - 0.5 * (ld + math.log(sc) - (ld_m + ld_d))
            cs[2, 0], cs[2, 1], cs[2, 2], cs[2, 3] = y0 - A0 * rr, y1 - A1 * rr, y2 - A2 * rr, rr
            okc[2] = 1.0
    if F[F_ALONG_SET] != 0.0:
        u0, u1, u2 = F[F_AX], F[F_AX + 1], F[F_AX + 2]
        Bu0 = b00 * u0 + b01 * u1 + b02 * u2
        Bu1 = b10 * u0 + b11 * u1 + b12 * u2
        Bu2 = b20 * u0 + b21 * u1 + b22 * u2
        Bu3 = b30 * u0 + b31 * u1 + b32 * u2
        S = u0 * Bu0 + u1 * Bu1 + u2 * Bu2
        mu = u0 * m0 + u1 * m1 + u2 * m2
        _, s_w = _prior_terms(F, C)
        s_n = (C[C_SPIN_ALONG] * C[C_KM]) ** 2
        if S > 0.0 and s_w > s_n:
            lam = 1.0 / s_n - 1.0 / s_w
            gg = 1.0 + lam * S
            half_log_ratio = 0.5 * math.log(s_w / s_n)
            lb = half_log_ratio - 0.5 * math.log(gg) - 0.5 * lam * mu * mu / gg
            kk = lam / gg
            lbf[3] = lb
            cs[3, 0], cs[3, 1], cs[3, 2] = u0 * kk * mu, u1 * kk * mu, u2 * kk * mu
            okc[3] = 1.0
            c2 = c - kk * Bu3 * Bu3
            if c2 > 0.0:
                d2 = d - kk * Bu3 * mu
                e2 = d2 / c2
                s = kk * (mu - Bu3 * e2)
                lbf[4] = lb - 0.5 * d2 * d2 / c2 - 0.5 * (math.log(c2) - ld_d)
                cs[4, 0], cs[4, 1], cs[4, 2], cs[4, 3] = u0 * s, u1 * s, u2 * s, e2
                okc[4] = 1.0


@njit(cache=True)
def _apply_c(x, P, cv):
    """x - P[:, 6:10] @ cv."""
    out = np.empty(10)
    for i in range(10):
        out[i] = x[i] - (P[i, 6] * cv[0] + P[i, 7] * cv[1] + P[i, 8] * cv[2] + P[i, 9] * cv[3])
    return out


@njit(cache=True)
def cork_log_odds(F, C):
    """SpinFilter.corkscrew_log_odds."""
    if C[C_SHAPE] != 0.0 or F[F_ALONG_SET] == 0.0:
        return -math.inf
    lbf = np.empty(5)
    cs = np.empty((5, 4))
    okc = np.empty(5)
    spin_nested(F, C, lbf, cs, okc)
    return lbf[3] + C[C_ALONG_LP]


@njit(cache=True)
def _cork_decided(F, C):
    """SpinFilter._corkscrew_decided: the state and covariance a bounce starts from."""
    x = F[F_X : F_X + 10].copy()
    P = F[F_P : F_P + 100].copy().reshape(10, 10)
    if C[C_SHAPE] != 0.0 or F[F_ALONG_SET] == 0.0:
        return x, P
    code = F[F_CORK]
    narrow = cork_log_odds(F, C) > 0.0 if code == 0.0 else code == 1.0
    if not narrow:
        return x, P
    lbf = np.empty(5)
    cs = np.empty((5, 4))
    okc = np.empty(5)
    spin_nested(F, C, lbf, cs, okc)
    xs = _apply_c(x, P, cs[3]) if okc[3] != 0.0 else x.copy()
    u0, u1, u2 = F[F_AX], F[F_AX + 1], F[F_AX + 2]
    ph = np.empty(10)
    for i in range(10):
        ph[i] = P[i, 6] * u0 + P[i, 7] * u1 + P[i, 8] * u2
    S = u0 * ph[6] + u1 * ph[7] + u2 * ph[8]
    _, s_w = _prior_terms(F, C)
    s_n = (C[C_SPIN_ALONG] * C[C_KM]) ** 2
    if not (S > 0.0 and s_w > s_n):
        return xs, P  # (the reference fails here: the narrow prior does not narrow)
    lam = 1.0 / s_n - 1.0 / s_w
    gg = 1.0 + lam * S
    k = ph * (lam / gg)
    Ps = P.copy()
    for i in range(10):
        for j in range(10):
            Ps[i, j] = P[i, j] - k[i] * ph[j]
    return xs, 0.5 * (Ps + Ps.T)


@njit(cache=True)
def _spin_init(F, C, t, z0, z1, z2):
    F[F_T] = t
    x = F[F_X : F_X + 10]
    x[:] = 0.0
    x[0], x[1], x[2] = z0, z1, z2
    P = F[F_P : F_P + 100]
    P[:] = 0.0
    for i in range(3):
        P[11 * i] = C[C_R]
        P[11 * (i + 3)] = C[C_VV0]
        P[11 * (i + 6)] = C[C_M0]
    P[99] = C[C_DD0]
    pm = F[F_PRIOR_M : F_PRIOR_M + 9]
    for i in range(3):
        for j in range(3):
            pm[3 * i + j] = P[11 * (i + 6) + (j - i)]
    F[F_PLD_OK] = 0.0


@njit(cache=True)
def spin_update(F, C, t, z0, z1, z2):
    """SpinFilter.update on the state F: fold in a frame; False if gated as an outlier."""
    if math.isnan(F[F_T]):
        _spin_init(F, C, t, z0, z1, z2)
        F[F_NFRAMES] = 1.0
        return True
    R = C[C_R]
    told = F[F_T]
    dt = t - told
    bounced = F[F_BOUNCED] != 0.0
    x0 = F[F_X : F_X + 10].copy()
    P0 = F[F_P : F_P + 100].copy().reshape(10, 10)
    x, P = spin_propagate(F, C, x0, P0, dt, bounced, C[C_QA])
    alt = False
    t_alt = 0.0
    xb = x
    Pb = P
    if not bounced and x[2] < _R + 0.05:
        # linear_params(self.x, False)
        px, pz, qz = F[F_BEFORE], F[F_BEFORE + 1], F[F_BEFORE + 2]
        sc = 1.0
        if F[F_INV_VREF] != 0.0:
            vv = x0[3] * x0[3] + x0[4] * x0[4] + x0[5] * x0[5]
            sc = min(max(math.sqrt(vv) * F[F_INV_VREF], 0.5), 2.0)
        l0, l1, l2 = px * sc + x0[9], pz * sc + x0[9], qz
        tc = collision_time_scalar(x0[2], x0[5], l1, l2, _R)
        if x0[6] != 0.0 or x0[7] != 0.0 or x0[8] != 0.0:
            mt = np.zeros(16, dtype=np.complex128)
            magnus_terms(x0[3:6], l0, l2, x0[6:9], mt)
            tc = collision_time_spin(x0[0:3], x0[3:6], l0, l1, l2, mt, _R, dt + 0.02, tc)
        if math.isnan(tc) and contact_now(x0[2], x0[5], _R):
            tc = 0.0
        if not math.isnan(tc) and tc <= dt:
            xs, Ps = _cork_decided(F, C)
            xc, Pc = spin_propagate(F, C, xs, Ps, tc, False, C[C_QA])
            if abs(xc[0]) <= _HL and abs(xc[1]) <= _HW:
                xb, Pb = spin_bounce(F, C, xc, Pc)
                xb, Pb = spin_propagate(F, C, xb, Pb, dt - tc, True, C[C_QA] + C[C_QBOUNCE])
                alt = True
                t_alt = told + tc
    nu, Si, det, nis = _innovation(x, P, z0, z1, z2, R)
    bounced_now = False
    if alt:
        nu_b, Si_b, det_b, nis_b = _innovation(xb, Pb, z0, z1, z2, R)
        if nis_b < nis or x[2] < _R - 3.0 * math.sqrt(P[2, 2] + R):
            x, P, nu, Si, det, nis, bounced_now = xb, Pb, nu_b, Si_b, det_b, nis_b, True
    if F[F_NFRAMES] >= 3.0 and nis > C[C_GATE]:
        F[F_LOGLIK_G] += -0.5 * (nis + math.log(det) + _LOG2PI3)
        F[F_NOUT] += 1.0
        F[F_CONSEC] += 1.0
        if F[F_CONSEC] >= C[C_MAXOUT]:
            keep_v = x[3:6].copy()
            _spin_init(F, C, t, z0, z1, z2)
            F[F_X + 3 : F_X + 6] = keep_v
            F[F_CONSEC] = 0.0
            if bounced_now:
                F[F_BOUNCED], F[F_BOUNCE_T] = 1.0, t_alt
        return False
    F[F_CONSEC] = 0.0
    if F[F_NFRAMES] >= 3.0:
        F[F_LOGLIK] += -0.5 * (nis + math.log(det) + _LOG2PI3)
    K = _matmul(P[:, 0:3].copy(), Si)
    xn = F[F_X : F_X + 10]
    for i in range(10):
        xn[i] = x[i] + (K[i, 0] * nu[0] + K[i, 1] * nu[1] + K[i, 2] * nu[2])
    KP = _matmul(K, P[0:3, :].copy())
    Pn = P - KP
    Pn = Pn + Pn.T
    Pn *= 0.5
    F[F_P : F_P + 100] = Pn.reshape(100)
    F[F_T] = t
    F[F_NFRAMES] += 1.0
    if F[F_NFRAMES] == 3.0 and not (F[F_BOUNCED] != 0.0):
        _shape_spin_prior(F, C)
    if bounced_now:
        F[F_BOUNCED], F[F_BOUNCE_T] = 1.0, t_alt
    return True


@njit(cache=True)
def _shape_spin_prior(F, C):
    """SpinFilter._shape_spin_prior."""
    vx, vy = F[F_X + 3], F[F_X + 4]
    sp = math.hypot(vx, vy)
    F[F_PLD_OK] = 0.0
    if sp < 0.5:
        F[F_ALONG_SET] = 0.0
        return
    u0, u1 = vx / sp, vy / sp
    F[F_ALONG_SET] = 1.0
    F[F_AX], F[F_AX + 1], F[F_AX + 2] = u0, u1, 0.0
    if C[C_SHAPE] == 0.0:
        return
    km = C[C_KM]
    a = (C[C_SPIN_SIGMA] * km) ** 2
    bcoef = (C[C_SPIN_ALONG] * km) ** 2 - a
    u = (u0, u1, 0.0)
    P = F[F_P : F_P + 100].reshape(10, 10)
    for i in range(6, 9):
        for j in range(10):
            P[i, j] = 0.0
            P[j, i] = 0.0
    for i in range(3):
        for j in range(3):
            v = (a if i == j else 0.0) + bcoef * (u[i] * u[j])
            P[6 + i, 6 + j] = v
            F[F_PRIOR_M + 3 * i + j] = v


# ---- the per-axis filter (predictor.filters.kalman.BallFilter) ---------------------------------------------------
@njit(cache=True)
def _transition(p, dt):
    if abs(p) < 1e-9:
        return 1.0, dt, 0.5 * dt * dt
    e = math.exp(p * dt)
    phi = (e - 1.0) / p
    return e, phi, (phi - dt) / p


@njit(cache=True)
def ball_propagate(B, C, x, P, dt, after, qa):
    """BallFilter._propagate: x (7,), P (12,) = x (3), y (3), z (6) over dt."""
    if after:
        px, pz, qz = B[B_PA], B[B_PA + 1], B[B_PA + 2]
    else:
        px, pz, qz = B[B_PB], B[B_PB + 1], B[B_PB + 2]
    if not after and B[B_INV_VREF] != 0.0:
        sc = math.sqrt(x[3] * x[3] + x[4] * x[4] + x[5] * x[5]) * B[B_INV_VREF]
        if sc > 0.0:
            sc = 0.5 if sc < 0.5 else (2.0 if sc > 2.0 else sc)
            px, pz = px * sc, pz * sc
    xs = x.copy()
    Ps = P.copy()
    dt2 = dt * dt
    e, phi, psi = _transition(px, dt)
    for k in range(2):
        s, v = x[k], x[k + 3]
        P00, P01, P11 = P[3 * k], P[3 * k + 1], P[3 * k + 2]
        xs[k] = s + phi * v + 0.0 * psi
        xs[k + 3] = e * v + 0.0 * phi
        a00 = P00 + 2.0 * phi * P01 + phi * phi * P11
        a01 = e * (P01 + phi * P11)
        a11 = e * e * P11
        Ps[3 * k] = a00 + qa * dt2 * dt / 3.0
        Ps[3 * k + 1] = a01 + qa * dt2 / 2.0
        Ps[3 * k + 2] = a11 + qa * dt
    e, phi, psi = _transition(pz, dt)
    a, c01, c02, d, f, g = P[6], P[7], P[8], P[9], P[10], P[11]
    r00 = a + phi * c01 + psi * c02
    r01 = c01 + phi * d + psi * f
    r02 = c02 + phi * f + psi * g
    r11 = e * d + phi * f
    r12 = e * f + phi * g
    b = x[6]
    xs[2] = x[2] + phi * x[5] + psi * (qz + b)
    xs[5] = e * x[5] + phi * (qz + b)
    Ps[6] = r00 + phi * r01 + psi * r02 + qa * dt2 * dt / 3.0
    Ps[7] = e * r01 + phi * r02 + qa * dt2 / 2.0
    Ps[8] = r02
    Ps[9] = e * r11 + phi * r12 + qa * dt
    Ps[10] = r12
    Ps[11] = g + C[CB_QB] * dt
    return xs, Ps


@njit(cache=True)
def _ball_fresh_P(C, P):
    r2, vv = C[CB_R2], C[CB_VV]
    P[0], P[1], P[2] = r2, 0.0, vv
    P[3], P[4], P[5] = r2, 0.0, vv
    P[6], P[7], P[8], P[9], P[10], P[11] = r2, 0.0, 0.0, vv, 0.0, C[CB_ZA2]


@njit(cache=True)
def ball_update(B, C, t, z0, z1, z2):
    """BallFilter.update on the state B; False if gated as an outlier."""
    xv = B[B_X : B_X + 7]
    Pv = B[B_P : B_P + 12]
    if math.isnan(B[B_T]):
        B[B_T] = t
        xv[:] = 0.0
        xv[0], xv[1], xv[2] = z0, z1, z2
        _ball_fresh_P(C, Pv)
        B[B_NFRAMES] = 1.0
        return True
    r2 = C[CB_R2]
    told = B[B_T]
    bounced = B[B_BOUNCED] != 0.0
    x0 = xv.copy()
    P0 = Pv.copy()
    x, P = ball_propagate(B, C, x0, P0, t - told, bounced, C[CB_QA])
    can_bounce = False
    tcol = 0.0
    xb, Pb = x, P
    if not bounced:
        qz, pz = B[B_PB + 2], B[B_PB + 1]
        dt = t - told
        if not (x0[2] - _R > max(-x0[5], 0.0) * dt + 0.5 * (abs(qz) + 5.0) * dt * dt + 0.01):
            tc = collision_time_scalar(x0[2], x0[5], pz, qz, _R)
            if math.isnan(tc) and contact_now(x0[2], x0[5], _R):
                tc = 0.0
            if not (math.isnan(tc) or told + tc > t):
                xc, Pc = ball_propagate(B, C, x0, P0, (told + tc) - told, False, C[CB_QA])
                if not (abs(xc[0]) > _HL or abs(xc[1]) > _HW):
                    ex, ez = B[B_ETA], B[B_ETA + 1]
                    xc[3] *= ex
                    xc[4] *= ex
                    xc[5] *= ez
                    xc[6] = 0.0
                    Pz = Pc.copy()
                    Pc[1], Pc[2] = Pz[1] * ex, Pz[2] * ex * ex
                    Pc[4], Pc[5] = Pz[4] * ex, Pz[5] * ex * ex
                    Pc[7], Pc[8], Pc[9], Pc[10], Pc[11] = Pz[7] * ez, 0.0, Pz[9] * ez * ez, 0.0, C[CB_ZA2]
                    xb, Pb = ball_propagate(B, C, xc, Pc, t - (told + tc), True, C[CB_QA] + C[CB_QBOUNCE])
                    can_bounce = True
                    tcol = told + tc
    nis = 0.0
    for k in range(3):
        nu = (z0, z1, z2)[k] - x[k]
        nis += nu * nu / (P[(0, 3, 6)[k]] + r2)
    bounced_now = False
    if can_bounce:
        nis_b = 0.0
        for k in range(3):
            nu = (z0, z1, z2)[k] - xb[k]
            nis_b += nu * nu / (Pb[(0, 3, 6)[k]] + r2)
        if nis_b < nis or x[2] < _R - 3.0 * math.sqrt(P[6] + r2):
            x, P, nis, bounced_now = xb, Pb, nis_b, True
    if B[B_NFRAMES] >= 3.0 and nis > C[CB_GATE]:
        B[B_NOUT] += 1.0
        B[B_CONSEC] += 1.0
        if B[B_CONSEC] >= C[CB_MAXOUT]:
            xv[:] = x
            B[B_T] = t
            _ball_fresh_P(C, Pv)
            xv[0], xv[1], xv[2] = z0, z1, z2
            xv[6] = 0.0
            B[B_CONSEC] = 0.0
            if bounced_now:
                B[B_BOUNCED], B[B_BOUNCE_T] = 1.0, tcol
        return False
    B[B_CONSEC] = 0.0
    if B[B_NFRAMES] >= 3.0:
        B[B_LOGLIK] += -0.5 * (nis + math.log((P[0] + r2) * (P[3] + r2) * (P[6] + r2)) + _LOG2PI3)
    zz = (z0, z1, z2)
    for k in range(2):
        P00, P01, P11 = P[3 * k], P[3 * k + 1], P[3 * k + 2]
        S = P00 + r2
        k0, k1 = P00 / S, P01 / S
        nu = zz[k] - x[k]
        x[k] += k0 * nu
        x[k + 3] += k1 * nu
        P[3 * k], P[3 * k + 1], P[3 * k + 2] = (1.0 - k0) * P00, (1.0 - k0) * P01, P11 - k1 * P01
    a, c01, c02, d, f, g = P[6], P[7], P[8], P[9], P[10], P[11]
    S = a + r2
    k0, k1, k2 = a / S, c01 / S, c02 / S
    nu = z2 - x[2]
    x[2] += k0 * nu
    x[5] += k1 * nu
    x[6] += k2 * nu
    P[6], P[7], P[8] = a - k0 * a, c01 - k0 * c01, c02 - k0 * c02
    P[9], P[10], P[11] = d - k1 * c01, f - k1 * c02, g - k2 * c02
    xv[:] = x
    Pv[:] = P
    B[B_T] = t
    if bounced_now:
        B[B_BOUNCED], B[B_BOUNCE_T] = 1.0, tcol
    B[B_NFRAMES] += 1.0
    return True


# ---- the predictor (predictor.methods.adaptive.SpinPredictor) ----------------------------------------------------
@njit(cache=True)
def _branch_weights(S):
    """SpinPredictor._branch_weights into S[P_BW:P_BW+2]; False without a branch."""
    Q = S[OFF_P:]
    if Q[P_HAS_BRANCH] == 0.0:
        return False
    F, G = S[OFF_F:OFF_G], S[OFF_G:OFF_B]
    base = Q[P_BASE]
    a = Q[P_LP_F] + F[F_LOGLIK] + F[F_LOGLIK_G] - base
    b = Q[P_LP_G] + G[F_LOGLIK] + G[F_LOGLIK_G] - base
    top = max(a, b)
    wa, wb = math.exp(a - top), math.exp(b - top)
    Q[P_BW], Q[P_BW + 1] = wa / (wa + wb), wb / (wa + wb)
    return True


@njit(cache=True)
def adaptive_state(S, C):
    """SpinPredictor.model_weights and _state into S (the weights, the mixture's t and state)."""
    Q = S[OFF_P:]
    F, G, B = S[OFF_F:OFF_G], S[OFF_G:OFF_B], S[OFF_B:OFF_P]
    w = Q[P_W : P_W + 7]
    x = F[F_X : F_X + 10]
    P = F[F_P : F_P + 100].reshape(10, 10)
    bounced = F[F_BOUNCED] != 0.0
    lbf = np.empty(5)
    cs = np.zeros((5, 4))
    okc = np.zeros(5)
    if bounced:
        w[:] = 0.0
        w[0] = 1.0
    else:
        spin_nested(F, C, lbf, cs, okc)
        base = F[F_LOGLIK]
        la = C[C_ALONG_LP]
        logp = np.empty(7)
        logp[0] = base
        logp[1] = base + lbf[0]
        logp[2] = base + lbf[1]
        logp[3] = base + lbf[2]
        logp[4] = base + lbf[3] + la
        logp[5] = base + lbf[4] + la
        logp[6] = B[B_LOGLIK] + C[C_PAPER_LP]
        top = logp[0]
        for k in range(1, 7):
            top = max(top, logp[k])
        tot = 0.0
        for k in range(7):
            w[k] = math.exp(logp[k] - top)
            tot += w[k]
        for k in range(7):
            w[k] = w[k] / tot
    Q[P_BW_OK] = 0.0
    xm = Q[P_XMIX : P_XMIX + 10]
    if bounced and _branch_weights(S):
        Q[P_BW_OK] = 1.0
        if G[F_BOUNCED] != 0.0:
            bw0, bw1 = Q[P_BW], Q[P_BW + 1]
            if G[F_T] == F[F_T]:
                Q[P_T0] = F[F_T]
                gx = G[F_X : F_X + 10]
                for i in range(10):
                    xm[i] = bw0 * x[i] + bw1 * gx[i]
            elif bw0 >= bw1:
                Q[P_T0] = F[F_T]
                xm[:] = x
            else:
                Q[P_T0] = G[F_T]
                xm[:] = G[F_X : F_X + 10]
            return
    wf = w[0]
    cv = np.zeros(4)
    for k in range(5):
        wk = w[1 + k]
        if wk > 1e-9:
            wf += wk
            for j in range(4):
                cv[j] = cv[j] + wk * cs[k, j]
    for i in range(10):
        xm[i] = wf * x[i] - (P[i, 6] * cv[0] + P[i, 7] * cv[1] + P[i, 8] * cv[2] + P[i, 9] * cv[3])
    wp = w[6]
    if wp > 1e-9:
        bx = B[B_X : B_X + 7]
        for i in range(6):
            xm[i] += wp * bx[i]
    Q[P_T0] = F[F_T]


@njit(cache=True)
def _adapt(S, C, W0, b0, W1, b1):
    """SpinPredictor._adapt (stacked maps): one Jacobi step from the mixture's estimate."""
    Q = S[OFF_P:]
    F, B = S[OFF_F:OFF_G], S[OFF_B:OFF_P]
    xm = Q[P_XMIX : P_XMIX + 10]
    pos, vel = xm[0:3], xm[3:6]
    cur = Q[P_PL : P_PL + 8]
    tv = crossing_time_x_scalar(pos[0], vel[0], cur[0], C[C_VPLANE])
    if math.isnan(tv):
        return
    sv = np.empty(3)
    vv = np.empty(3)
    propagate_scalar(pos, vel, cur[0], cur[1], cur[2], tv, sv, vv)
    vref = math.sqrt(vv[0] * vv[0] + vv[1] * vv[1] + vv[2] * vv[2])
    F[F_INV_VREF] = 1.0 / vref if vref > 0.0 else 0.0
    B[B_INV_VREF] = 1.0 / vref if (C[CB_SPEED_DRAG] != 0.0 and vref > 0.0) else 0.0
    # stacked_map_step
    tc = collision_time_scalar(sv[2], vv[2], cur[1], cur[2], _R)
    if math.isnan(tc):
        return
    s2 = np.empty(3)
    vin = np.empty(3)
    propagate_scalar(sv, vv, cur[0], cur[1], cur[2], tc, s2, vin)
    xin = np.empty(11)
    xin[0], xin[1], xin[2], xin[3], xin[4] = sv[1], sv[2], vv[0], vv[1], vv[2]
    xin[5], xin[6], xin[7] = vin[0], vin[1], vin[2]
    xin[8], xin[9], xin[10] = vin[0] * cur[6], vin[1] * cur[6], vin[2] * cur[7]
    H = W0.shape[1]
    hid = np.empty(H)
    for j in range(H):
        acc = 0.0
        for i in range(11):
            acc += xin[i] * W0[i, j]
        hid[j] = math.tanh(acc + b0[j])
    for k in range(8):
        acc = 0.0
        for j in range(H):
            acc += hid[j] * W1[j, k]
        v = acc + b1[k]
        cur[k] = min(max(v, C[C_LO + k]), C[C_HI + k])
    _apply_params(S)


@njit(cache=True)
def _apply_params(S):
    """SpinPredictor._apply: the parameters to the spin filter and the per-axis filter."""
    Q = S[OFF_P:]
    F, B = S[OFF_F:OFF_G], S[OFF_B:OFF_P]
    pl = Q[P_PL : P_PL + 8]
    F[F_BEFORE : F_BEFORE + 3] = pl[0:3]
    F[F_AFTER : F_AFTER + 3] = pl[3:6]
    F[F_ETA_Z] = pl[7]
    B[B_PB : B_PB + 3] = pl[0:3]
    B[B_PA : B_PA + 3] = pl[3:6]
    B[B_ETA], B[B_ETA + 1] = pl[6], pl[7]


@njit(cache=True)
def adaptive_update(S, C, W0, b0, W1, b1, t, z0, z1, z2):
    """SpinPredictor.update on the state S for an accepted frame (t [s], z [m]): the per-axis filter, the spin
    filter (and its corkscrew branch, split here at the bounce), the model weights and the mixture's state, and
    the adaptation through the stacked maps. Returns the spin filter's verdict (False: gated)."""
    Q = S[OFF_P:]
    F, G, B = S[OFF_F:OFF_G], S[OFF_G:OFF_B], S[OFF_B:OFF_P]
    ball_update(B, C, t, z0, z1, z2)
    snap = False
    if C[C_BRANCH] != 0.0 and F[F_BOUNCED] == 0.0 and F[F_ALONG_SET] != 0.0 and C[C_SHAPE] == 0.0:
        dt = t - F[F_T]
        if F[F_X + 2] + F[F_X + 5] * dt - 10.0 * dt * dt < _R + 0.1:
            snap = True
            snapF = F.copy()
    ok = spin_update(F, C, t, z0, z1, z2)
    if Q[P_HAS_BRANCH] != 0.0:
        spin_update(G, C, t, z0, z1, z2)
    elif snap and F[F_BOUNCED] != 0.0:
        G[:] = snapF
        lo = cork_log_odds(G, C)
        narrow = lo > 0.0
        G[F_CORK] = 2.0 if narrow else 1.0
        base = G[F_LOGLIK] + G[F_LOGLIK_G]
        spin_update(G, C, t, z0, z1, z2)
        Q[P_HAS_BRANCH] = 1.0
        Q[P_LP_F] = lo if narrow else 0.0
        Q[P_LP_G] = 0.0 if narrow else lo
        Q[P_BASE] = base
    adaptive_state(S, C)
    if ok and C[C_ADAPTIVE] != 0.0 and F[F_NFRAMES] >= C[C_MIN_FRAMES] and F[F_BOUNCED] == 0.0:
        _adapt(S, C, W0, b0, W1, b1)
    return ok


@njit(cache=True)
def spin_reported(F, C, out):
    """SpinFilter.spin_reported's sd into out (3,)."""
    km = C[C_KM]
    P = F[F_P : F_P + 100].reshape(10, 10)
    pm = F[F_PRIOR_M : F_PRIOR_M + 9].reshape(3, 3)
    for k in range(3):
        s = math.sqrt(max(P[6 + k, 6 + k], 0.0)) / km
        out[k] = s if s < 0.5 * (math.sqrt(max(pm[k, k], 0.0)) / km) else _NAN
    vx, vy = F[F_X + 3], F[F_X + 4]
    sp = math.hypot(vx, vy)
    if sp >= 0.5:
        u0, u1 = vx / sp, vy / sp
        qp = u0 * u0 * P[6, 6] + u0 * u1 * (P[6, 7] + P[7, 6]) + u1 * u1 * P[7, 7]
        qm = u0 * u0 * pm[0, 0] + u0 * u1 * (pm[0, 1] + pm[1, 0]) + u1 * u1 * pm[1, 1]
        post = math.sqrt(max(qp, 0.0)) / km
        prior = math.sqrt(max(qm, 0.0)) / km
        if post > min(0.5 * prior, C[C_SPIN_ALONG]):
            out[0 if abs(u0) >= abs(u1) else 1] = _NAN


# the codes of adaptive_predict's outcome (out[0])
R_OK, R_NO_BOUNCE, R_OFF_TABLE, R_PAST, R_NO_REACH, R_FLOOR = 0, 1, 2, 3, 4, 5


@njit(cache=True)
def adaptive_predict(S, C, hit_plane_x, floor_z, out):
    """SpinPredictor.predict's numbers (the estimate ready) into out (40,): [code, has_bounce, drag offset,
    p_spinning, spin w (3), spin sd (3), bounce t, pc (3), vin (3), vout (3), hit t, ph (3), vh (3), ms (3)]
    (the codes R_*); updates the root searches' guesses in S."""
    Q = S[OFF_P:]
    F = S[OFF_F:OFF_G]
    km = C[C_KM]
    xm = Q[P_XMIX : P_XMIX + 10]
    w = Q[P_W : P_W + 7]
    t0 = Q[P_T0]
    pos, vel, m = xm[0:3].copy(), xm[3:6].copy(), xm[6:9].copy()
    d = xm[9]
    out[:] = _NAN
    out[1] = 0.0
    out[2] = d
    out[3] = w[0] + w[2] + w[4] + w[5]
    for k in range(3):
        out[4 + k] = m[k] / km
    sd = out[7:10]
    spin_reported(F, C, sd)
    pl = Q[P_PL : P_PL + 8]
    mt = np.zeros(16, dtype=np.complex128)
    ps = np.empty(3)
    vs = np.empty(3)
    ms = np.empty(3)
    if F[F_BOUNCED] == 0.0:
        b0, b1, b2 = pl[0] + d, pl[1] + d, pl[2]
        if not math.isnan(Q[P_GUESS_TC]):
            guess = Q[P_GUESS_TC] - (t0 - Q[P_GUESS_FROM])
        else:
            guess = collision_time_scalar(pos[2], vel[2], b1, b2, _R)
        magnus_terms(vel, b0, b2, m, mt)
        tc = collision_time_spin(pos, vel, b0, b1, b2, mt, _R, 1.5, guess)
        if math.isnan(tc) and contact_now(pos[2], vel[2], _R):
            tc = 0.0
        if math.isnan(tc):
            Q[P_GUESS_TC] = _NAN
            out[0] = R_NO_BOUNCE
            return
        Q[P_GUESS_TC], Q[P_GUESS_FROM] = tc, t0
        pc = np.empty(3)
        vin = np.empty(3)
        propagate_spin_scalar(pos, vel, b0, b1, b2, mt, tc, pc, vin)
        out[11:14] = pc
        if not ((abs(pc[0]) <= _HL + _R) and (abs(pc[1]) <= _HW + _R)):
            out[0] = R_OFF_TABLE
            return
        reb = np.empty(6)
        table_rebound(vin[0], vin[1], vin[2], m[0] / km, m[1] / km, m[2] / km, pl[7], C[C_MU], C[C_ET], reb)
        out[1] = 1.0
        out[10] = t0 + tc
        out[14:17] = vin
        out[17:20] = reb[0:3]
        ts = t0 + tc
        ps[:] = pc
        vs[:] = reb[0:3]
        for k in range(3):
            ms[k] = reb[3 + k] * km
    else:
        ts = t0
        ps[:] = pos
        vs[:] = vel
        ms[:] = m
    a0, a1, a2 = pl[3] + d, pl[4] + d, pl[5]
    guess = crossing_time_x_scalar(ps[0], vs[0], a0, hit_plane_x)
    if not math.isnan(guess) and guess < 0.0:
        out[0] = R_PAST
        return
    if not math.isnan(Q[P_GUESS_HIT]) and Q[P_GUESS_HIT] > ts:
        guess = Q[P_GUESS_HIT] - ts
    mt[:] = 0.0
    magnus_terms(vs, a0, a2, ms, mt)
    th = crossing_time_spin(ps, vs, a0, a2, mt, hit_plane_x, 1.5, guess)
    Q[P_GUESS_HIT] = ts + th
    if math.isnan(th):
        out[0] = R_NO_REACH
        return
    ph = np.empty(3)
    vh = np.empty(3)
    propagate_spin_scalar(ps, vs, a0, a1, a2, mt, th, ph, vh)
    if ph[2] < floor_z + _R:
        out[0] = R_FLOOR
        return
    out[0] = R_OK
    out[20] = ts + th
    out[21:24] = ph
    out[24:27] = vh
    for k in range(3):
        out[27 + k] = ms[k] / km
