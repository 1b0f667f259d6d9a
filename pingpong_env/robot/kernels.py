"""Compiled kernels (numba, ``@njit(cache=True)``, no fastmath) of the stroke planner's inner loops.

The Python functions of :mod:`pingpong_env.robot.arm` and :mod:`pingpong_env.robot.stroke` stay the public API and
the reference; these kernels do the same arithmetic (forward kinematics, the Jacobian, the damped-least-squares
inverse kinematics, the contact-posture search, the joint velocity, the quintic time law and its limit checks) on
numpy arrays in one call per plan, so the planner pays Python's call overhead a few times per plan instead of
thousands. Their answers agree with the plain path's to rounding (the small linear solves and eigen-decompositions are
loops of their own, numpy's run through LAPACK; tests/test_arm_compiled.py bounds the difference).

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


# -- small dense linear algebra (loops: numba compiles these in a fraction of the time np.linalg's take) -----------


@njit(cache=True)
def solve_small(A, b):
    """(x, ok): the solution of A x = b (n x n, Gaussian elimination with partial pivoting); ok False (and x
    meaningless) when a pivot is exactly 0, where numpy's ``solve`` raises LinAlgError."""
    n = b.shape[0]
    M = A.copy()
    x = b.copy()
    for c in range(n):
        piv = c
        for r in range(c + 1, n):
            if abs(M[r, c]) > abs(M[piv, c]):
                piv = r
        if M[piv, c] == 0.0:
            return x, False
        if piv != c:
            for k in range(n):
                M[c, k], M[piv, k] = M[piv, k], M[c, k]
            x[c], x[piv] = x[piv], x[c]
        for r in range(c + 1, n):
            f = M[r, c] / M[c, c]
            if f != 0.0:
                for k in range(c, n):
                    M[r, k] -= f * M[c, k]
                x[r] -= f * x[c]
    for c in range(n - 1, -1, -1):
        acc = x[c]
        for k in range(c + 1, n):
            acc -= M[c, k] * x[k]
        x[c] = acc / M[c, c]
    return x, True


@njit(cache=True)
def chol_solve(G, b):
    """x with G x = b for a symmetric positive-definite G (Cholesky)."""
    n = b.shape[0]
    L = np.zeros((n, n))
    for j in range(n):
        acc = G[j, j]
        for k in range(j):
            acc -= L[j, k] * L[j, k]
        L[j, j] = math.sqrt(acc)
        for i in range(j + 1, n):
            acc = G[i, j]
            for k in range(j):
                acc -= L[i, k] * L[j, k]
            L[i, j] = acc / L[j, j]
    y = np.empty(n)
    for i in range(n):
        acc = b[i]
        for k in range(i):
            acc -= L[i, k] * y[k]
        y[i] = acc / L[i, i]
    x = np.empty(n)
    for i in range(n - 1, -1, -1):
        acc = y[i]
        for k in range(i + 1, n):
            acc -= L[k, i] * x[k]
        x[i] = acc / L[i, i]
    return x


@njit(cache=True)
def sym_eig(S):
    """(eigenvalues (n,), eigenvectors (n, n) as columns) of the symmetric S: cyclic Jacobi rotations until the
    off-diagonal part is below 1e-15 of the whole (in norm; rounding keeps it near 1e-16)."""
    n = S.shape[0]
    A = S.copy()
    V = np.eye(n)
    for _sweep in range(30):
        off = 0.0
        tot = 0.0
        for p in range(n):
            for q in range(n):
                tot += A[p, q] * A[p, q]
                if p != q:
                    off += A[p, q] * A[p, q]
        if off <= 1e-30 * tot:
            break
        for p in range(n - 1):
            for q in range(p + 1, n):
                apq = A[p, q]
                if apq == 0.0:
                    continue
                theta = (A[q, q] - A[p, p]) / (2.0 * apq)
                t = 1.0 / (abs(theta) + math.sqrt(theta * theta + 1.0))
                if theta < 0.0:
                    t = -t
                c = 1.0 / math.sqrt(t * t + 1.0)
                s = t * c
                for k in range(n):
                    akp, akq = A[k, p], A[k, q]
                    A[k, p] = c * akp - s * akq
                    A[k, q] = s * akp + c * akq
                for k in range(n):
                    apk, aqk = A[p, k], A[q, k]
                    A[p, k] = c * apk - s * aqk
                    A[q, k] = s * apk + c * aqk
                for k in range(n):
                    vkp, vkq = V[k, p], V[k, q]
                    V[k, p] = c * vkp - s * vkq
                    V[k, q] = s * vkp + c * vkq
    w = np.empty(n)
    for i in range(n):
        w[i] = A[i, i]
    return w, V


@njit(cache=True)
def _constraint_rows(J, nx, ny, nz):
    """(6, n): the rows of J's linear part and of its angular part projected off the unit normal (nx, ny, nz)."""
    nj = J.shape[1]
    A = np.empty((6, nj))
    for c in range(nj):
        A[0, c], A[1, c], A[2, c] = J[0, c], J[1, c], J[2, c]
        d = nx * J[3, c] + ny * J[4, c] + nz * J[5, c]
        A[3, c] = J[3, c] - nx * d
        A[4, c] = J[4, c] - ny * d
        A[5, c] = J[5, c] - nz * d
    return A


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
    q_ref = seed.copy()
    nj = q.shape[0]
    ep, en = np.inf, np.inf
    W = np.empty(nj)
    vmax2 = 0.0
    for c in range(nj):
        vmax2 = max(vmax2, vel_limit[c] ** 2)
    for c in range(nj):
        W[c] = vel_limit[c] ** 2 / vmax2
    hist = np.empty(max_iter + 1)
    nh = 0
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
        A = _constraint_rows(J, nx, ny, nz)
        s = math.sqrt(ewx**2 + ewy**2 + ewz**2)
        f = en / s if s > 1e-12 else 0.0
        e[0], e[1], e[2], e[3], e[4], e[5] = epx, epy, epz, ewx * f, ewy * f, ewz * f
        err = ep + 0.2 * en
        hist[nh] = err
        nh += 1
        if nh > 8 and err > 0.95 * hist[nh - 9]:
            break
        lam2 = min(1e-2, (0.5 * err) ** 2) + 1e-8
        # weighted DLS: dq = (A W)^T (A W A^T + lam2 I)^-1 e
        G = np.empty((6, 6))
        for i in range(6):
            for k in range(6):
                acc = 0.0
                for c in range(nj):
                    acc += A[i, c] * W[c] * A[k, c]
                G[i, k] = acc
            G[i, i] += lam2
        y = chol_solve(G, e)
        dq = np.zeros(nj)
        for c in range(nj):
            acc = 0.0
            for i in range(6):
                acc += A[i, c] * y[i]
            dq[c] = W[c] * acc
        if err > 1e-3:
            r = _axpy(q_ref, -1.0, q)
            Ar = np.zeros(6)
            for i in range(6):
                for c in range(nj):
                    Ar[i] += A[i, c] * r[c]
            y2 = chol_solve(G, Ar)
            for c in range(nj):
                acc = 0.0
                for i in range(6):
                    acc += A[i, c] * y2[i]
                dq[c] += (r[c] - W[c] * acc) * 0.2
        step = 0.0
        for c in range(nj):
            step = max(step, abs(dq[c]))
        scale = 0.5 / step if step > 0.5 else 1.0
        for c in range(nj):
            q[c] = min(max(q[c] + dq[c] * scale, lower[c]), upper[c])
    return q, ep, en


@njit(cache=True)
def _ik_ok(ep, en):
    return ep < 2e-3 and en < 2e-2


@njit(cache=True)
def swing_cost(q, q_from, vel_limit):
    """max_i |q_i - q_from_i| / qd_max_i [s] (:meth:`Kinematics.swing_cost`)."""
    out = 0.0
    for i in range(q.shape[0]):
        out = max(out, abs(q[i] - q_from[i]) / vel_limit[i])
    return out


@njit(cache=True)
def fastest_pose(
    S, base_p, base_R, prismatic, lower, upper, vel_limit, pos, normal, q, q_from, rounds, power, max_step, goal
):
    """(q, position error, normal error, round of the best pose (0: q's own)): :meth:`Kinematics.fastest_pose`."""
    nn = math.sqrt(normal[0] ** 2 + normal[1] ** 2 + normal[2] ** 2)
    n_t = np.empty(3)
    for i in range(3):
        n_t[i] = normal[i] / nn
    nj = q.shape[0]
    _, _, p, R = chain_fk(S, base_p, base_R, q)
    d0 = _axpy(pos, -1.0, p)
    best_q = q.copy()
    best_ep = math.sqrt(d0[0] ** 2 + d0[1] ** 2 + d0[2] ** 2)
    best_en = math.acos(min(max(R[2] * n_t[0] + R[5] * n_t[1] + R[8] * n_t[2], -1.0), 1.0))
    best_r = 0
    best_cost = swing_cost(best_q, q_from, vel_limit)
    cur = best_q
    for r in range(1, rounds + 1):
        if best_cost <= goal:
            break
        J, _, _ = jac_fk(S, base_p, base_R, prismatic, cur)
        A6 = _constraint_rows(J, n_t[0], n_t[1], n_t[2])
        # the constraints' null space (2 of the 7 joint motions): the eigenvectors of A^T A of its 2 least
        # eigenvalues (the right singular vectors of A's 2 least singular values)
        ATA = np.empty((nj, nj))
        for i in range(nj):
            for k in range(nj):
                acc = 0.0
                for m in range(6):
                    acc += A6[m, i] * A6[m, k]
                ATA[i, k] = acc
        w, V = sym_eig(ATA)
        i0 = 0
        for i in range(nj):
            if w[i] < w[i0]:
                i0 = i
        i1 = 1 if i0 == 0 else 0
        for i in range(nj):
            if i != i0 and w[i] < w[i1]:
                i1 = i
        N = np.empty((nj, 2))
        for i in range(nj):
            N[i, 0], N[i, 1] = V[i, i0], V[i, i1]
        M = np.empty((nj, 2))
        d = np.empty(nj)
        for i in range(nj):
            M[i, 0], M[i, 1] = N[i, 0] / vel_limit[i], N[i, 1] / vel_limit[i]
            d[i] = (cur[i] - q_from[i]) / vel_limit[i]
        z = np.zeros(2)
        e = np.empty(nj)
        for _ in range(4):  # Newton on the p-norm, scaled by the current max so nothing overflows
            s = 0.0
            for i in range(nj):
                e[i] = d[i] + M[i, 0] * z[0] + M[i, 1] * z[1]
                s = max(s, abs(e[i]))
            if s <= 0.0:
                break
            g = np.zeros(2)
            H = np.zeros((2, 2))
            for i in range(nj):
                u = e[i] / s
                gu = u ** (power - 1)
                hu = (power - 1) * u ** (power - 2)
                g[0] += M[i, 0] * gu
                g[1] += M[i, 1] * gu
                H[0, 0] += M[i, 0] * hu * M[i, 0]
                H[0, 1] += M[i, 0] * hu * M[i, 1]
                H[1, 1] += M[i, 1] * hu * M[i, 1]
            H[1, 0] = H[0, 1]
            H[0, 0] += 1e-9
            H[1, 1] += 1e-9
            dz, ok_ = solve_small(H, g)
            if not ok_:
                break
            z[0] -= dz[0] * s
            z[1] -= dz[1] * s
            step = 0.0
            for i in range(nj):
                step = max(step, abs(N[i, 0] * z[0] + N[i, 1] * z[1]))
            if step > max_step:
                z[0] *= max_step / step
                z[1] *= max_step / step
        if z[0] == 0.0 and z[1] == 0.0:
            break
        seed = np.empty(nj)
        for i in range(nj):
            seed[i] = min(max(cur[i] + N[i, 0] * z[0] + N[i, 1] * z[1], lower[i]), upper[i])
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
    A = _constraint_rows(J, R[2], R[5], R[8])
    for i in range(6):
        for c in range(nj):
            A[i, c] *= vel_limit[c]
    # pinv(A, rcond=1e-6) @ (v_lin, 0): A^T (A A^T)^+ rhs, the pseudo-inverse of A A^T over its eigenvalues above
    # 1e-12 of the largest (A's singular values above 1e-6 of the largest)
    G = np.empty((6, 6))
    for i in range(6):
        for k in range(6):
            acc = 0.0
            for c in range(nj):
                acc += A[i, c] * A[k, c]
            G[i, k] = acc
    w, V = sym_eig(G)
    cut = 1e-12 * np.max(w)
    y = np.zeros(6)
    for m in range(6):
        if w[m] > cut:
            proj = (V[0, m] * v_lin[0] + V[1, m] * v_lin[1] + V[2, m] * v_lin[2]) / w[m]
            for i in range(6):
                y[i] += V[i, m] * proj
    out = np.empty(nj)
    for c in range(nj):
        acc = 0.0
        for i in range(6):
            acc += A[i, c] * y[i]
        out[c] = vel_limit[c] * acc
    return out


# -- the time law ---------------------------------------------------------------------------------------------------

_FLAT_W = np.array([1.0 / 14.0, -5.0 / 14.0, 9.0 / 14.0, -0.5, 1.0 / 7.0])


@njit(cache=True)
def quintic_coeffs(p0, v0, a0, p1, v1, a1, T, flat):
    """Coefficients (6 or, with flat != 0, 8 rows; one column per joint) of :func:`stroke.quintic_coeffs` for
    joint arrays (each (n,)): the same expressions, joint by joint."""
    T2, T3, T4, T5 = T * T, T**3, T**4, T**5
    T6, T7 = T**6, T**7
    nj = p1.shape[0]
    rows = 6 if flat == 0.0 else 8
    c = np.zeros((rows, nj))
    w3, w4, w5, w6, w7 = _FLAT_W[0], _FLAT_W[1], _FLAT_W[2], _FLAT_W[3], _FLAT_W[4]
    for j in range(nj):
        c0, c1, c2 = p0[j], v0[j], 0.5 * a0[j]
        d = p1[j] - (c0 + c1 * T + c2 * T2)
        dv = v1[j] - (c1 + 2 * c2 * T)
        da = a1[j] - 2 * c2
        c3 = (10 * d - 4 * dv * T + 0.5 * da * T2) / T3
        c4 = (-15 * d + 7 * dv * T - da * T2) / T4
        c5 = (6 * d - 3 * dv * T + 0.5 * da * T2) / T5
        c[0, j], c[1, j], c[2, j] = c0, c1, c2
        if flat == 0.0:
            c[3, j], c[4, j], c[5, j] = c3, c4, c5
        else:
            f = flat * d
            c[3, j], c[4, j], c[5, j] = c3 + f * w3 / T3, c4 + f * w4 / T4, c5 + f * w5 / T5
            c[6, j], c[7, j] = f * w6 / T6, f * w7 / T7
    return c


@njit(cache=True)
def _axpy(y, a, x):
    """y + a x for arrays y, x (n,) and a float a (a new array)."""
    out = np.empty(x.shape[0])
    for i in range(x.shape[0]):
        out[i] = y[i] + a * x[i]
    return out


@njit(cache=True)
def _scale(x, a):
    """a x (a new array)."""
    out = np.empty(x.shape[0])
    for i in range(x.shape[0]):
        out[i] = x[i] * a
    return out


@njit(cache=True)
def _clip(x, lo, hi):
    """x clipped to [lo, hi] elementwise (a new array)."""
    out = np.empty(x.shape[0])
    for i in range(x.shape[0]):
        out[i] = min(max(x[i], lo[i]), hi[i])
    return out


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
    PF, F = quintic_eval(quintic_coeffs(zero, qd_full, zero, _scale(qd_full, 0.5 * Tf), zero, zero, Tf, 0.0), s2)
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
    seg = segments(q0, qd0, qdd0, q, _scale(unit, speed), T1, Tf, samples, 0.0)
    return _axpy(p_c, offset, nrm), unit, seg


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
    vmax = _scale(vel_limit, limit_margin)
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
    qd_c = _scale(_scale(qd_unit, speed), k)
    q_f = _axpy(q_c, 0.5 * Tf, qd_c)
    ratio, over = seg_check(seg, q_c, 1.0, vmax, lower, upper)
    if ratio > 1.0 and speed > 0.0:
        k = seg_max_fraction(seg, vmax)
        codes[nc] = R_SPEED
        nc += 1
        qd_c = _scale(_scale(qd_unit, speed), k)
        q_f = _axpy(q_c, 0.5 * Tf, qd_c)
        ratio, over = seg_check(seg, q_c, k, vmax, lower, upper)
    if ratio > 1.0 and flat_top:
        fseg = segments(q0, qd0, qdd0, q_c, _scale(qd_unit, speed), T1, Tf, samples, flat_factor)
        fvmax = _scale(vmax, 1.0 - 1e-3)
        fk = 1.0
        f_ratio, f_over = seg_check(fseg, q_c, 1.0, fvmax, lower, upper)
        if f_ratio > 1.0 and speed > 0.0:
            fk = seg_max_fraction(fseg, fvmax)
            f_ratio, f_over = seg_check(fseg, q_c, fk, fvmax, lower, upper)
        if f_ratio <= 1.0:
            if accel_limit.shape[0] != q_c.shape[0]:
                return 2, t_c, q_c, qd_c, q_f, k, contact_pos, ik_err, 0.0, codes, nc
            f_qd_c = _scale(_scale(qd_unit, speed), fk)
            f_q_f = _clip(_axpy(q_c, 0.5 * Tf, f_qd_c), lower, upper)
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
            a1 = quintic_peak_accel(c1, t_c - t0, 21)
            a2 = quintic_peak_accel(c2, t_f - t_c, 21)
            within = True
            for j in range(a1.shape[0]):
                if max(a1[j], a2[j]) > accel_limit[j]:
                    within = False
            if within:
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
            tseg = segments(q0, qd0, qdd0, q_c, _scale(qd_unit, speed), T_base * 1.1**mid, Tf, samples, 0.0)
            r_, o_ = seg_check(tseg, q_c, k, vmax, lower, upper)
            if r_ <= 1.0:
                hi = mid
                found = True
                b_over = o_
            else:
                lo = mid
        if not found:
            tseg = segments(q0, qd0, qdd0, q_c, _scale(qd_unit, speed), T_base * 1.1**hi, Tf, samples, 0.0)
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
    return 0, t_c, q_c, qd_c, _clip(q_f, lower, upper), k, contact_pos, ik_err, 0.0, codes, nc
