"""Scripted controller (no learning): hit at the predicted point with a spin-aware mirror-law stroke.

``ScriptedController(env).act(obs) -> action``. It reads what the observation encodes (the predicted, or in
oracle mode the true, hit-plane position, velocity, time and spin, and the landing target; see
:mod:`pingpong_env.observations`) and

1. meets the ball at the predicted hit point and time (action channels 0-2 = 0);
2. picks the outgoing velocity v_out that carries the ball from the hit point to the episode's landing target
   in flight time T (Miyazaki's "mirror" construction): the drag-free parabola, corrected by shooting (three
   fixed-point steps) through the world's flight model with drag and the Magnus force of the ball's spin after
   the stroke, with the shortest T in [flight_time, max_flight_time] (0.05 s steps) whose path clears the
   table's end edge and the net by ``clearance``;
3. finds the face normal n (pitch, yaw) and the paddle speed u along it that turn the incoming (v_in, w_in) into
   v_out through the rubber model the world uses (:func:`pingpong_env.world.bounce.rebound` with the paddle's
   speed-dependent restitution and friction, :class:`pingpong_env.robot.paddle.PaddleConfig`): Newton's method
   on the three unknowns, started from the spin-free mirror law n ~ v_out - v_in,
   u = (v_out.n + e v_in.n) / (1 + e). The rebound also gives the spin after the stroke, so steps 2 and 3 are
   iterated (two rounds), and a last Newton solve on the stroke itself (the landing point of the rebound's
   flight against the target, to 2 mm) closes the loop.
4. (``within_limits``) takes the shortest flight time whose stroke the arm can swing at its paddle speed (the
   robot's stroke planner); where none can, it aims with the speed the planner gives instead: the face and the
   flight time re-solved for the target at that speed, or for a point nearer the net where the slower ball cannot
   reach the target (a short return, not a stroke slowed into the net); each flight time's stroke is tried so,
   the one the planner gives the most speed first, until one lands.

``ScriptedConfig(spin_aware=False)`` is a spin-free reference: the mirror law with a constant restitution, a flight
with drag only where it lobs. In raw mode there is no estimate: the controller feeds the frames seen by the decision
(``env.unwrapped.episode``) to its own adaptive predictor, so it is still a fair, non-learning baseline.

The controller reads the environment through its public API only: ``obs_mode``, ``scale``, ``raw_frames``,
``config``, ``task.kin``, ``episode`` and ``decision_time``, and in a re-planning environment ``replan``, ``plan``
and ``arm_state()``.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from pingpong_env.observations import (
    PRED_OFFSET,
    PRED_SCALE,
    SPIN_SLICE,
    decode_target,
    face_normal,
    normal_angles,
    observation_space,
)
from pingpong_env.robot.kernels import use_compiled
from pingpong_env.robot.stroke import PaddleCommand, plan_stroke
from pingpong_env.world.bounce import SHELL_INERTIA, rebound_scalar
from pingpong_env.world.flight import make_rk4
from pingpong_env.world.scene import BALL_RADIUS, NET_HEIGHT, ROBOT_END_X


@dataclass(frozen=True)
class ScriptedConfig:
    """flight_time [s] from hit to landing (the shortest; up to max_flight_time when the path must clear the
    table's end edge or the net by clearance [m]); spin_aware: the rubber model and the Magnus force of the
    ball's spin (True), or the spin-free mirror law with a constant rubber restitution ``restitution`` (False).
    drag (spin_aware=False only): where to aim through a spinless flight with air drag instead of the drag-free
    parabola: "lob" (the flights longer than flight_time), "always" or "never". within_limits (spin_aware only):
    prefer the shortest flight time whose stroke the arm can swing at the asked paddle speed (the robot's own
    stroke planner, :func:`pingpong_env.robot.stroke.plan_stroke`, from the ready pose): a stroke the planner
    slows down sends the ball short of the target; where every flight time's is slowed, the stroke is aimed at
    the speed the planner gives (step 4 of the module docstring). compiled (a bool): the rubber inversion and the
    Newton solves on the stroke run as compiled kernels (:mod:`policies.scripted_kernels`; the same arithmetic, equal
    to rounding), and the stroke planner it consults as its own compiled kernel (``StrokeConfig.compiled``); False,
    or the environment variable ``PINGPONG_COMPILED=0``: the plain Python path, the reference."""

    flight_time: float = 0.50
    max_flight_time: float = 1.2
    clearance: float = 0.03
    restitution: float = 0.90
    drag: str = "lob"
    spin_aware: bool = True
    within_limits: bool = True
    compiled: bool = True

    def __post_init__(self) -> None:
        if self.drag not in ("lob", "always", "never"):
            raise ValueError(f"ScriptedConfig.drag must be 'lob', 'always' or 'never', got {self.drag!r}")
        if not (0.1 <= self.flight_time <= self.max_flight_time <= 3.0):
            raise ValueError(
                "ScriptedConfig needs 0.1 <= flight_time <= max_flight_time <= 3 s, got "
                f"{self.flight_time}, {self.max_flight_time}"
            )
        for name in ("spin_aware", "within_limits", "compiled"):
            if not isinstance(getattr(self, name), bool):
                raise ValueError(f"ScriptedConfig.{name} must be a bool, got {getattr(self, name)!r}")


def _newton(
    miss: Callable[[np.ndarray], np.ndarray],
    z: np.ndarray,
    eps: np.ndarray,
    iters: int,
    tol: float,
    step: Callable[[np.ndarray], float] | None = None,
    lo: np.ndarray | None = None,
    hi: np.ndarray | None = None,
) -> tuple[np.ndarray, np.ndarray]:
    """Newton's method on miss(z) = 0 (3 unknowns, 3 residuals) with a forward-difference Jacobian (steps eps),
    at most ``iters`` steps, until max |miss| < tol; each step divided by ``step(dz)`` and clipped to [lo, hi] if
    given. Returns (z, miss(z))."""
    f = miss(z)
    for _ in range(iters):
        if float(np.max(np.abs(f))) < tol:
            break
        J = np.empty((3, 3))
        for k in range(3):
            zk = z.copy()
            zk[k] += eps[k]
            J[:, k] = (miss(zk) - f) / eps[k]
        try:
            dz = np.linalg.solve(J, -f)
        except np.linalg.LinAlgError:
            break
        z = z + (dz if step is None else dz / step(dz))
        if lo is not None:
            z = np.clip(z, lo, hi)
        f = miss(z)
    return z, f


def _f64(a) -> np.ndarray:
    """``a`` as a float64 array (what the compiled kernels take)."""
    return np.asarray(a, dtype=np.float64)


class ScriptedController:
    """``ScriptedController(env).act(obs)``: a deterministic paddle command (an action of ``env``) from an
    observation of ``env``, a ``PingPong-v0`` or ``PingPongReplan-v0`` environment (wrapped or not) in any
    observation mode (see the module docstring)."""

    def __init__(self, env, config: ScriptedConfig | None = None) -> None:
        base = env.unwrapped
        self.env = base
        self.config = config or ScriptedConfig()
        self.obs_mode = base.obs_mode
        self.scale = base.scale
        # the one-step layout's length: a re-planning env appends its plan entries, which the controller ignores
        self._n_obs = observation_space(base.obs_mode, base.raw_frames).shape[0]
        self.hit_plane_x = base.config.hit_plane_x
        self.paddle = base.config.paddle
        self.kin = base.task.kin
        self.stroke_config = base.config.stroke
        self._pred = None
        aero = base.config.world.aero
        self._g = aero.g_eff
        self._rk4_drag = make_rk4(aero.k_d, 0.0, aero.g_eff, 0.0, 0.0)
        self._rk4_free = make_rk4(0.0, 0.0, aero.g_eff, 0.0, 0.0)
        self._rk4_spin = make_rk4(aero.k_d, aero.k_m, aero.g_eff, aero.spin_decay, 0.0)
        self._kernels = None
        if use_compiled(self.config.compiled):
            from policies import scripted_kernels

            self._kernels = scripted_kernels
            pad = self.paddle
            self._pad = (
                float(pad.restitution_slow),
                float(pad.restitution_fast),
                float(pad.speed_slow),
                float(pad.speed_fast),
                float(pad.friction),
                float(SHELL_INERTIA),
                float(BALL_RADIUS),
            )
            self._aero = (float(aero.k_d), float(aero.k_m), float(aero.g_eff), float(aero.spin_decay))
        # without an estimate: the nominal stroke in a one-step env (its only chance); in a re-planning env, which
        # decides again when the estimate comes, hold the arm near its ready pose instead of swinging at a guess
        self._no_estimate = self._hold_action() if hasattr(base, "replan") else np.zeros(6, dtype=np.float32)

    def _hold_action(self) -> np.ndarray:
        """The command nearest the ready pose: its face and height at the hit plane, the latest contact time the
        nominal channels reach, paddle speed 0 (the arm creeps the few cm to the hit plane and waits there)."""
        p, R = self.kin.fk(self.kin.home)
        n = R[:, 2]
        contact = p + (BALL_RADIUS + self.stroke_config.blade_half_thickness) * n
        pitch, yaw = normal_angles(n)
        sc = self.scale
        a = [
            1.0,
            (contact[1] - sc.y_nominal) / sc.dy_raw,
            (contact[2] - sc.z_nominal) / sc.dz_raw,
            pitch / sc.max_angle,
            yaw / sc.max_angle,
            -1.0,
        ]
        return np.clip(np.array(a), -1.0, 1.0).astype(np.float32)

    def _estimate_from_raw(self):
        if self._pred is None:
            from pingpong_env.envs import predictor_settings
            from predictor import make_predictor

            self._pred = make_predictor(
                "adaptive", hit_plane_x=self.hit_plane_x, **predictor_settings("adaptive", self.env.config.camera)
            )
        ep = self.env.episode
        p = self._pred
        p.reset()
        for t, xyz in zip(ep.seen_t, ep.seen_pos):
            p.update(float(t), xyz)
        pr = p.predict()
        if not pr.ready or pr.hit is None:
            return None
        spin = np.zeros(3) if pr.hit.spin is None else np.asarray(pr.hit.spin, float)
        dt_hit = float(pr.hit.t) - self.env.decision_time
        return np.asarray(pr.hit.pos, float), np.asarray(pr.hit.vel, float), dt_hit, spin

    # -- the flight after the stroke ------------------------------------------------------------------------
    #: RK4 steps of a flight after the stroke (:meth:`fly`, :meth:`_land`)
    FLIGHT_STEPS = 25

    def fly(
        self,
        p0: np.ndarray,
        v0: np.ndarray,
        T: float,
        drag: bool,
        n: int = FLIGHT_STEPS,
        spin: np.ndarray | None = None,
    ) -> np.ndarray:
        """Positions (n+1, 3) of the ball over [0, T] (the world's RK4 step, n steps): with ``spin`` (rad/s) drag
        and the Magnus force; else gravity and, if ``drag``, air drag (without drag: the exact parabola)."""
        rk4, s = self._flight_start(p0, v0, drag, spin)
        out = [s[:3]]
        rk4(s, T / n, n, out)
        return np.array(out)

    def _land(
        self, p0: np.ndarray, v0: np.ndarray, T: float, drag: bool = True, spin: np.ndarray | None = None
    ) -> np.ndarray:
        """The end point [m] of :meth:`fly` (the same floats), without the path."""
        rk4, s = self._flight_start(p0, v0, drag, spin)
        return np.array(rk4(s, T / self.FLIGHT_STEPS, self.FLIGHT_STEPS)[:3])

    def _flight_start(
        self, p0: np.ndarray, v0: np.ndarray, drag: bool, spin: np.ndarray | None
    ) -> tuple[Callable[..., tuple], tuple]:
        """The RK4 of :meth:`fly`'s force law and its start state tuple."""
        rk4 = self._rk4_spin if spin is not None else (self._rk4_drag if drag else self._rk4_free)
        w = (0.0, 0.0, 0.0) if spin is None else tuple(float(c) for c in spin)
        return rk4, (*p0.tolist(), *v0.tolist(), *w)

    def clears(self, path: np.ndarray, clearance: float | None = None) -> bool:
        """True if the path passes the robot's end edge and the net ``clearance`` [m] above them (default the
        config's; 0: just over them)."""
        margin = self.config.clearance if clearance is None else float(clearance)
        for x_c, z_c in ((ROBOT_END_X, BALL_RADIUS), (0.0, NET_HEIGHT + BALL_RADIUS)):
            k = np.nonzero(path[:, 0] <= x_c)[0]
            if len(k) == 0 or k[0] == 0:
                continue
            i = k[0]
            f = (x_c - path[i - 1, 0]) / (path[i, 0] - path[i - 1, 0])
            if path[i - 1, 2] + f * (path[i, 2] - path[i - 1, 2]) < z_c + margin:
                return False
        return True

    def _parabola(self, d: np.ndarray, T: float) -> np.ndarray:
        """Initial velocity [m/s] of the drag-free parabola that covers the displacement d [m] in T [s]."""
        return np.array([d[0] / T, d[1] / T, (d[2] + 0.5 * self._g * T * T) / T])

    def _shoot(
        self, pos: np.ndarray, v_out: np.ndarray, goal: np.ndarray, T: float, drag: bool, spin: np.ndarray | None
    ) -> np.ndarray:
        """v_out corrected by three fixed-point steps so that the flight (:meth:`fly`) is at ``goal`` after T."""
        if self._kernels is not None and spin is not None:
            steps = self.FLIGHT_STEPS
            return self._kernels.shoot(_f64(pos), _f64(v_out), _f64(goal), float(T), _f64(spin), self._aero, steps)
        for _ in range(3):
            v_out = v_out + (goal - self._land(pos, v_out, T, drag, spin)) / T
        return v_out

    def _v_out(self, pos: np.ndarray, target: np.ndarray) -> np.ndarray:
        """The spin-free step 2 (``spin_aware=False``): the outgoing velocity that lands the ball on the target
        after the shortest clearing flight time, through the drag-free parabola (or with drag, ``drag``)."""
        c = self.config
        goal = np.array([target[0], target[1], BALL_RADIUS])
        d = goal - pos
        drag = c.drag != "never"  # the flight the clearance is checked on
        v_out = None
        for T in np.arange(c.flight_time, c.max_flight_time + 1e-9, 0.05):
            v_out = self._parabola(d, T)
            if c.drag == "always" or (c.drag == "lob" and T > c.flight_time + 1e-9):
                v_out = self._shoot(pos, v_out, goal, T, drag, None)
            if self.clears(self.fly(pos, v_out, T, drag)):
                break
        return v_out

    # -- the rubber ------------------------------------------------------------------------------------------
    def rebound(self, v_in: np.ndarray, w_in: np.ndarray, x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(v_out, w_out) of the ball after a paddle with face (pitch, yaw) = x[:2] [rad] moving at x[2] [m/s]
        along its normal (the world's rubber model)."""
        if self._kernels is not None:
            return self._kernels.rebound(_f64(v_in), _f64(w_in), float(x[0]), float(x[1]), float(x[2]), self._pad)
        pitch, yaw, speed = float(x[0]), float(x[1]), float(x[2])
        cp = math.cos(pitch)
        nx, ny, nz = -cp * math.cos(yaw), cp * math.sin(yaw), math.sin(pitch)  # observations.face_normal
        ux, uy, uz = speed * nx, speed * ny, speed * nz
        vx, vy, vz = v_in.tolist()
        rx, ry, rz = vx - ux, vy - uy, vz - uz  # in the paddle's frame: the rubber at rest
        vn = rx * nx + ry * ny + rz * nz
        pad = self.paddle
        out = rebound_scalar(
            rx, ry, rz, *w_in.tolist(), nx, ny, nz, pad.restitution(vn), pad.friction, SHELL_INERTIA, BALL_RADIUS
        )
        return np.array([out[0] + ux, out[1] + uy, out[2] + uz]), np.array(out[3:])

    def _invert_rubber(self, v_in: np.ndarray, w_in: np.ndarray, v_out: np.ndarray, x: np.ndarray) -> np.ndarray:
        """(pitch, yaw, speed) whose rebound sends the ball off at v_out: Newton's method from x with a forward-
        difference Jacobian (the rebound is smooth within its slip and its grip regime)."""
        if self._kernels is not None:
            return self._kernels.invert_rubber(_f64(v_in), _f64(w_in), _f64(v_out), _f64(x), self._pad)
        eps = np.array([1e-5, 1e-5, 1e-4])
        lim = np.array([1.45, 1.45, 20.0])
        for _ in range(8):
            f = self.rebound(v_in, w_in, x)[0] - v_out
            if float(f @ f) < 1e-8:  # 0.1 mm/s: the stroke's Newton solve (_polish) finishes the job
                break
            J = np.empty((3, 3))
            for k in range(3):
                xk = x.copy()
                xk[k] += eps[k]
                J[:, k] = (self.rebound(v_in, w_in, xk)[0] - v_out - f) / eps[k]
            try:
                dx = np.linalg.solve(J, -f)
            except np.linalg.LinAlgError:
                break
            step = max(1.0, float(np.max(np.abs(dx[:2]))) / 0.3)  # at most ~17 deg of face per step
            x = np.clip(x + dx / step, -lim, lim)
        return x

    def _mirror(self, v_in: np.ndarray, v_out: np.ndarray) -> np.ndarray:
        """The spin-free mirror law's (pitch, yaw, speed): n ~ v_out - v_in, u from a constant restitution."""
        n = v_out - v_in
        n = n / np.linalg.norm(n)
        e = self.config.restitution
        u = (v_out @ n + e * (v_in @ n)) / (1.0 + e)
        return np.array([*normal_angles(n), u])

    def _swing_speed(self, pos: np.ndarray, dt_hit: float, x: np.ndarray, arm=None) -> float:
        """The paddle speed [m/s] the stroke planner gives a contact at ``pos`` dt_hit [s] after a start from the
        ready pose (or, with ``arm``, a re-planning env's (q, qd, qdd) now,
        :meth:`~pingpong_env.replan.PingPongReplanEnv.arm_state`) with face (pitch, yaw) = x[:2] at the asked speed
        x[2]: x[2] itself unless the planner slows the swing to stay within the joint limits."""
        asked = max(float(x[2]), 0.0)
        cmd = PaddleCommand(dt_hit, pos, face_normal(float(x[0]), float(x[1])), asked)
        if arm is None:
            plan = plan_stroke(self.kin, cmd, 0.0, self.kin.home, self.stroke_config, BALL_RADIUS)
        else:
            plan = plan_stroke(
                self.kin,
                cmd,
                0.0,
                arm[0],
                self.stroke_config,
                BALL_RADIUS,
                arm[1],
                arm[2],
                min_time=self.env.replan.commit,
                q_seed=self.env.plan.q_c,
            )
        return float(plan.speed) if "speed" in plan.reasons else asked

    def stroke(
        self,
        pos: np.ndarray,
        v_in: np.ndarray,
        w_in: np.ndarray,
        target: tuple[float, float],
        dt_hit: float | None = None,
    ) -> tuple[float, float, float]:
        """(pitch [rad], yaw [rad], paddle speed [m/s]) that send a ball met at ``pos`` with velocity v_in [m/s] and
        spin w_in [rad/s] to the landing target (x, y) [m] (steps 2-3 of the module docstring); with dt_hit, the
        time [s] from the swing's start to the contact, and ``within_limits``, the shortest flight whose swing
        the arm can make at full speed (else the shortest that clears)."""
        c = self.config
        if not c.spin_aware:
            return tuple(self._mirror(v_in, self._v_out(pos, np.asarray(target, float))))
        goal = np.array([target[0], target[1], BALL_RADIUS])
        d = goal - pos
        x = None
        slowed = []  # each clearing flight time's (stroke, flight time, the speed the planner gives it), if slowed
        arm = self.env.arm_state() if hasattr(self.env, "arm_state") else None  # once, for every flight time
        for T in np.arange(c.flight_time, c.max_flight_time + 1e-9, 0.05):
            v_aim = self._parabola(d, T)
            x = self._mirror(v_in, v_aim) if x is None else x
            w_out = self.rebound(v_in, w_in, x)[1]
            for _ in range(2):
                v_aim = self._shoot(pos, v_aim, goal, T, True, w_out)
                x = self._invert_rubber(v_in, w_in, v_aim, x)
                w_out = self.rebound(v_in, w_in, x)[1]
            x = self._polish(pos, v_in, w_in, goal, T, x)
            T_fly = float(T)
            if x[2] < 0.0:
                # the stroke would need the paddle moving back (a fast ball to a near target), which a command
                # cannot ask (its speed is >= 0, a negative one executes as 0 and the ball lands long): the face
                # and the flight time that reach the target with the paddle still instead
                y, T_fly, err = self._polish_at_speed(pos, v_in, w_in, goal, T_fly, x, 0.0)
                if err > 0.05:
                    continue
                x = y
            v_real, w_out = self.rebound(v_in, w_in, x)
            if not self.clears(self.fly(pos, v_real, T_fly, True, spin=w_out)):
                continue
            if dt_hit is None or not c.within_limits:
                break
            speed = self._swing_speed(pos, dt_hit, x, arm)
            if speed >= float(x[2]) - 0.05:  # not slowed by more than 5 cm/s
                break
            slowed.append((x.copy(), T_fly, speed))
        else:
            if slowed:
                # every clearing flight time's stroke is slowed: aim each at the speed the planner gives it, the
                # fastest first, and take the first that the arm can swing and that lands (at the target or
                # nearer the net); else the shortest clearing stroke as aimed at its speed. Which flight time's
                # swing is fastest depends on the arm's state: a re-plan from a moving arm can be slowed most on
                # the shortest
                for i in sorted(range(len(slowed)), key=lambda j: -slowed[j][2]):
                    xs, Ts, ss = slowed[i]
                    y, ok = self._aim_at_arm_speed(pos, v_in, w_in, goal, Ts, xs, dt_hit, ss, arm)
                    if i == 0:  # slowed[0] is the shortest clearing stroke
                        x = y
                    if ok:
                        x = y
                        break
        return float(x[0]), float(x[1]), float(x[2])

    #: where a stroke too slow for the target aims instead: fractions of the way from the target to x = SHORT_X [m]
    SHORTEN = (0.0, 0.2, 0.4, 0.6, 0.8, 1.0)
    SHORT_X = -0.35

    def _aim_at_arm_speed(
        self,
        pos: np.ndarray,
        v_in: np.ndarray,
        w_in: np.ndarray,
        goal: np.ndarray,
        T: float,
        x: np.ndarray,
        dt_hit: float,
        speed: float,
        arm=None,
        rounds: int = 3,
    ) -> tuple[np.ndarray, bool]:
        """No flight time's stroke is within the arm's limits at the asked speed: aim with the speed the planner
        gives instead (``speed`` [m/s] for x, :meth:`_swing_speed`), the face (pitch, yaw) and the flight time
        re-solved for the target at that speed (:meth:`_polish_at_speed`; the speed of the new face is checked
        again, ``rounds`` times).
        Where the slower ball cannot reach the target, it aims nearer the net (``SHORTEN``). Returns (stroke, ok):
        ok when the stroke was re-aimed and the planner gives it the speed it asks; x unchanged where no stroke at
        that speed lands within 5 cm of its aim and clears."""
        s = speed
        ok = False
        for i in range(rounds):
            if i > 0:
                s = self._swing_speed(pos, dt_hit, x, arm)
            if s >= float(x[2]) - 0.05:
                ok = i > 0
                break
            short = self._polish_at_speed(pos, v_in, w_in, self._shortened(goal, self.SHORTEN[-1]), T, x, s)
            if short[2] > 0.05:  # not even the shortest aim: no return at this speed
                break
            for f in self.SHORTEN[:-1]:  # the target first, then points nearer the net: a short return beats the net
                y, T_new, err = self._polish_at_speed(pos, v_in, w_in, self._shortened(goal, f), T, x, s)
                if err <= 0.05:
                    break
            else:
                y, T_new, err = short
            v_real, w_out = self.rebound(v_in, w_in, y)
            if not self.clears(self.fly(pos, v_real, T_new, True, spin=w_out)):
                break
            x, T = y, T_new
        return x, ok

    def _shortened(self, goal: np.ndarray, f: float) -> np.ndarray:
        """The point the fraction f of the way from ``goal`` to x = SHORT_X at the goal's y and height [m]."""
        return goal + f * (np.array([self.SHORT_X, goal[1], goal[2]]) - goal)

    def _polish_at_speed(
        self,
        pos: np.ndarray,
        v_in: np.ndarray,
        w_in: np.ndarray,
        goal: np.ndarray,
        T: float,
        x: np.ndarray,
        speed: float,
        tol: float = 0.002,
    ) -> tuple[np.ndarray, float, float]:
        """Newton's method on (pitch [rad], yaw [rad], flight time [s]) with the paddle speed held at ``speed``
        [m/s]: the face and flight time whose rebound and flight put the ball at ``goal``, to ``tol`` [m]. Returns
        ((pitch, yaw, speed), flight time, the remaining miss [m])."""
        if self._kernels is not None:
            y, T_new, err = self._kernels.polish_at_speed(
                _f64(pos), _f64(v_in), _f64(w_in), _f64(goal), float(T), _f64(x), float(speed), float(tol),
                self._pad, self._aero, self.FLIGHT_STEPS,
            )  # fmt: skip
            return y, float(T_new), float(err)
        eps = np.array([1e-5, 1e-5, 1e-4])
        lo, hi = np.array([-1.45, -1.45, 0.2]), np.array([1.45, 1.45, 3.0])

        def miss(z: np.ndarray) -> np.ndarray:
            v, w = self.rebound(v_in, w_in, np.array([z[0], z[1], speed]))
            return self._land(pos, v, float(z[2]), spin=w) - goal

        def step(dz: np.ndarray) -> float:  # at most ~17 deg of face and 0.2 s of flight per step
            return max(1.0, float(np.max(np.abs(dz[:2]))) / 0.3, abs(float(dz[2])) / 0.2)

        z, f = _newton(miss, np.array([float(x[0]), float(x[1]), float(T)]), eps, 6, tol, step, lo, hi)
        return np.array([z[0], z[1], speed]), float(z[2]), float(np.linalg.norm(f))

    def _polish(
        self,
        pos: np.ndarray,
        v_in: np.ndarray,
        w_in: np.ndarray,
        goal: np.ndarray,
        T: float,
        x: np.ndarray,
        tol: float = 0.002,
    ) -> np.ndarray:
        """Newton's method on the stroke itself: (pitch, yaw, speed) whose rebound and flight put the ball at
        ``goal`` after T, to ``tol`` [m] (the rounds before leave the spin after the stroke a step behind)."""
        if self._kernels is not None:
            return self._kernels.polish(
                _f64(pos), _f64(v_in), _f64(w_in), _f64(goal), float(T), _f64(x), float(tol),
                self._pad, self._aero, self.FLIGHT_STEPS,
            )  # fmt: skip
        eps = np.array([1e-5, 1e-5, 1e-4])

        def miss(xx: np.ndarray) -> np.ndarray:
            v, w = self.rebound(v_in, w_in, xx)
            return self._land(pos, v, T, spin=w) - goal

        return _newton(miss, x, eps, 4, tol)[0]

    def act(self, obs: np.ndarray) -> np.ndarray:
        obs = np.asarray(obs, dtype=float)[: self._n_obs]
        a = np.zeros(6, dtype=np.float32)
        target = decode_target(obs)
        if self.obs_mode == "raw":
            est = self._estimate_from_raw()
            if est is None:
                return self._no_estimate.copy()
            pos, v_in, dt_hit, w_in = est
            sc = self.scale
            t_nom = sc.t_nominal
            a[0] = np.clip((dt_hit - t_nom) / sc.dt_raw, -1, 1)
            a[1] = np.clip((pos[1] - sc.y_nominal) / sc.dy_raw, -1, 1)
            a[2] = np.clip((pos[2] - sc.z_nominal) / sc.dz_raw, -1, 1)
        else:
            phys = obs * PRED_SCALE + PRED_OFFSET
            if phys[9] < 0.5:
                return self._no_estimate.copy()
            pos = np.array([self.hit_plane_x, phys[3], phys[4]])
            v_in = phys[5:8]
            w_in = phys[SPIN_SLICE]
            dt_hit = phys[8]
        pitch, yaw, u = self.stroke(pos, v_in, w_in, target, dt_hit)
        sc = self.scale
        a[3] = np.clip(pitch / sc.max_angle, -1, 1)
        a[4] = np.clip(yaw / sc.max_angle, -1, 1)
        a[5] = np.clip(2.0 * u / sc.max_speed - 1.0, -1, 1)
        return a
