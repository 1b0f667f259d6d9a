"""Compiled (numba, ``@njit(cache=True)``, no fastmath) RK4 steps of :func:`pingpong_env.world.flight.make_rk4`.

The same operations in the same order as the plain closure's (no fused multiply-add: numba contracts nothing
without fastmath), so the floats agree bit for bit (tests/test_arm_compiled.py checks it on flights). Compiled on
the first call, or loaded from numba's on-disk cache; imported only when a compiled RK4 is made.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit


@njit(cache=True)
def _steps(s, h, n, kd, km, g, c, pts):
    x, y, z, vx, vy, vz, wx, wy, wz = s
    nkd = -kd
    dh = math.exp(-c * h / 2)
    df = dh * dh
    hh = 0.5 * h
    h6 = h / 6.0
    sqrt = math.sqrt
    for i in range(n):
        mx, my, mz = wx * dh, wy * dh, wz * dh
        ex, ey, ez = wx * df, wy * df, wz * df
        # stage 1
        ks = nkd * sqrt(vx * vx + vy * vy + vz * vz)
        a1x = ks * vx + km * (wy * vz - wz * vy)
        a1y = ks * vy + km * (wz * vx - wx * vz)
        a1z = ks * vz + km * (wx * vy - wy * vx) - g
        # stage 2
        v2x = vx + hh * a1x
        v2y = vy + hh * a1y
        v2z = vz + hh * a1z
        ks = nkd * sqrt(v2x * v2x + v2y * v2y + v2z * v2z)
        a2x = ks * v2x + km * (my * v2z - mz * v2y)
        a2y = ks * v2y + km * (mz * v2x - mx * v2z)
        a2z = ks * v2z + km * (mx * v2y - my * v2x) - g
        # stage 3
        v3x = vx + hh * a2x
        v3y = vy + hh * a2y
        v3z = vz + hh * a2z
        ks = nkd * sqrt(v3x * v3x + v3y * v3y + v3z * v3z)
        a3x = ks * v3x + km * (my * v3z - mz * v3y)
        a3y = ks * v3y + km * (mz * v3x - mx * v3z)
        a3z = ks * v3z + km * (mx * v3y - my * v3x) - g
        # stage 4
        v4x = vx + h * a3x
        v4y = vy + h * a3y
        v4z = vz + h * a3z
        ks = nkd * sqrt(v4x * v4x + v4y * v4y + v4z * v4z)
        a4x = ks * v4x + km * (ey * v4z - ez * v4y)
        a4y = ks * v4y + km * (ez * v4x - ex * v4z)
        a4z = ks * v4z + km * (ex * v4y - ey * v4x) - g
        x = x + h6 * (vx + 2.0 * (v2x + v3x) + v4x)
        y = y + h6 * (vy + 2.0 * (v2y + v3y) + v4y)
        z = z + h6 * (vz + 2.0 * (v2z + v3z) + v4z)
        vx, vy, vz = (
            vx + h6 * (a1x + 2.0 * (a2x + a3x) + a4x),
            vy + h6 * (a1y + 2.0 * (a2y + a3y) + a4y),
            vz + h6 * (a1z + 2.0 * (a2z + a3z) + a4z),
        )
        wx, wy, wz = ex, ey, ez
        if pts.shape[0] > 0:
            pts[i, 0], pts[i, 1], pts[i, 2] = x, y, z
    return x, y, z, vx, vy, vz, wx, wy, wz


@njit(cache=True)
def rk4_steps(s, h, n, kd, km, g, c):
    """n RK4 steps of size h [s] from the state tuple s (9 floats) -> the state tuple."""
    return _steps(s, h, n, kd, km, g, c, np.zeros((0, 3)))


@njit(cache=True)
def rk4_path(s, h, n, kd, km, g, c):
    """:func:`rk4_steps` and the (n, 3) positions after each step."""
    pts = np.empty((n, 3))
    return _steps(s, h, n, kd, km, g, c, pts), pts


@njit(cache=True)
def rk4_one(kd, km, g, c, s, h):
    """One RK4 step (:func:`rk4_steps` with n = 1), the constants first (for a bound partial)."""
    return _steps(s, h, 1, kd, km, g, c, np.zeros((0, 3)))
