"""Stroke controller: a paddle command -> a joint trajectory within the arm's limits (IK + polynomial time law).

A :class:`PaddleCommand` asks for the ball centre to meet the paddle at ``pos`` at time ``t`` with the paddle's
face normal ``normal`` moving along that normal at ``speed``. :func:`plan_stroke` turns it into a
:class:`StrokePlan`:

1. inverse kinematics for the contact pose: paddle centre at ``pos - (r_ball + h/2) normal`` (the ball touches
   the face), face normal ``normal`` (:meth:`pingpong_env.robot.arm.Kinematics.ik`); if the swing there would be
   too fast even at zero paddle speed, the posture with the same paddle point and normal that the arm reaches
   soonest instead (:meth:`~pingpong_env.robot.arm.Kinematics.fastest_pose`; ``StrokeConfig.fastest_posture``);
2. joint velocity at contact from the limit-weighted Jacobian pseudo-inverse (:meth:`Kinematics.joint_velocity`);
3. a swing: a quintic from the start state (rest at the ready pose, or, when the stroke is re-planned, the
   position, velocity and acceleration the arm has at that moment, so nothing jumps) to (q_c, qd_c, zero
   acceleration) at ``t`` (it winds up by itself when the paddle must arrive fast), then a follow-through quintic
   to rest over ``follow_through`` s;
4. the joint position and velocity limits are checked along both quintics. If they are exceeded the paddle
   speed is reduced (reason ``speed``); if even a zero-speed arrival is too fast, the flat-top swing (a degree-7
   polynomial with the same boundary values whose velocity peaks at 1.43 times its mean instead of the
   quintic's 1.875, :data:`FLAT_TOP`; ``StrokeConfig.flat_top``) is taken if it is within the velocity limits
   and the motors' accelerations (:data:`ACCEL_LIMIT`), else the swing is stretched and the paddle arrives late
   (reason ``late``); an unreachable pose is replaced by the closest reachable one (reason ``ik``); a contact
   time too soon after the start is delayed (reason ``time``). ``StrokePlan.clipped`` and
   ``StrokePlan.reasons`` say what was changed; the environment puts them in ``info``.
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass, field
from typing import Literal, overload

import numpy as np

from pingpong_env.robot.arm import Kinematics
from pingpong_env.robot.kernels import use_compiled
from pingpong_env.world.checks import check_bool, check_int, check_real, is_real
from predictor.constants import BALL_RADIUS

#: The flat-top swing's shape factor alpha (:func:`quintic_coeffs`' ``flat``): its velocity profile
#: tau^2 (1 - tau)^2 (30 + alpha ((tau - 1/2)^2 - 1/28)) per unit of the move over its duration, tau = s / T, peaks at
#: 1.432 times its mean (the quintic, alpha = 0: 15/8 = 1.875), so a joint at its velocity limit makes the move in
#: 0.764 of the quintic's time, at a peak acceleration of 6.64 (quintic 5.77) times the move over the duration squared.
FLAT_TOP = 200.0
#: peak over mean velocity of the flat-top swing (FLAT_TOP) and of the quintic
FLAT_TOP_PEAK, QUINTIC_PEAK = 1.4324, 1.875

#: The joint accelerations the arm's motors give (rail [m/s^2], A1-A6 [rad/s^2]): each joint alone, the URDF's effort
#: over the diagonal of PyBullet's joint-space mass matrix (``calculateMassMatrix``), measured at the ready pose and
#: at two contact postures (rail 46, A1 66-107, A2 66-103, A3 241, A4 4377-4960, A5 3568, A6 31250), rounded down to
#: the least; gravity and the other joints' coupling take part of it, so a swing at these limits is tracked, one far
#: beyond is not (the paddle then meets the ball off its plan).
ACCEL_LIMIT = (45.0, 65.0, 65.0, 240.0, 4300.0, 3500.0, 31000.0)


def check_accel_limit(value, name: str) -> tuple[float, ...]:
    """Joint acceleration limits (:data:`ACCEL_LIMIT`'s form) as a tuple of floats, else ValueError naming the field
    and what it accepts: a non-empty list or tuple of finite numbers > 0."""
    lim = tuple(value) if isinstance(value, (tuple, list)) else None
    if not lim or not all(is_real(v) and math.isfinite(float(v)) and v > 0 for v in lim):
        raise ValueError(
            f"{name} must be a sequence of finite numbers > 0 (one per joint, rail first: m/s^2, then "
            f"rad/s^2), got {value!r}"
        )
    return tuple(float(v) for v in lim)


# the flat-top term's polynomial in tau: W(tau) = tau^3/14 - 5 tau^4/14 + 9 tau^5/14 - tau^6/2 + tau^7/7, the
# integral of tau^2 (1 - tau)^2 ((tau - 1/2)^2 - 1/28): zero position, velocity and acceleration at both ends
_FLAT_W = (1.0 / 14.0, -5.0 / 14.0, 9.0 / 14.0, -0.5, 1.0 / 7.0)


@dataclass(frozen=True)
class PaddleCommand:
    """Contact time t [s], ball-centre contact point pos [m], face normal (unit), paddle speed along it [m/s]."""

    t: float
    pos: np.ndarray
    normal: np.ndarray
    speed: float

    def __post_init__(self) -> None:
        pos = np.asarray(self.pos, dtype=float)
        n = np.asarray(self.normal, dtype=float)
        if pos.shape != (3,) or n.shape != (3,):
            raise ValueError(f"PaddleCommand pos and normal must have shape (3,), got {pos.shape} and {n.shape}")
        if not (
            np.all(np.isfinite(pos)) and np.all(np.isfinite(n)) and np.isfinite(self.t) and np.isfinite(self.speed)
        ):
            raise ValueError("PaddleCommand fields must be finite")
        nn = np.linalg.norm(n)
        if nn < 1e-9:
            raise ValueError("PaddleCommand normal must be non-zero")
        object.__setattr__(self, "pos", pos)
        object.__setattr__(self, "normal", n / nn)


@dataclass(frozen=True)
class StrokeConfig:
    """Time-law settings.

    follow_through: duration [s] of the deceleration after contact, in [0.02, 1].
    min_swing: shortest swing [s] from the start pose to contact (the arm's reaction time included), in [0.02, 1].
    blade_half_thickness: half the blade + rubber thickness [m] (ball centre sits r_ball + this off the blade),
    in (0, 0.01] (as :class:`~pingpong_env.robot.paddle.PaddleConfig`'s half_thickness).
    limit_margin: fraction of each joint velocity limit the planner may use, in (0, 1].
    samples: points per quintic at which limits are checked, an integer >= 2 (both ends included).
    fastest_posture (a bool): when the swing to the inverse kinematics' contact posture is too fast even at zero
    paddle speed, use instead the posture with the same paddle point and normal that the arm reaches soonest
    (:meth:`pingpong_env.robot.arm.Kinematics.fastest_pose`, the arm's two redundant joints chosen for the swing's
    time); False keeps the inverse kinematics' posture (the planner before this option).
    flat_top (a bool): a swing that the quintic time law could only make late is made with the flat-top swing
    instead (:data:`FLAT_TOP`: the same boundary values, its peak velocity 1.43 times its mean instead of 1.875, so
    at the joints' velocity limits it arrives in 0.76 of the time) if that one is within the velocity limits and
    asks no joint for more acceleration than ``accel_limit`` (one finite number > 0 per joint, rail first
    [m/s^2], then A1-A6 [rad/s^2]; default :data:`ACCEL_LIMIT`, what the motors give); False: the quintic always
    (the planner before this option).
    compiled (a bool): :func:`plan_stroke`'s numeric body (the inverse kinematics, the contact-posture search, the
    time law and its checks) runs as one compiled kernel (:func:`pingpong_env.robot.kernels.plan`; the same
    arithmetic, equal to rounding); False, or the environment variable ``PINGPONG_COMPILED=0``: the plain Python
    path, the reference.
    """

    follow_through: float = 0.15
    min_swing: float = 0.10
    blade_half_thickness: float = 0.003
    limit_margin: float = 0.98
    samples: int = 41
    fastest_posture: bool = True
    flat_top: bool = True
    accel_limit: tuple[float, ...] = ACCEL_LIMIT
    compiled: bool = True

    def __post_init__(self) -> None:
        """ValueError naming the field and its range for a value out of range, NaN, or of a wrong type."""
        check_real(self.follow_through, "StrokeConfig.follow_through", 0.02, 1.0, unit="s")
        check_real(self.min_swing, "StrokeConfig.min_swing", 0.02, 1.0, unit="s")
        check_real(self.blade_half_thickness, "StrokeConfig.blade_half_thickness", 0.0, 0.01, lo_open=True, unit="m")
        check_real(self.limit_margin, "StrokeConfig.limit_margin", 0.0, 1.0, lo_open=True)
        check_int(self.samples, "StrokeConfig.samples", 2)
        check_bool(self.fastest_posture, "StrokeConfig.fastest_posture")
        check_bool(self.flat_top, "StrokeConfig.flat_top")
        check_bool(self.compiled, "StrokeConfig.compiled")
        object.__setattr__(self, "accel_limit", check_accel_limit(self.accel_limit, "StrokeConfig.accel_limit"))


def quintic_coeffs(p0, v0, a0, p1, v1, a1, T: float, flat: float = 0.0) -> np.ndarray:
    """Coefficients c[0..5] (rows) of p(s) = sum c_k s^k, s in [0, T], meeting position/velocity/acceleration.

    ``flat`` > 0 (:data:`FLAT_TOP`): the flat-top swing, c[0..7], the same boundary values with ``flat`` d W(s / T)
    added, d the move beyond the start state's own drift (d = p1 - p0 - v0 T - a0 T^2 / 2): its middle is flattened,
    its peak velocity lower."""
    p1 = np.asarray(p1, dtype=float)
    zero = np.zeros(p1.shape)
    p0, v0, a0, v1, a1 = (zero + np.asarray(x, dtype=float) for x in (p0, v0, a0, v1, a1))  # scalars broadcast
    T2, T3, T4, T5 = T * T, T**3, T**4, T**5
    c0, c1, c2 = p0, v0, 0.5 * a0
    d = p1 - (c0 + c1 * T + c2 * T2)
    dv = v1 - (c1 + 2 * c2 * T)
    da = a1 - 2 * c2
    c3 = (10 * d - 4 * dv * T + 0.5 * da * T2) / T3
    c4 = (-15 * d + 7 * dv * T - da * T2) / T4
    c5 = (6 * d - 3 * dv * T + 0.5 * da * T2) / T5
    if flat == 0.0:
        return np.array([c0, c1, c2, c3, c4, c5])
    f = flat * d
    w3, w4, w5, w6, w7 = _FLAT_W
    return np.array([c0, c1, c2, c3 + f * w3 / T3, c4 + f * w4 / T4, c5 + f * w5 / T5, f * w6 / T**6, f * w7 / T**7])


def quintic_eval(c: np.ndarray, s: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Position and velocity of a quintic at local times s (shape (m,)) -> arrays (m, n)."""
    s = np.asarray(s, dtype=float)[:, None]
    if len(c) > 6:  # the flat-top swing's degree 7: Horner's rule over every coefficient
        P = c[-1] + 0.0 * s
        V = (len(c) - 1) * c[-1] + 0.0 * s
        for k in range(len(c) - 2, -1, -1):
            P = c[k] + s * P
            if k > 0:
                V = k * c[k] + s * V
        return P, V
    P = c[0] + s * (c[1] + s * (c[2] + s * (c[3] + s * (c[4] + s * c[5]))))
    V = c[1] + s * (2 * c[2] + s * (3 * c[3] + s * (4 * c[4] + s * 5 * c[5])))
    return P, V


def quintic_accel(c: np.ndarray, s: np.ndarray) -> np.ndarray:
    """Acceleration of a quintic at local times s (shape (m,)) -> array (m, n)."""
    s = np.asarray(s, dtype=float)[:, None]
    if len(c) > 6:
        n = len(c) - 1
        A = n * (n - 1) * c[-1] + 0.0 * s
        for k in range(n - 1, 1, -1):
            A = k * (k - 1) * c[k] + s * A
        return A
    return 2 * c[2] + s * (6 * c[3] + s * (12 * c[4] + s * 20 * c[5]))


@dataclass
class StrokePlan:
    """Joint trajectory: at q0 until t0 (moving with qd0, qdd0 at t0 when re-planned from a moving arm), swing to
    contact at t_c, follow-through to rest at t_f."""

    t0: float
    t_c: float
    t_f: float
    q0: np.ndarray
    q_c: np.ndarray
    qd_c: np.ndarray
    q_f: np.ndarray
    lower: np.ndarray
    upper: np.ndarray
    command: PaddleCommand
    speed: float  # planned paddle speed along the normal [m/s]
    contact_pos: np.ndarray  # planned ball-centre contact point [m]
    ik_error_m: float
    reasons: list[str] = field(default_factory=list)
    qd0: np.ndarray | None = None  # joint velocity and acceleration at t0 (None: at rest)
    qdd0: np.ndarray | None = None
    flat: float = 0.0  # the swing's flat-top factor (0: a quintic; FLAT_TOP: the flat-top swing, quintic_coeffs)

    @functools.cached_property
    def _c1(self) -> np.ndarray:
        """The swing's coefficients (computed on first use: a plan only asked for its speed needs none)."""
        qd0 = 0 if self.qd0 is None else self.qd0
        qdd0 = 0 if self.qdd0 is None else self.qdd0
        return quintic_coeffs(self.q0, qd0, qdd0, self.q_c, self.qd_c, 0, self.t_c - self.t0, self.flat)

    @functools.cached_property
    def _c2(self) -> np.ndarray:
        """The follow-through's coefficients."""
        return quintic_coeffs(self.q_c, self.qd_c, 0, self.q_f, 0, 0, self.t_f - self.t_c)

    @property
    def clipped(self) -> bool:
        """True if the command could not be executed as asked."""
        return bool(self.reasons)

    def at(self, t: float | np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Reference joint positions and velocities at time(s) t; shape (n,) for a scalar t, else (m, n)."""
        scalar = np.ndim(t) == 0
        t = np.atleast_1d(np.asarray(t, dtype=float))
        q = np.empty((t.size, self.q0.size))
        qd = np.zeros_like(q)
        pre = t <= self.t0
        q[pre] = self.q0
        m1 = (t > self.t0) & (t <= self.t_c)
        if m1.any():
            q[m1], qd[m1] = quintic_eval(self._c1, t[m1] - self.t0)
        m2 = (t > self.t_c) & (t < self.t_f)
        if m2.any():
            q[m2], qd[m2] = quintic_eval(self._c2, t[m2] - self.t_c)
        post = t >= self.t_f
        q[post] = self.q_f
        np.clip(q, self.lower, self.upper, out=q)
        return (q[0], qd[0]) if scalar else (q, qd)

    def peak_accel(self, samples: int = 21) -> np.ndarray:
        """Largest |joint acceleration| [rad/s^2, m/s^2] per joint over the swing and the follow-through (both
        quintics sampled at ``samples`` points each, ends included)."""
        a1 = quintic_accel(self._c1, np.linspace(0.0, self.t_c - self.t0, samples))
        a2 = quintic_accel(self._c2, np.linspace(0.0, self.t_f - self.t_c, samples))
        return np.maximum(np.abs(a1).max(axis=0), np.abs(a2).max(axis=0))

    def state(self, t: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(position, velocity, acceleration) of the reference at one time t in [t0, t_f] [s, rad, rad/s, rad/s^2]:
        the state a re-planned stroke starts from."""
        t = float(t)
        if t <= self.t_c:
            c, s = self._c1, t - self.t0
        elif t < self.t_f:
            c, s = self._c2, t - self.t_c
        else:
            return self.q_f.copy(), np.zeros_like(self.q_f), np.zeros_like(self.q_f)
        q, qd = quintic_eval(c, [s])
        return q[0], qd[0], quintic_accel(c, [s])[0]


class _Segments:
    """Both segments of a swing sampled as functions of the contact-speed fraction k (``samples`` points each).

    The swing (rest at q0 -> q_c with velocity k qd_full, duration T) and the follow-through (q_c -> rest at
    q_c + k Tf qd_full / 2, duration Tf) are quintics whose coefficients are affine in k, so their sampled
    positions and velocities are P(k) = P_move + k P_unit and V(k) = A + k B (swing), q_c + k PF and k F
    (follow-through): one evaluation serves every k (the limit check at k = 1, the largest feasible k, the
    check at that k)."""

    def __init__(self, q0, q_c, qd_full, T: float, Tf: float, samples: int, qd0=0, qdd0=0, flat: float = 0.0) -> None:
        s1 = np.linspace(0.0, T, samples)
        s2 = np.linspace(0.0, Tf, samples)
        self.P_move, self.A = quintic_eval(quintic_coeffs(q0, qd0, qdd0, q_c, 0, 0, T, flat), s1)
        qd_full = np.asarray(qd_full, dtype=float)
        self.P_unit, self.B = quintic_eval(quintic_coeffs(0, 0, 0, np.zeros_like(qd_full), qd_full, 0, T), s1)
        self.PF, self.F = quintic_eval(quintic_coeffs(0, qd_full, 0, 0.5 * Tf * qd_full, 0, 0, Tf), s2)
        self.q_c = np.asarray(q_c, dtype=float)

    def check(self, k: float, vmax: np.ndarray, lower, upper) -> tuple[float, bool]:
        """Largest |joint velocity| / vmax over both segments at fraction k, and whether a joint leaves its
        position limits (1e-9 tolerance)."""
        V1 = self.A + k * self.B
        P1 = self.P_move + k * self.P_unit
        P2 = self.q_c + k * self.PF
        ratio = max(float(np.max(np.abs(V1) / vmax)), abs(k) * float(np.max(np.abs(self.F) / vmax)))
        over = any(bool(np.any(P < lower - 1e-9) or np.any(P > upper + 1e-9)) for P in (P1, P2))
        return ratio, over

    def max_fraction(self, vmax: np.ndarray) -> float:
        """Largest k in [0, 1] with |joint velocity| <= vmax on both segments; 0 if even k = 0 (the move alone)
        is too fast. Each swing sample bounds k by (sign(B) vmax - A) / B, each follow-through one by vmax / |F|."""
        A, B, F = self.A, self.B, self.F
        if np.any(np.abs(A) > vmax * (1.0 + 1e-12)):
            return 0.0
        with np.errstate(divide="ignore", invalid="ignore"):
            ub = np.where(B > 0, (vmax - A) / B, np.where(B < 0, (-vmax - A) / B, np.inf))
            uf = np.where(F != 0, vmax / np.abs(F), np.inf)
        return float(np.clip(min(ub.min(), uf.min()) * (1.0 - 1e-9), 0.0, 1.0))  # a hair inside the limit


@overload
def plan_stroke(
    kin: Kinematics,
    cmd: PaddleCommand,
    t_start: float,
    q_start: np.ndarray | None = None,
    config: StrokeConfig | None = None,
    ball_radius: float = BALL_RADIUS,
    qd_start: np.ndarray | None = None,
    qdd_start: np.ndarray | None = None,
    min_time: float | None = None,
    q_seed: np.ndarray | None = None,
    stretch: Literal[True] = ...,
) -> StrokePlan: ...


@overload
def plan_stroke(
    kin: Kinematics,
    cmd: PaddleCommand,
    t_start: float,
    q_start: np.ndarray | None = None,
    config: StrokeConfig | None = None,
    ball_radius: float = BALL_RADIUS,
    qd_start: np.ndarray | None = None,
    qdd_start: np.ndarray | None = None,
    min_time: float | None = None,
    q_seed: np.ndarray | None = None,
    stretch: bool = ...,
) -> StrokePlan | None: ...


def plan_stroke(
    kin: Kinematics,
    cmd: PaddleCommand,
    t_start: float,
    q_start: np.ndarray | None = None,
    config: StrokeConfig | None = None,
    ball_radius: float = BALL_RADIUS,
    qd_start: np.ndarray | None = None,
    qdd_start: np.ndarray | None = None,
    min_time: float | None = None,
    q_seed: np.ndarray | None = None,
    stretch: bool = True,
) -> StrokePlan | None:
    """Plan the swing for ``cmd`` starting at ``q_start`` (default: ready pose) at time ``t_start`` [s], at rest or,
    re-planned, with joint velocity ``qd_start`` and acceleration ``qdd_start``; the contact comes no sooner than
    ``min_time`` [s] after the start (default ``config.min_swing``, the reaction time of a swing from rest). The
    contact pose's inverse kinematics starts from ``q_seed`` (default the start pose; a re-plan passes its last
    contact pose, which is near the new one). ``stretch=False``: None instead of a plan when the swing would have
    to be stretched (the paddle late, reason ``late``); a re-planner that refuses late plans skips the stretch."""
    cfg = config or StrokeConfig()
    q0 = kin.home.copy() if q_start is None else np.asarray(q_start, dtype=float)
    qd0 = np.zeros_like(q0) if qd_start is None else np.asarray(qd_start, dtype=float)
    qdd0 = np.zeros_like(q0) if qdd_start is None else np.asarray(qdd_start, dtype=float)
    reasons: list[str] = []
    t_c = float(cmd.t)
    soonest = cfg.min_swing if min_time is None else float(min_time)
    if t_c < t_start + soonest:
        t_c = t_start + soonest
        reasons.append("time")
    n = cmd.normal
    offset = ball_radius + cfg.blade_half_thickness
    target = cmd.pos - offset * n
    if use_compiled(cfg.compiled):
        return _plan_compiled(
            kin, cmd, cfg, t_start, t_c, q0, qd0, qdd0, q0 if q_seed is None else q_seed, target, offset, reasons,
            qd_start is None, qdd_start is None, stretch,
        )  # fmt: skip
    ik = kin.ik(target, n, q_seed=q0 if q_seed is None else q_seed)
    if not ik.ok:
        reasons.append("ik")
    vmax = kin.vel_limit * cfg.limit_margin
    speed = max(float(cmd.speed), 0.0)
    T1 = t_c - t_start
    Tf = cfg.follow_through

    def contact(q: np.ndarray) -> tuple[np.ndarray, np.ndarray, _Segments]:
        """The contact pose's ball-centre point, its joint velocity per 1 m/s along the normal, and its swing."""
        p_c, R_c = kin.fk(q)
        unit = kin.joint_velocity(q, R_c[:, 2])
        return p_c + offset * R_c[:, 2], unit, _Segments(q0, q, unit * speed, T1, Tf, cfg.samples, qd0, qdd0)

    q_c = ik.q
    contact_pos, qd_unit, seg = contact(q_c)
    goal = cfg.limit_margin * T1 / QUINTIC_PEAK  # the swing cost a rest-to-rest quintic (peak 15/8 of its mean) allows
    if (
        cfg.fastest_posture
        and ik.ok
        and kin.swing_cost(q_c, q0) < 2.0 * goal
        and (move_ratio := seg.check(0.0, vmax, kin.lower, kin.upper)[0]) > 1.0
    ):
        # the move alone is too fast from here to this posture: the contact posture the arm reaches soonest (the
        # same paddle point and normal, the arm's two redundant joints chosen for the swing's time), if better.
        # Not tried for a posture over twice too far (the redundancy buys only a part of the swing's time there);
        # the search stops once the swing would be feasible with some room for the paddle's speed
        fast = kin.fastest_pose(target, n, q_c, q0, goal=0.85 * goal)
        if fast.iterations > 0:
            alt = contact(fast.q)
            if alt[2].check(0.0, vmax, kin.lower, kin.upper)[0] < move_ratio:
                q_c, (contact_pos, qd_unit, seg), ik = fast.q, alt, fast

    def segments(k: float, seg: _Segments, room: float = 0.0):
        qd_c = qd_unit * speed * k
        ratio, over = seg.check(k, vmax * (1.0 - room), kin.lower, kin.upper)
        return qd_c, q_c + 0.5 * Tf * qd_c, ratio, over

    k = 1.0
    qd_c, q_f, ratio, over = segments(1.0, seg)
    if ratio > 1.0 and speed > 0.0:
        # reduce the contact speed to the largest feasible fraction k of it; exactly, since both segments'
        # joint velocities are affine in k (the quintics' boundary velocity is k qd_unit speed)
        k = seg.max_fraction(vmax)
        reasons.append("speed")
        qd_c, q_f, ratio, over = segments(k, seg)

    def plan(t_c: float, qd_c, q_f, k: float, reasons: list[str], flat: float = 0.0) -> StrokePlan:
        return StrokePlan(
            t0=float(t_start),
            t_c=float(t_c),
            t_f=float(t_c + Tf),
            q0=q0,
            q_c=q_c,
            qd_c=qd_c,
            q_f=np.clip(q_f, kin.lower, kin.upper),
            lower=kin.lower,
            upper=kin.upper,
            command=cmd,
            speed=speed * k,
            contact_pos=contact_pos,
            ik_error_m=float(ik.pos_error),
            reasons=reasons,
            qd0=None if qd_start is None else qd0,
            qdd0=None if qdd_start is None else qdd0,
            flat=flat,
        )

    if ratio > 1.0 and cfg.flat_top:
        # the quintic can only make it late: the flat-top swing to the same contact (lower peak velocity, higher
        # acceleration), at the largest feasible fraction of the paddle speed, if the motors give its accelerations.
        # Its velocity can peak between the samples (by up to 0.03 % of the limit at 41 samples; a quintic's peaks
        # lie on them): it is checked against 0.1 % less
        fseg = _Segments(q0, q_c, qd_unit * speed, T1, Tf, cfg.samples, qd0, qdd0, FLAT_TOP)
        fk = 1.0
        f_qd_c, f_q_f, f_ratio, f_over = segments(1.0, fseg, 1e-3)
        if f_ratio > 1.0 and speed > 0.0:
            fk = fseg.max_fraction(vmax * (1.0 - 1e-3))
            f_qd_c, f_q_f, f_ratio, f_over = segments(fk, fseg, 1e-3)
        if f_ratio <= 1.0:
            if len(cfg.accel_limit) != kin.n:
                raise ValueError(
                    f"StrokeConfig.accel_limit needs one limit per joint of the arm ({kin.n}: "
                    f"{', '.join(kin.names)}), got {len(cfg.accel_limit)}"
                )
            f_reasons = [r for r in reasons if r != "speed"] + (["speed"] if fk < 1.0 else [])
            f_reasons += ["joint_limit"] if f_over else []
            alt = plan(t_c, f_qd_c, f_q_f, fk, f_reasons, FLAT_TOP)
            if np.all(alt.peak_accel() <= np.asarray(cfg.accel_limit)):
                return alt
    if ratio > 1.0 and not stretch:
        return None
    if ratio > 1.0:
        # even the move alone is too fast: stretch the swing by the least factor 1.1^j (j = 1..30) that is
        # feasible, the paddle arrives late; feasibility grows with the swing's duration, so j is found by
        # bisection (the first feasible j of a linear search, in 5 evaluations instead of up to 30)
        T_base = T1

        def trial(j: int):
            return segments(k, _Segments(q0, q_c, qd_unit * speed, T_base * 1.1**j, Tf, cfg.samples, qd0, qdd0))

        lo, hi = 0, 30  # j = lo infeasible (the unstretched swing); j = hi taken even if infeasible
        best = None
        while hi - lo > 1:
            mid = (lo + hi) // 2
            res = trial(mid)
            if res[2] <= 1.0:
                hi, best = mid, res
            else:
                lo = mid
        qd_c, q_f, ratio, over = best if best is not None else trial(hi)
        T1 = T_base * 1.1**hi
        t_c = t_start + T1
        reasons.append("late")
    if over:
        reasons.append("joint_limit")
    return plan(t_c, qd_c, q_f, k, reasons)


_REASON_NAMES = {1: "ik", 2: "speed", 3: "late", 4: "joint_limit"}


def _plan_compiled(
    kin: Kinematics,
    cmd: PaddleCommand,
    cfg: StrokeConfig,
    t_start: float,
    t_c: float,
    q0: np.ndarray,
    qd0: np.ndarray,
    qdd0: np.ndarray,
    q_seed: np.ndarray,
    target: np.ndarray,
    offset: float,
    reasons: list[str],
    rest_v: bool,
    rest_a: bool,
    stretch: bool,
) -> StrokePlan | None:
    """:func:`plan_stroke` after its contact-time check, its numeric body in one call of
    :func:`pingpong_env.robot.kernels.plan` (``reasons`` holds what the check appended)."""
    from pingpong_env.robot import kernels

    status, t_c, q_c, qd_c, q_f, k, contact_pos, ik_err, flat, codes, nc = kernels.plan(
        *kin._kargs,
        kin.lower,
        kin.upper,
        kin.vel_limit,
        q0,
        qd0,
        qdd0,
        np.asarray(q_seed, dtype=float),
        target,
        cmd.normal,
        max(float(cmd.speed), 0.0),
        float(t_start),
        float(t_c),
        float(cfg.follow_through),
        float(offset),
        float(cfg.limit_margin),
        int(cfg.samples),
        bool(cfg.fastest_posture),
        bool(cfg.flat_top),
        FLAT_TOP,
        QUINTIC_PEAK,
        np.asarray(cfg.accel_limit, dtype=float),
        bool(stretch),
    )
    if status == 2:
        raise ValueError(
            f"StrokeConfig.accel_limit needs one limit per joint of the arm ({kin.n}: "
            f"{', '.join(kin.names)}), got {len(cfg.accel_limit)}"
        )
    if status == 1:
        return None
    return StrokePlan(
        t0=float(t_start),
        t_c=float(t_c),
        t_f=float(t_c + cfg.follow_through),
        q0=q0,
        q_c=q_c,
        qd_c=qd_c,
        q_f=q_f,
        lower=kin.lower,
        upper=kin.upper,
        command=cmd,
        speed=max(float(cmd.speed), 0.0) * float(k),
        contact_pos=contact_pos,
        ik_error_m=float(ik_err),
        reasons=reasons + [_REASON_NAMES[int(c)] for c in codes[:nc]],
        qd0=None if rest_v else qd0,
        qdd0=None if rest_a else qdd0,
        flat=float(flat),
    )


def warm_up_kernels(kin: Kinematics | None = None, entries: bool = False) -> None:
    """Compile (or load from the cache) the stroke planner's kernel (:func:`pingpong_env.robot.kernels.plan`) and
    the flight's RK4 by one call of each on a reachable stroke; ``entries``: also the arm's own compiled entry points
    (:meth:`Kinematics.ik`, ``fastest_pose``, ``joint_velocity``). ``kin``: a :class:`Kinematics` (default the
    packaged arm's)."""
    from pingpong_env.world._flight_kernels import rk4_one, rk4_path, rk4_steps

    kin = kin if kin is not None else Kinematics()
    pos, normal = np.array([1.6, 0.3, 0.35]), np.array([-1.0, 0.0, 0.2])
    if entries:
        res = kin.ik(pos, normal)
        kin.fastest_pose(pos, normal, res.q, kin.home)
        kin.joint_velocity(res.q, normal / np.linalg.norm(normal))
    plan_stroke(kin, PaddleCommand(0.2, pos, normal, 3.0), 0.0, kin.home, StrokeConfig(compiled=True))
    s = (0.0, 0.0, 0.3, 5.0, 0.0, 1.0, 0.0, 50.0, 0.0)
    rk4_steps(s, 0.001, 1, 0.1, 0.001, 9.8, 0.0)
    rk4_path(s, 0.001, 2, 0.1, 0.001, 9.8, 0.0)
    rk4_one(0.1, 0.001, 9.8, 0.0, s, 0.001)
