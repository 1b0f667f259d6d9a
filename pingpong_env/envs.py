"""Gymnasium hitting environments: ``PingPong-v0`` (:class:`PingPongEnv`, one decision per episode) and
``PingPongGoal-v0`` (:class:`PingPongGoalEnv`, the same task with a goal-conditioned observation for HER).

Robot (:mod:`pingpong_env.robot.arm`), task (:mod:`pingpong_env.task`) and observation
(:mod:`pingpong_env.observations`) are kept apart; ``obs_mode=`` picks the observation.
"""

from __future__ import annotations

import dataclasses
import math
import time
from collections.abc import Mapping
from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from pingpong_env.observations import (
    OBS_BOUND,
    OBS_MODES,
    PREDICTOR_MODES,
    ActionScale,
    HitEstimate,
    action_space,
    action_to_command,
    check_action,
    estimate_obs,
    observation_space,
    raw_obs,
)
from pingpong_env.render import Camera as RenderCamera
from pingpong_env.render import Markers, RenderConfig, draw_markers, gui_markers
from pingpong_env.robot.stroke import PaddleCommand
from pingpong_env.task import (
    Episode,
    HittingTask,
    StrokeResult,
    TaskConfig,
    check_target,
    landing_term,
    task_config_with,
)
from pingpong_env.world.camera import CameraConfig
from pingpong_env.world.checks import check_int
from pingpong_env.world.client import require_display
from pingpong_env.world.flight import OFF_TABLE, Serve
from pingpong_env.world.scene import BALL_RADIUS, HALF_WIDTH, ROBOT_END_X


class PingPongEnv(gym.Env):
    """One-step table-tennis stroke environment, ``gym.make("PingPong-v0", obs_mode=...)``.

    ## Description
    A serve is drawn from a preset; the simulated stereo camera observes the ball; at the decision time (the first frame
    at or beyond the decision plane x = -0.3 m, before the net) the agent sees one observation and answers with one
    paddle command. The KR 6-class arm on its rail then swings, the ball is hit (or not) and flies to the end of the
    rally. One step per episode.

    ## Observation space
    ``Box(-10, 10, (18,))`` in the predictor modes (:data:`~pingpong_env.observations.PREDICTOR_MODES`) and ``oracle``:
    the predicted (or true) bounce point and time, the hit-plane state, the spin there with its sd, and the landing
    target; ``Box(-10, 10, (5 K + 2,))`` in ``raw`` mode: the last K camera frames and the target. Layouts and physical
    scaling: :mod:`pingpong_env.observations`. ``PingPongGoal-v0`` (:class:`PingPongGoalEnv`) splits the target off into
    a GoalEnv dict observation for HER.

    ## Action space
    ``Box(-1, 1, (6,))``: contact time, contact y, contact z (relative to the predicted hit in predictor modes, to a
    fixed nominal point in raw mode), face pitch, face yaw, paddle speed. Out-of-bounds values are clipped
    (``info["action_clipped"]``); NaN/inf or a wrong shape raise ValueError. Commands the arm cannot execute are clipped
    by the stroke planner (``info["stroke_clipped"]``, ``info["stroke_clip_reasons"]``).

    ## Rewards
    See :mod:`pingpong_env.task`: return 1.0 + hit 0.2 + landing shaping up to 0.5 (by the distance to the episode's
    target) - miss-distance shaping up to 0.3. Each term is in ``info["reward_terms"]``.

    ## Episode start
    ``reset(seed=..., options=None)`` draws a legal serve of the preset (one that reaches the hit plane, unless
    ``TaskConfig.reach_hit_plane`` is False) and a landing target from ``TaskConfig.target_region`` (default: the
    opponent's half less 15 cm margins; ``TaskConfig.target`` fixes one). ``options={"serve": Serve(pos, vel, spin)}``
    (:class:`pingpong_env.world.flight.Serve`) plays that exact serve instead, ``options={"target": (x, y)}`` aims at
    that target [m]; ValueError, before anything is simulated, if the serve is not legal, if ``serve`` is not a Serve
    (or None), if the target is not 2 finite numbers on the opponent's half (-1.37 < x < 0, |y| <= 0.7625), or for any
    other option key. ``info["target"]`` holds the episode's target. With ``TaskConfig.randomize`` (off by default)
    the episode's physics and camera are drawn from the reset's seed and played in (the predictor and the
    observation keep the nominal model); ``info["randomized"]`` holds the draws ({dotted key: value}) at reset and
    at every step, and is absent when randomisation is off.

    ## Episode end
    Always after the one step (``terminated=True``) with ``info["outcome"]`` in return / net / out / miss /
    double_bounce, ``info["hit"]`` and ``info["landing_error_m"]`` (NaN without a landing after a hit);
    ``info["prediction_error_m"]`` and ``info["prediction_bounce_error_m"]``: the distance [m] of the observation's
    hit-plane point and bounce point from the true ones at the decision (NaN where it has none: raw frames, or no bounce
    ahead). Stepping again before ``reset`` raises RuntimeError; so do ``reset`` and ``step`` after ``close``.

    ## Arguments
    ``obs_mode`` (one of :data:`~pingpong_env.observations.OBS_MODES`, default 'adaptive'; ValueError listing them for
    another), ``serve`` (preset, 'paper'), ``render_mode`` (None, 'rgb_array', 'human'), ``raw_frames`` (K = 8, an
    integer in [1, 64]), ``predictor_model`` (a model file for the predictor, default packaged; for ``learned`` a file
    from ``pingpong train-learned``), ``config`` (a :class:`~pingpong_env.task.TaskConfig`, or a mapping of settings
    applied to the default one by :func:`~pingpong_env.task.task_config_with`, as a YAML file's ``env_kwargs`` gives it:
    ``{camera.noise_std: 0.005}`` or ``{camera: {noise_std: 0.005}}``; ``serve`` overrides its preset; the predictor's
    Kalman filters take the camera's noise, :func:`predictor_settings`), ``action_scale``, ``render_size`` ((640, 480)
    px) and ``render_markers`` (True: the ball's trail, the predicted bounce and hit points and the landing target drawn
    over each frame; :mod:`pingpong_env.render`). ``render_mode="human"`` without a display raises
    :class:`~pingpong_env.world.client.DisplayUnavailableError` at once.
    """

    metadata = {"render_modes": ["rgb_array", "human"], "render_fps": 30}

    def __init__(
        self,
        obs_mode: str = "adaptive",
        serve: str | None = None,
        render_mode: str | None = None,
        raw_frames: int = 8,
        predictor_model: Any = None,
        config: TaskConfig | dict[str, Any] | None = None,
        action_scale: ActionScale | None = None,
        render_size: tuple[int, int] = (640, 480),
        render_markers: bool = True,
    ) -> None:
        if obs_mode not in OBS_MODES:
            raise ValueError(f"unknown obs_mode {obs_mode!r}; accepted: {', '.join(OBS_MODES)}")
        if render_mode is not None and render_mode not in self.metadata["render_modes"]:
            raise ValueError(f"unknown render_mode {render_mode!r}; accepted: None, 'rgb_array', 'human'")
        if render_mode == "human":
            require_display("render_mode='human'")  # before anything is built: without a display PyBullet hangs
        check_int(raw_frames, "raw_frames", 1, 64)  # a bool, a float or a string is refused too
        cfg = task_config_with(config) if isinstance(config, dict) else (config or TaskConfig())
        if serve is not None:
            cfg = dataclasses.replace(cfg, serve=serve)
        self.obs_mode = obs_mode
        self.render_mode = render_mode
        self.raw_frames = int(raw_frames)
        self.scale = action_scale or ActionScale()
        self.observation_space = observation_space(obs_mode, self.raw_frames)
        self.action_space = action_space()
        self.task = HittingTask(cfg, gui=render_mode == "human")
        self.config = cfg
        self.predictor = None
        if obs_mode in PREDICTOR_MODES:
            from predictor import make_predictor

            self.predictor = make_predictor(
                obs_mode, hit_plane_x=cfg.hit_plane_x, model=predictor_model, **predictor_settings(obs_mode, cfg.camera)
            )
        self.render_config = RenderConfig(size=tuple(render_size), markers=bool(render_markers))
        self._camera: RenderCamera | None = None
        self._trail: list[np.ndarray] = []
        self.frames: list[np.ndarray] = []
        self._episode: Episode | None = None
        self._estimate: HitEstimate | None = None
        self._obs: np.ndarray | None = None
        self._done = True
        self._last: StrokeResult | None = None
        self._closed = False

    # -- gymnasium API ------------------------------------------------------------------------------------
    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None):
        """Start an episode: a serve drawn from the preset, or ``options={"serve": Serve(...)}``, and a landing
        target drawn from the region, or ``options={"target": (x, y)}`` (ValueError for an illegal serve, a target
        off the opponent's half or any other option). RuntimeError after :meth:`close`."""
        if self._closed:
            raise RuntimeError(
                "reset() on a closed environment: close() released its simulator; make a new environment"
            )
        serve, target = _reset_options(options)
        super().reset(seed=seed)
        rng = np.random.default_rng(self.np_random.integers(0, 2**63 - 1))
        ep = self.task.new_episode(rng, serve, target)
        self._episode = ep
        self._estimate = self._observe_estimate(ep)
        if self.obs_mode == "raw":
            self._obs = raw_obs(ep.seen_t, ep.seen_pos, ep.t_d, self.raw_frames, ep.target)
        else:
            self._obs = estimate_obs(self._estimate, ep.t_d, ep.target)
        self._done = False
        self._last = None
        self.frames = []
        self._trail = []
        info = {
            "decision_time": ep.t_d,
            "frames_seen": ep.n_seen,
            "serve_draws": ep.serve_draws,
            "serve": ep.serve.to_dict(),
            "target": list(ep.target),
        }
        if ep.randomized:
            info["randomized"] = dict(ep.randomized)
        if self.render_mode is not None:
            self._render_episode(until=ep.t_d)
        return self._obs.copy(), info

    def step(self, action):
        a, a_clipped, ep = self._check_step(action)
        est = None if self.obs_mode == "raw" else self._estimate
        t_c, pos, normal, speed = action_to_command(a, est, ep.t_d, self.config.hit_plane_x, self.scale)
        res = self.task.run_stroke(ep, PaddleCommand(t_c, pos, normal, speed))
        reward, terms = self.task.reward(res)
        self._done = True
        self._last = res
        info = self._outcome_info(ep, res, terms, a_clipped)
        if self.render_mode is not None:
            self._render_episode(since=ep.t_d)
        return self._obs.copy(), reward, True, False, info

    def _check_step(self, action: Any) -> tuple[np.ndarray, bool, Episode]:
        """(clipped action, whether it was clipped, the episode) for a step; RuntimeError after close or the
        episode's end, ValueError for a bad action (:func:`~pingpong_env.observations.check_action`)."""
        if self._closed:
            raise RuntimeError("step() on a closed environment: close() released its simulator; make a new environment")
        if self._done or self._episode is None:
            raise RuntimeError("step() called on a finished episode: the episode ended, call reset() first")
        a, a_clipped = check_action(action)
        return a, a_clipped, self._episode

    def _outcome_info(self, ep: Episode, res: StrokeResult, terms: dict[str, float], a_clipped: bool) -> dict[str, Any]:
        """The ``info`` of the step that ends an episode (see the module docstring)."""
        hit_err, bounce_err = prediction_errors(self._estimate, ep.truth)
        info: dict[str, Any] = {
            "outcome": res.outcome,
            "hit": bool(res.hit),
            "target": list(ep.target),
            "landing_error_m": _f(res.landing_error_m),
            "landing": None if res.landing is None else res.landing.tolist(),
            "reward_terms": terms,
            "closest_m": res.closest_m,
            "action_clipped": a_clipped,
            "stroke_clipped": res.plan.clipped,
            "stroke_clip_reasons": list(res.plan.reasons),
            "decision_time": ep.t_d,
            "contact_time_planned": res.plan.t_c,
            "paddle_speed_planned": res.plan.speed,
            "contact_time": None if res.contact is None else float(res.contact.t),
            "ball_speed_out": None if res.contact is None else float(np.linalg.norm(res.contact.vel_out)),
            "tracking_error_m": _f(res.tracking_error_m),
            "physics_steps": res.physics_steps,
            "prediction_error_m": hit_err,
            "prediction_bounce_error_m": bounce_err,
        }
        if ep.randomized:
            info["randomized"] = dict(ep.randomized)
        return info

    def render(self):
        if self.render_mode == "rgb_array":
            return self.frames[-1] if self.frames else self._frame()
        return None

    def close(self) -> None:
        if not self._closed:
            self.task.close()
            self._closed = True

    # -- helpers ----------------------------------------------------------------------------------------
    def _observe_estimate(self, ep: Episode) -> HitEstimate:
        if self.obs_mode == "oracle":
            return ep.truth
        if self.predictor is None:
            return HitEstimate(None, None, None, None, None)
        p = self.predictor
        p.reset()
        for t, xyz in zip(ep.seen_t, ep.seen_pos):
            p.update(float(t), xyz)
        return prediction_estimate(p.predict())

    @property
    def episode(self) -> Episode | None:
        """The current episode (None before the first reset): its serve, the true flight and the ball at the hit
        plane (``truth``), the camera frames seen by the current decision (``seen_t`` [s], ``seen_pos`` [m]), the
        first decision's time ``t_d`` [s] and the landing ``target`` (x, y) [m]; :class:`pingpong_env.task.Episode`.
        For reading: a policy or a diagnostic that changes it changes the episode."""
        return self._episode

    @property
    def decision_time(self) -> float | None:
        """The decision's time [s] (None before the first reset)."""
        return None if self._episode is None else self._episode.t_d

    @property
    def estimate(self) -> HitEstimate | None:
        """What the observation encodes about the ball (None-able fields), for controllers and diagnostics."""
        return self._estimate

    @property
    def last_result(self) -> StrokeResult | None:
        """The last stroke's result (None before the episode's end): :class:`pingpong_env.task.StrokeResult`."""
        return self._last

    def _arm_q(self, t: float) -> np.ndarray:
        """The arm's joint positions at time t [s] for rendering: the stroke's plan, at the ready pose before it."""
        if self._last is not None:
            return self._last.plan.at(t)[0]
        return self.task.arm.kin.home

    def _markers(self, t: float) -> Markers:
        """What is drawn over the frame at time t [s] (:mod:`pingpong_env.render`)."""
        est, r = self._estimate, self._last
        landing = None
        fps = self.metadata["render_fps"]
        if r is not None and r.landing is not None and r.landing_t is not None and t >= r.landing_t - 1.0 / fps:
            landing = r.landing
        return Markers(
            trail=np.array(self._trail).reshape(-1, 3),
            bounce=None if est is None else est.bounce_pos,
            hit=None if est is None else est.hit_pos,
            target=None if self._episode is None else np.array([*self._episode.target, 0.0]),
            landing=landing,
        )

    def _frame(self, t: float | None = None) -> np.ndarray:
        """The scene as it stands now, with the markers at time t (default: the end of the trail)."""
        if self._camera is None:
            self._camera = RenderCamera(self.task.world.client, self.render_config)
        img = self._camera.image()
        if not self.render_config.markers:
            return img
        return draw_markers(img, self._camera, self._markers(math.inf if t is None else t))

    def _render_episode(self, until: float | None = None, since: float | None = None) -> None:
        """Replay the episode's ball and arm at render_fps into ``self.frames`` (or the GUI)."""
        ep = self._episode
        assert ep is not None
        fps = self.metadata["render_fps"]
        world, arm = self.task.world, self.task.arm
        segs = []
        if until is not None:
            segs.append((ep.traj_in, float(ep.traj_in.t[0]), until))
        else:
            r = self._last
            assert r is not None
            segs.append((ep.traj_in, since, r.window[0]))
            segs.append((r.traj_window, r.window[0], float(r.traj_window.t[-1])))
            segs.append((r.traj_after, float(r.traj_after.t[0]), float(r.traj_after.t[-1])))
            if r.traj_after.stop_reason == OFF_TABLE:  # the outcome ends there; the video shows the fall
                t_off = float(r.traj_after.t[-1])
                fall, _ = world.fly(r.traj_after.state(len(r.traj_after) - 1), t_off, t_off + 2.0, stop_on=("floor",))
                segs.append((fall, t_off, float(fall.t[-1])))
        if self.render_mode == "human" and self.render_config.markers:
            gui_markers(world.client, self._markers(math.inf))
        for traj, a, b in segs:
            if b <= a or len(traj.t) < 2:
                continue
            a, b = max(a, float(traj.t[0])), min(b, float(traj.t[-1]))
            times = np.arange(a, b, 1.0 / fps)
            if len(times) == 0:
                continue
            pos, _, _ = traj.at(times)
            for t, p in zip(times, pos):
                world.client.resetBasePositionAndOrientation(world.ball_id, p.tolist(), [0, 0, 0, 1])
                arm.reset(self._arm_q(float(t)))
                self._trail.append(p)
                if self.render_mode == "rgb_array":
                    self.frames.append(self._frame(float(t)))
                else:
                    time.sleep(1.0 / fps)


class NaN(float):
    """A float NaN that equals another NaN, so that identical episodes give equal ``info`` dicts (gymnasium's
    determinism check compares them with ``==``). It is a ``float``: ``math.isnan`` and JSON work as usual."""

    def __new__(cls, *_: object) -> NaN:
        return super().__new__(cls, "nan")

    def __reduce__(self):
        return (NaN, ())

    def __eq__(self, other: object) -> bool:
        return isinstance(other, float) and math.isnan(other)

    def __ne__(self, other: object) -> bool:
        return not self.__eq__(other)

    __hash__ = float.__hash__


RESET_OPTIONS = ("serve", "target")


def _reset_options(options: Any) -> tuple[Serve | None, tuple[float, float] | None]:
    """(serve, target) that ``reset``'s options ask for (None: draw one); ValueError for anything but None or a
    dict whose keys are among :data:`RESET_OPTIONS` with ``serve`` None or a
    :class:`~pingpong_env.world.flight.Serve` and ``target`` None or (x, y) [m] on the opponent's half."""
    if options is None:
        return None, None
    if not isinstance(options, Mapping):
        raise ValueError(f"reset options must be None or a dict with keys {list(RESET_OPTIONS)}, got {options!r}")
    unknown = sorted(set(options) - set(RESET_OPTIONS), key=str)
    if unknown:
        raise ValueError(f"unknown reset option(s) {unknown}; accepted: {list(RESET_OPTIONS)}")
    serve = options.get("serve")
    if serve is not None and not isinstance(serve, Serve):
        raise ValueError(
            "reset option 'serve' must be a pingpong_env.world.flight.Serve(pos, vel, spin) or None "
            f"(draw one from the preset), got {serve!r}"
        )
    target = options.get("target")
    if target is not None:
        target = check_target(target, "reset option 'target'")
    return serve, target


def prediction_estimate(pr: Any) -> HitEstimate:
    """The :class:`~pingpong_env.observations.HitEstimate` of a predictor's answer (all None when not ready)."""
    if not pr.ready:
        return HitEstimate(None, None, None, None, None)
    b, h = pr.bounce, pr.hit
    spin = None if h is None or h.spin is None else np.asarray(h.spin, float)
    return HitEstimate(
        bounce_pos=None if b is None else np.asarray(b.pos, float),
        bounce_t=None if b is None else float(b.t),
        hit_pos=None if h is None else np.asarray(h.pos, float),
        hit_vel=None if h is None else np.asarray(h.vel, float),
        hit_t=None if h is None else float(h.t),
        hit_spin=spin,
        spin_sd=None if spin is None or pr.spin_sd is None else np.asarray(pr.spin_sd, float),
    )


#: the least measurement noise [m] the Kalman filters assume: their tuned default, kept where the camera is at least
#: as good
MIN_MEAS_SIGMA = 0.003


def predictor_settings(obs_mode: str, camera: CameraConfig) -> dict[str, Any]:
    """The predictor settings that match the env's camera, as a robot's calibration would set them: the Kalman
    filters of ``adaptive``, ``paper`` and ``fixed`` take the camera's position noise (its largest axis, at least
    :data:`MIN_MEAS_SIGMA`) as their measurement noise (a filter assuming less noise than the camera has gates
    good frames as outliers); the others have none to set."""
    if obs_mode not in ("adaptive", "paper", "fixed"):
        return {}
    return {"filter": {"meas_sigma": max(max(float(v) for v in camera.noise_std), MIN_MEAS_SIGMA)}}


def _f(x: float) -> float:
    """Plain float, or :class:`NaN` for a missing value."""
    x = float(x)
    return NaN() if math.isnan(x) else x


def prediction_errors(est: HitEstimate | None, truth: HitEstimate) -> tuple[float, float]:
    """(hit-plane point error, bounce point error) [m] of an estimate against the truth at the decision, each
    :class:`NaN` where either side has none (no estimate: both)."""
    if est is None:
        return NaN(), NaN()
    return _f(est.hit_error(truth)), _f(est.bounce_error(truth))


GOAL_BOUND = 5.0  # [m] the goal boxes; an achieved goal beyond it (a ball flown far off) is clipped
NO_LANDING = (GOAL_BOUND, GOAL_BOUND)  # the achieved goal of a ball that was not hit, or never landed after it


class PingPongGoalEnv(PingPongEnv):
    """``PingPongGoal-v0``: the hitting task as a goal-conditioned environment with the GoalEnv interface
    (gymnasium-robotics' ``GoalEnv``): stable-baselines3's ``HerReplayBuffer`` trains on it unchanged (its
    default ``copy_info_dict=False``: the reward is a function of the goals alone).

    Observation: ``Dict(observation=Box(-10, 10, (n - 2,)), achieved_goal=Box(-5, 5, (2,)),
    desired_goal=Box(-5, 5, (2,)))``: ``observation`` is the ``obs_mode``'s observation (default ``adaptive``;
    :mod:`pingpong_env.observations`) without its last two entries, the target, which is ``desired_goal`` as
    (x, y) [m]. ``achieved_goal`` is the landing point (x, y) [m] of the hit ball
    (:class:`pingpong_env.task.StrokeResult`'s ``landing``) after the step, and :data:`NO_LANDING` (5, 5) at
    reset (nothing has landed yet) and after a stroke that did not hit, or whose hit ball never landed. Action,
    start and end as :class:`PingPongEnv`.

    Reward: :meth:`compute_reward` ``(achieved_goal, desired_goal, info)``, from the goals alone with the task's
    weights (:class:`pingpong_env.task.RewardConfig`): ``w_hit + w_return [achieved goal on the opponent's half of
    the table] + w_landing exp(-(d / landing_scale)^2)`` for a landing, d = |achieved - desired|, and ``-w_miss``
    without one. It is the task's reward (``info["task_reward"]``) but for two terms the goals cannot carry: a
    miss earns the saturated penalty instead of the shaping by its closest distance, and a hit ball that never
    landed counts as a miss. The step's reward is ``compute_reward`` of its own goals, so a relabelled goal is
    rewarded as if it had been the target.
    """

    def __init__(self, **kw: Any) -> None:
        super().__init__(**kw)
        n = self.observation_space.shape[0] - 2
        goal = spaces.Box(-GOAL_BOUND, GOAL_BOUND, shape=(2,), dtype=np.float32)
        self.observation_space = spaces.Dict(
            {
                "observation": spaces.Box(-OBS_BOUND, OBS_BOUND, shape=(n,), dtype=np.float32),
                "achieved_goal": goal,
                "desired_goal": goal,
            }
        )

    def _goal_obs(self, obs: np.ndarray, achieved: Any) -> dict[str, np.ndarray]:
        ep = self._episode
        assert ep is not None
        return {
            "observation": obs[:-2].copy(),
            "achieved_goal": np.clip(np.asarray(achieved, float), -GOAL_BOUND, GOAL_BOUND).astype(np.float32),
            "desired_goal": np.asarray(ep.target, np.float32),
        }

    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None):
        obs, info = super().reset(seed=seed, options=options)
        return self._goal_obs(obs, NO_LANDING), info

    def step(self, action):
        obs, task_reward, terminated, truncated, info = super().step(action)
        res = self._last
        assert res is not None
        landed = res.hit and res.landing is not None
        goal_obs = self._goal_obs(obs, res.landing[:2] if landed else NO_LANDING)
        info["task_reward"] = task_reward
        reward = self.compute_reward(goal_obs["achieved_goal"], goal_obs["desired_goal"], info)
        return goal_obs, reward, terminated, truncated, info

    def compute_reward(self, achieved_goal: Any, desired_goal: Any, info: Any = None) -> Any:
        """Reward [-] of achieved and desired goals (x, y) [m] (see the class docstring): shape (2,) gives a float,
        (N, 2) an array of N (as ``HerReplayBuffer`` calls it); ``info`` is not used."""
        ag, dg = np.asarray(achieved_goal, float), np.asarray(desired_goal, float)
        single = ag.ndim == 1
        ag, dg = ag.reshape(-1, 2), dg.reshape(-1, 2)
        c = self.config.reward
        landed = np.all(np.abs(ag) < GOAL_BOUND - 1e-6, axis=-1)
        on_half = (
            (ag[:, 0] < 0.0)
            & (ag[:, 0] >= -(ROBOT_END_X + BALL_RADIUS))
            & (np.abs(ag[:, 1]) <= HALF_WIDTH + BALL_RADIUS)
        )
        d = np.linalg.norm(ag - dg, axis=-1)
        r = np.where(landed, c.w_hit + c.w_return * on_half + landing_term(d, c), -c.w_miss)
        return float(r[0]) if single else r
