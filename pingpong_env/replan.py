"""Re-planning hitting environment ``PingPongReplan-v0``: the stroke is corrected as new camera frames arrive."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
from gymnasium import spaces

from pingpong_env.envs import PingPongEnv, prediction_errors, prediction_estimate
from pingpong_env.observations import (
    OBS_BOUND,
    PLAN_SCALE,
    HitEstimate,
    action_to_command,
    estimate_obs,
    observation_space,
    plan_obs,
    raw_obs,
)
from pingpong_env.robot.stroke import ACCEL_LIMIT, PaddleCommand, StrokePlan, check_accel_limit, plan_stroke
from pingpong_env.task import Episode
from pingpong_env.world.checks import check_int, check_real
from pingpong_env.world.scene import BALL_RADIUS

#: x [m] of the re-planning envs' first decision (the one-step env's is :data:`pingpong_env.task.DEFAULT_DECISION_X`)
REPLAN_DECISION_X = -1.0


@dataclass(frozen=True)
class ReplanConfig:
    """every: decide at every ``every``-th camera frame (an integer in [1, 100]; 1: each frame, 120 Hz by
    default). commit: the stroke is committed this long [s] before the planned contact (or the ball's hit-plane
    crossing, if sooner), in [0.03, 0.2]; at least the task's ``window_pre`` (the stroke window must start after
    the last re-plan, which the environment checks). A re-plan's contact comes no sooner than ``commit`` after it.
    accel_limit: the most acceleration a re-plan may ask of each joint while the current plan is on time (one
    finite number > 0 per joint of the arm, rail first [m/s^2], then A1-A6 [rad/s^2]; default :data:`ACCEL_LIMIT`,
    what the motors give)."""

    every: int = 1
    commit: float = 0.04
    accel_limit: tuple[float, ...] = ACCEL_LIMIT

    def __post_init__(self) -> None:
        check_int(self.every, "ReplanConfig.every", 1, 100)
        check_real(self.commit, "ReplanConfig.commit", 0.03, 0.2, unit="s")
        object.__setattr__(self, "accel_limit", check_accel_limit(self.accel_limit, "ReplanConfig.accel_limit"))


class PingPongReplanEnv(PingPongEnv):
    """Multi-decision hitting environment, ``gym.make("PingPongReplan-v0", obs_mode=...)``.

    ## Description
    The same task as :class:`pingpong_env.envs.PingPongEnv` (serve, camera, predictor, arm, stroke window, contact,
    outcome; :mod:`pingpong_env.task`), but the agent decides many times: at the decision time t_d (the first frame at
    or beyond the decision plane) and then at every ``every``-th camera frame's arrival, each time from what the frames
    that arrived by then tell. The first command is planned from rest at the ready pose; each later one is re-planned
    from the arm's state on its current plan at that moment (position, velocity and acceleration continuous, the joint
    limits checked by the same planner, :func:`pingpong_env.robot.stroke.plan_stroke`); a command equal to the current
    plan's keeps it, and so does one the arm could only meet late from where it is, or only with more acceleration than
    its motors give. The stroke is committed ``commit`` seconds before the planned contact (or the ball's crossing of
    the hit plane, if sooner): from there the last plan is executed by :meth:`pingpong_env.task.HittingTask.execute`,
    the one-step environment's physics (its stroke window starts after the last re-plan). The predictor is fed each
    frame once, as on a robot.

    ## Observation space
    The one-step environment's layout for the observation mode (18 values, or 5 K + 2 in raw mode; times relative to the
    current decision), then the current plan (5 values: time to the planned contact, contact y and z, paddle speed,
    valid): ``Box(-10, 10, (23,))``, ``Box(-10, 10, (5 K + 7,))`` in raw mode (:mod:`pingpong_env.observations`).

    ## Action space
    ``Box(-1, 1, (6,))``, the one-step environment's channels, relative to the current prediction (raw mode: to the
    nominal point after the current decision time).

    ## Rewards
    0 at every decision but the last; at the last (the commit), the one-step environment's reward for the outcome
    (:meth:`pingpong_env.task.HittingTask.reward`, terms in ``info["reward_terms"]``). The return is the one-step
    reward, undiscounted.

    ## Episode start
    ``reset`` as the one-step environment (``options`` ``serve`` and ``target``).

    ## Episode end
    ``terminated=True`` at the commit, with the one-step ``info`` (outcome, hit, landing error, the last plan's clip
    reasons; its ``prediction_error_m`` and ``prediction_bounce_error_m`` are the last decision's, and
    ``prediction_first_error_m`` / ``prediction_first_bounce_error_m`` the first decision's, as the one-step env's) plus
    ``decisions`` (how many commands the episode took), ``plans`` (how many of them changed the plan: a command equal to
    the one the current plan was made for, to 1e-6, keeps that plan as it is) and ``replan_reasons`` (every plan's clip
    reasons) and ``replans_refused``: while the current plan is on time, a re-plan that could only arrive late (the
    planner's ``late``) or that asks a joint for more acceleration than its motor gives
    (:data:`pingpong_env.robot.stroke.ACCEL_LIMIT`, ``ReplanConfig.accel_limit``) is refused, and the arm keeps its
    current plan (``replans_refused_accel``: how many of them for the acceleration). Stepping after the end raises
    RuntimeError.

    ## Arguments
    Those of :class:`~pingpong_env.envs.PingPongEnv`, plus ``replan`` (a :class:`ReplanConfig`, or a mapping of its
    fields, as a YAML file's ``env_kwargs`` gives it: ``{replan: {every: 2}}``). The first decision comes earlier than
    the one-step environment's: at :data:`REPLAN_DECISION_X` (x = -1.0 m, just past the opponent's end) unless
    ``config`` sets ``decision_x`` (a mapping with that key, or a :class:`~pingpong_env.task.TaskConfig`, which is taken
    as it is). A re-planning environment can start the swing early on a rough prediction and correct it as the frames
    come. A ``mixed`` serve kicked sideways at its bounce can cross the hit plane beyond the packaged rail's +-0.80 m:
    ``config={"arm.rail_limit": 1.2}`` widens the rail.
    """

    def __init__(self, replan: ReplanConfig | dict[str, Any] | None = None, **kw: Any) -> None:
        cfg = kw.get("config")
        if cfg is None or (isinstance(cfg, dict) and "decision_x" not in cfg):
            kw["config"] = {**(cfg or {}), "decision_x": REPLAN_DECISION_X}
        super().__init__(**kw)
        if isinstance(replan, dict):  # from a YAML file's env_kwargs: {replan: {every: 2}}
            unknown = sorted(set(replan) - {"every", "commit", "accel_limit"})
            if unknown:
                raise ValueError(
                    f"replan: unknown key(s) {', '.join(map(repr, unknown))}; accepted 'every', 'commit', 'accel_limit'"
                )
            replan = ReplanConfig(**replan)
        self.replan = replan or ReplanConfig()
        if not isinstance(self.replan, ReplanConfig):
            raise ValueError(
                f"replan must be a ReplanConfig or a mapping with 'every' / 'commit' / 'accel_limit', "
                f"got {self.replan!r}"
            )
        if len(self.replan.accel_limit) != self.task.kin.n:
            raise ValueError(
                f"ReplanConfig.accel_limit needs one limit per joint of the arm ({self.task.kin.n}: "
                f"{', '.join(self.task.kin.names)}), got {len(self.replan.accel_limit)}"
            )
        self._accel_limit = np.array(self.replan.accel_limit)
        if self.replan.commit < self.config.window_pre:
            raise ValueError(
                f"ReplanConfig.commit ({self.replan.commit} s) must be at least TaskConfig.window_pre "
                f"({self.config.window_pre} s): the stroke window must start after the last re-plan"
            )
        n = observation_space(self.obs_mode, self.raw_frames).shape[0] + len(PLAN_SCALE)
        self.observation_space = spaces.Box(-OBS_BOUND, OBS_BOUND, shape=(n,), dtype=np.float32)
        self._t = 0.0
        self._plan: StrokePlan | None = None
        self._plans: list[StrokePlan] = []
        self._decisions = 0
        self._refused = 0
        self._refused_accel = 0
        self._first_estimate: HitEstimate | None = None

    # -- gymnasium API ------------------------------------------------------------------------------------
    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None):
        _, info = super().reset(seed=seed, options=options)
        ep = self._episode
        assert ep is not None
        self._t = ep.t_d
        self._plan = None
        self._plans = []
        self._decisions = 0
        self._refused = 0
        self._refused_accel = 0
        if self.predictor is not None:  # fed from scratch by the one-step reset; from here on frame by frame
            self._fed = ep.n_seen
        self._obs = self._observe()
        self._first_estimate = self._estimate
        return self._obs.copy(), info

    def step(self, action):
        a, a_clipped, ep = self._check_step(action)
        cfg, rp = self.config, self.replan
        est = None if self.obs_mode == "raw" else self._estimate
        t_c, pos, normal, speed = action_to_command(a, est, self._t, cfg.hit_plane_x, self.scale)
        cmd = PaddleCommand(t_c, pos, normal, speed)
        kin = self.task.kin
        if self._plan is None:
            plan = plan_stroke(kin, cmd, self._t, kin.home, cfg.stroke, BALL_RADIUS)
        elif _same_command(cmd, self._plan.command):
            plan = self._plan  # the command the plan was made for: nothing to re-plan (a clipped plan stays as is)
        else:
            q, qd, qdd = self.arm_state()
            on_time = "late" not in self._plan.reasons
            # the contact pose's IK from the current plan's contact pose, else from the arm's pose now: the two can
            # land on different postures (the arm has 2 redundant joints); the first keeps the plan's posture, so a
            # small change of the command is a small change of the swing (from the pose now, a posture a few frames
            # before contact can differ by 7 cm of rail and 0.28 rad of wrist roll, more than the motors follow),
            # the second is the one nearer the arm's path when the first could only be met late
            # While the current plan is on time, a re-plan is refused if it could only arrive late or if it asks
            # a joint for more acceleration than its motor gives (ACCEL_LIMIT): the arm would not follow it.
            new, too_fast = None, False
            for seed in (self._plan.q_c, q):
                new = plan_stroke(
                    kin,
                    cmd,
                    self._t,
                    q,
                    cfg.stroke,
                    BALL_RADIUS,
                    qd,
                    qdd,
                    min_time=rp.commit,
                    q_seed=seed,
                    stretch=not on_time,
                )
                if new is not None and on_time and np.any(new.peak_accel() > self._accel_limit):
                    new, too_fast = None, True
                if new is not None:
                    break
            if new is None:
                # from where the arm is now it cannot make the new contact in time: keep the plan it can make
                self._refused += 1
                self._refused_accel += too_fast
                plan = self._plan
            else:
                plan = new
        if plan is not self._plan or not self._plans:
            self._plans.append(plan)
        self._plan = plan
        self._decisions += 1
        t_next = self._next_decision(ep)
        t_x = ep.truth.hit_t if ep.truth.hit_t is not None else plan.t_c
        if t_next is not None and t_next <= min(plan.t_c, t_x) - rp.commit:
            self._t = t_next
            self._obs = self._observe()
            info = {
                "decision_time": self._t,
                "frames_seen": ep.n_seen,
                "action_clipped": a_clipped,
                "stroke_clipped": plan.clipped,
                "stroke_clip_reasons": list(plan.reasons),
            }
            if ep.randomized:
                info["randomized"] = dict(ep.randomized)
            return self._obs.copy(), 0.0, False, False, info
        return self._finish(ep, plan, a_clipped)

    # -- helpers ----------------------------------------------------------------------------------------
    def _finish(self, ep: Episode, plan: StrokePlan, a_clipped: bool):
        res = self.task.execute(ep, plan)
        reward, terms = self.task.reward(res)
        self._done = True
        self._last = res
        info = self._outcome_info(ep, res, terms, a_clipped)
        info["decision_time"] = self._t  # the last decision's; the first was at info["first_decision_time"]
        info["first_decision_time"] = ep.t_d
        # the one-step env's prediction errors, at the first decision (info's own are the last decision's)
        info["prediction_first_error_m"], info["prediction_first_bounce_error_m"] = prediction_errors(
            self._first_estimate, ep.truth
        )
        info["decisions"] = self._decisions
        info["plans"] = len(self._plans)
        info["replans_refused"] = self._refused
        info["replans_refused_accel"] = self._refused_accel
        info["replan_reasons"] = sorted({r for p in self._plans for r in p.reasons})
        if self.render_mode is not None:
            self._render_episode(since=ep.t_d)
        return self._obs.copy(), reward, True, False, info

    def _next_decision(self, ep: Episode) -> float | None:
        """Arrival time [s] of the ``every``-th frame after those seen, or None when no frame is left."""
        k = ep.n_seen - 1 + self.replan.every
        return float(ep.frames.arrival[k]) if k < len(ep.frames.arrival) else None

    def _observe(self) -> np.ndarray:
        """Feed the frames arrived by the current decision time, update the estimate, build the observation."""
        ep = self._episode
        assert ep is not None
        ep.n_seen = int(np.searchsorted(ep.frames.arrival, self._t, side="right"))
        if self.obs_mode == "oracle":
            self._estimate = ep.truth
        elif self.predictor is not None:
            p = self.predictor
            for t, xyz in zip(ep.frames.t[self._fed : ep.n_seen], ep.frames.pos[self._fed : ep.n_seen]):
                p.update(float(t), xyz)
            self._fed = ep.n_seen
            self._estimate = prediction_estimate(p.predict())
        else:
            self._estimate = HitEstimate(None, None, None, None, None)
        if self.obs_mode == "raw":
            base = raw_obs(ep.seen_t, ep.seen_pos, self._t, self.raw_frames, ep.target)
        else:
            base = estimate_obs(self._estimate, self._t, ep.target)
        p = self._plan
        extra = plan_obs(
            None if p is None else p.t_c, None if p is None else p.contact_pos, None if p is None else p.speed, self._t
        )
        return np.clip(np.concatenate([base, extra]), -OBS_BOUND, OBS_BOUND).astype(np.float32)

    @property
    def decision_time(self) -> float:
        """The current decision's time [s]."""
        return self._t

    @property
    def plan(self) -> StrokePlan | None:
        """The arm's current plan (None before the first decision's)."""
        return self._plan

    def arm_state(self) -> tuple[np.ndarray, np.ndarray, np.ndarray] | None:
        """The arm's reference (q [rad, m], qd, qdd) at the current decision time on its current plan, the state a
        re-plan starts from (the robot's own proprioception); None before the first plan (at rest, ready pose)."""
        return None if self._plan is None else self._plan.state(self._t)

    def _arm_q(self, t: float) -> np.ndarray:
        """The arm at time t [s]: each plan from its start to the next one's, the ready pose before the first."""
        for plan in reversed(self._plans):
            if t >= plan.t0:
                return plan.at(t)[0]
        return self.task.arm.kin.home


def _same_command(a: PaddleCommand, b: PaddleCommand, tol: float = 1e-6) -> bool:
    """True if two paddle commands agree to ``tol`` (s, m, unit normal, m/s)."""
    return (
        abs(a.t - b.t) <= tol
        and bool(np.all(np.abs(a.pos - b.pos) <= tol))
        and bool(np.all(np.abs(a.normal - b.normal) <= tol))
        and abs(a.speed - b.speed) <= tol
    )
