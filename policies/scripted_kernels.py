"""Compiled kernels (numba, ``@njit(cache=True)``, no fastmath) of the scripted controller's per-decision solve.

:class:`policies.scripted.ScriptedController`'s methods stay the API and the reference; with
``ScriptedConfig.compiled`` (and not ``PINGPONG_COMPILED=0``) its rubber inversion and its two Newton solves on the
stroke (each a loop over the rubber model and the flight after it) run here in one call each. The rubber model is
:func:`pingpong_env.world.bounce.rebound_scalar` with the paddle's speed-dependent restitution
(:meth:`pingpong_env.robot.paddle.PaddleConfig.restitution`), the flight the world's RK4
(:mod:`pingpong_env.world._flight_kernels`), the same operations in the same order; the 3 x 3 solves by Gaussian
elimination (:func:`pingpong_env.robot.kernels.solve_small`; numpy's run through LAPACK), so answers agree with the
plain path's to rounding.

``pad``: (restitution_slow, restitution_fast, speed_slow [m/s], speed_fast [m/s], friction, shell inertia factor,
ball radius [m]); ``aero``: (k_d, k_m, g_eff, spin_decay) of the flight with spin; ``steps``: RK4 steps of a flight.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from pingpong_env.robot.kernels import solve_small
from pingpong_env.world._flight_kernels import rk4_steps


@njit(cache=True)
def rebound(v_in, w_in, pitch, yaw, speed, pad):
    """(v_out (3,), w_out (3,)) of :meth:`ScriptedController.rebound` for the face (pitch, yaw) [rad] moving at
    ``speed`` [m/s] along its normal."""
    e_slow, e_fast, s_slow, s_fast, mu, alpha, radius = pad
    cp = math.cos(pitch)
    nx, ny, nz = -cp * math.cos(yaw), cp * math.sin(yaw), math.sin(pitch)
    ux, uy, uz = speed * nx, speed * ny, speed * nz
    vx, vy, vz = v_in[0] - ux, v_in[1] - uy, v_in[2] - uz
    wx, wy, wz = w_in[0], w_in[1], w_in[2]
    vn = vx * nx + vy * ny + vz * nz
    f = min(max((abs(vn) - s_slow) / (s_fast - s_slow), 0.0), 1.0)
    e = e_slow + f * (e_fast - e_slow)
    vo = np.empty(3)
    wo = np.empty(3)
    if vn >= 0.0:
        vo[0], vo[1], vo[2] = vx + ux, vy + uy, vz + uz
        wo[0], wo[1], wo[2] = wx, wy, wz
        return vo, wo
    cx = wy * nz - wz * ny
    cy = wz * nx - wx * nz
    cz = wx * ny - wy * nx
    sx = vx - vn * nx - radius * cx
    sy = vy - vn * ny - radius * cy
    sz = vz - vn * nz - radius * cz
    s = math.sqrt(sx * sx + sy * sy + sz * sz)
    jn = (1.0 + e) * (-vn)
    if s > 0.0:
        pm = min(mu * jn, (1.0 + 0.0) * alpha / (1.0 + alpha) * s) / s
        px, py, pz = -pm * sx, -pm * sy, -pm * sz
    else:
        px = py = pz = 0.0
    k = 1.0 / (alpha * radius)
    vo[0] = vx + jn * nx + px + ux
    vo[1] = vy + jn * ny + py + uy
    vo[2] = vz + jn * nz + pz + uz
    wo[0] = wx - (ny * pz - nz * py) * k
    wo[1] = wy - (nz * px - nx * pz) * k
    wo[2] = wz - (nx * py - ny * px) * k
    return vo, wo


@njit(cache=True)
def land(p0, v0, w0, T, steps, aero):
    """End point (3,) [m] of the flight with spin over T [s] (:meth:`ScriptedController._land`)."""
    kd, km, g, c = aero
    s = (p0[0], p0[1], p0[2], v0[0], v0[1], v0[2], w0[0], w0[1], w0[2])
    out = rk4_steps(s, T / steps, steps, kd, km, g, c)
    return np.array([out[0], out[1], out[2]])


@njit(cache=True)
def shoot(pos, v_out, goal, T, w, aero, steps):
    """v_out corrected by three fixed-point steps so that the flight with spin w is at ``goal`` after T
    (:meth:`ScriptedController._shoot` with a spin)."""
    v = v_out.copy()
    for _ in range(3):
        p = land(pos, v, w, T, steps, aero)
        for i in range(3):
            v[i] = v[i] + (goal[i] - p[i]) / T
    return v


@njit(cache=True)
def _stroke_miss(pos, v_in, w_in, goal, pitch, yaw, speed, T, pad, aero, steps):
    v, w = rebound(v_in, w_in, pitch, yaw, speed, pad)
    p = land(pos, v, w, T, steps, aero)
    for i in range(3):
        p[i] -= goal[i]
    return p


@njit(cache=True)
def _vout_miss(v_in, w_in, v_out, x0, x1, x2, pad):
    v = rebound(v_in, w_in, x0, x1, x2, pad)[0]
    for i in range(3):
        v[i] -= v_out[i]
    return v


@njit(cache=True)
def _newton_step(z, J, f, scale_face, scale_third, clip, lo, hi):
    """(z + dz / step, True) with J dz = -f, step = max(1, max(|dz_0|, |dz_1|) / scale_face, |dz_2| / scale_third)
    (a scale <= 0 leaves its term out), clipped to [lo, hi] with ``clip``; (z, False) where J is singular."""
    dz, ok = solve_small(J, -f)
    if not ok:
        return z, False
    step = 1.0
    if scale_face > 0.0:
        step = max(step, max(abs(dz[0]), abs(dz[1])) / scale_face)
    if scale_third > 0.0:
        step = max(step, abs(dz[2]) / scale_third)
    out = np.empty(3)
    for i in range(3):
        v = z[i] + dz[i] / step
        out[i] = min(max(v, lo[i]), hi[i]) if clip else v
    return out, True


@njit(cache=True)
def _max_abs(f):
    return max(abs(f[0]), abs(f[1]), abs(f[2]))


@njit(cache=True)
def invert_rubber(v_in, w_in, v_out, x, pad):
    """(pitch, yaw, speed) whose rebound sends the ball off at v_out (:meth:`ScriptedController._invert_rubber`)."""
    eps = (1e-5, 1e-5, 1e-4)
    lo = np.array([-1.45, -1.45, -20.0])
    hi = np.array([1.45, 1.45, 20.0])
    x = x.copy()
    J = np.empty((3, 3))
    for _ in range(8):
        f = _vout_miss(v_in, w_in, v_out, x[0], x[1], x[2], pad)
        if f[0] * f[0] + f[1] * f[1] + f[2] * f[2] < 1e-8:
            break
        for k in range(3):
            xk = x.copy()
            xk[k] += eps[k]
            fk = _vout_miss(v_in, w_in, v_out, xk[0], xk[1], xk[2], pad)
            for i in range(3):
                J[i, k] = (fk[i] - f[i]) / eps[k]
        x, ok = _newton_step(x, J, f, 0.3, 0.0, True, lo, hi)
        if not ok:
            break
    return x


@njit(cache=True)
def polish(pos, v_in, w_in, goal, T, x, tol, pad, aero, steps):
    """Newton's method on (pitch, yaw, speed) (:meth:`ScriptedController._polish`, 4 steps)."""
    eps = (1e-5, 1e-5, 1e-4)
    z = x.copy()
    J = np.empty((3, 3))
    f = _stroke_miss(pos, v_in, w_in, goal, z[0], z[1], z[2], T, pad, aero, steps)
    for _ in range(4):
        if _max_abs(f) < tol:
            break
        for k in range(3):
            zk = z.copy()
            zk[k] += eps[k]
            fk = _stroke_miss(pos, v_in, w_in, goal, zk[0], zk[1], zk[2], T, pad, aero, steps)
            for i in range(3):
                J[i, k] = (fk[i] - f[i]) / eps[k]
        z, ok = _newton_step(z, J, f, 0.0, 0.0, False, z, z)
        if not ok:
            break
        f = _stroke_miss(pos, v_in, w_in, goal, z[0], z[1], z[2], T, pad, aero, steps)
    return z


@njit(cache=True)
def polish_at_speed(pos, v_in, w_in, goal, T, x, speed, tol, pad, aero, steps):
    """Newton's method on (pitch, yaw, flight time) at the paddle speed ``speed`` (6 steps): ((pitch, yaw, speed),
    flight time [s], remaining miss [m]) (:meth:`ScriptedController._polish_at_speed`)."""
    eps = (1e-5, 1e-5, 1e-4)
    lo = np.array([-1.45, -1.45, 0.2])
    hi = np.array([1.45, 1.45, 3.0])
    z = np.array([x[0], x[1], T])
    J = np.empty((3, 3))
    f = _stroke_miss(pos, v_in, w_in, goal, z[0], z[1], speed, z[2], pad, aero, steps)
    for _ in range(6):
        if _max_abs(f) < tol:
            break
        for k in range(3):
            zk = z.copy()
            zk[k] += eps[k]
            fk = _stroke_miss(pos, v_in, w_in, goal, zk[0], zk[1], speed, zk[2], pad, aero, steps)
            for i in range(3):
                J[i, k] = (fk[i] - f[i]) / eps[k]
        z, ok = _newton_step(z, J, f, 0.3, 0.2, True, lo, hi)
        if not ok:
            break
        f = _stroke_miss(pos, v_in, w_in, goal, z[0], z[1], speed, z[2], pad, aero, steps)
    return np.array([z[0], z[1], speed]), z[2], math.sqrt(f[0] * f[0] + f[1] * f[1] + f[2] * f[2])


def warm_up() -> None:
    """Compile (or load from the cache) every kernel of this module by one call of each."""
    pad = (0.9, 0.75, 2.0, 20.0, 0.8, 2.0 / 3.0, 0.02)
    aero = (0.1, 0.001, 9.8, 0.0)
    v, w, x = np.array([5.0, 0.0, 1.0]), np.zeros(3), np.array([0.2, 0.0, 2.0])
    pos, goal = np.array([1.6, 0.0, 0.3]), np.array([-0.8, 0.0, 0.02])
    rebound(v, w, 0.2, 0.0, 2.0, pad)
    land(pos, v, w, 0.5, 25, aero)
    invert_rubber(v, w, np.array([-5.0, 0.0, 2.0]), x, pad)
    polish(pos, v, w, goal, 0.5, x, 0.002, pad, aero, 25)
    polish_at_speed(pos, v, w, goal, 0.5, x, 2.0, 0.002, pad, aero, 25)
    shoot(pos, v, goal, 0.5, w, aero, 25)
