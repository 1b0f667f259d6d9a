"""Compiled kernels (numba, ``@njit(cache=True)``, no fastmath) of the stroke planner's inner loops.

The Python functions of :mod:`pingpong_env.robot.arm` and :mod:`pingpong_env.robot.stroke` stay the public API and
the reference; these kernels do the same arithmetic (forward kinematics, the Jacobian, the damped-least-squares
inverse kinematics, the contact-posture search, the joint velocity, the quintic time law and its limit checks) on
numpy arrays in one call per plan, so the planner pays Python's call overhead a few times per plan instead of
thousands. Their answers agree with the plain path's to rounding (the linear algebra runs through LAPACK in a
different order; tests/test_arm_compiled.py bounds the difference).

Which path runs: :func:`use_compiled` (``StrokeConfig.compiled``, ``Kinematics.compiled``, and the environment
variable ``PINGPONG_COMPILED=0``, which turns every compiled path of the project off). Nothing compiles at import:
each kernel compiles on its first call (or loads from numba's on-disk cache, ``NUMBA_CACHE_DIR``).

A chain is an array ``S`` (steps, 20), one row per URDF joint root first: has_offset, offset xyz, has_rotation,
rotation (row-major 9), kind (0 fixed, 1 prismatic, 2 revolute), coordinate-axis index (-1: a general axis),
axis sign, unit axis xyz (:func:`chain_array`).
"""

from __future__ import annotations

import math
import os

import numpy as np
from numba import njit

#: environment variable that turns the compiled paths off (``0``, ``false``, ``no``, ``off``)
ENV_VAR = "PINGPONG_COMPILED"


def use_compiled(flag: bool = True) -> bool:
    """True when a compiled path asked for with ``flag`` runs: ``flag`` and not ``PINGPONG_COMPILED=0``."""
    return bool(flag) and os.environ.get(ENV_VAR, "1").strip().lower() not in ("0", "false", "no", "off")


def chain_array(steps: list) -> np.ndarray:
    """The chain of :func:`pingpong_env.robot.arm._compile`'s steps as the kernels' array (module docstring)."""
    S = np.zeros((len(steps), 20))
    for i, (xyz, rot, kind, idx, sign, axis) in enumerate(steps):
        if xyz is not None:
            S[i, 0] = 1.0
            S[i, 1:4] = xyz
        if rot is not None:
            S[i, 4] = 1.0
            S[i, 5:14] = rot
        S[i, 14] = kind
        S[i, 15] = idx
        S[i, 16] = sign
        S[i, 17:20] = axis
    return S


# -- kinematics ---------------------------------------------------------------------------------------------------


@njit(cache=True)
def _matmul9(R, B):
    out = np.empty(9)
    for r in range(3):
        for c in range(3):
            out[3 * r + c] = R[3 * r] * B[c] + R[3 * r + 1] * B[3 + c] + R[3 * r + 2] * B[6 + c]
    return out


@njit(cache=True)
def chain_fk(S, base_p, base_R, q):
    """(axes (n, 3), origins (n, 3), tool position (3,), tool rotation row-major (9,)) of the chain S at joints q:
    the arithmetic of :func:`pingpong_env.robot.arm._chain_fk`."""
    n = q.shape[0]
    axes = np.empty((n, 3))
    origins = np.empty((n, 3))
    px, py, pz = base_p[0], base_p[1], base_p[2]
    R = base_R.copy()
    k = 0
    for row in range(S.shape[0]):
        st = S[row]
        if st[0] != 0.0:
            x, y, z = st[1], st[2], st[3]
            px += R[0] * x + R[1] * y + R[2] * z
            py += R[3] * x + R[4] * y + R[5] * z
            pz += R[6] * x + R[7] * y + R[8] * z
        if st[4] != 0.0:
            R = _matmul9(R, st[5:14])
        kind = int(st[14])
        if kind == 0:
            continue
        idx = int(st[15])
        sign = st[16]
        if idx >= 0:
            ax, ay, az = sign * R[idx], sign * R[3 + idx], sign * R[6 + idx]
        else:
            x, y, z = st[17], st[18], st[19]
            ax = R[0] * x + R[1] * y + R[2] * z
            ay = R[3] * x + R[4] * y + R[5] * z
            az = R[6] * x + R[7] * y + R[8] * z
        axes[k, 0], axes[k, 1], axes[k, 2] = ax, ay, az
        origins[k, 0], origins[k, 1], origins[k, 2] = px, py, pz
        qk = q[k]
        k += 1
        if kind == 1:
            px += ax * qk
            py += ay * qk
            pz += az * qk
            continue
        if idx < 0:
            x, y, z = st[17], st[18], st[19]
            c, s = np.cos(qk), np.sin(qk)
            C = 1.0 - c
            M = np.array(
                [
                    c + x * x * C,
                    x * y * C - z * s,
                    x * z * C + y * s,
                    y * x * C + z * s,
                    c + y * y * C,
                    y * z * C - x * s,
                    z * x * C - y * s,
                    z * y * C + x * s,
                    c + z * z * C,
                ]
            )
            R = _matmul9(R, M)
            continue
        c, s = math.cos(sign * qk), math.sin(sign * qk)
        if idx == 0:
            i, j = 1, 2
        elif idx == 1:
            i, j = 2, 0
        else:
            i, j = 0, 1
        for r0 in (0, 3, 6):
            ci, cj = R[r0 + i], R[r0 + j]
            R[r0 + i] = c * ci + s * cj
            R[r0 + j] = c * cj - s * ci
    p = np.empty(3)
    p[0], p[1], p[2] = px, py, pz
    return axes, origins, p, R


@njit(cache=True)
def jac_fk(S, base_p, base_R, prismatic, q):
    """(J (6, n), tool position (3,), tool rotation row-major (9,)): :meth:`Kinematics._jac_fk`."""
    axes, origins, p, R = chain_fk(S, base_p, base_R, q)
    n = q.shape[0]
    J = np.zeros((6, n))
    for k in range(n):
        ax, ay, az = axes[k, 0], axes[k, 1], axes[k, 2]
        if prismatic[k]:
            J[0, k], J[1, k], J[2, k] = ax, ay, az
        else:
            dx, dy, dz = p[0] - origins[k, 0], p[1] - origins[k, 1], p[2] - origins[k, 2]
            J[0, k] = ay * dz - az * dy
            J[1, k] = az * dx - ax * dz
            J[2, k] = ax * dy - ay * dx
            J[3, k], J[4, k], J[5, k] = ax, ay, az
    return J, p, R


@njit(cache=True)
def ik(S, base_p, base_R, prismatic, lower, upper, vel_limit, pos, normal, seed, max_iter, tol):
    """(q, position error [m], normal error [rad]): :meth:`Kinematics.ik`'s damped least squares."""
    nn = math.sqrt(normal[0] ** 2 + normal[1] ** 2 + normal[2] ** 2)
    tx, ty, tz = normal[0] / nn, normal[1] / nn, normal[2] / nn
    q = seed.copy()
    q_ref = q.copy()
    nj = q.shape[0]
    ep, en = np.inf, np.inf
    vl2 = vel_limit**2
    W = vl2 / np.max(vl2)
    hist = np.empty(max_iter + 1)
    nh = 0
    A = np.empty((6, nj))
    e = np.empty(6)
    for _it in range(1, max_iter + 1):
        J, p, R = jac_fk(S, base_p, base_R, prismatic, q)
        nx, ny, nz = R[2], R[5], R[8]
        epx, epy, epz = pos[0] - p[0], pos[1] - p[1], pos[2] - p[2]
        ewx, ewy, ewz = ny * tz - nz * ty, nz * tx - nx * tz, nx * ty - ny * tx
        ep = math.sqrt(epx * epx + epy * epy + epz * epz)
        en = math.acos(min(max(nx * tx + ny * ty + nz * tz, -1.0), 1.0))
        if ep < tol and en < tol:
            break
        for c in range(nj):
            A[0, c], A[1, c], A[2, c] = J[0, c], J[1, c], J[2, c]
            d = nx * J[3, c] + ny * J[4, c] + nz * J[5, c]
            A[3, c] = J[3, c] - nx * d
            A[4, c] = J[4, c] - ny * d
            A[5, c] = J[5, c] - nz * d
        s = math.sqrt(ewx**2 + ewy**2 + ewz**2)
        f = en / s if s > 1e-12 else 0.0
        e[0], e[1], e[2], e[3], e[4], e[5] = epx, epy, epz, ewx * f, ewy * f, ewz * f
        err = ep + 0.2 * en
        hist[nh] = err
        nh += 1
        if nh > 8 and err > 0.95 * hist[nh - 9]:
            break
        lam2 = min(1e-2, (0.5 * err) ** 2) + 1e-8
        AW = A * W
        G = AW @ A.T
        for i in range(6):
            G[i, i] += lam2
        Ginv = np.linalg.inv(G)
        dq = AW.T @ (Ginv @ e)
        if err > 1e-3:
            r = q_ref - q
            dq += (r - AW.T @ (Ginv @ (A @ r))) * 0.2
        step = np.max(np.abs(dq))
        if step > 0.5:
            dq *= 0.5 / step
        q = np.minimum(np.maximum(q + dq, lower), upper)
    return q, ep, en


@njit(cache=True)
def _ik_ok(ep, en):
    return ep < 2e-3 and en < 2e-2


@njit(cache=True)
def swing_cost(q, q_from, vel_limit):
    """max_i |q_i - q_from_i| / qd_max_i [s] (:meth:`Kinematics.swing_cost`)."""
    return np.max(np.abs(q - q_from) / vel_limit)


@njit(cache=True)
def fastest_pose(
    S, base_p, base_R, prismatic, lower, upper, vel_limit, pos, normal, q, q_from, rounds, power, max_step, goal
):
    """(q, position error, normal error, round of the best pose (0: q's own)): :meth:`Kinematics.fastest_pose`."""
    nn = math.sqrt(normal[0] ** 2 + normal[1] ** 2 + normal[2] ** 2)
    n_t = normal / nn
    nj = q.shape[0]
    _, _, p, R = chain_fk(S, base_p, base_R, q)
    d0 = pos - p
    best_q = q.copy()
    best_ep = math.sqrt(d0[0] ** 2 + d0[1] ** 2 + d0[2] ** 2)
    best_en = math.acos(min(max(R[2] * n_t[0] + R[5] * n_t[1] + R[8] * n_t[2], -1.0), 1.0))
    best_r = 0
    best_cost = swing_cost(best_q, q_from, vel_limit)
    cur = best_q
    proj = np.eye(3) - np.outer(n_t, n_t)
    A6 = np.empty((6, nj))
    for r in range(1, rounds + 1):
        if best_cost <= goal:
            break
        J, _, _ = jac_fk(S, base_p, base_R, prismatic, cur)
        A6[0:3] = J[0:3]
        A6[3:6] = proj @ np.ascontiguousarray(J[3:6])
        Vt = np.linalg.svd(A6)[2]
        N = np.ascontiguousarray(Vt[5:].T)  # (n, 2)
        M = N / vel_limit.reshape(-1, 1)
        d = (cur - q_from) / vel_limit
        z = np.zeros(2)
        for _ in range(4):
            e = d + M @ z
            s = np.max(np.abs(e))
            if s <= 0.0:
                break
            u = e / s
            g = M.T @ u ** (power - 1)
            H = (M * ((power - 1) * u ** (power - 2)).reshape(-1, 1)).T @ M + 1e-9 * np.eye(2)
            z = z - np.linalg.solve(H, g) * s
            step = np.max(np.abs(N @ z))
            if step > max_step:
                z *= max_step / step
        if not np.any(z):
            break
        seed = np.minimum(np.maximum(cur + N @ z, lower), upper)
        qi, ep, en = ik(S, base_p, base_R, prismatic, lower, upper, vel_limit, pos, n_t, seed, 40, 1e-5)
        cost = swing_cost(qi, q_from, vel_limit)
        if not _ik_ok(ep, en) or cost >= best_cost - 1e-6:
            break
        best_q, best_ep, best_en, best_r, best_cost, cur = qi, ep, en, r, cost, qi
    return best_q, best_ep, best_en, best_r


@njit(cache=True)
def joint_velocity(S, base_p, base_R, prismatic, vel_limit, q, v_lin):
    """Joint velocities giving the paddle centre velocity v_lin with no tilt of the face normal
    (:meth:`Kinematics.joint_velocity`)."""
    J, _, R = jac_fk(S, base_p, base_R, prismatic, q)
    nj = q.shape[0]
    n = np.array([R[2], R[5], R[8]])
    P = np.eye(3) - np.outer(n, n)
    A = np.empty((6, nj))
    A[0:3] = J[0:3]
    A[3:6] = P @ np.ascontiguousarray(J[3:6])
    A = A * vel_limit
    rhs = np.zeros(6)
    rhs[0:3] = v_lin
    return vel_limit * (np.linalg.pinv(A, 1e-6) @ rhs)


# -- the time law ---------------------------------------------------------------------------------------------------

_FLAT_W = np.array([1.0 / 14.0, -5.0 / 14.0, 9.0 / 14.0, -0.5, 1.0 / 7.0])


@njit(cache=True)
def quintic_coeffs(p0, v0, a0, p1, v1, a1, T, flat):
    """Coefficients (6 or, with flat != 0, 8 rows; one column per joint) of :func:`stroke.quintic_coeffs` for
    joint arrays (each (n,))."""
    T2, T3, T4, T5 = T * T, T**3, T**4, T**5
    c0, c1, c2 = p0, v0, 0.5 * a0
    d = p1 - (c0 + c1 * T + c2 * T2)
    dv = v1 - (c1 + 2 * c2 * T)
    da = a1 - 2 * c2
    nj = p1.shape[0]
    rows = 6 if flat == 0.0 else 8
    c = np.zeros((rows, nj))
    c[0], c[1], c[2] = c0, c1, c2
    c[3] = (10 * d - 4 * dv * T + 0.5 * da * T2) / T3
    c[4] = (-15 * d + 7 * dv * T - da * T2) / T4
    c[5] = (6 * d - 3 * dv * T + 0.5 * da * T2) / T5
    if flat != 0.0:
        f = flat * d
        c[3] = c[3] + f * _FLAT_W[0] / T3
        c[4] = c[4] + f * _FLAT_W[1] / T4
        c[5] = c[5] + f * _FLAT_W[2] / T5
        c[6] = f * _FLAT_W[3] / T**6
        c[7] = f * _FLAT_W[4] / T**7
    return c


@njit(cache=True)
def quintic_eval(c, s):
    """Positions and velocities (m, n) of coefficients c at local times s (m,) (:func:`stroke.quintic_eval`)."""
    m, nj = s.shape[0], c.shape[1]
    P = np.empty((m, nj))
    V = np.empty((m, nj))
    deg = c.shape[0] - 1
    for i in range(m):
        si = s[i]
        for j in range(nj):
            if deg > 5:
                p = c[deg, j] + 0.0 * si
                v = deg * c[deg, j] + 0.0 * si
                for k in range(deg - 1, -1, -1):
                    p = c[k, j] + si * p
                    if k > 0:
                        v = k * c[k, j] + si * v
            else:
                p = c[0, j] + si * (c[1, j] + si * (c[2, j] + si * (c[3, j] + si * (c[4, j] + si * c[5, j]))))
                v = c[1, j] + si * (2 * c[2, j] + si * (3 * c[3, j] + si * (4 * c[4, j] + si * 5 * c[5, j])))
            P[i, j] = p
            V[i, j] = v
    return P, V


@njit(cache=True)
def quintic_peak_accel(c, T, samples):
    """Largest |acceleration| per joint of coefficients c over ``samples`` points of [0, T] (ends included)."""
    nj = c.shape[1]
    deg = c.shape[0] - 1
    out = np.zeros(nj)
    s_all = np.linspace(0.0, T, samples)
    for i in range(samples):
        s = s_all[i]
        for j in range(nj):
            if deg > 5:
                a = deg * (deg - 1) * c[deg, j] + 0.0 * s
                for k in range(deg - 1, 1, -1):
                    a = k * (k - 1) * c[k, j] + s * a
            else:
                a = 2 * c[2, j] + s * (6 * c[3, j] + s * (12 * c[4, j] + s * 20 * c[5, j]))
            out[j] = max(out[j], abs(a))
    return out


@njit(cache=True)
def segments(q0, qd0, qdd0, q_c, qd_full, T, Tf, samples, flat):
    """(P_move, A, P_unit, B, PF, F): :class:`stroke._Segments`' sampled swing and follow-through."""
    zero = np.zeros(q_c.shape[0])
    s1 = np.linspace(0.0, T, samples)
    s2 = np.linspace(0.0, Tf, samples)
    P_move, A = quintic_eval(quintic_coeffs(q0, qd0, qdd0, q_c, zero, zero, T, flat), s1)
    P_unit, B = quintic_eval(quintic_coeffs(zero, zero, zero, zero, qd_full, zero, T, 0.0), s1)
    PF, F = quintic_eval(quintic_coeffs(zero, qd_full, zero, 0.5 * Tf * qd_full, zero, zero, Tf, 0.0), s2)
    return P_move, A, P_unit, B, PF, F


@njit(cache=True)
def seg_check(seg, q_c, k, vmax, lower, upper):
    """(largest |joint velocity| / vmax over both segments at fraction k, whether a joint leaves its limits):
    :meth:`stroke._Segments.check`."""
    P_move, A, P_unit, B, PF, F = seg
    m, nj = A.shape
    r1 = 0.0
    rf = 0.0
    over = False
    for i in range(m):
        for j in range(nj):
            r1 = max(r1, abs(A[i, j] + k * B[i, j]) / vmax[j])
            rf = max(rf, abs(F[i, j]) / vmax[j])
            p1 = P_move[i, j] + k * P_unit[i, j]
            p2 = q_c[j] + k * PF[i, j]
            if p1 < lower[j] - 1e-9 or p1 > upper[j] + 1e-9 or p2 < lower[j] - 1e-9 or p2 > upper[j] + 1e-9:
                over = True
    return max(r1, abs(k) * rf), over


@njit(cache=True)
def seg_max_fraction(seg, vmax):
    """Largest k in [0, 1] with |joint velocity| <= vmax on both segments (_Segments.max_fraction)."""
    _, A, _, B, _, F = seg
    m, nj = A.shape
    lim = np.inf
    for i in range(m):
        for j in range(nj):
            if abs(A[i, j]) > vmax[j] * (1.0 + 1e-12):
                return 0.0
    for i in range(m):
        for j in range(nj):
            b = B[i, j]
            if b > 0:
                lim = min(lim, (vmax[j] - A[i, j]) / b)
            elif b < 0:
                lim = min(lim, (-vmax[j] - A[i, j]) / b)
            if F[i, j] != 0:
                lim = min(lim, vmax[j] / abs(F[i, j]))
    return min(max(lim * (1.0 - 1e-9), 0.0), 1.0)


# reason codes of plan() (stroke.plan_stroke maps them to names)
R_IK, R_SPEED, R_LATE, R_JOINT = 1, 2, 3, 4


@njit(cache=True)
def _contact(S, base_p, base_R, prismatic, vel_limit, q, offset, q0, qd0, qdd0, speed, T1, Tf, samples):
    _, _, p_c, R_c = chain_fk(S, base_p, base_R, q)
    nrm = np.array([R_c[2], R_c[5], R_c[8]])
    unit = joint_velocity(S, base_p, base_R, prismatic, vel_limit, q, nrm)
    seg = segments(q0, qd0, qdd0, q, unit * speed, T1, Tf, samples, 0.0)
    return p_c + offset * nrm, unit, seg


@njit(cache=True)
def plan(
    S,
    base_p,
    base_R,
    prismatic,
    lower,
    upper,
    vel_limit,
    q0,
    qd0,
    qdd0,
    q_seed,
    target,
    normal,
    speed,
    t_start,
    t_c,
    Tf,
    offset,
    limit_margin,
    samples,
    fastest_posture,
    flat_top,
    flat_factor,
    quintic_peak,
    accel_limit,
    stretch,
):
    """The numeric body of :func:`stroke.plan_stroke` after its contact-time check, in one call. Returns (status
    (0 a plan, 1 none: it would be late and ``stretch`` is False, 2 the accel limit has the wrong length), t_c, q_c,
    qd_c, q_f (clipped), speed fraction k, contact_pos, ik position error, flat factor, reason codes (4,), their
    number)."""
    codes = np.zeros(4, np.int64)
    nc = 0
    qi, ep, en = ik(S, base_p, base_R, prismatic, lower, upper, vel_limit, target, normal, q_seed, 40, 1e-5)
    ok = _ik_ok(ep, en)
    if not ok:
        codes[nc] = R_IK
        nc += 1
    vmax = vel_limit * limit_margin
    T1 = t_c - t_start
    q_c = qi
    ik_err = ep
    contact_pos, qd_unit, seg = _contact(
        S, base_p, base_R, prismatic, vel_limit, q_c, offset, q0, qd0, qdd0, speed, T1, Tf, samples
    )
    goal = limit_margin * T1 / quintic_peak
    if fastest_posture and ok and swing_cost(q_c, q0, vel_limit) < 2.0 * goal:
        move_ratio = seg_check(seg, q_c, 0.0, vmax, lower, upper)[0]
        if move_ratio > 1.0:
            fq, fep, _, fr = fastest_pose(
                S, base_p, base_R, prismatic, lower, upper, vel_limit, target, normal, q_c, q0, 6, 16, 0.3, 0.85 * goal
            )
            if fr > 0:
                a_pos, a_unit, a_seg = _contact(
                    S, base_p, base_R, prismatic, vel_limit, fq, offset, q0, qd0, qdd0, speed, T1, Tf, samples
                )
                if seg_check(a_seg, fq, 0.0, vmax, lower, upper)[0] < move_ratio:
                    q_c, contact_pos, qd_unit, seg, ik_err = fq, a_pos, a_unit, a_seg, fep
    k = 1.0
    qd_c = qd_unit * speed * k
    q_f = q_c + 0.5 * Tf * qd_c
    ratio, over = seg_check(seg, q_c, 1.0, vmax, lower, upper)
    if ratio > 1.0 and speed > 0.0:
        k = seg_max_fraction(seg, vmax)
        codes[nc] = R_SPEED
        nc += 1
        qd_c = qd_unit * speed * k
        q_f = q_c + 0.5 * Tf * qd_c
        ratio, over = seg_check(seg, q_c, k, vmax, lower, upper)
    if ratio > 1.0 and flat_top:
        fseg = segments(q0, qd0, qdd0, q_c, qd_unit * speed, T1, Tf, samples, flat_factor)
        fvmax = vmax * (1.0 - 1e-3)
        fk = 1.0
        f_ratio, f_over = seg_check(fseg, q_c, 1.0, fvmax, lower, upper)
        if f_ratio > 1.0 and speed > 0.0:
            fk = seg_max_fraction(fseg, fvmax)
            f_ratio, f_over = seg_check(fseg, q_c, fk, fvmax, lower, upper)
        if f_ratio <= 1.0:
            if accel_limit.shape[0] != q_c.shape[0]:
                return 2, t_c, q_c, qd_c, q_f, k, contact_pos, ik_err, 0.0, codes, nc
            f_qd_c = qd_unit * speed * fk
            f_q_f = np.minimum(np.maximum(q_c + 0.5 * Tf * f_qd_c, lower), upper)
            fcodes = np.zeros(4, np.int64)
            fn = 0
            for i in range(nc):
                if codes[i] != R_SPEED:
                    fcodes[fn] = codes[i]
                    fn += 1
            if fk < 1.0:
                fcodes[fn] = R_SPEED
                fn += 1
            if f_over:
                fcodes[fn] = R_JOINT
                fn += 1
            # the plan's own quintics (StrokePlan), sampled at 21 points each for their peak accelerations
            t0 = t_start
            t_f = t_c + Tf
            zero = np.zeros(q_c.shape[0])
            c1 = quintic_coeffs(q0, qd0, qdd0, q_c, f_qd_c, zero, t_c - t0, flat_factor)
            c2 = quintic_coeffs(q_c, f_qd_c, zero, f_q_f, zero, zero, t_f - t_c, 0.0)
            acc = np.maximum(quintic_peak_accel(c1, t_c - t0, 21), quintic_peak_accel(c2, t_f - t_c, 21))
            if np.all(acc <= accel_limit):
                return 0, t_c, q_c, f_qd_c, f_q_f, fk, contact_pos, ik_err, flat_factor, fcodes, fn
    if ratio > 1.0 and not stretch:
        return 1, t_c, q_c, qd_c, q_f, k, contact_pos, ik_err, 0.0, codes, nc
    if ratio > 1.0:
        T_base = T1
        lo, hi = 0, 30
        found = False
        b_qd_c, b_q_f, b_over = qd_c, q_f, over
        while hi - lo > 1:
            mid = (lo + hi) // 2
            tseg = segments(q0, qd0, qdd0, q_c, qd_unit * speed, T_base * 1.1**mid, Tf, samples, 0.0)
            r_, o_ = seg_check(tseg, q_c, k, vmax, lower, upper)
            if r_ <= 1.0:
                hi = mid
                found = True
                b_over = o_
            else:
                lo = mid
        if not found:
            tseg = segments(q0, qd0, qdd0, q_c, qd_unit * speed, T_base * 1.1**hi, Tf, samples, 0.0)
            b_over = seg_check(tseg, q_c, k, vmax, lower, upper)[1]
        # qd_c and q_f depend on k only, not on the swing's duration
        qd_c, q_f, over = b_qd_c, b_q_f, b_over
        T1 = T_base * 1.1**hi
        t_c = t_start + T1
        codes[nc] = R_LATE
        nc += 1
    if over:
        codes[nc] = R_JOINT
        nc += 1
    return 0, t_c, q_c, qd_c, np.minimum(np.maximum(q_f, lower), upper), k, contact_pos, ik_err, 0.0, codes, nc
