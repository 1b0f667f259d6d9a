"""Paddle geometry and the exact ball-paddle contact: a swept sphere against a disc, in the paddle's frame.

The blade is a disc of radius ``radius`` (ITTF-size: 0.150 m across) and half-thickness ``half_thickness``,
centred on the paddle frame's origin with its face normal along the frame's z axis. The ball (radius r) touches
a face when its centre is at normal distance h = r + half_thickness from the blade plane and within ``radius``
of the blade axis (rim contacts are not modelled: a ball that only grazes the rim passes).

Per physics step the ball centre and the paddle pose are known at the step's start and end. In the paddle's
own frame the ball's relative position is interpolated linearly between the two, and the first crossing of the
slab |z| = h inside the disc is solved in closed form. A crossing is found however far the ball moves relative
to the paddle in one step, so the test cannot tunnel at any speed (it is exact for a paddle translating at
constant velocity and a ball in straight flight over the step; with rotation it errs by O(w dt)^2).

At contact the ball's velocity relative to the moving face point is reflected with the rubber's speed-dependent
restitution and high friction (:func:`pingpong_env.world.bounce.rebound`, spin-aware), and the ball continues from the
contact point for the rest of the step.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from pingpong_env.world.bounce import SHELL_INERTIA, ReboundParams, rebound, surface_point_velocity
from pingpong_env.world.checks import check_real, is_real
from pingpong_env.world.flight import ContactEvent


@dataclass(frozen=True)
class PaddleConfig:
    """Blade and rubber.

    radius: blade radius [m] (ITTF-size blade 0.150 m across), in [0.05, 0.10]; half_thickness: blade + rubber
    [m], in (0, 0.01]. restitution_slow, restitution_fast: normal restitution of the rubber (each in [0, 1]) at
    normal impact speeds <= speed_slow and >= speed_fast [m/s] (finite, 0 <= speed_slow < speed_fast), linear in
    between (physics.md: about 0.7-0.9 depending on speed).
    friction: Coulomb friction coefficient ball-rubber (physics.md: 0.4-1.0 and more), in [0, 5].
    """

    radius: float = 0.075
    half_thickness: float = 0.003
    restitution_slow: float = 0.90
    restitution_fast: float = 0.75
    speed_slow: float = 2.0
    speed_fast: float = 20.0
    friction: float = 0.8

    def __post_init__(self) -> None:
        """ValueError naming the field and its range for a value out of range, NaN, infinite, or of a wrong type."""
        check_real(self.radius, "PaddleConfig.radius", 0.05, 0.10, unit="m")
        check_real(self.half_thickness, "PaddleConfig.half_thickness", 0.0, 0.01, lo_open=True, unit="m")
        for name in ("restitution_slow", "restitution_fast"):
            check_real(getattr(self, name), f"PaddleConfig.{name}", 0.0, 1.0)
        slow, fast = self.speed_slow, self.speed_fast
        if not (is_real(slow) and is_real(fast) and math.isfinite(fast) and 0.0 <= slow < fast):
            raise ValueError(
                "PaddleConfig.speed_slow and speed_fast must be finite numbers with 0 <= speed_slow < "
                f"speed_fast [m/s], got speed_slow {slow!r}, speed_fast {fast!r}"
            )
        check_real(self.friction, "PaddleConfig.friction", 0.0, 5.0)

    def restitution(self, normal_speed: float) -> float:
        """Rubber restitution for a normal impact speed [m/s] (relative to the paddle)."""
        f = min(max((abs(normal_speed) - self.speed_slow) / (self.speed_fast - self.speed_slow), 0.0), 1.0)
        return float(self.restitution_slow + f * (self.restitution_fast - self.restitution_slow))

    def rebound_params(self, normal_speed: float) -> ReboundParams:
        return ReboundParams(restitution=self.restitution(normal_speed), friction=self.friction, inertia=SHELL_INERTIA)


def swept_contact(
    p0: np.ndarray,
    p1: np.ndarray,
    c0: np.ndarray,
    R0: np.ndarray,
    c1: np.ndarray,
    R1: np.ndarray,
    h: float,
    radius: float,
) -> tuple[float, int] | None:
    """First fraction s in [0, 1] of the step at which the ball centre reaches the blade's slab |z| = h.

    p0, p1: ball centre at the step's start and end; (c0, R0), (c1, R1): paddle centre and rotation (z = face
    normal) at the start and end. Returns (s, face) or None. A ball that starts inside the slab over the disc
    and is moving deeper counts as touching at s = 0.
    """
    r0 = R0.T @ (p0 - c0)
    r1 = R1.T @ (p1 - c1)
    return slab_crossing(tuple(float(v) for v in r0), tuple(float(v) for v in r1), h, radius)


def slab_crossing(r0: tuple, r1: tuple, h: float, radius: float) -> tuple[float, int] | None:
    """:func:`swept_contact` in the paddle's frames: r0, r1 the ball centre (x, y, z) [m] relative to the paddle
    at the step's start and end (z along the face normal)."""
    z0, z1 = r0[2], r1[2]
    for face in (1, -1):
        a, b = face * z0, face * z1
        if a >= h and b < h:  # crossing into the slab from this face's side
            s = (a - h) / (a - b)
        elif 0.0 <= a < h and b < a:  # started inside the slab on this side, moving in
            s = 0.0
        else:
            continue
        x = r0[0] + s * (r1[0] - r0[0])
        y = r0[1] + s * (r1[1] - r0[1])
        if x * x + y * y <= radius * radius:
            return float(s), face
    return None


def to_paddle_frame(p: tuple, c: tuple, R: tuple) -> tuple[float, float, float]:
    """R^T (p - c) in plain floats: point p [m] in the paddle frame with centre c and rotation R (row-major 9,
    as pybullet.getMatrixFromQuaternion gives it)."""
    dx, dy, dz = p[0] - c[0], p[1] - c[1], p[2] - c[2]
    return (R[0] * dx + R[3] * dy + R[6] * dz, R[1] * dx + R[4] * dy + R[7] * dz, R[2] * dx + R[5] * dy + R[8] * dz)


def disc_distance_local(r: tuple, radius: float) -> float:
    """Distance [m] from a point r in the paddle frame to the blade disc of the given radius."""
    rho = math.hypot(r[0], r[1])
    return math.hypot(max(rho - radius, 0.0), r[2])


def disc_distance(p: np.ndarray, c: np.ndarray, R: np.ndarray, radius: float) -> float:
    """Distance [m] from point p (ball centre) to the blade disc (a flat disc of the given radius)."""
    r = R.T @ (p - c)
    return disc_distance_local((float(r[0]), float(r[1]), float(r[2])), radius)


def apply_contact(
    s: float,
    face: int,
    t0: float,
    dt: float,
    p0: np.ndarray,
    v0: np.ndarray,
    p1: np.ndarray,
    v1: np.ndarray,
    spin: np.ndarray,
    c_s: np.ndarray,
    R_s: np.ndarray,
    v_lin: np.ndarray,
    w_ang: np.ndarray,
    config: PaddleConfig,
    ball_radius: float,
    gravity: float = 9.81,
) -> tuple[ContactEvent, np.ndarray, np.ndarray, np.ndarray]:
    """Rebound the ball at fraction s of the step; return the contact (a ``paddle`` ContactEvent, ``point`` on the
    face, ``normal`` the face normal) and the ball's (pos, vel, spin) at step end.

    c_s, R_s: paddle centre and rotation at the contact; v_lin, w_ang: paddle centre velocity and angular
    velocity. The ball then flies ballistically (gravity only) for the remaining (1 - s) dt.
    """
    n = face * R_s[:, 2]
    pc = p0 + s * (p1 - p0)
    vc = v0 + s * (v1 - v0)
    # keep the contact point exactly on the face (s = 0 starts can be slightly inside)
    r = R_s.T @ (pc - c_s)
    h = ball_radius + config.half_thickness
    pc = pc + (h - face * r[2]) * n
    point = pc - ball_radius * n
    u = surface_point_velocity(v_lin, w_ang, c_s, point)
    vn = float((vc - u) @ n)
    v_out, w_out = rebound(vc, spin, n, config.rebound_params(vn), ball_radius, surface_vel=u)
    rest = (1.0 - s) * dt
    g = np.array([0.0, 0.0, -gravity])
    p_end = pc + v_out * rest + 0.5 * g * rest * rest
    v_end = v_out + g * rest
    contact = ContactEvent(
        "paddle", t0 + s * dt, pc, vc, v_out, np.asarray(spin, float).copy(), w_out, point=point, normal=n
    )
    return contact, p_end, v_end, w_out
