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
C_MAXITER, C_TOL = 48, 49  # the paper's adaptation (predictor.methods.paper.AdaptConfig)
C_H = 50  # the stacked maps' hidden units H (their weights: one flat array, :func:`pack_maps`)
C_SIZE = 52
# ---- the paper's predictor (predictor.methods.paper.ModelPredictor): the per-axis filter, then these ---------------
M_PL, M_NITER = BS, BS + 8  # the 8 parameters, the adaptation's iterations so far
M_SIZE = BS + 9

_LOG2PI3 = 3.0 * math.log(2.0 * math.pi)
_NAN = math.nan
_R = BALL_RADIUS
_HL, _HW = TABLE_HALF_LENGTH, TABLE_HALF_WIDTH


# Written for a short first compile: scalars, flat arrays (a 10 x 10 covariance is 100 entries, row-major) and
# loops; no array expressions, slices assigned, reshapes or LAPACK calls.


# ---- small helpers ------------------------------------------------------------------------------------------------
@njit(cache=True, no_cpython_wrapper=True)
def _put(dst, start, src, n):
    """dst[start:start + n] = src[0:n]."""
    for i in range(n):
        dst[start + i] = src[i]


@njit(cache=True, no_cpython_wrapper=True)
def _mm(A, B, n, k, m):
    """(n x k) @ (k x m), flat row-major."""
    out = np.empty(n * m)
    for i in range(n):
        for j in range(m):
            acc = 0.0
            for q in range(k):
                acc += A[i * k + q] * B[q * m + j]
            out[i * m + j] = acc
    return out


@njit(cache=True, no_cpython_wrapper=True)
def _fpft(Fm, P):
    """F P F^T of 10 x 10 flat matrices, as (F P) F^T."""
    T = _mm(Fm, P, 10, 10, 10)
    out = np.empty(100)
    for i in range(10):
        for j in range(10):
            acc = 0.0
            for q in range(10):
                acc += T[i * 10 + q] * Fm[j * 10 + q]
            out[i * 10 + j] = acc
    return out


# ---- closed forms (predictor.flight) ------------------------------------------------------------------------------
@njit(cache=True, no_cpython_wrapper=True)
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


@njit(cache=True, no_cpython_wrapper=True)
def contact_now(z, v_z, r):
    """:func:`predictor.flight.contact_now` (UNDER_CONTACT_TOL 0.02 m)."""
    return r - 0.02 < z < r and v_z < 0.0


@njit(cache=True, no_cpython_wrapper=True)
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


@njit(cache=True, no_cpython_wrapper=True)
def propagate_scalar(s0, s1, s2, v0, v1, v2, px, pz, qz, t):
    """:func:`predictor.flight.propagate_scalar`: (position, velocity) as 6 floats."""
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
        s0 + v0 * phx,
        s1 + v1 * phx,
        s2 + v2 * phz + qz * psz,
        v0 * ex,
        v1 * ex,
        v2 * ez + qz * phz,
    )


# ---- the Magnus closed form (predictor.spin) ---------------------------------------------------------------------
@njit(cache=True, no_cpython_wrapper=True)
def _rphi(p, t):
    return t if abs(p) < 1e-12 else math.expm1(p * t) / p


@njit(cache=True, no_cpython_wrapper=True)
def _rpsi(p, t):
    return 0.5 * t * t if abs(p) < 1e-6 else (math.expm1(p * t) - p * t) / (p * p)


@njit(cache=True, no_cpython_wrapper=True)
def magnus_terms(a0, a1, a2, p, q_z, m0, m1, m2, mt):
    """:class:`predictor.spin.MagnusTerms` into the complex array mt (16,): [active, p, lam, u (3), g (3), -,
    vp (3), gp (3)] (vp, gp real)."""
    w = math.sqrt(m0 * m0 + m1 * m1 + m2 * m2)
    active = w > 1e-9
    mt[0] = 1.0 if active else 0.0
    mt[1] = p
    if not active:
        return
    n0, n1, n2 = m0 / w, m1 / w, m2 / w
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


@njit(cache=True, no_cpython_wrapper=True)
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


@njit(cache=True, no_cpython_wrapper=True)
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


@njit(cache=True, no_cpython_wrapper=True)
def propagate_spin_scalar(s0, s1, s2, v0, v1, v2, px, pz, qz, mt, t):
    """:func:`predictor.spin.propagate_spin_scalar` with the launch's terms mt: 6 floats."""
    ex, ez = math.exp(px * t), math.exp(pz * t)
    fx, fz = _rphi(px, t), _rphi(pz, t)
    r0 = s0 + v0 * fx
    r1 = s1 + v1 * fx
    r2 = s2 + v2 * fz + qz * _rpsi(pz, t)
    w0 = v0 * ex
    w1 = v1 * ex
    w2 = v2 * ez + qz * fz
    if mt[0].real != 0.0:
        e, cphi, cpsi, ep, rphi, rpsi = _mt_scalars(mt, t)
        u, g, vp, gp = mt[3], mt[6], mt[10].real, mt[13].real
        r0 = r0 + ((cphi * u).real - rphi * vp + (cpsi * g).real - rpsi * gp)
        w0 = w0 + ((e * u).real - ep * vp + (cphi * g).real - rphi * gp)
        u, g, vp, gp = mt[4], mt[7], mt[11].real, mt[14].real
        r1 = r1 + ((cphi * u).real - rphi * vp + (cpsi * g).real - rpsi * gp)
        w1 = w1 + ((e * u).real - ep * vp + (cphi * g).real - rphi * gp)
        u, g, vp, gp = mt[5], mt[8], mt[12].real, mt[15].real
        r2 = r2 + ((cphi * u).real - rphi * vp + (cpsi * g).real - rpsi * gp)
        w2 = w2 + ((e * u).real - ep * vp + (cphi * g).real - rphi * gp)
    return r0, r1, r2, w0, w1, w2


@njit(cache=True, no_cpython_wrapper=True)
def _fdf(kind, mt, s0, v0, pp, qz, target, t):
    """The root searches' f and df/dt: kind 0 the height above the contact (collision_time_spin's), 1 the distance
    still to go to the plane x = target (crossing_time_spin's)."""
    if kind == 0:
        ds, dv = mt_both(mt, t, 2)
        ph = _rphi(pp, t)
        return s0 + v0 * ph + qz * _rpsi(pp, t) + ds - target, v0 * math.exp(pp * t) + qz * ph + dv
    ds, dv = mt_both(mt, t, 0)
    return target - (s0 + v0 * _rphi(pp, t) + ds), -(v0 * math.exp(pp * t) + dv)


@njit(cache=True, no_cpython_wrapper=True)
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


@njit(cache=True, no_cpython_wrapper=True)
def table_rebound(vx, vy, vz, wx, wy, wz, eta_z, mu, e_t):
    """:func:`predictor.spin.table_rebound`: velocity [m/s] and spin [rad/s] after the bounce, 6 floats."""
    r = _R
    alpha = SHELL_INERTIA
    sx, sy = vx - r * wy, vy + r * wx
    s = math.hypot(sx, sy)
    jn = (1.0 - eta_z) * abs(vz)
    px = py = 0.0
    if s > 0.0:
        k = min(mu * jn, (1.0 + e_t) * alpha / (1.0 + alpha) * s) / s
        px, py = -k * sx, -k * sy
    return vx + px, vy + py, eta_z * vz, wx + py / (alpha * r), wy - px / (alpha * r), wz


# ---- the spin filter (predictor.filters.spin.SpinFilter) ---------------------------------------------------------
@njit(cache=True, no_cpython_wrapper=True)
def _innovation(x, P, z0, z1, z2, r):
    """(nu0, nu1, nu2, S^-1 (9, flat), det S, nis): :func:`predictor.filters.spin._innovation`."""
    a, b, c = P[0] + r, P[1], P[2]
    d, e, f = P[10], P[11] + r, P[12]
    g, h, i = P[20], P[21], P[22] + r
    A, B, C = e * i - f * h, f * g - d * i, d * h - e * g
    det = a * A + b * B + c * C
    rr = 1.0 / det
    Si = np.empty(9)
    Si[0], Si[1], Si[2] = A * rr, (c * h - b * i) * rr, (b * f - c * e) * rr
    Si[3], Si[4], Si[5] = B * rr, (a * i - c * g) * rr, (c * d - a * f) * rr
    Si[6], Si[7], Si[8] = C * rr, (b * g - a * h) * rr, (a * e - b * d) * rr
    n0, n1, n2 = z0 - x[0], z1 - x[1], z2 - x[2]
    nis = (
        n0 * (Si[0] * n0 + Si[1] * n1 + Si[2] * n2)
        + n1 * (Si[3] * n0 + Si[4] * n1 + Si[5] * n2)
        + n2 * (Si[6] * n0 + Si[7] * n1 + Si[8] * n2)
    )
    return n0, n1, n2, Si, det, nis


@njit(cache=True, no_cpython_wrapper=True)
def spin_propagate(F, C, x, P, dt, after, qa):
    """SpinFilter._propagate (with _accel, the maps' linear model): (x, P) over dt; after 1.0 / 0.0."""
    if after != 0.0:
        px, pz, qz = F[F_AFTER], F[F_AFTER + 1], F[F_AFTER + 2]
    else:
        px, pz, qz = F[F_BEFORE], F[F_BEFORE + 1], F[F_BEFORE + 2]
    vx, vy, vz, mx, my, mz, d = x[3], x[4], x[5], x[6], x[7], x[8], x[9]
    jac_sc = 0.0
    inv_vref = F[F_INV_VREF]
    if after == 0.0 and inv_vref != 0.0:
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
    if jac_sc != 0.0:
        p0, p1, p2 = px * vx, px * vy, pz * vz
        A00, A01, A02 = ax + p0 * vx * jac_sc, -mz + p0 * vy * jac_sc, my + p0 * vz * jac_sc
        A10, A11, A12 = mz + p1 * vx * jac_sc, ay + p1 * vy * jac_sc, -mx + p1 * vz * jac_sc
        A20, A21, A22 = -my + p2 * vx * jac_sc, mx + p2 * vy * jac_sc, az + p2 * vz * jac_sc
    else:
        A00, A01, A02 = ax, -mz, my
        A10, A11, A12 = mz, ay, -mx
        A20, A21, A22 = -my, mx, az
    j0 = A00 * a0 + A01 * a1 + A02 * a2
    j1 = A10 * a0 + A11 * a1 + A12 * a2
    j2 = A20 * a0 + A21 * a1 + A22 * a2
    dt2 = dt * dt
    h2, h3 = 0.5 * dt2, dt2 * dt / 6.0
    xn = x[0 : 0 + 10].copy()
    xn[0] = x[0] + vx * dt + a0 * h2 + j0 * h3
    xn[1] = x[1] + vy * dt + a1 * h2 + j1 * h3
    xn[2] = x[2] + vz * dt + a2 * h2 + j2 * h3
    xn[3] = vx + a0 * dt + j0 * h2
    xn[4] = vy + a1 * dt + j1 * h2
    xn[5] = vz + a2 * dt + j2 * h2
    J = np.zeros(100)
    J[3], J[14], J[25] = 1.0, 1.0, 1.0
    J[33], J[34], J[35], J[36], J[37], J[38], J[39] = A00, A01, A02, 0.0, vz, -vy, vx
    J[43], J[44], J[45], J[46], J[47], J[48], J[49] = A10, A11, A12, -vz, 0.0, vx, vy
    J[53], J[54], J[55], J[56], J[57], J[58], J[59] = A20, A21, A22, vy, -vx, 0.0, vz
    M = np.empty(100)
    for k in range(100):
        M[k] = J[k] * h2
    for i in range(10):
        M[11 * i] += dt
    Fm = _mm(J, M, 10, 10, 10)
    for i in range(10):
        Fm[11 * i] += 1.0
    Pn = _fpft(Fm, P)
    c0, c1, c2 = qa * dt2 * dt / 3.0, qa * dt2 / 2.0, qa * dt
    for i in range(3):
        Pn[11 * i] += c0
        Pn[10 * i + i + 3] += c1
        Pn[10 * (i + 3) + i] += c1
        Pn[11 * (i + 3)] += c2
        Pn[11 * (i + 6)] += dt * C[C_SPIN_Q]
    Pn[99] += dt * C[C_DRAG_Q]
    return xn, Pn


@njit(cache=True, no_cpython_wrapper=True)
def spin_bounce(F, C, x, P):
    """SpinFilter._bounce: the state and covariance just after the rebound (finite-difference Jacobian)."""
    km = C[C_KM]
    eta_z, mu, e_t = F[F_ETA_Z], C[C_MU], C[C_ET]
    y0 = x[3 : 3 + 6].copy()
    f0 = np.empty(6)
    r = table_rebound(y0[0], y0[1], y0[2], y0[3] / km, y0[4] / km, y0[5] / km, eta_z, mu, e_t)
    f0[0], f0[1], f0[2], f0[3], f0[4], f0[5] = r[0], r[1], r[2], r[3] * km, r[4] * km, r[5] * km
    T = np.zeros(100)
    for i in range(10):
        T[11 * i] = 1.0
    for i in range(6):
        h = 1e-6 * max(1.0, abs(y0[i]))
        dy = y0[0 : 0 + 6].copy()
        dy[i] += h
        r = table_rebound(dy[0], dy[1], dy[2], dy[3] / km, dy[4] / km, dy[5] / km, eta_z, mu, e_t)
        fd0, fd1, fd2, fd3, fd4, fd5 = r[0], r[1], r[2], r[3] * km, r[4] * km, r[5] * km
        T[10 * 3 + 3 + i] = (fd0 - f0[0]) / h
        T[10 * 4 + 3 + i] = (fd1 - f0[1]) / h
        T[10 * 5 + 3 + i] = (fd2 - f0[2]) / h
        T[10 * 6 + 3 + i] = (fd3 - f0[3]) / h
        T[10 * 7 + 3 + i] = (fd4 - f0[4]) / h
        T[10 * 8 + 3 + i] = (fd5 - f0[5]) / h
    xb = x[0 : 0 + 10].copy()
    _put(xb, 3, f0, 6)
    return xb, _fpft(T, P)


@njit(cache=True, no_cpython_wrapper=True)
def _prior_terms(F):
    """(log det prior_m, s_w) of SpinFilter._prior_terms (the determinant by cofactors), cached in F."""
    if F[F_PLD_OK] == 0.0:
        o = F_PRIOR_M
        a, b, c = F[o], F[o + 1], F[o + 2]
        d, e, f = F[o + 3], F[o + 4], F[o + 5]
        g, h, i = F[o + 6], F[o + 7], F[o + 8]
        det = a * (e * i - f * h) + b * (f * g - d * i) + c * (d * h - e * g)
        F[F_PLD_M] = math.log(abs(det)) if det != 0.0 else -math.inf
        if F[F_ALONG_SET] != 0.0:
            acc = 0.0
            for j in range(3):  # (u @ prior_m) @ u
                col = 0.0
                for k in range(3):
                    col += F[F_AX + k] * F[o + 3 * k + j]
                acc += col * F[F_AX + j]
            F[F_PLD_SW] = acc
        else:
            F[F_PLD_SW] = _NAN
        F[F_PLD_OK] = 1.0
    return F[F_PLD_M], F[F_PLD_SW]


@njit(cache=True, no_cpython_wrapper=True)
def spin_nested(F, C, lbf, cs, okc):
    """SpinFilter.nested: for the blocks (spin, drag, both, along, along_drag) the log Bayes factors into lbf (5,),
    the c vectors into cs (20, flat 5 x 4), okc (5,) 1 where c exists."""
    o = F_P
    b00, b01, b02 = F[o + 66], F[o + 67], F[o + 68]
    b10, b11, b12 = F[o + 76], F[o + 77], F[o + 78]
    b20, b21, b22 = F[o + 86], F[o + 87], F[o + 88]
    b30, b31, b32, c = F[o + 96], F[o + 97], F[o + 98], F[o + 99]
    m0, m1, m2, d = F[F_X + 6], F[F_X + 7], F[F_X + 8], F[F_X + 9]
    ld_d = C[C_LD_D]
    for k in range(5):
        lbf[k] = -math.inf
        okc[k] = 0.0
    for k in range(20):
        cs[k] = 0.0
    if c > 0.0:
        lbf[1] = -0.5 * d * d / c - 0.5 * (math.log(c) - ld_d)
        cs[7] = d / c
        okc[1] = 1.0
    A, B, Cc = b11 * b22 - b12 * b21, b12 * b20 - b10 * b22, b10 * b21 - b11 * b20
    det = b00 * A + b01 * B + b02 * Cc
    if det > 0.0:
        i00, i01, i02 = A / det, (b02 * b21 - b01 * b22) / det, (b01 * b12 - b02 * b11) / det
        i10, i11, i12 = B / det, (b00 * b22 - b02 * b20) / det, (b02 * b10 - b00 * b12) / det
        i20, i21, i22 = Cc / det, (b01 * b20 - b00 * b21) / det, (b00 * b11 - b01 * b10) / det
        y0 = i00 * m0 + i01 * m1 + i02 * m2
        y1 = i10 * m0 + i11 * m1 + i12 * m2
        y2 = i20 * m0 + i21 * m1 + i22 * m2
        q = m0 * y0 + m1 * y1 + m2 * y2
        ld = math.log(det)
        ld_m, _ = _prior_terms(F)
        lbf[0] = -0.5 * q - 0.5 * (ld - ld_m)
        cs[0], cs[1], cs[2] = y0, y1, y2
        okc[0] = 1.0
        A0 = i00 * b30 + i01 * b31 + i02 * b32
        A1 = i10 * b30 + i11 * b31 + i12 * b32
        A2 = i20 * b30 + i21 * b31 + i22 * b32
        sc = c - (b30 * A0 + b31 * A1 + b32 * A2)
        if sc > 0.0:
            rr = (d - (b30 * y0 + b31 * y1 + b32 * y2)) / sc
            lbf[2] = -0.5 * (q + rr * rr * sc) - 0.5 * (ld + math.log(sc) - (ld_m + ld_d))
            cs[8], cs[9], cs[10], cs[11] = y0 - A0 * rr, y1 - A1 * rr, y2 - A2 * rr, rr
            okc[2] = 1.0
    if F[F_ALONG_SET] != 0.0:
        u0, u1, u2 = F[F_AX], F[F_AX + 1], F[F_AX + 2]
        Bu0 = b00 * u0 + b01 * u1 + b02 * u2
        Bu1 = b10 * u0 + b11 * u1 + b12 * u2
        Bu2 = b20 * u0 + b21 * u1 + b22 * u2
        Bu3 = b30 * u0 + b31 * u1 + b32 * u2
        S = u0 * Bu0 + u1 * Bu1 + u2 * Bu2
        mu = u0 * m0 + u1 * m1 + u2 * m2
        _, s_w = _prior_terms(F)
        s_n = (C[C_SPIN_ALONG] * C[C_KM]) ** 2
        if S > 0.0 and s_w > s_n:
            lam = 1.0 / s_n - 1.0 / s_w
            gg = 1.0 + lam * S
            half_log_ratio = 0.5 * math.log(s_w / s_n)
            lb = half_log_ratio - 0.5 * math.log(gg) - 0.5 * lam * mu * mu / gg
            kk = lam / gg
            lbf[3] = lb
            cs[12], cs[13], cs[14] = u0 * kk * mu, u1 * kk * mu, u2 * kk * mu
            okc[3] = 1.0
            c2 = c - kk * Bu3 * Bu3
            if c2 > 0.0:
                d2 = d - kk * Bu3 * mu
                e2 = d2 / c2
                s = kk * (mu - Bu3 * e2)
                lbf[4] = lb - 0.5 * d2 * d2 / c2 - 0.5 * (math.log(c2) - ld_d)
                cs[16], cs[17], cs[18], cs[19] = u0 * s, u1 * s, u2 * s, e2
                okc[4] = 1.0


@njit(cache=True, no_cpython_wrapper=True)
def cork_log_odds(F, C):
    """SpinFilter.corkscrew_log_odds."""
    if C[C_SHAPE] != 0.0 or F[F_ALONG_SET] == 0.0:
        return -math.inf
    lbf = np.empty(5)
    cs = np.empty(20)
    okc = np.empty(5)
    spin_nested(F, C, lbf, cs, okc)
    return lbf[3] + C[C_ALONG_LP]


@njit(cache=True, no_cpython_wrapper=True)
def _cork_decided(F, C):
    """SpinFilter._corkscrew_decided: the state and covariance a bounce starts from."""
    x = F[F_X : F_X + 10].copy()
    P = F[F_P : F_P + 100].copy()
    if C[C_SHAPE] != 0.0 or F[F_ALONG_SET] == 0.0:
        return x, P
    code = F[F_CORK]
    narrow = cork_log_odds(F, C) > 0.0 if code == 0.0 else code == 1.0
    if not narrow:
        return x, P
    lbf = np.empty(5)
    cs = np.empty(20)
    okc = np.empty(5)
    spin_nested(F, C, lbf, cs, okc)
    xs = x[0 : 0 + 10].copy()
    if okc[3] != 0.0:
        for i in range(10):
            xs[i] = x[i] - (P[10 * i + 6] * cs[12] + P[10 * i + 7] * cs[13] + P[10 * i + 8] * cs[14])
    u0, u1, u2 = F[F_AX], F[F_AX + 1], F[F_AX + 2]
    ph = np.empty(10)
    for i in range(10):
        ph[i] = P[10 * i + 6] * u0 + P[10 * i + 7] * u1 + P[10 * i + 8] * u2
    S = u0 * ph[6] + u1 * ph[7] + u2 * ph[8]
    _, s_w = _prior_terms(F)
    s_n = (C[C_SPIN_ALONG] * C[C_KM]) ** 2
    if not (S > 0.0 and s_w > s_n):
        return xs, P  # (the reference fails here: the narrow prior does not narrow)
    lam = 1.0 / s_n - 1.0 / s_w
    gg = 1.0 + lam * S
    kf = lam / gg
    Ps = np.empty(100)
    for i in range(10):
        ki = ph[i] * kf
        for j in range(10):
            Ps[10 * i + j] = P[10 * i + j] - ki * ph[j]
    out = np.empty(100)
    for i in range(10):
        for j in range(10):
            out[10 * i + j] = 0.5 * (Ps[10 * i + j] + Ps[10 * j + i])
    return xs, out


@njit(cache=True, no_cpython_wrapper=True)
def _spin_init(F, C, t, z0, z1, z2):
    F[F_T] = t
    for i in range(10):
        F[F_X + i] = 0.0
    F[F_X], F[F_X + 1], F[F_X + 2] = z0, z1, z2
    for i in range(100):
        F[F_P + i] = 0.0
    for i in range(3):
        F[F_P + 11 * i] = C[C_R]
        F[F_P + 11 * (i + 3)] = C[C_VV0]
        F[F_P + 11 * (i + 6)] = C[C_M0]
    F[F_P + 99] = C[C_DD0]
    for i in range(3):
        for j in range(3):
            F[F_PRIOR_M + 3 * i + j] = F[F_P + 10 * (i + 6) + j + 6]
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
    bounced = F[F_BOUNCED]
    x0 = F[F_X : F_X + 10].copy()
    P0 = F[F_P : F_P + 100].copy()
    x, P = spin_propagate(F, C, x0, P0, dt, bounced, C[C_QA])
    alt = False
    t_alt = 0.0
    xb, Pb = x, P
    if bounced == 0.0 and x[2] < _R + 0.05:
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
            magnus_terms(x0[3], x0[4], x0[5], l0, l2, x0[6], x0[7], x0[8], mt)
            tc = _root(0, mt, x0[2], x0[5], l1, l2, _R, tc, dt + 0.02, x0[2] - _R)
        if math.isnan(tc) and contact_now(x0[2], x0[5], _R):
            tc = 0.0
        if not math.isnan(tc) and tc <= dt:
            xs, Ps = _cork_decided(F, C)
            xc, Pc = spin_propagate(F, C, xs, Ps, tc, 0.0, C[C_QA])
            if abs(xc[0]) <= _HL and abs(xc[1]) <= _HW:
                xb, Pb = spin_bounce(F, C, xc, Pc)
                xb, Pb = spin_propagate(F, C, xb, Pb, dt - tc, 1.0, C[C_QA] + C[C_QBOUNCE])
                alt = True
                t_alt = told + tc
    n0, n1, n2, Si, det, nis = _innovation(x, P, z0, z1, z2, R)
    bounced_now = False
    if alt:
        m0, m1, m2, Si_b, det_b, nis_b = _innovation(xb, Pb, z0, z1, z2, R)
        if nis_b < nis or x[2] < _R - 3.0 * math.sqrt(P[22] + R):
            x, P, n0, n1, n2, Si, det, nis, bounced_now = xb, Pb, m0, m1, m2, Si_b, det_b, nis_b, True
    if F[F_NFRAMES] >= 3.0 and nis > C[C_GATE]:
        F[F_LOGLIK_G] += -0.5 * (nis + math.log(det) + _LOG2PI3)
        F[F_NOUT] += 1.0
        F[F_CONSEC] += 1.0
        if F[F_CONSEC] >= C[C_MAXOUT]:
            k3, k4, k5 = x[3], x[4], x[5]
            _spin_init(F, C, t, z0, z1, z2)
            F[F_X + 3], F[F_X + 4], F[F_X + 5] = k3, k4, k5
            F[F_CONSEC] = 0.0
            if bounced_now:
                F[F_BOUNCED], F[F_BOUNCE_T] = 1.0, t_alt
        return False
    F[F_CONSEC] = 0.0
    if F[F_NFRAMES] >= 3.0:
        F[F_LOGLIK] += -0.5 * (nis + math.log(det) + _LOG2PI3)
    K = np.empty(30)  # P[:, 0:3] @ S^-1
    for i in range(10):
        for j in range(3):
            K[3 * i + j] = P[10 * i] * Si[j] + P[10 * i + 1] * Si[3 + j] + P[10 * i + 2] * Si[6 + j]
    for i in range(10):
        F[F_X + i] = x[i] + (K[3 * i] * n0 + K[3 * i + 1] * n1 + K[3 * i + 2] * n2)
    Pn = np.empty(100)  # P - K @ P[0:3, :]
    for i in range(10):
        for j in range(10):
            Pn[10 * i + j] = P[10 * i + j] - (K[3 * i] * P[j] + K[3 * i + 1] * P[10 + j] + K[3 * i + 2] * P[20 + j])
    for i in range(10):
        for j in range(10):
            F[F_P + 10 * i + j] = (Pn[10 * i + j] + Pn[10 * j + i]) * 0.5
    F[F_T] = t
    F[F_NFRAMES] += 1.0
    if F[F_NFRAMES] == 3.0 and F[F_BOUNCED] == 0.0:
        _shape_spin_prior(F, C)
    if bounced_now:
        F[F_BOUNCED], F[F_BOUNCE_T] = 1.0, t_alt
    return True


@njit(cache=True, no_cpython_wrapper=True)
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
    for i in range(6, 9):
        for j in range(10):
            F[F_P + 10 * i + j] = 0.0
            F[F_P + 10 * j + i] = 0.0
    for i in range(3):
        ui = u0 if i == 0 else (u1 if i == 1 else 0.0)
        for j in range(3):
            uj = u0 if j == 0 else (u1 if j == 1 else 0.0)
            v = (a if i == j else 0.0) + bcoef * (ui * uj)
            F[F_P + 10 * (6 + i) + 6 + j] = v
            F[F_PRIOR_M + 3 * i + j] = v


# ---- the per-axis filter (predictor.filters.kalman.BallFilter) ---------------------------------------------------
@njit(cache=True, no_cpython_wrapper=True)
def _transition(p, dt):
    if abs(p) < 1e-9:
        return 1.0, dt, 0.5 * dt * dt
    e = math.exp(p * dt)
    phi = (e - 1.0) / p
    return e, phi, (phi - dt) / p


@njit(cache=True, no_cpython_wrapper=True)
def ball_propagate(B, C, x, P, dt, after, qa):
    """BallFilter._propagate: x (7,), P (12,) = x (3), y (3), z (6) over dt; after 1.0 / 0.0."""
    if after != 0.0:
        px, pz, qz = B[B_PA], B[B_PA + 1], B[B_PA + 2]
    else:
        px, pz, qz = B[B_PB], B[B_PB + 1], B[B_PB + 2]
    if after == 0.0 and B[B_INV_VREF] != 0.0:
        sc = math.sqrt(x[3] * x[3] + x[4] * x[4] + x[5] * x[5]) * B[B_INV_VREF]
        if sc > 0.0:
            sc = 0.5 if sc < 0.5 else (2.0 if sc > 2.0 else sc)
            px, pz = px * sc, pz * sc
    xs = x[0 : 0 + 7].copy()
    Ps = P[0 : 0 + 12].copy()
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


@njit(cache=True, no_cpython_wrapper=True)
def _ball_fresh_P(C, B):
    r2, vv = C[CB_R2], C[CB_VV]
    o = B_P
    B[o], B[o + 1], B[o + 2] = r2, 0.0, vv
    B[o + 3], B[o + 4], B[o + 5] = r2, 0.0, vv
    B[o + 6], B[o + 7], B[o + 8], B[o + 9], B[o + 10], B[o + 11] = r2, 0.0, 0.0, vv, 0.0, C[CB_ZA2]


@njit(cache=True, no_cpython_wrapper=True)
def ball_update(B, C, t, z0, z1, z2):
    """BallFilter.update on the state B; False if gated as an outlier."""
    if math.isnan(B[B_T]):
        B[B_T] = t
        for i in range(7):
            B[B_X + i] = 0.0
        B[B_X], B[B_X + 1], B[B_X + 2] = z0, z1, z2
        _ball_fresh_P(C, B)
        B[B_NFRAMES] = 1.0
        return True
    r2 = C[CB_R2]
    told = B[B_T]
    bounced = B[B_BOUNCED]
    x0 = B[B_X : B_X + 7].copy()
    P0 = B[B_P : B_P + 12].copy()
    x, P = ball_propagate(B, C, x0, P0, t - told, bounced, C[CB_QA])
    can_bounce = False
    tcol = 0.0
    xb, Pb = x, P
    if bounced == 0.0:
        qz, pz = B[B_PB + 2], B[B_PB + 1]
        dt = t - told
        if not (x0[2] - _R > max(-x0[5], 0.0) * dt + 0.5 * (abs(qz) + 5.0) * dt * dt + 0.01):
            tc = collision_time_scalar(x0[2], x0[5], pz, qz, _R)
            if math.isnan(tc) and contact_now(x0[2], x0[5], _R):
                tc = 0.0
            if not (math.isnan(tc) or told + tc > t):
                xc, Pc = ball_propagate(B, C, x0, P0, (told + tc) - told, 0.0, C[CB_QA])
                if not (abs(xc[0]) > _HL or abs(xc[1]) > _HW):
                    ex, ez = B[B_ETA], B[B_ETA + 1]
                    xc[3] *= ex
                    xc[4] *= ex
                    xc[5] *= ez
                    xc[6] = 0.0
                    Pc[1], Pc[2] = Pc[1] * ex, Pc[2] * ex * ex
                    Pc[4], Pc[5] = Pc[4] * ex, Pc[5] * ex * ex
                    Pc[7], Pc[8], Pc[9], Pc[10], Pc[11] = Pc[7] * ez, 0.0, Pc[9] * ez * ez, 0.0, C[CB_ZA2]
                    xb, Pb = ball_propagate(B, C, xc, Pc, t - (told + tc), 1.0, C[CB_QA] + C[CB_QBOUNCE])
                    can_bounce = True
                    tcol = told + tc
    nis = 0.0
    nu = z0 - x[0]
    nis += nu * nu / (P[0] + r2)
    nu = z1 - x[1]
    nis += nu * nu / (P[3] + r2)
    nu = z2 - x[2]
    nis += nu * nu / (P[6] + r2)
    bounced_now = False
    if can_bounce:
        nis_b = 0.0
        nu = z0 - xb[0]
        nis_b += nu * nu / (Pb[0] + r2)
        nu = z1 - xb[1]
        nis_b += nu * nu / (Pb[3] + r2)
        nu = z2 - xb[2]
        nis_b += nu * nu / (Pb[6] + r2)
        if nis_b < nis or x[2] < _R - 3.0 * math.sqrt(P[6] + r2):
            x, P, nis, bounced_now = xb, Pb, nis_b, True
    if B[B_NFRAMES] >= 3.0 and nis > C[CB_GATE]:
        B[B_NOUT] += 1.0
        B[B_CONSEC] += 1.0
        if B[B_CONSEC] >= C[CB_MAXOUT]:
            _put(B, B_X, x, 7)
            B[B_T] = t
            _ball_fresh_P(C, B)
            B[B_X], B[B_X + 1], B[B_X + 2] = z0, z1, z2
            B[B_X + 6] = 0.0
            B[B_CONSEC] = 0.0
            if bounced_now:
                B[B_BOUNCED], B[B_BOUNCE_T] = 1.0, tcol
        return False
    B[B_CONSEC] = 0.0
    if B[B_NFRAMES] >= 3.0:
        B[B_LOGLIK] += -0.5 * (nis + math.log((P[0] + r2) * (P[3] + r2) * (P[6] + r2)) + _LOG2PI3)
    for k in range(2):
        P00, P01, P11 = P[3 * k], P[3 * k + 1], P[3 * k + 2]
        S = P00 + r2
        k0, k1 = P00 / S, P01 / S
        nu = (z0 if k == 0 else z1) - x[k]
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
    _put(B, B_X, x, 7)
    _put(B, B_P, P, 12)
    B[B_T] = t
    if bounced_now:
        B[B_BOUNCED], B[B_BOUNCE_T] = 1.0, tcol
    B[B_NFRAMES] += 1.0
    return True


# ---- the predictor (predictor.methods.adaptive.SpinPredictor) ----------------------------------------------------
@njit(cache=True)
def adaptive_state(S, C):
    """SpinPredictor.model_weights and _state into S (the weights, the branch weights, the mixture's t and
    state)."""
    Q, F, G, B = OFF_P, OFF_F, OFF_G, OFF_B
    w = P_W + Q
    bounced = S[F + F_BOUNCED] != 0.0
    lbf = np.empty(5)
    cs = np.zeros(20)
    okc = np.zeros(5)
    if bounced:
        for k in range(7):
            S[w + k] = 0.0
        S[w] = 1.0
    else:
        spin_nested(S[F:G], C, lbf, cs, okc)
        base = S[F + F_LOGLIK]
        la = C[C_ALONG_LP]
        logp = np.empty(7)
        logp[0] = base
        logp[1] = base + lbf[0]
        logp[2] = base + lbf[1]
        logp[3] = base + lbf[2]
        logp[4] = base + lbf[3] + la
        logp[5] = base + lbf[4] + la
        logp[6] = S[B + B_LOGLIK] + C[C_PAPER_LP]
        top = logp[0]
        for k in range(1, 7):
            top = max(top, logp[k])
        tot = 0.0
        for k in range(7):
            S[w + k] = math.exp(logp[k] - top)
            tot += S[w + k]
        for k in range(7):
            S[w + k] = S[w + k] / tot
    S[Q + P_BW_OK] = 0.0
    xm = Q + P_XMIX
    fx, gx = F + F_X, G + F_X
    if bounced and S[Q + P_HAS_BRANCH] != 0.0:
        base = S[Q + P_BASE]
        a = S[Q + P_LP_F] + S[F + F_LOGLIK] + S[F + F_LOGLIK_G] - base
        b = S[Q + P_LP_G] + S[G + F_LOGLIK] + S[G + F_LOGLIK_G] - base
        top = max(a, b)
        wa, wb = math.exp(a - top), math.exp(b - top)
        bw0, bw1 = wa / (wa + wb), wb / (wa + wb)
        S[Q + P_BW], S[Q + P_BW + 1] = bw0, bw1
        S[Q + P_BW_OK] = 1.0
        if S[G + F_BOUNCED] != 0.0:
            if S[G + F_T] == S[F + F_T]:
                S[Q + P_T0] = S[F + F_T]
                for i in range(10):
                    S[xm + i] = bw0 * S[fx + i] + bw1 * S[gx + i]
            elif bw0 >= bw1:
                S[Q + P_T0] = S[F + F_T]
                for i in range(10):
                    S[xm + i] = S[fx + i]
            else:
                S[Q + P_T0] = S[G + F_T]
                for i in range(10):
                    S[xm + i] = S[gx + i]
            return
    wf = S[w]
    c0 = c1 = c2 = c3 = 0.0
    for k in range(5):
        wk = S[w + 1 + k]
        if wk > 1e-9:
            wf += wk
            c0 = c0 + wk * cs[4 * k]
            c1 = c1 + wk * cs[4 * k + 1]
            c2 = c2 + wk * cs[4 * k + 2]
            c3 = c3 + wk * cs[4 * k + 3]
    fp = F + F_P
    for i in range(10):
        r = fp + 10 * i
        S[xm + i] = wf * S[fx + i] - (S[r + 6] * c0 + S[r + 7] * c1 + S[r + 8] * c2 + S[r + 9] * c3)
    wp = S[w + 6]
    if wp > 1e-9:
        for i in range(6):
            S[xm + i] += wp * S[B + B_X + i]
    S[Q + P_T0] = S[F + F_T]


@njit(cache=True)
def _apply_params(S):
    """SpinPredictor._apply: the parameters to the spin filter and the per-axis filter."""
    pl = OFF_P + P_PL
    for k in range(3):
        S[OFF_F + F_BEFORE + k] = S[pl + k]
        S[OFF_F + F_AFTER + k] = S[pl + 3 + k]
        S[OFF_B + B_PB + k] = S[pl + k]
        S[OFF_B + B_PA + k] = S[pl + 3 + k]
    S[OFF_F + F_ETA_Z] = S[pl + 7]
    S[OFF_B + B_ETA], S[OFF_B + B_ETA + 1] = S[pl + 6], S[pl + 7]


@njit(cache=True, no_cpython_wrapper=True)
def _adapt(S, C, W):
    """SpinPredictor._adapt (stacked maps): one Jacobi step from the mixture's estimate."""
    xm = OFF_P + P_XMIX
    pl = OFF_P + P_PL
    p0, p1, p2, v0, v1, v2 = S[xm], S[xm + 1], S[xm + 2], S[xm + 3], S[xm + 4], S[xm + 5]
    c0, c1, c2 = S[pl], S[pl + 1], S[pl + 2]
    tv = crossing_time_x_scalar(p0, v0, c0, C[C_VPLANE])
    if math.isnan(tv):
        return
    sv0, sv1, sv2, vv0, vv1, vv2 = propagate_scalar(p0, p1, p2, v0, v1, v2, c0, c1, c2, tv)
    vref = math.sqrt(vv0 * vv0 + vv1 * vv1 + vv2 * vv2)
    S[OFF_F + F_INV_VREF] = 1.0 / vref if vref > 0.0 else 0.0
    S[OFF_B + B_INV_VREF] = 1.0 / vref if (C[CB_SPEED_DRAG] != 0.0 and vref > 0.0) else 0.0
    # stacked_map_step
    tc = collision_time_scalar(sv2, vv2, c1, c2, _R)
    if math.isnan(tc):
        return
    _, _, _, vi0, vi1, vi2 = propagate_scalar(sv0, sv1, sv2, vv0, vv1, vv2, c0, c1, c2, tc)
    xin = np.empty(11)
    xin[0], xin[1], xin[2], xin[3], xin[4] = sv1, sv2, vv0, vv1, vv2
    xin[5], xin[6], xin[7] = vi0, vi1, vi2
    xin[8], xin[9], xin[10] = vi0 * S[pl + 6], vi1 * S[pl + 6], vi2 * S[pl + 7]
    y = np.empty(8)
    _stacked(xin, W, int(C[C_H]), y)
    for k in range(8):
        S[pl + k] = min(max(y[k], C[C_LO + k]), C[C_HI + k])
    _apply_params(S)


@njit(cache=True)
def adaptive_update(S, C, W, t, z0, z1, z2):
    """SpinPredictor.update on the state S for an accepted frame (t [s], z [m]): the per-axis filter, the spin
    filter (and its corkscrew branch, split here at the bounce), the model weights and the mixture's state, and
    the adaptation through the stacked maps. Returns the spin filter's verdict (False: gated)."""
    Q, F, G, B = OFF_P, OFF_F, OFF_G, OFF_B
    ball_update(S[B:Q], C, t, z0, z1, z2)
    snap = False
    snapF = np.empty(FS)
    if C[C_BRANCH] != 0.0 and S[F + F_BOUNCED] == 0.0 and S[F + F_ALONG_SET] != 0.0 and C[C_SHAPE] == 0.0:
        dt = t - S[F + F_T]
        if S[F + F_X + 2] + S[F + F_X + 5] * dt - 10.0 * dt * dt < _R + 0.1:
            snap = True
            for i in range(FS):
                snapF[i] = S[F + i]
    ok = spin_update(S[F:G], C, t, z0, z1, z2)
    if S[Q + P_HAS_BRANCH] != 0.0:
        spin_update(S[G:B], C, t, z0, z1, z2)
    elif snap and S[F + F_BOUNCED] != 0.0:
        _put(S, G, snapF, FS)
        lo = cork_log_odds(S[G:B], C)
        narrow = lo > 0.0
        S[G + F_CORK] = 2.0 if narrow else 1.0
        base = S[G + F_LOGLIK] + S[G + F_LOGLIK_G]
        spin_update(S[G:B], C, t, z0, z1, z2)
        S[Q + P_HAS_BRANCH] = 1.0
        S[Q + P_LP_F] = lo if narrow else 0.0
        S[Q + P_LP_G] = 0.0 if narrow else lo
        S[Q + P_BASE] = base
    adaptive_state(S, C)
    if ok and C[C_ADAPTIVE] != 0.0 and S[F + F_NFRAMES] >= C[C_MIN_FRAMES] and S[F + F_BOUNCED] == 0.0:
        _adapt(S, C, W)
    return ok


@njit(cache=True, no_cpython_wrapper=True)
def spin_reported(F, C, out, o):
    """SpinFilter.spin_reported's sd into out[o:o + 3]."""
    km = C[C_KM]
    for k in range(3):
        s = math.sqrt(max(F[F_P + 11 * (6 + k)], 0.0)) / km
        out[o + k] = s if s < 0.5 * (math.sqrt(max(F[F_PRIOR_M + 4 * k], 0.0)) / km) else _NAN
    vx, vy = F[F_X + 3], F[F_X + 4]
    sp = math.hypot(vx, vy)
    if sp >= 0.5:
        u0, u1 = vx / sp, vy / sp
        pp, pm = F_P, F_PRIOR_M
        qp = u0 * u0 * F[pp + 66] + u0 * u1 * (F[pp + 67] + F[pp + 76]) + u1 * u1 * F[pp + 77]
        qm = u0 * u0 * F[pm] + u0 * u1 * (F[pm + 1] + F[pm + 3]) + u1 * u1 * F[pm + 4]
        post = math.sqrt(max(qp, 0.0)) / km
        prior = math.sqrt(max(qm, 0.0)) / km
        if post > min(0.5 * prior, C[C_SPIN_ALONG]):
            out[o + (0 if abs(u0) >= abs(u1) else 1)] = _NAN


# the codes of adaptive_predict's outcome (out[0])
R_OK, R_NO_BOUNCE, R_OFF_TABLE, R_PAST, R_NO_REACH, R_FLOOR = 0, 1, 2, 3, 4, 5


@njit(cache=True)
def adaptive_predict(S, C, hit_plane_x, floor_z, out):
    """SpinPredictor.predict's numbers (the estimate ready) into out (30,): [code (R_*), has_bounce, drag offset,
    p_spinning, spin w (3), spin sd (3), bounce t, pc (3), vin (3), vout (3), hit t, ph (3), vh (3), hit spin (3)];
    updates the root searches' guesses in S."""
    Q = OFF_P
    km = C[C_KM]
    xm = Q + P_XMIX
    w = Q + P_W
    pl = Q + P_PL
    t0 = S[Q + P_T0]
    p0, p1, p2, v0, v1, v2 = S[xm], S[xm + 1], S[xm + 2], S[xm + 3], S[xm + 4], S[xm + 5]
    m0, m1, m2, d = S[xm + 6], S[xm + 7], S[xm + 8], S[xm + 9]
    for k in range(30):
        out[k] = _NAN
    out[1] = 0.0
    out[2] = d
    out[3] = S[w] + S[w + 2] + S[w + 4] + S[w + 5]
    out[4], out[5], out[6] = m0 / km, m1 / km, m2 / km
    spin_reported(S[OFF_F:OFF_G], C, out, 7)
    mt = np.zeros(16, dtype=np.complex128)
    if S[OFF_F + F_BOUNCED] == 0.0:
        b0, b1, b2 = S[pl] + d, S[pl + 1] + d, S[pl + 2]
        if not math.isnan(S[Q + P_GUESS_TC]):
            guess = S[Q + P_GUESS_TC] - (t0 - S[Q + P_GUESS_FROM])
        else:
            guess = collision_time_scalar(p2, v2, b1, b2, _R)
        magnus_terms(v0, v1, v2, b0, b2, m0, m1, m2, mt)
        tc = _root(0, mt, p2, v2, b1, b2, _R, guess, 1.5, p2 - _R)
        if math.isnan(tc) and contact_now(p2, v2, _R):
            tc = 0.0
        if math.isnan(tc):
            S[Q + P_GUESS_TC] = _NAN
            out[0] = R_NO_BOUNCE
            return
        S[Q + P_GUESS_TC], S[Q + P_GUESS_FROM] = tc, t0
        c0, c1, c2, i0, i1, i2 = propagate_spin_scalar(p0, p1, p2, v0, v1, v2, b0, b1, b2, mt, tc)
        out[11], out[12], out[13] = c0, c1, c2
        if not ((abs(c0) <= _HL + _R) and (abs(c1) <= _HW + _R)):
            out[0] = R_OFF_TABLE
            return
        r = table_rebound(i0, i1, i2, m0 / km, m1 / km, m2 / km, S[pl + 7], C[C_MU], C[C_ET])
        out[1] = 1.0
        out[10] = t0 + tc
        out[14], out[15], out[16] = i0, i1, i2
        out[17], out[18], out[19] = r[0], r[1], r[2]
        ts = t0 + tc
        s0, s1, s2, u0, u1, u2 = c0, c1, c2, r[0], r[1], r[2]
        n0, n1, n2 = r[3] * km, r[4] * km, r[5] * km
    else:
        ts = t0
        s0, s1, s2, u0, u1, u2 = p0, p1, p2, v0, v1, v2
        n0, n1, n2 = m0, m1, m2
    a0, a1, a2 = S[pl + 3] + d, S[pl + 4] + d, S[pl + 5]
    guess = crossing_time_x_scalar(s0, u0, a0, hit_plane_x)
    if not math.isnan(guess) and guess < 0.0:
        out[0] = R_PAST
        return
    if not math.isnan(S[Q + P_GUESS_HIT]) and S[Q + P_GUESS_HIT] > ts:
        guess = S[Q + P_GUESS_HIT] - ts
    for k in range(16):
        mt[k] = 0.0
    magnus_terms(u0, u1, u2, a0, a2, n0, n1, n2, mt)
    th = _root(1, mt, s0, u0, a0, a2, hit_plane_x, guess, 1.5, hit_plane_x - s0)
    S[Q + P_GUESS_HIT] = ts + th
    if math.isnan(th):
        out[0] = R_NO_REACH
        return
    h0, h1, h2, g0, g1, g2 = propagate_spin_scalar(s0, s1, s2, u0, u1, u2, a0, a1, a2, mt, th)
    if h2 < floor_z + _R:
        out[0] = R_FLOOR
        return
    out[0] = R_OK
    out[20] = ts + th
    out[21], out[22], out[23] = h0, h1, h2
    out[24], out[25], out[26] = g0, g1, g2
    out[27], out[28], out[29] = n0 / km, n1 / km, n2 / km


# ---- the paper's predictor (predictor.methods.paper.ModelPredictor) ----------------------------------------------
def pack_maps(W0: np.ndarray, b0: np.ndarray, W1: np.ndarray, b1: np.ndarray) -> np.ndarray:
    """The stacked maps (:func:`predictor.model.stack_maps`: W0 (11, H), b0 (H,), W1 (H, 8), b1 (8,)) as one flat
    float64 array [W0 row-major, b0, W1 row-major, b1], what the kernels take (H in the constants' C_H)."""
    return np.concatenate([np.ravel(W0), np.ravel(b0), np.ravel(W1), np.ravel(b1)]).astype(float)


@njit(cache=True, no_cpython_wrapper=True)
def _stacked(xin, W, H, out):
    """The stacked maps (flat, :func:`pack_maps`) at xin (11,) into out (8,): tanh(x W0 + b0) W1 + b1."""
    hid = np.empty(H)
    for j in range(H):
        acc = 0.0
        for i in range(11):
            acc += xin[i] * W[i * H + j]
        hid[j] = math.tanh(acc + W[11 * H + j])
    o = 12 * H
    for k in range(8):
        acc = 0.0
        for j in range(H):
            acc += hid[j] * W[o + j * 8 + k]
        out[k] = acc + W[20 * H + k]


@njit(cache=True, no_cpython_wrapper=True)
def paper_adapt(M, C, W):
    """ModelPredictor._adapt with stacked maps: up to max_iter fixed-point steps from the filter's estimate."""
    x = M[B_X : B_X + 7]
    p0, p1, p2, v0, v1, v2 = x[0], x[1], x[2], x[3], x[4], x[5]
    bounced = M[B_BOUNCED] != 0.0
    cur = np.empty(8)
    new = np.empty(8)
    y = np.empty(8)
    xin = np.zeros(11)
    for k in range(8):
        cur[k] = M[M_PL + k]
    vref = 0.0
    H = int(C[C_H])
    for _ in range(int(C[C_MAXITER])):
        for k in range(8):
            new[k] = cur[k]
        if not bounced:
            tv = crossing_time_x_scalar(p0, v0, cur[0], C[C_VPLANE])
            if math.isnan(tv):
                break
            sv0, sv1, sv2, vv0, vv1, vv2 = propagate_scalar(p0, p1, p2, v0, v1, v2, cur[0], cur[1], cur[2], tv)
            vref = math.sqrt(vv0 * vv0 + vv1 * vv1 + vv2 * vv2)
            tc = collision_time_scalar(sv2, vv2, cur[1], cur[2], _R)
            xin[0], xin[1], xin[2], xin[3], xin[4] = sv1, sv2, vv0, vv1, vv2
            if not math.isnan(tc):  # stacked_map_step
                _, _, _, vi0, vi1, vi2 = propagate_scalar(sv0, sv1, sv2, vv0, vv1, vv2, cur[0], cur[1], cur[2], tc)
                xin[5], xin[6], xin[7] = vi0, vi1, vi2
                xin[8], xin[9], xin[10] = vi0 * cur[6], vi1 * cur[6], vi2 * cur[7]
                _stacked(xin, W, H, y)
                for k in range(8):
                    new[k] = y[k]
            else:  # the flight map alone (its block of the stacked maps)
                for k in range(5, 11):
                    xin[k] = 0.0
                _stacked(xin, W, H, y)
                new[0], new[1], new[2] = y[0], y[1], y[2]
        else:
            back = M[B_BOUNCE_T] - M[B_T]
            _, _, _, o0, o1, o2 = propagate_scalar(p0, p1, p2, v0, v1, v2, cur[3], cur[4], cur[5], back)
            for k in range(8):
                xin[k] = 0.0
            xin[8], xin[9], xin[10] = o0, o1, o2
            _stacked(xin, W, H, y)  # the after-bounce map alone
            new[3], new[4], new[5] = y[3], y[4], y[5]
        for k in range(8):
            new[k] = min(max(new[k], C[C_LO + k]), C[C_HI + k])
        M[M_NITER] += 1.0
        done = True
        for k in range(8):
            if not (abs(new[k] - cur[k]) <= C[C_TOL] * (abs(cur[k]) + 1e-3)):
                done = False
        for k in range(8):
            cur[k] = new[k]
        if done:
            break
    for k in range(8):
        M[M_PL + k] = cur[k]
    M[B_PB], M[B_PB + 1], M[B_PB + 2] = cur[0], cur[1], cur[2]
    M[B_PA], M[B_PA + 1], M[B_PA + 2] = cur[3], cur[4], cur[5]
    M[B_ETA], M[B_ETA + 1] = cur[6], cur[7]
    if vref > 0.0:
        M[B_INV_VREF] = 1.0 / vref if C[CB_SPEED_DRAG] != 0.0 else 0.0


@njit(cache=True)
def paper_update(M, C, W, t, z0, z1, z2):
    """ModelPredictor.update for an accepted frame: the per-axis filter, then (adaptive, enough frames) the
    adaptation."""
    ok = ball_update(M, C, t, z0, z1, z2)
    if ok and C[C_ADAPTIVE] != 0.0 and M[B_NFRAMES] >= C[C_MIN_FRAMES]:
        paper_adapt(M, C, W)
    return ok


@njit(cache=True)
def paper_predict(M, hit_plane_x, floor_z, out):
    """predict_from_state's numbers into out (21,): [code (R_*; R_PAST for a hit time < 0, R_NO_REACH for none),
    has_bounce, bounce t, pc (3), vin (3), vout (3), hit t, ph (3), vh (3), -, -]."""
    for k in range(21):
        out[k] = _NAN
    out[1] = 0.0
    x = M[B_X : B_X + 7]
    bounced = M[B_BOUNCED] != 0.0
    t = M[B_T]
    pl = np.empty(8)
    for k in range(8):
        pl[k] = M[M_PL + k]
    b = x[6]
    if b != 0.0:
        pl[5 if bounced else 2] += b
    p0, p1, p2, v0, v1, v2 = x[0], x[1], x[2], x[3], x[4], x[5]
    if not bounced:
        tc = collision_time_scalar(p2, v2, pl[1], pl[2], _R)
        if math.isnan(tc) and contact_now(p2, v2, _R):
            tc = 0.0
        if math.isnan(tc):
            out[0] = R_NO_BOUNCE
            return
        c0, c1, c2, i0, i1, i2 = propagate_scalar(p0, p1, p2, v0, v1, v2, pl[0], pl[1], pl[2], tc)
        out[3], out[4], out[5] = c0, c1, c2
        if not ((abs(c0) <= _HL + _R) and (abs(c1) <= _HW + _R)):
            out[0] = R_OFF_TABLE
            return
        ex, ez = pl[6], pl[7]
        o0, o1, o2 = i0 * ex, i1 * ex, i2 * ez
        out[1] = 1.0
        out[2] = t + tc
        out[6], out[7], out[8] = i0, i1, i2
        out[9], out[10], out[11] = o0, o1, o2
        t0 = t + tc
        s0, s1, s2, u0, u1, u2 = c0, c1, c2, o0, o1, o2
    else:
        t0 = t
        s0, s1, s2, u0, u1, u2 = p0, p1, p2, v0, v1, v2
    th = crossing_time_x_scalar(s0, u0, pl[3], hit_plane_x)
    if math.isnan(th):
        out[0] = R_NO_REACH
        return
    if th < 0.0:
        out[0] = R_PAST
        return
    h0, h1, h2, g0, g1, g2 = propagate_scalar(s0, s1, s2, u0, u1, u2, pl[3], pl[4], pl[5], th)
    if h2 < floor_z + _R:
        out[0] = R_FLOOR
        return
    out[0] = R_OK
    out[12] = t0 + th
    out[13], out[14], out[15] = h0, h1, h2
    out[16], out[17], out[18] = g0, g1, g2
