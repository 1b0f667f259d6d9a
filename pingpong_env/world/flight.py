"""The ball world: a ball flying over the ITTF table, with aerodynamics, spin-aware bounces and contact events.

Free flight is carried by our own fixed-step RK4 integrator of the aerodynamic ODE (:mod:`pingpong_env.world.aero`)
at the physics step ``dt`` (1 kHz by default), with exact event location against the analytic table, net and
floor geometry (:data:`pingpong_env.world.scene.CONTACT_BOXES`): the contact instant inside a step is found by a
root search on re-integrated sub-steps, the rebound impulse (:func:`pingpong_env.world.bounce.rebound`) is applied
there, and the step is finished from the contact. PyBullet (one client per world) keeps the scene, the ball
body's pose (synced), contacts with other bodies (the arm's paddle, through ``on_step``) and rendering.
Why: PyBullet's own contact restitution depends on the step and vanishes for slow balls, and a Python
round-trip per step to apply aerodynamic forces costs ~7x the bare stepping rate.
"""

from __future__ import annotations

import math
import os
from collections.abc import Callable, Iterable, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from pingpong_env.world.aero import DRAG_SP, VALLEY_RE, VALLEY_SP, VALLEY_WIDTH, AeroParams
from pingpong_env.world.bounce import FLOOR_REBOUND, NET_REBOUND, TABLE_REBOUND, ReboundParams, rebound_scalar
from pingpong_env.world.checks import check_real, is_real
from pingpong_env.world.scene import (
    BALL_RADIUS,
    FLOOR_Z,
    HALF_WIDTH,
    NET_HALF_SPAN,
    NET_HEIGHT,
    NET_THICKNESS,
    ROBOT_END_X,
    TABLE_Z,
    build_scene,
    create_ball,
    table_side,
)

CONTACT_KINDS = ("table", "net", "floor", "paddle")
STOP_MODES = ("second_bounce", "floor", "duration")
# Not a contact: the ball's centre passes down through the plane of the playing surface raised by the ball's radius
# (the height of a ball resting on it) outside the table's footprint widened by the radius. From there the ball
# can no longer land on the playing surface; the flight ends at the crossing (fast path only).
OFF_TABLE = "off_table"
# Bounds of an exact launch (:class:`Serve`): position box [m], speed [m/s], spin [rad/s].
POS_RANGE = ((-4.0, 4.0), (-3.0, 3.0), (FLOOR_Z + BALL_RADIUS, 3.0))
MAX_SPEED = 40.0
MAX_SPIN = 1000.0


@dataclass
class Serve:
    """An exact serve: ball-centre position [m], velocity [m/s] and spin [rad/s] at t = 0 (world frame).

    Validated: each component finite; x in [-4, 4], y in [-3, 3], z in (floor + r, 3] m; |vel| <= 40 m/s;
    |spin| <= 1000 rad/s. Otherwise ValueError naming the field and the range."""

    pos: np.ndarray
    vel: np.ndarray
    spin: np.ndarray = field(default_factory=lambda: np.zeros(3))

    def __post_init__(self) -> None:
        for name in ("pos", "vel", "spin"):
            arr = np.asarray(getattr(self, name), dtype=float).reshape(-1)
            if arr.shape != (3,):
                raise ValueError(f"serve {name} must have 3 components (x, y, z), got {np.shape(getattr(self, name))}")
            if not np.all(np.isfinite(arr)):
                raise ValueError(f"serve {name} must be finite, got {arr.tolist()}")
            setattr(self, name, arr)
        for i, (axis, (lo, hi)) in enumerate(zip("xyz", POS_RANGE)):
            if not (lo <= self.pos[i] <= hi) or (i == 2 and self.pos[i] == lo):
                raise ValueError(f"serve pos {axis} = {self.pos[i]} m out of range [{lo:.2f}, {hi:.2f}] m")
        speed = float(np.linalg.norm(self.vel))
        if speed > MAX_SPEED:
            raise ValueError(f"serve speed |vel| = {speed:.3f} m/s out of range [0, {MAX_SPEED}] m/s")
        spin = float(np.linalg.norm(self.spin))
        if spin > MAX_SPIN:
            raise ValueError(f"serve spin |spin| = {spin:.3f} rad/s out of range [0, {MAX_SPIN}] rad/s")

    def to_dict(self) -> dict[str, list[float]]:
        return {"pos": self.pos.tolist(), "vel": self.vel.tolist(), "spin": self.spin.tolist()}


def _vec3(a: Any, name: str) -> np.ndarray:
    arr = np.asarray(a, dtype=float).reshape(-1)
    if arr.shape != (3,):
        raise ValueError(f"{name} must have 3 components, got shape {np.shape(a)}")
    return arr


@dataclass
class BallState:
    """Ball centre position [m], velocity [m/s] and spin (angular velocity) [rad/s], world frame, (3,) each."""

    pos: np.ndarray
    vel: np.ndarray
    spin: np.ndarray = field(default_factory=lambda: np.zeros(3))

    def __post_init__(self) -> None:
        self.pos = _vec3(self.pos, "pos")
        self.vel = _vec3(self.vel, "vel")
        self.spin = _vec3(self.spin, "spin")

    def as_tuple(self) -> tuple[float, ...]:
        """(x, y, z, vx, vy, vz, wx, wy, wz) as plain floats."""
        return tuple(np.concatenate([self.pos, self.vel, self.spin]).astype(float).tolist())

    @classmethod
    def from_tuple(cls, s: Sequence[float]) -> BallState:
        """From (x, y, z, vx, vy, vz, wx, wy, wz) (no validation: the hot path of the lock-step loop)."""
        obj = cls.__new__(cls)
        a = np.array(s[0:9], dtype=float)
        obj.pos, obj.vel, obj.spin = a[0:3], a[3:6], a[6:9]
        return obj

    def copy(self) -> BallState:
        return BallState(self.pos.copy(), self.vel.copy(), self.spin.copy())


@dataclass
class ContactEvent:
    """A contact: ``kind`` in table/net/floor/paddle, time [s], ball-centre position [m] at contact,
    velocity [m/s] and spin [rad/s] just before and after. ``point``: the contact point on the surface;
    ``normal``: surface normal; ``side``: 'robot'/'opponent' half for table contacts, else None."""

    kind: str
    t: float
    pos: np.ndarray
    vel_in: np.ndarray
    vel_out: np.ndarray
    spin_in: np.ndarray
    spin_out: np.ndarray
    point: np.ndarray | None = None
    normal: np.ndarray | None = None
    side: str | None = None

    def to_dict(self) -> dict[str, Any]:
        d: dict[str, Any] = {
            "kind": self.kind,
            "t": float(self.t),
            "pos": np.asarray(self.pos, float).tolist(),
            "vel_in": np.asarray(self.vel_in, float).tolist(),
            "vel_out": np.asarray(self.vel_out, float).tolist(),
            "spin_in": np.asarray(self.spin_in, float).tolist(),
            "spin_out": np.asarray(self.spin_out, float).tolist(),
        }
        if self.point is not None:
            d["point"] = np.asarray(self.point, float).tolist()
        if self.normal is not None:
            d["normal"] = np.asarray(self.normal, float).tolist()
        if self.side is not None:
            d["side"] = self.side
        return d


@dataclass
class Trajectory:
    """Sampled flight: times (N,) [s], pos/vel/spin (N, 3), and the contact events in time order.

    Samples lie on the physics grid t0 + k dt; a flight that stops at a contact ends with a sample at the
    contact time holding the state just after it. ``stop_reason`` says why the flight ended.
    """

    t: np.ndarray
    pos: np.ndarray
    vel: np.ndarray
    spin: np.ndarray
    events: list[ContactEvent] = field(default_factory=list)
    stop_reason: str = ""

    def __len__(self) -> int:
        return len(self.t)

    @property
    def duration(self) -> float:
        return float(self.t[-1] - self.t[0]) if len(self.t) else 0.0

    def state(self, i: int) -> BallState:
        """Sample i as a :class:`BallState`."""
        return BallState(self.pos[i].copy(), self.vel[i].copy(), self.spin[i].copy())

    def to_dict(self) -> dict[str, Any]:
        return {
            "t": self.t.tolist(),
            "pos": self.pos.tolist(),
            "vel": self.vel.tolist(),
            "spin": self.spin.tolist(),
            "events": [e.to_dict() for e in self.events],
            "stop_reason": self.stop_reason,
        }

    def _knots(self) -> tuple[np.ndarray, ...]:
        """Samples plus event knots, each with the velocity/spin arriving (L) and leaving (R)."""
        t, p, v, w = self.t, self.pos, self.vel, self.spin
        if not self.events:
            return t, p, v, v, w, w
        et = np.array([e.t for e in self.events])
        keep = np.ones(len(t), bool)
        for te in et:  # a sample at an event instant (the final one of a stopped flight) is the event knot
            keep &= np.abs(t - te) > 1e-12
        T = np.concatenate([t[keep], et])
        P = np.concatenate([p[keep], np.array([e.pos for e in self.events])])
        VL = np.concatenate([v[keep], np.array([e.vel_in for e in self.events])])
        VR = np.concatenate([v[keep], np.array([e.vel_out for e in self.events])])
        WL = np.concatenate([w[keep], np.array([e.spin_in for e in self.events])])
        WR = np.concatenate([w[keep], np.array([e.spin_out for e in self.events])])
        order = np.argsort(T, kind="stable")
        return T[order], P[order], VL[order], VR[order], WL[order], WR[order]

    def at(self, times: Iterable[float] | float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(pos, vel, spin) at ``times`` [s] by cubic Hermite interpolation between samples (exact at the
        samples, continuous in position across contacts, velocity switching at the contact instant).
        Times must lie within [t[0], t[-1]]."""
        q = np.atleast_1d(np.asarray(times, dtype=float))
        if len(self.t) < 2:
            raise ValueError("Trajectory.at needs at least two samples")
        lo, hi = float(self.t[0]), float(self.t[-1])
        if not np.all(np.isfinite(q)) or q.min() < lo - 1e-12 or q.max() > hi + 1e-12:
            raise ValueError(f"Trajectory.at: times must be finite and within [{lo}, {hi}] s")
        T, P, VL, VR, WL, WR = self._knots()
        i = np.clip(np.searchsorted(T, q, side="right") - 1, 0, len(T) - 2)
        h = T[i + 1] - T[i]
        hs = np.where(h > 0, h, 1.0)
        s = np.clip((q - T[i]) / hs, 0.0, 1.0)[:, None]
        hh = h[:, None]
        p0, p1, v0, v1 = P[i], P[i + 1], VR[i], VL[i + 1]
        h00 = 2 * s**3 - 3 * s**2 + 1
        h10 = s**3 - 2 * s**2 + s
        h01 = -2 * s**3 + 3 * s**2
        h11 = s**3 - s**2
        pos = h00 * p0 + h10 * hh * v0 + h01 * p1 + h11 * hh * v1
        d00 = 6 * s**2 - 6 * s
        d10 = 3 * s**2 - 4 * s + 1
        d01 = -6 * s**2 + 6 * s
        d11 = 3 * s**2 - 2 * s
        vel = (d00 * p0 + d01 * p1) / np.where(hh > 0, hh, 1.0) + d10 * v0 + d11 * v1
        spin = (1 - s) * WR[i] + s * WL[i + 1]
        return pos, vel, spin

    def resample(self, rate: float) -> Trajectory:
        """The same flight sampled at ``rate`` [Hz] from t[0] (the final sample kept); events unchanged."""
        if not (math.isfinite(rate) and 0 < rate <= 1e6):
            raise ValueError(f"rate must be in (0, 1e6] Hz, got {rate}")
        t0, t1 = float(self.t[0]), float(self.t[-1])
        n = int(math.floor((t1 - t0) * rate + 1e-9))
        times = t0 + np.arange(n + 1) / rate
        if t1 - times[-1] > 1e-9:
            times = np.append(times, t1)
        pos, vel, spin = self.at(times)
        return Trajectory(times, pos, vel, spin, list(self.events), self.stop_reason)


@dataclass(frozen=True)
class WorldConfig:
    """Ball-world settings: physics step ``dt`` [s] (1 kHz default), aerodynamics, rebound parameters of
    table/net/floor, ``max_duration`` [s] cap of a flight, ``rest_speed`` [m/s]: a ball meeting a surface
    slower than this (normal speed) is at rest and the flight ends (stop_reason 'rest')."""

    dt: float = 0.001
    aero: AeroParams = AeroParams()
    table_rebound: ReboundParams = TABLE_REBOUND
    net_rebound: ReboundParams = NET_REBOUND
    floor_rebound: ReboundParams = FLOOR_REBOUND
    max_duration: float = 3.0
    rest_speed: float = 0.02

    def __post_init__(self) -> None:
        if not (is_real(self.dt) and math.isfinite(self.dt) and 1e-5 <= self.dt <= 1e-3):
            raise ValueError(f"WorldConfig.dt must be in [1e-5, 1e-3] s (1 kHz or faster), got {self.dt!r}")
        check_real(self.max_duration, "WorldConfig.max_duration", 0.0, 60.0, lo_open=True, unit="s")
        check_real(self.rest_speed, "WorldConfig.rest_speed", 0.0, 1.0, unit="m/s")
        if not isinstance(self.aero, AeroParams):
            raise ValueError(f"WorldConfig.aero must be an AeroParams, got {self.aero!r}")
        for name in ("table_rebound", "net_rebound", "floor_rebound"):
            if not isinstance(getattr(self, name), ReboundParams):
                raise ValueError(f"WorldConfig.{name} must be a ReboundParams, got {getattr(self, name)!r}")


# ------------------------------------------------------------------------------------------------------
# The flight integrator (no PyBullet): plain-float RK4 with exact contact location.

_State = tuple  # (x, y, z, vx, vy, vz, wx, wy, wz)


def compiled_flight() -> bool:
    """True unless the environment variable ``PINGPONG_COMPILED`` is ``0`` (``false``, ``no``, ``off``): the flights'
    RK4 (:func:`make_rk4`) then runs as a compiled kernel (numba), the same floats bit for bit."""
    return os.environ.get("PINGPONG_COMPILED", "1").strip().lower() not in ("0", "false", "no", "off")


def make_rk4(kd: float, km: float, g: float, c: float, dt: float, compiled: bool | None = None) -> Callable[..., tuple]:
    """``rk4(s, h, n=1, path=None)``: n RK4 steps of size h [s] of dv/dt = -k_d |v| v + k_m (w x v) - g z_hat with
    w(t) = w0 e^{-c t} (exact), for a state tuple (x, y, z, vx, vy, vz, wx, wy, wz); with a list ``path``, each
    step's (x, y, z) is appended to it. The constants live in the closure and the n steps run in one call on local
    floats (the hot path of every flight and of the scripted controller's aiming: no attribute look-ups, no
    state tuple per step); n steps give exactly the floats of n calls of one step. ``compiled`` (default
    :func:`compiled_flight`): the steps run in a numba kernel (:func:`_rk4_kernel`, compiled on first use and cached
    on disk) doing the same operations in the same order, so the floats are the plain path's bit for bit."""
    if compiled_flight() if compiled is None else compiled:
        return _compiled_rk4(float(kd), float(km), float(g), float(c))
    sqrt, exp = math.sqrt, math.exp
    nkd = -kd  # -kd * sp * v is (-kd * sp) * v: the same floats with the product taken once per stage
    decay_half = exp(-c * dt / 2)
    decay_full = decay_half * decay_half

    def rk4(s: tuple, h: float, n: int = 1, path: list | None = None) -> tuple:
        x, y, z, vx, vy, vz, wx, wy, wz = s
        if h == dt:
            dh, df = decay_half, decay_full
        else:
            dh = exp(-c * h / 2)
            df = dh * dh
        hh = 0.5 * h
        h6 = h / 6.0
        for _ in range(n):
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
            if path is not None:
                path.append((x, y, z))
        return x, y, z, vx, vy, vz, wx, wy, wz

    return rk4


def make_rk4_valley(kd: float, km: float, g: float, c: float, dt: float, aero: AeroParams) -> Callable[..., tuple]:
    """:func:`make_rk4` for the laws that are not linear in the spin (``aero.model`` 'sp_valley'): the Magnus term
    k_m (w x v) times :func:`~pingpong_env.world.aero.lift_factor` of (v, w) and the drag k_d |v| v times
    :func:`~pingpong_env.world.aero.drag_factor` of its SP. Both factors are taken at the step's midpoint (its
    velocity estimated with the factors at the step's start) and held over the four stages: second order in the
    step, ~1e-6 m from the exact law over 0.5 s of a 30 m/s ball at 1 ms (tested against an independent
    integration), at two factor evaluations a step instead of four."""
    sqrt, exp = math.sqrt, math.exp
    nkd = -kd
    decay_half = exp(-c * dt / 2)
    decay_full = decay_half * decay_half
    r = aero.radius
    ks = (aero.c_l * r / aero.lift_max) ** 2  # (c_l SP / L)^2 = ks |w x v|^2 / |v|^4; the factor's 1 / (1 + ()^2)^(1/4)
    re2 = (aero.re_per_speed / VALLEY_RE) ** 2  # (Re / Re_v)^2 = re2 |v|^2
    sp0, inv_w = VALLEY_SP, 1.0 / VALLEY_WIDTH
    f0, df1, inv_dsp = aero.drag_f0, aero.drag_f1 - aero.drag_f0, 1.0 / DRAG_SP

    def rk4(s: tuple, h: float, n: int = 1, path: list | None = None) -> tuple:
        x, y, z, vx, vy, vz, wx, wy, wz = s
        if h == dt:
            dh, df = decay_half, decay_full
        else:
            dh = exp(-c * h / 2)
            df = dh * dh
        hh = 0.5 * h
        h6 = h / 6.0
        for _ in range(n):
            mx, my, mz = wx * dh, wy * dh, wz * dh
            ex, ey, ez = wx * df, wy * df, wz * df
            # the factors at the step's midpoint (second order): first at the start, which gives stage 1's
            # estimate of the midpoint velocity, then there (with the midpoint spin m)
            cx = wy * vz - wz * vy
            cy = wz * vx - wx * vz
            cz = wx * vy - wy * vx
            v2 = vx * vx + vy * vy + vz * vz
            c2 = cx * cx + cy * cy + cz * cz
            sv = sqrt(v2)
            if v2 > 0.0:
                sp = r * sqrt(c2) / v2
                q = (sp - sp0) * inv_w
                k = km * (1.0 - (1.0 - exp(-re2 * v2)) * exp(-q * q)) / sqrt(sqrt(1.0 + (ks * c2 / (v2 * v2)) ** 2))
                d = nkd * (f0 + df1 * (1.0 - exp(-sp * inv_dsp)))
            else:
                k = km
                d = nkd * f0
            ux = vx + hh * (d * sv * vx + k * cx)
            uy = vy + hh * (d * sv * vy + k * cy)
            uz = vz + hh * (d * sv * vz + k * cz - g)
            u2 = ux * ux + uy * uy + uz * uz
            if u2 > 0.0:
                bx = my * uz - mz * uy
                by = mz * ux - mx * uz
                bz = mx * uy - my * ux
                b2 = bx * bx + by * by + bz * bz
                sp = r * sqrt(b2) / u2
                q = (sp - sp0) * inv_w
                k = km * (1.0 - (1.0 - exp(-re2 * u2)) * exp(-q * q)) / sqrt(sqrt(1.0 + (ks * b2 / (u2 * u2)) ** 2))
                d = nkd * (f0 + df1 * (1.0 - exp(-sp * inv_dsp)))
            # stage 1
            ks1 = d * sv
            a1x = ks1 * vx + k * cx
            a1y = ks1 * vy + k * cy
            a1z = ks1 * vz + k * cz - g
            # stage 2
            v2x = vx + hh * a1x
            v2y = vy + hh * a1y
            v2z = vz + hh * a1z
            kv = d * sqrt(v2x * v2x + v2y * v2y + v2z * v2z)
            a2x = kv * v2x + k * (my * v2z - mz * v2y)
            a2y = kv * v2y + k * (mz * v2x - mx * v2z)
            a2z = kv * v2z + k * (mx * v2y - my * v2x) - g
            # stage 3
            v3x = vx + hh * a2x
            v3y = vy + hh * a2y
            v3z = vz + hh * a2z
            kv = d * sqrt(v3x * v3x + v3y * v3y + v3z * v3z)
            a3x = kv * v3x + k * (my * v3z - mz * v3y)
            a3y = kv * v3y + k * (mz * v3x - mx * v3z)
            a3z = kv * v3z + k * (mx * v3y - my * v3x) - g
            # stage 4
            v4x = vx + h * a3x
            v4y = vy + h * a3y
            v4z = vz + h * a3z
            kv = d * sqrt(v4x * v4x + v4y * v4y + v4z * v4z)
            a4x = kv * v4x + k * (ey * v4z - ez * v4y)
            a4y = kv * v4y + k * (ez * v4x - ex * v4z)
            a4z = kv * v4z + k * (ex * v4y - ey * v4x) - g
            x = x + h6 * (vx + 2.0 * (v2x + v3x) + v4x)
            y = y + h6 * (vy + 2.0 * (v2y + v3y) + v4y)
            z = z + h6 * (vz + 2.0 * (v2z + v3z) + v4z)
            vx, vy, vz = (
                vx + h6 * (a1x + 2.0 * (a2x + a3x) + a4x),
                vy + h6 * (a1y + 2.0 * (a2y + a3y) + a4y),
                vz + h6 * (a1z + 2.0 * (a2z + a3z) + a4z),
            )
            wx, wy, wz = ex, ey, ez
            if path is not None:
                path.append((x, y, z))
        return x, y, z, vx, vy, vz, wx, wy, wz

    return rk4


def _compiled_rk4(kd: float, km: float, g: float, c: float) -> Callable[..., tuple]:
    """:func:`make_rk4`'s ``rk4`` through the compiled kernels."""
    from pingpong_env.world._flight_kernels import rk4_path, rk4_steps

    def rk4(s: tuple, h: float, n: int = 1, path: list | None = None) -> tuple:
        if path is None:
            return rk4_steps(tuple(s), h, n, kd, km, g, c)
        out, pts = rk4_path(tuple(s), h, n, kd, km, g, c)
        path.extend(map(tuple, pts.tolist()))
        return out

    return rk4


def make_flight_rk4(aero: AeroParams, dt: float) -> Callable[..., tuple]:
    """The RK4 stepper of ``aero``'s law (:func:`make_rk4` for the linear laws, :func:`make_rk4_valley` else)."""
    if aero.model == "sp_valley":
        return make_rk4_valley(aero.k_d, aero.k_m, aero.g_eff, aero.spin_decay, dt, aero)
    return make_rk4(aero.k_d, aero.k_m, aero.g_eff, aero.spin_decay, dt)


# Largest step for a free flight (no arm): the contact pre-check looks at each step's end, and the thinnest
# obstacle, the net plate widened by the ball radius, is 4.2 cm across: at 2 ms a ball must exceed 21 m/s to
# step over it (the arm's returns stay below ~12 m/s). RK4's error at 2 ms is ~1e-9 m over a flight (tested).
MAX_FREE_DT = 0.002
# Away from every obstacle the free flight may take longer steps (``clear_steps`` of them merged, at most
# MAX_CLEAR_DT): while the ball's centre is CLEAR_MARGIN above the playing surface's plane (TABLE_Z + r) and, within
# CLEAR_MARGIN of the net's plate widened by r, above the net, at both ends of a step that does not cross the net
# plane. A step's path leaves the chord between its ends by at most |a| h^2 / 8 (6e-5 m at 30 m/s^2 and 4 ms), and
# crossing the 14 cm net zone in x within one step would take 36 m/s, so such a step touches nothing. RK4's error
# grows as h^4: ~1e-8 m over a flight at 4 ms.
CLEAR_MARGIN = 0.05
MAX_CLEAR_DT = 0.004


def check_clear_steps(clear_steps: int, dt: float, dt_name: str = "dt") -> None:
    """ValueError unless ``clear_steps`` is an integer >= 1 whose merged step clear_steps * dt [s] is at most
    :data:`MAX_CLEAR_DT` (``dt_name`` names dt in the message)."""
    if not (isinstance(clear_steps, int) and clear_steps >= 1 and clear_steps * dt <= MAX_CLEAR_DT + 1e-12):
        raise ValueError(
            f"clear_steps must be an integer >= 1 with clear_steps * {dt_name} <= {MAX_CLEAR_DT} s, "
            f"got {clear_steps!r} ({dt_name} {dt} s)"
        )


class FlightIntegrator:
    """Fixed-step RK4 of dv/dt = -k_d f_d |v| v + k_m f_l (w x v) - g_eff z_hat, w(t) = w0 e^{-c t} (exact), f_d and
    f_l the law's drag and lift factors (1 for the linear laws; :func:`make_flight_rk4`), with contacts against the
    table block, the net plate and the floor located to ~1e-12 s inside each step."""

    def __init__(self, config: WorldConfig = WorldConfig()) -> None:
        self.config = config
        a = config.aero
        self.kd = a.k_d
        self.km = a.k_m
        self.g = a.g_eff
        self.c = a.spin_decay
        self.r = a.radius
        self.dt = config.dt
        self._rk4 = make_flight_rk4(a, self.dt)
        if compiled_flight() and a.model != "sp_valley":  # one step straight into the compiled kernel (the hot path)
            import functools

            from pingpong_env.world._flight_kernels import rk4_one

            self.rk4 = functools.partial(rk4_one, float(self.kd), float(self.km), float(self.g), float(self.c))
        self.params = {"table": config.table_rebound, "net": config.net_rebound, "floor": config.floor_rebound}
        r = self.r
        # Pre-check bounds (ball centre): cheap rejection before exact distance tests.
        self._tbl_x = ROBOT_END_X + r
        self._tbl_y = HALF_WIDTH + r
        self._tbl_z = TABLE_Z + r
        self._net_x = NET_THICKNESS / 2 + r
        self._net_y = NET_HALF_SPAN + r
        self._net_z = TABLE_Z + NET_HEIGHT + r
        self._floor_z = FLOOR_Z + r

    # -- one RK4 step ---------------------------------------------------------------------------------
    def rk4(self, s: _State, h: float) -> _State:
        """One RK4 step of size h [s] (no contacts)."""
        return self._rk4(s, h)

    # -- contact geometry -------------------------------------------------------------------------------
    def _gap(self, kind: str, s: _State) -> tuple[float, float, float, float]:
        """Signed gap [m] between the ball surface and ``kind``'s surface, and the unit normal there."""
        x, y, z = s[0], s[1], s[2]
        if kind == "floor":
            return z - FLOOR_Z - self.r, 0.0, 0.0, 1.0
        if kind == "table":
            lo = (-ROBOT_END_X, -HALF_WIDTH, FLOOR_Z)
            hi = (ROBOT_END_X, HALF_WIDTH, TABLE_Z)
        else:
            lo = (-NET_THICKNESS / 2, -NET_HALF_SPAN, TABLE_Z)
            hi = (NET_THICKNESS / 2, NET_HALF_SPAN, TABLE_Z + NET_HEIGHT)
        dx = x - min(max(x, lo[0]), hi[0])
        dy = y - min(max(y, lo[1]), hi[1])
        dz = z - min(max(z, lo[2]), hi[2])
        d = math.sqrt(dx * dx + dy * dy + dz * dz)
        if d == 0.0:  # centre inside the box (should not happen at dt <= 1 ms below ~40 m/s)
            return -self.r, 0.0, 0.0, 1.0
        return d - self.r, dx / d, dy / d, dz / d

    def _candidates(self, s: _State) -> list[str]:
        x, y, z = s[0], s[1], s[2]
        out = []
        if z < self._tbl_z and abs(x) < self._tbl_x and abs(y) < self._tbl_y:
            out.append("table")
        if z < self._net_z and abs(x) < self._net_x and abs(y) < self._net_y:
            out.append("net")
        if z < self._floor_z:
            out.append("floor")
        return out

    def _locate(self, kind: str, s0: _State, h: float) -> float:
        """Time tau in [0, h] where the gap to ``kind`` closes."""
        return self._locate_root(lambda s: self._gap(kind, s)[0], s0, h)

    def _locate_root(self, gap: Callable[[_State], float], s0: _State, h: float) -> float:
        """Time tau in [0, h] where ``gap`` of the RK4 sub-step state falls to 0, from gap(s0) >= 0 (Illinois
        regula falsi on RK4 sub-steps; 0 if it starts at or below 0)."""
        a, fa = 0.0, gap(s0)
        if fa <= 0.0:
            return 0.0
        b = h
        fb = gap(self.rk4(s0, b))
        side = 0
        for _ in range(60):
            if fb == fa:
                break
            c = b - fb * (b - a) / (fb - fa)
            if not (a < c < b):
                c = 0.5 * (a + b)
            fc = gap(self.rk4(s0, c))
            if abs(fc) < 1e-13 or (b - a) < 1e-13:
                return c
            if fc > 0.0:  # root in (c, b)
                a, fa = c, fc
                if side == 1:
                    fb *= 0.5
                side = 1
            else:
                b, fb = c, fc
                if side == -1:
                    fa *= 0.5
                side = -1
        return b

    def advance(self, s: _State, t: float, h: float) -> tuple[_State, list[ContactEvent], bool]:
        """Advance the state by h [s] from time t, resolving every contact inside the step.

        Returns (state, events, at_rest)."""
        events: list[ContactEvent] = []
        new = self.rk4(s, h)
        cands = self._candidates(new)
        if not cands:
            return new, events, False
        tau_done = 0.0
        for _ in range(8):  # at most a few contacts per step
            best = None
            for kind in cands:
                if self._gap(kind, new)[0] >= 0.0:
                    continue
                g0, nx0, ny0, nz0 = self._gap(kind, s)
                if g0 < -1e-9:  # overlapping at the start (a state handed in that way): resolve now if approaching
                    if s[3] * nx0 + s[4] * ny0 + s[5] * nz0 >= 0.0:
                        continue
                    tau = 0.0
                else:
                    tau = self._locate(kind, s, h - tau_done)
                if best is None or tau < best[0]:
                    best = (tau, kind)
            if best is None:
                return new, events, False
            tau, kind = best
            sc = self.rk4(s, tau) if tau > 0.0 else s
            _, nx, ny, nz = self._gap(kind, sc)
            vn = sc[3] * nx + sc[4] * ny + sc[5] * nz
            if vn >= 0.0:  # grazing / leaving: no impulse
                return new, events, False
            if -vn < self.config.rest_speed:  # at rest on the surface: drop the normal velocity
                return (*sc[0:3], sc[3] - vn * nx, sc[4] - vn * ny, sc[5] - vn * nz, *sc[6:9]), events, True
            rp = self.params[kind]
            out = rebound_scalar(
                *sc[3:9], nx, ny, nz, rp.restitution, rp.friction, rp.inertia, self.r, rp.tangential_restitution
            )
            sa = (sc[0], sc[1], sc[2], *out)
            tc = t + tau_done + tau
            pos = np.array(sc[0:3])
            normal = np.array([nx, ny, nz])
            events.append(
                ContactEvent(
                    kind=kind,
                    t=tc,
                    pos=pos,
                    vel_in=np.array(sc[3:6]),
                    vel_out=np.array(out[0:3]),
                    spin_in=np.array(sc[6:9]),
                    spin_out=np.array(out[3:6]),
                    point=pos - self.r * normal,
                    normal=normal,
                    side=table_side(sc[0]) if kind == "table" else None,
                )
            )
            tau_done += tau
            s = sa
            rest = h - tau_done
            new = self.rk4(s, rest) if rest > 1e-15 else s
            cands = self._candidates(new)
            if not cands:
                return new, events, False
        return new, events, False

    def run(
        self,
        state: _State,
        t0: float,
        t_end: float,
        stop_on: Sequence[str] = ("floor",),
        dt: float | None = None,
        clear_steps: int = 1,
    ) -> tuple[list[float], list[_State], list[ContactEvent], str]:
        """Integrate from t0 to t_end [s] on the grid t0 + k dt, stopping at the first contact whose kind is in
        ``stop_on`` ('second_bounce': the second table-or-floor contact). Returns (times, states, events,
        stop_reason) with the initial sample included. With :data:`OFF_TABLE` in ``stop_on`` the flight also ends
        where the ball's centre comes down through the plane z = TABLE_Z + r outside the table's footprint widened
        by r (stop_reason 'off_table', the last sample at the crossing). ``clear_steps`` > 1: while the ball is
        clear of the net and the playing surface (:data:`CLEAR_MARGIN`) one RK4 step spans that many steps of dt
        (at most :data:`MAX_CLEAR_DT`); the samples stay on the grid t0 + k dt. ``dt`` [s]: a step other than
        the world's, in (0, MAX_FREE_DT] (see :data:`MAX_FREE_DT`)."""
        if dt is None:
            dt = self.dt
        elif not (0.0 < dt <= MAX_FREE_DT):
            raise ValueError(f"flight step dt must be in (0, {MAX_FREE_DT}] s, got {dt}")
        check_clear_steps(clear_steps, dt)
        n_full = int(math.floor((t_end - t0) / dt + 1e-9))
        ts = [t0]
        ss = [state]
        events: list[ContactEvent] = []
        stop_kinds = set(stop_on)
        second = "second_bounce" in stop_kinds
        off = OFF_TABLE in stop_kinds
        tbl_x, tbl_y = self._tbl_x, self._tbl_y
        bounces = 0
        s = state
        advance = self.advance
        rk4 = self._rk4
        cand = self._candidates
        tbl_z, floor_z, net_x, net_z = self._tbl_z, self._floor_z, self._net_x, self._net_z
        m = clear_steps
        h_clear = m * dt
        zc, nxc, nzc = tbl_z + CLEAR_MARGIN, net_x + CLEAR_MARGIN, net_z + CLEAR_MARGIN
        x, z = state[0], state[2]
        clear = m > 1 and z >= zc and not (-nxc < x < nxc and z < nzc)
        k = 0
        while True:
            if clear and k + m <= n_full:
                nxt = rk4(s, h_clear)
                x, z = nxt[0], nxt[2]
                if z >= zc and not (-nxc < x < nxc and z < nzc) and (x > 0.0) == (s[0] > 0.0):
                    k += m
                    s = nxt
                    ts.append(t0 + k * dt)
                    ss.append(s)
                    continue
                # the long step would end near an obstacle: take steps of dt from here
            t = t0 + k * dt
            if k < n_full:
                h = dt
            else:
                h = t_end - t
                if h <= 1e-12:
                    return ts, ss, events, "duration"
            nxt = rk4(s, h)
            x, y, z = nxt[0], nxt[1], nxt[2]
            if z < tbl_z or z < floor_z or (-net_x < x < net_x and z < net_z):
                if off and z < tbl_z <= s[2] and (x >= tbl_x or -x >= tbl_x or y >= tbl_y or -y >= tbl_y):
                    tau = self._locate_root(lambda st: st[2] - tbl_z, s, h)  # the plane z = TABLE_Z + r
                    ts.append(t + tau)
                    ss.append(rk4(s, tau))
                    return ts, ss, events, OFF_TABLE
                if cand(nxt):
                    nxt, evs, rest = advance(s, t, h)
                    if rest:
                        ts.append(t + h)
                        ss.append(nxt)
                        return ts, ss, events, "rest"
                    for e in evs:
                        events.append(e)
                        if e.kind in ("table", "floor"):
                            bounces += 1
                        if e.kind in stop_kinds or (second and bounces >= 2 and e.kind in ("table", "floor")):
                            ts.append(e.t)
                            ss.append(
                                (
                                    *(float(v) for v in e.pos),
                                    *(float(v) for v in e.vel_out),
                                    *(float(v) for v in e.spin_out),
                                )
                            )
                            return ts, ss, events, e.kind if e.kind in stop_kinds else "second_bounce"
            k += 1
            s = nxt
            ts.append(t0 + k * dt if k <= n_full else t_end)
            ss.append(s)
            if m > 1:
                x, z = s[0], s[2]
                clear = z >= zc and not (-nxc < x < nxc and z < nzc)


def _to_trajectory(ts: list[float], ss: list[_State], events: list[ContactEvent], reason: str) -> Trajectory:
    arr = np.array(ss, dtype=float).reshape(-1, 9)
    return Trajectory(
        np.array(ts, dtype=float), arr[:, 0:3].copy(), arr[:, 3:6].copy(), arr[:, 6:9].copy(), events, reason
    )


OnStep = Callable[[float, BallState, BallState, float], Any]


class BallWorld:
    """One ball world: its own PyBullet client (DIRECT, or GUI with ``gui=True``) holding the table, net,
    floor and ball, plus the flight integrator. Use as a context manager or call :meth:`close`.

    Attributes: ``client`` (:class:`~pingpong_env.world.client.PyBulletClient`, load other bodies into it),
    ``ball_id``, ``scene_ids`` (floor, table, net, post_left, post_right), ``config``, ``flight``.
    """

    def __init__(self, config: WorldConfig = WorldConfig(), gui: bool = False) -> None:
        from pingpong_env.world.client import PyBulletClient

        self.config = config
        self.flight = FlightIntegrator(config)
        self.client = PyBulletClient(gui=gui)
        self.client.setTimeStep(config.dt)
        self.client.setGravity(0, 0, -config.aero.g)
        self.scene_ids = build_scene(self.client)
        self.ball_id = create_ball(self.client, (0.0, 0.0, 0.5), config.aero.radius, config.aero.mass)
        # The ball's table/net/floor contacts are ours: PyBullet must not resolve them a second time.
        for bid in self.scene_ids.values():
            self.client.setCollisionFilterPair(self.ball_id, bid, -1, -1, 0)
        # Bound once (BulletClient builds a partial on every attribute access).
        self._reset_pose = self.client.bc.resetBasePositionAndOrientation
        self._reset_vel = self.client.bc.resetBaseVelocity

    # -- PyBullet sync -----------------------------------------------------------------------------------
    def set_ball(self, state: BallState) -> None:
        """Put the PyBullet ball body at ``state`` (pose and velocities)."""
        self._sync(state.as_tuple())

    def _sync(self, s: _State) -> None:
        self._reset_pose(self.ball_id, s[0:3], (0.0, 0.0, 0.0, 1.0))
        self._reset_vel(self.ball_id, s[3:6], s[6:9])

    def get_ball(self) -> BallState:
        """The PyBullet ball body's state."""
        pos, _ = self.client.getBasePositionAndOrientation(self.ball_id)
        vel, spin = self.client.getBaseVelocity(self.ball_id)
        return BallState(np.array(pos), np.array(vel), np.array(spin))

    # -- flights -----------------------------------------------------------------------------------------
    def fly(
        self,
        state: BallState,
        t0: float = 0.0,
        t_end: float | None = None,
        stop_on: Sequence[str] = ("floor",),
        on_step: OnStep | None = None,
        dt: float | None = None,
        clear_steps: int = 1,
    ) -> tuple[Trajectory, BallState]:
        """Fly the ball from ``state`` at time t0 to t_end [s] (default t0 + config.max_duration), handling table,
        net and floor contacts; stop at the first contact of a kind in ``stop_on`` (also 'second_bounce', and
        :data:`OFF_TABLE` on the fast path: the ball comes down through the playing surface's plane outside the
        table, ending at the crossing).

        Without ``on_step`` the flight is integrated without touching PyBullet (fast path) and the ball body
        is synced at the end. With ``on_step`` the world advances in lock-step at dt: each step integrates the
        ball, calls ``client.stepSimulation()`` (so motors of other bodies advance), syncs the ball body and
        then calls ``on_step(t, state_before, state_after, dt)``. It may return None (no change), a
        :class:`BallState` (replaces the ball's state at the end of that step) or a tuple
        ``(BallState, ContactEvent)``: the event (e.g. kind 'paddle') is recorded and counts for ``stop_on``.
        ``dt`` [s]: the fast path's step instead of config.dt, in (0, MAX_FREE_DT] (not with ``on_step``);
        ``clear_steps``: longer steps while the ball is clear of every obstacle (fast path; see
        :meth:`FlightIntegrator.run`).
        Returns the trajectory and the final state.
        """
        if not isinstance(state, BallState):
            state = BallState(state.pos, state.vel, state.spin)
        s0 = state.as_tuple()
        if not all(math.isfinite(v) for v in s0):
            raise ValueError("fly: state must be finite (pos, vel, spin)")
        if t_end is None:
            t_end = t0 + self.config.max_duration
        if not (math.isfinite(t0) and math.isfinite(t_end) and t_end >= t0):
            raise ValueError(f"fly: need finite t0 <= t_end, got t0={t0}, t_end={t_end}")
        bad = set(stop_on) - set(CONTACT_KINDS) - {"second_bounce", OFF_TABLE}
        if bad:
            raise ValueError(
                f"fly: unknown stop_on {sorted(bad)}; accepted: {list(CONTACT_KINDS) + ['second_bounce', OFF_TABLE]}"
            )
        if on_step is not None and OFF_TABLE in stop_on:
            raise ValueError(f"fly: stop_on {OFF_TABLE!r} is for the fast path only (no on_step)")
        if on_step is None:
            ts, ss, events, reason = self.flight.run(s0, t0, t_end, stop_on, dt, clear_steps)
        elif dt is not None or clear_steps != 1:
            raise ValueError("fly: dt and clear_steps are for the fast path only; the lock-step runs at config.dt")
        else:
            ts, ss, events, reason = self._lockstep(s0, t0, t_end, stop_on, on_step)
        traj = _to_trajectory(ts, ss, events, reason)
        final = traj.state(len(traj) - 1)
        self.set_ball(final)
        return traj, final

    def _lockstep(self, s0: _State, t0: float, t_end: float, stop_on: Sequence[str], on_step: OnStep):
        dt = self.config.dt
        stop_kinds = set(stop_on)
        second = "second_bounce" in stop_kinds
        bounces = 0
        n_full = int(math.floor((t_end - t0) / dt + 1e-9))
        ts, ss, events = [t0], [s0], []
        s = s0
        k = 0
        step = self.client.bc.stepSimulation
        while True:
            t = t0 + k * dt
            h = dt if k < n_full else t_end - t
            if h <= 1e-12:
                return ts, ss, events, "duration"
            before = BallState.from_tuple(s)
            new, evs, rest = self.flight.advance(s, t, h)
            step()
            after = BallState.from_tuple(new)
            self._sync(new)
            k += 1
            tn = t0 + k * dt if k <= n_full else t_end
            res = on_step(tn, before, after, h)
            if res is not None:
                ev = None
                if isinstance(res, tuple):
                    res, ev = res
                new = res.as_tuple() if isinstance(res, BallState) else BallState(res.pos, res.vel, res.spin).as_tuple()
                self._sync(new)
                if ev is not None:
                    evs = list(evs) + [ev]
            s = new
            ts.append(tn)
            ss.append(s)
            if rest:
                return ts, ss, events + list(evs), "rest"
            for e in evs:
                events.append(e)
                if e.kind in ("table", "floor"):
                    bounces += 1
                stop_here = e.kind in stop_kinds or (second and bounces >= 2 and e.kind in ("table", "floor"))
                if stop_here:
                    if e.kind != "paddle" and e.t < tn:  # end at the contact, as the fast path does
                        ts[-1] = e.t
                        ss[-1] = (
                            *(float(v) for v in e.pos),
                            *(float(v) for v in e.vel_out),
                            *(float(v) for v in e.spin_out),
                        )
                    return ts, ss, events, e.kind if e.kind in stop_kinds else "second_bounce"

    def simulate(
        self, serve: Any, duration: float | None = None, stop: str = "second_bounce", rate: float | None = None
    ) -> Trajectory:
        """Simulate one serve (a :class:`~pingpong_env.world.serves.Serve` or anything with pos/vel/spin) from t = 0.

        ``stop``: 'second_bounce' (second table-or-floor contact), 'floor', or 'duration' (run the whole
        ``duration``). ``duration`` [s] caps the flight (default config.max_duration). ``rate`` [Hz]
        resamples the output (default: the physics rate)."""
        if stop not in STOP_MODES:
            raise ValueError(f"unknown stop {stop!r}; accepted: {list(STOP_MODES)}")
        if duration is None:
            duration = self.config.max_duration
        if not (isinstance(duration, (int, float)) and math.isfinite(duration) and 0 < duration <= 60):
            raise ValueError(f"duration must be in (0, 60] s, got {duration}")
        if rate is not None and not (math.isfinite(rate) and 0 < rate <= 1e6):
            raise ValueError(f"rate must be in (0, 1e6] Hz, got {rate}")
        if not isinstance(serve, Serve):
            serve = Serve(serve.pos, serve.vel, serve.spin)
        stop_on: tuple[str, ...] = {"second_bounce": ("second_bounce",), "floor": ("floor",), "duration": ()}[stop]
        traj, _ = self.fly(BallState(serve.pos, serve.vel, serve.spin), 0.0, float(duration), stop_on)
        if rate is not None:
            traj = traj.resample(rate)
        return traj

    def step_bare(self, n: int) -> None:
        """Step PyBullet n times without the ball integrator (benchmark of the bare scene)."""
        step = self.client.stepSimulation
        for _ in range(n):
            step()

    def close(self) -> None:
        """Disconnect the PyBullet client (idempotent)."""
        self.client.close()

    def __enter__(self) -> BallWorld:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()
