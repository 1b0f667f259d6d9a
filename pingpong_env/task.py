"""The hitting task: serve -> camera frames -> decision -> stroke -> return flight -> outcome and reward.

One episode (:class:`HittingTask`):

1. **Serve.** A serve of the preset is drawn and flown by the world's fast free flight (2 ms RK4 steps). It is
   kept when it is legal by :func:`pingpong_env.world.serves.is_legal`'s rule (first contact on the robot's half of
   the playing surface, next contact the floor); :func:`pingpong_env.world.serves.surely_illegal` throws out most
   illegal draws before they are flown; the flight is cut once the ball is past the hit plane and can no longer
   touch the table. With ``reach_hit_plane`` (default) a serve must also reach the hit plane, moving through it
   at vx >= ``min_hit_plane_vx`` (a sidespin ball that curves off the table's side first cannot be met there). The
   landing target is drawn from
   ``target_region`` (or fixed by ``target``).
2. **Frames and decision.** The camera observes the incoming flight. The **decision time** t_d is the arrival
   of the first frame whose measured x is at or beyond ``decision_x`` (default x = -0.3 m, before the net,
   so the arm has its lead time); only frames that arrived by t_d are seen (by the predictor, or raw).
3. **Stroke.** The paddle command is planned (:func:`pingpong_env.robot.stroke.plan_stroke`) from rest at the ready
   pose at t_d. Within the **stroke window** [min(t_c, t_x) - window_pre, max(t_c, t_x) + window_post]
   (t_c: planned contact, t_x: the ball's true hit-plane crossing) the arm is simulated by PyBullet's
   force-limited motors in lock-step with the ball at 1 kHz, with the exact swept ball-paddle contact
   (:mod:`pingpong_env.robot.paddle`). Outside the window the arm follows its plan kinematically and the ball flies
   on the world's fast path: neither can touch the other there (``full_physics=True`` simulates the arm for
   the whole swing instead; a test checks both give the same outcomes).
4. **Outcome.** After the stroke window the ball flies until its first table or floor contact, or until it
   comes down through the plane of the playing surface (centre height r) outside the table, from where it can
   no longer land on it (:data:`pingpong_env.world.flight.OFF_TABLE`; the flight ends there). After a hit: a first
   contact on the opponent's half (x < 0) is a ``return`` (a net touch on the way is allowed); otherwise
   ``net`` if it touched the net or fell on the robot's half, else ``out``. Without a hit: a second table
   contact on the robot's half is a ``double_bounce``, else a ``miss``.

Reward (:class:`RewardConfig`, each term in ``info["reward_terms"]``):
``w_return * [return] + w_hit * [hit] + w_landing * exp(-(d / landing_scale)^2) [hit, landed]
- w_miss * min(gap / miss_scale, 1) [no hit]``, with d the distance [m] from the first landing point after the
hit (a table contact, else the crossing of the playing surface's plane outside the table, else the floor) to
the episode's target on the opponent's half (:attr:`Episode.target`: drawn from ``TaskConfig.target_region`` or
fixed; so d grows continuously as a ball lands past the end line), and gap the
closest paddle-ball surface distance [m] in the stroke window. Defaults 1.0, 0.2, 0.5 (0.5 m), 0.3 (0.3 m): the
reward lies in [-0.3, 1.7].
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from pingpong_env.observations import HitEstimate
from pingpong_env.robot.arm import Arm, ArmConfig
from pingpong_env.robot.paddle import (
    PaddleConfig,
    apply_contact,
    disc_distance,
    disc_distance_local,
    slab_crossing,
    to_paddle_frame,
)
from pingpong_env.robot.stroke import PaddleCommand, StrokeConfig, StrokePlan, plan_stroke
from pingpong_env.world.camera import Camera, CameraConfig, Frames
from pingpong_env.world.checks import check_bool, check_real, check_reals, is_real
from pingpong_env.world.flight import (
    MAX_CLEAR_DT,
    MAX_FREE_DT,
    OFF_TABLE,
    BallState,
    BallWorld,
    ContactEvent,
    FlightIntegrator,
    Trajectory,
    WorldConfig,
    check_clear_steps,
)
from pingpong_env.world.scene import BALL_RADIUS, HALF_WIDTH, ROBOT_END_X
from pingpong_env.world.serves import PRESETS, Serve, ServeSampler, is_legal, surely_illegal
from predictor.interface import DEFAULT_HIT_PLANE_X  # one definition for the predictor and the task

OUTCOMES = ("return", "net", "out", "miss", "double_bounce")
DEFAULT_DECISION_X = -0.3  # before the net (the predictor's virtual plane is the net plane x = 0)
TARGET_MARGIN = 0.15  # [m] the default target region keeps this far from the opponent's lines and the net
DEFAULT_TARGET_REGION = (
    -ROBOT_END_X + TARGET_MARGIN,
    -TARGET_MARGIN,
    -HALF_WIDTH + TARGET_MARGIN,
    HALF_WIDTH - TARGET_MARGIN,
)
HALF_RULE = f"the opponent's half (-{ROBOT_END_X} < x < 0, |y| <= {HALF_WIDTH})"
TARGET_RULE = f"(x, y) [m] on {HALF_RULE}"


def check_target(target: Any, name: str = "target") -> tuple[float, float]:
    """(x, y) as plain floats; ValueError naming ``name`` and the accepted region unless ``target`` is 2 finite
    numbers on the opponent's half."""
    try:
        tx, ty = check_reals(target, name, 2)
    except (ValueError, TypeError):
        raise ValueError(f"{name} must be 2 finite numbers {TARGET_RULE}, got {target!r}") from None
    if not (-ROBOT_END_X < tx < 0.0 and abs(ty) <= HALF_WIDTH):
        raise ValueError(f"{name} must be 2 finite numbers {TARGET_RULE}, got {target!r}")
    return tx, ty


def check_target_region(region: Any) -> tuple[float, float, float, float]:
    """(x_min, x_max, y_min, y_max) as floats; ValueError unless it is 4 finite numbers with x_min <= x_max,
    y_min <= y_max, all on the opponent's half."""
    rule = f"4 finite numbers (x_min, x_max, y_min, y_max) [m] with x_min <= x_max, y_min <= y_max, on {HALF_RULE}"
    try:
        x0, x1, y0, y1 = check_reals(region, "TaskConfig.target_region", 4)
    except (ValueError, TypeError):
        raise ValueError(f"TaskConfig.target_region must be {rule}, got {region!r}") from None
    if not (-ROBOT_END_X < x0 <= x1 < 0.0 and -HALF_WIDTH <= y0 <= y1 <= HALF_WIDTH):
        raise ValueError(f"TaskConfig.target_region must be {rule}, got {region!r}")
    return x0, x1, y0, y1


@dataclass(frozen=True)
class RewardConfig:
    """Weights of the reward terms (see the module docstring); distances in m."""

    w_return: float = 1.0
    w_hit: float = 0.2
    w_landing: float = 0.5
    landing_scale: float = 0.5
    w_miss: float = 0.3
    miss_scale: float = 0.3

    def __post_init__(self) -> None:
        """ValueError (naming the field and its range) unless the weights are numbers in [0, 100] and the scales
        in (0, 10] m."""
        for name in ("w_return", "w_hit", "w_landing", "w_miss"):
            check_real(getattr(self, name), f"RewardConfig.{name}", 0.0, 100.0)
        for name in ("landing_scale", "miss_scale"):
            check_real(getattr(self, name), f"RewardConfig.{name}", 0.0, 10.0, lo_open=True, unit="m")


def landing_term(d: Any, c: RewardConfig) -> Any:
    """The reward's landing term w_landing exp(-(d / landing_scale)^2) for distances d [m] to the target (a float
    or an array; the caller applies it only after a hit that landed)."""
    return c.w_landing * np.exp(-((np.asarray(d, float) / c.landing_scale) ** 2))


def _check_serve_file(cfg: Any) -> None:
    """TaskConfig.serve_file as a str path to a readable file of real ball states, else ValueError."""
    import os

    from pingpong_env.world.realplay import load_file

    if not isinstance(cfg.serve_file, (str, os.PathLike)) or not str(cfg.serve_file):
        raise ValueError(
            f"TaskConfig.serve_file (serve.file) must be a path to a CSV file or None, got {cfg.serve_file!r}"
        )
    object.__setattr__(cfg, "serve_file", str(cfg.serve_file))
    load_file(cfg.serve_file)


@dataclass(frozen=True)
class TaskConfig:
    """Episode settings.

    serve_file (``--set serve.file=PATH``): a CSV of real ball states (DeepMind's columns and frame,
    :mod:`pingpong_env.world.realplay`) to draw the serves from instead of the ``serve`` preset, or None (default);
    checked when set (ValueError naming the row and the column).

    serve: serve preset (pingpong_env.world.serves.PRESETS). hit_plane_x: x of the hit plane [m] (behind the end line,
    in [1.4, 2.0]). decision_x: x [m] of the plane whose crossing (first camera frame at or beyond it) is the
    decision time, in [-1.2, 1.2]. target: a fixed landing target (x, y) [m] on the opponent's half (-1.37 < x <
    0, |y| <= 0.7625; stored as a tuple of floats), or None (default): each episode draws its target uniformly
    from target_region = (x_min, x_max, y_min, y_max) [m] (default the opponent's half less 15 cm margins from
    its lines and the net: x in [-1.22, -0.15], |y| <= 0.6125; it must lie on the half, x_min <= x_max,
    y_min <= y_max). reach_hit_plane (a bool, default True): a drawn serve is kept only if it also reaches the
    hit plane (a launcher aimed at the robot: a sidespin ball that curves off the table's side before the hit
    plane cannot be met there, and is drawn again) moving through it at vx >= min_hit_plane_vx [m/s] (default
    1.0, in [0, 5]: a ball that curves away and only grazes the plane while flying along it is not met there
    either: a share of the sidespin and mixed serves). window_pre,
    window_post: stroke-window margins [s], each in
    [0.005, 0.2]. full_physics (a bool): simulate the arm's motors for the whole swing (slow reference).
    return_duration: cap [s] of the flight after the stroke window, in [0.5, 5]. return_dt, incoming_dt: RK4
    steps [s] of the ball's free flights (no arm) after the stroke window and from the serve to beyond the hit
    plane, each in (0, world.MAX_FREE_DT]: 2 ms moves a landing or a contact by ~1e-9 m against 1 ms at half the
    flight's cost.
    clear_steps: both flights take RK4 steps of clear_steps times their step while the ball is clear of the net
    and the playing surface (world.CLEAR_MARGIN; at most world.MAX_CLEAR_DT): 2 (4 ms) keeps contacts within
    1e-7 m of 1 kHz flights (tested) and cuts an episode's RK4 steps by a third (732 -> 498 with random
    strokes); 1 turns it off. The stroke window itself always runs at the world's 1 kHz step,
    on the same grid as a 1 ms incoming flight. reward, arm, stroke, paddle, camera, world: the nested configs
    (instances of their classes). randomize: the world's physics and the camera drawn per episode (off by
    default): ``"default"`` (:data:`DEFAULT_RANDOMIZATION`) or a mapping of :data:`RANDOMIZABLE_KEYS` to [low, high]
    ranges, each drawn uniformly per episode; the fields above stay the robot's nominal model (see
    :func:`check_randomize`; stored as a sorted tuple of (key, low, high), :attr:`randomize_ranges` as a dict).
    Every number must be finite; anything else raises ValueError naming the field and its accepted range.
    """

    serve: str = "paper"
    serve_file: str | None = None
    hit_plane_x: float = DEFAULT_HIT_PLANE_X
    decision_x: float = DEFAULT_DECISION_X
    target: tuple[float, float] | None = None
    target_region: tuple[float, float, float, float] = DEFAULT_TARGET_REGION
    reach_hit_plane: bool = True
    min_hit_plane_vx: float = 1.0
    window_pre: float = 0.03
    window_post: float = 0.03
    full_physics: bool = False
    return_duration: float = 2.5
    return_dt: float = 0.002
    incoming_dt: float = 0.002
    clear_steps: int = 2
    reward: RewardConfig = field(default_factory=RewardConfig)
    arm: ArmConfig = field(default_factory=ArmConfig)
    stroke: StrokeConfig = field(default_factory=StrokeConfig)
    paddle: PaddleConfig = field(default_factory=PaddleConfig)
    camera: CameraConfig = field(default_factory=CameraConfig)
    world: WorldConfig = field(default_factory=WorldConfig)
    randomize: tuple[tuple[str, float, float], ...] = ()

    def __post_init__(self) -> None:
        """ValueError naming the field and the accepted values for anything outside the ranges above (NaN, a
        wrong type, a wrong-length target or a nested config of the wrong class included)."""
        if not (isinstance(self.serve, str) and self.serve in PRESETS):
            raise ValueError(f"unknown serve preset {self.serve!r}; accepted: {', '.join(PRESETS)}")
        if self.serve_file is not None:
            _check_serve_file(self)
        check_real(self.hit_plane_x, "TaskConfig.hit_plane_x", 1.4, 2.0, unit="m")
        check_real(self.decision_x, "TaskConfig.decision_x", -1.2, 1.2, unit="m")
        if self.target is not None:  # a list or an array is kept as a plain (x, y) tuple
            object.__setattr__(self, "target", check_target(self.target, "TaskConfig.target"))
        object.__setattr__(self, "target_region", check_target_region(self.target_region))
        check_bool(self.reach_hit_plane, "TaskConfig.reach_hit_plane")
        check_real(self.min_hit_plane_vx, "TaskConfig.min_hit_plane_vx", 0.0, 5.0, unit="m/s")
        for name in ("window_pre", "window_post"):
            check_real(getattr(self, name), f"TaskConfig.{name}", 0.005, 0.2, unit="s")
        check_bool(self.full_physics, "TaskConfig.full_physics")
        check_real(self.return_duration, "TaskConfig.return_duration", 0.5, 5.0, unit="s")
        for name in ("return_dt", "incoming_dt"):
            check_real(getattr(self, name), f"TaskConfig.{name}", 0.0, MAX_FREE_DT, lo_open=True, unit="s")
        if isinstance(self.clear_steps, (bool, np.bool_)):  # check_clear_steps takes True for the integer 1
            raise ValueError(
                f"clear_steps must be an integer >= 1 with clear_steps * max(return_dt, incoming_dt) "
                f"<= {MAX_CLEAR_DT} s, got {self.clear_steps!r}"
            )
        check_clear_steps(self.clear_steps, max(self.return_dt, self.incoming_dt), "max(return_dt, incoming_dt)")
        for name, cls in (
            ("reward", RewardConfig),
            ("arm", ArmConfig),
            ("stroke", StrokeConfig),
            ("paddle", PaddleConfig),
            ("camera", CameraConfig),
            ("world", WorldConfig),
        ):
            if not isinstance(getattr(self, name), cls):
                raise ValueError(f"TaskConfig.{name} must be a {cls.__name__}, got {getattr(self, name)!r}")
        object.__setattr__(self, "randomize", check_randomize(self.randomize, self))

    @property
    def randomize_ranges(self) -> dict[str, tuple[float, float]]:
        """The randomised settings as {dotted key: (low, high)} (empty when off)."""
        return {k: (lo, hi) for k, lo, hi in self.randomize}


@dataclass
class Episode:
    """One serve as the agent meets it: the true incoming flight, the frames and the decision time."""

    serve: Serve
    traj_in: Trajectory
    frames: Frames
    n_seen: int  # frames arrived by t_d
    t_d: float
    truth: HitEstimate  # the true bounce ahead and hit-plane state (oracle)
    serve_draws: int
    target: tuple[float, float] = (-0.8, 0.0)  # the episode's landing target (x, y) [m]
    #: the settings of the world the episode is played in: the task's config with the episode's draws applied
    #: (None: the task's config itself)
    config: TaskConfig | None = None
    #: the episode's draws of :attr:`TaskConfig.randomize` ({dotted key: value}; empty when off)
    randomized: dict[str, float] = field(default_factory=dict)

    @property
    def seen_t(self) -> np.ndarray:
        return self.frames.t[: self.n_seen]

    @property
    def seen_pos(self) -> np.ndarray:
        return self.frames.pos[: self.n_seen]


@dataclass
class StrokeResult:
    """What happened after the command."""

    outcome: str
    hit: bool
    landing: (
        np.ndarray | None
    )  # ball centre at the first table contact / off-table crossing / floor contact after the hit [m]
    landing_error_m: float
    landing_t: float | None  # time [s] of that landing (None without one)
    closest_m: float  # closest paddle-ball surface distance in the window [m] (0 on a hit)
    contact: ContactEvent | None
    plan: StrokePlan
    window: tuple[float, float]
    traj_window: Trajectory
    traj_after: Trajectory
    tracking_error_m: float  # |paddle - plan| at the planned contact time (if inside the window) [m]
    physics_steps: int


def _concat(a: Trajectory, b: Trajectory) -> Trajectory:
    keep = b.t > a.t[-1] + 1e-12
    return Trajectory(
        np.concatenate([a.t, b.t[keep]]),
        np.concatenate([a.pos, b.pos[keep]]),
        np.concatenate([a.vel, b.vel[keep]]),
        np.concatenate([a.spin, b.spin[keep]]),
        list(a.events) + list(b.events),
        b.stop_reason,
    )


def plane_crossing(traj: Trajectory, x: float) -> int | None:
    """Index i of the first sample pair with pos[i, 0] < x <= pos[i + 1, 0], or None."""
    xs = traj.pos[:, 0]
    idx = np.nonzero((xs[:-1] < x) & (xs[1:] >= x))[0]
    return int(idx[0]) if len(idx) else None


def crossing_state(traj: Trajectory, x: float) -> tuple[float, np.ndarray, np.ndarray] | None:
    """(t, pos, vel) where the trajectory crosses the plane at x (Hermite-refined), or None."""
    i = plane_crossing(traj, x)
    if i is None:
        return None
    t0, t1 = float(traj.t[i]), float(traj.t[i + 1])
    x0, x1 = traj.pos[i, 0], traj.pos[i + 1, 0]
    t = t0 + (x - x0) / (x1 - x0) * (t1 - t0)
    for _ in range(2):  # secant refinement on the interpolant
        p, v, _ = traj.at(t)
        if abs(v[0, 0]) < 1e-9:
            break
        t = float(np.clip(t - (p[0, 0] - x) / v[0, 0], t0, t1))
    p, v, _ = traj.at(t)
    return t, p[0], v[0]


class HittingTask:
    """Runs episodes in a :class:`~pingpong_env.world.flight.BallWorld` with an :class:`~pingpong_env.robot.arm.Arm`."""

    def __init__(self, config: TaskConfig, gui: bool = False) -> None:
        self.config = config
        self.world = BallWorld(config.world, gui=gui)
        self.arm = Arm(self.world.client, config.arm)
        self.kin = self.arm.kin
        self.sampler = ServeSampler(config.serve, np.random.default_rng(0), config.world, file=config.serve_file)
        self.h_slab = BALL_RADIUS + config.paddle.half_thickness
        # randomised episodes: the nominal config without its ranges (the base the draws are applied to) and the
        # nominal flight, put back for an episode whose world is the nominal one
        self._bare = dataclasses.replace(config, randomize=()) if config.randomize else config
        self._nominal_flight = self.world.flight
        self._mass = config.world.aero.mass

    def use_world(self, world: WorldConfig) -> None:
        """Play on in the physics of ``world`` (an episode's drawn :class:`WorldConfig`): the ball world's flight
        integrator, the serve sampler's (a launcher aims with the real physics) and the PyBullet ball's mass. The
        PyBullet client is kept; nothing is done when ``world`` is already in use."""
        w = self.world
        if world == w.config:
            return
        flight = self._nominal_flight if world == self.config.world else FlightIntegrator(world)
        w.config, w.flight = world, flight
        self.sampler.flight = flight
        if world.aero.mass != self._mass:  # the body plays no part in the contacts; kept true for inspection
            w.client.changeDynamics(w.ball_id, -1, mass=world.aero.mass)
            self._mass = world.aero.mass

    def episode_config(self, rng: np.random.Generator) -> tuple[TaskConfig, dict[str, float]]:
        """The settings of one episode's world and its draws: the task's config with the draws of its
        ``randomize`` applied (:func:`draw_randomization`), or the config itself when randomisation is off. The
        draws come from a child of ``rng`` (``rng.spawn(1)[0]``), which leaves ``rng``'s own stream as it was: a
        seed draws the same serves in every world (a serve legal in one world and not in another is drawn again
        there; the camera's noise and the target, drawn after it, follow the number of frames, which the flight
        sets)."""
        if not self.config.randomize:
            return self.config, {}
        draws = draw_randomization(self.config, rng.spawn(1)[0])
        return with_draws(self._bare, draws), draws

    def close(self) -> None:
        self.world.close()

    # -- 1-2: serve, frames, decision -------------------------------------------------------------------
    def _incoming(self, serve: Serve, precheck: bool = True, cfg: TaskConfig | None = None) -> Trajectory | None:
        """The serve's flight up to beyond the hit plane, or None if the serve is not legal (``precheck=False``:
        without the cheap pre-check, the exact flight alone decides), in the world in use (:meth:`use_world`) with
        the settings of ``cfg`` (default the task's)."""
        if precheck and surely_illegal(serve, self.world.flight):
            return None
        cfg = cfg or self.config

        def fly(state: BallState, t0: float, t1: float) -> tuple[Trajectory, BallState]:
            return self.world.fly(
                state, t0, t1, stop_on=("table", "net", "floor"), dt=cfg.incoming_dt, clear_steps=cfg.clear_steps
            )

        a, sa = fly(BallState(serve.pos, serve.vel, serve.spin), 0.0, 3.0)
        if not a.events or not is_legal(a.events[:1]):
            return None
        tb = float(a.t[-1])
        x_goal = max(cfg.hit_plane_x, ROBOT_END_X + BALL_RADIUS) + 0.08
        vx = max(float(sa.vel[0]), 0.5)
        dur = min(1.2 * (x_goal - sa.pos[0]) / vx + 0.02, 3.0 - tb)
        b, sb = fly(sa, tb, tb + dur)
        traj = _concat(a, b)
        while not b.events and sb.pos[0] <= x_goal and traj.t[-1] < 3.0 - 1e-9:
            t = float(traj.t[-1])
            b, sb = fly(sb, t, min(t + 0.1, 3.0))
            traj = _concat(traj, b)
        if not is_legal(traj.events):
            return None
        if cfg.reach_hit_plane:
            cs = crossing_state(traj, cfg.hit_plane_x)
            if cs is None or cs[2][0] < cfg.min_hit_plane_vx:
                return None
        return traj

    def new_episode(
        self, rng: np.random.Generator, serve: Serve | None = None, target: tuple[float, float] | None = None
    ) -> Episode:
        """Draw a legal serve (or use ``serve``), observe it, find the decision time and set the landing target:
        ``target`` (checked), else the config's fixed one, else one drawn from its region (after the serve and
        the camera noise, so a seed's serves do not depend on the targets). With ``TaskConfig.randomize`` the
        episode's physics and camera are drawn first, from a child stream of ``rng`` (:meth:`episode_config`), and
        the whole episode is played in them: the serve's flight, its legality, the frames and, in
        :meth:`execute`, the stroke."""
        if target is not None:
            target = check_target(target, "target")
        cfg, draws_r = self.episode_config(rng)
        self.use_world(cfg.world)
        self.sampler.rng = rng
        draws = 0
        traj = None
        while traj is None:
            if serve is None:
                s = self.sampler.draw()
            else:
                s = serve
            draws += 1
            traj = self._incoming(s, cfg=cfg)
            if traj is None and serve is not None:
                raise ValueError(
                    "the given serve is not legal: its first contact must be a bounce on the robot's half "
                    "of the table (0 < x <= 1.37 m, on the top) and its next contact the floor (or none "
                    "within 3 s), and with reach_hit_plane it must reach the hit plane x = "
                    f"{self.config.hit_plane_x} m moving through it at vx >= "
                    f"{self.config.min_hit_plane_vx} m/s"
                )
            if draws > 1000:
                raise RuntimeError(f"no legal serve of preset {self.config.serve!r} in 1000 draws")
        frames = Camera(cfg.camera, rng).observe(traj)
        cross = np.nonzero(frames.pos[:, 0] >= cfg.decision_x)[0]
        if len(cross) == 0:  # cannot happen for a legal serve; keep the episode well defined
            t_d = float(frames.arrival[-1])
        else:
            t_d = float(frames.arrival[cross[0]])
        n_seen = int(np.searchsorted(frames.arrival, t_d, side="right"))
        truth = self._truth(traj, t_d)
        if target is None:
            target = self.config.target
        if target is None:
            x0, x1, y0, y1 = self.config.target_region
            target = (float(rng.uniform(x0, x1)), float(rng.uniform(y0, y1)))
        return Episode(s, traj, frames, n_seen, t_d, truth, draws, target, cfg, draws_r)

    def _truth(self, traj: Trajectory, t_d: float) -> HitEstimate:
        bounce = next((e for e in traj.events if e.kind == "table" and e.t > t_d), None)
        cs = crossing_state(traj, self.config.hit_plane_x)
        return HitEstimate(
            hit_spin=None if cs is None else traj.at(cs[0])[2][0],
            spin_sd=None if cs is None else np.zeros(3),
            bounce_pos=None if bounce is None else bounce.pos.copy(),
            bounce_t=None if bounce is None else float(bounce.t),
            hit_pos=None if cs is None else cs[1],
            hit_vel=None if cs is None else cs[2],
            hit_t=None if cs is None else cs[0],
        )

    # -- 3-4: stroke and outcome ------------------------------------------------------------------------
    def run_stroke(self, ep: Episode, cmd: PaddleCommand) -> StrokeResult:
        """Plan the stroke from rest at the ready pose at the decision time, execute it, fly the ball to its end
        and classify the outcome."""
        return self.execute(ep, plan_stroke(self.kin, cmd, ep.t_d, self.kin.home, self.config.stroke, BALL_RADIUS))

    def execute(self, ep: Episode, plan: StrokePlan) -> StrokeResult:
        """Execute a planned stroke (the arm follows ``plan`` from its start ``plan.t0``; a re-planned stroke's
        last plan starts from where the earlier ones left the arm), fly the ball to its end and classify the
        outcome. The stroke window (module docstring, step 3) starts no sooner than ``plan.t0``. The ball flies in
        the episode's world (:attr:`Episode.config`: its drawn physics and rubber with ``TaskConfig.randomize``)."""
        cfg = ep.config or self.config
        self.use_world(cfg.world)
        dt = cfg.world.dt
        t_x = ep.truth.hit_t if ep.truth.hit_t is not None else plan.t_c
        traj = ep.traj_in
        start = max(ep.t_d, plan.t0)
        if cfg.full_physics:
            w0, w1 = start, max(plan.t_f, t_x + cfg.window_post)
        else:
            w0 = max(min(plan.t_c, t_x) - cfg.window_pre, start)
            w1 = max(plan.t_c, t_x) + cfg.window_post
        # Start on the physics grid of the flight's samples (t_k + j dt, as a 1 kHz incoming flight samples it):
        # from the last sample at or before w0, step the ball to the last grid time at or before w0 (no contact
        # lies in between: contacts are samples of the incoming flight).
        k = max(int(np.searchsorted(traj.t, w0, side="right")) - 1, 0)
        t_k = float(traj.t[k])
        j = int(math.floor((w0 - t_k) / dt + 1e-9)) if k < len(traj.t) - 1 else 0
        state = traj.state(k)
        if j > 0:
            state = self.world.fly(state, t_k, t_k + j * dt, stop_on=())[1]
        w0 = t_k + j * dt
        prior_table = [e for e in traj.events if e.t <= w0 + 1e-12 and e.kind == "table"]

        arm = self.arm
        n_steps = int(math.ceil((w1 - w0) / dt - 1e-9)) + 2
        Q, QD = plan.at(w0 + dt * np.arange(n_steps + 1))  # motor references on the physics grid
        arm.reset(Q[0], QD[0])
        Ql, QDl = Q.tolist(), QD.tolist()
        arm.command(Ql[1], QDl[1])
        pc = cfg.paddle
        radius = pc.radius
        h_slab = self.h_slab
        # Per physics step: the ball centre in the paddle's frame at the step's end (r1); the start's (r0) is the
        # previous step's end (the ball's state is only replaced at the hit, which ends the checks).
        prev = arm.paddle_state_raw()
        r_prev = to_paddle_frame(tuple(state.pos), prev[0], prev[1])
        st: dict[str, Any] = {"hit": None, "closest": math.inf, "steps": 0, "track": math.nan}

        def on_step(tn: float, before: BallState, after: BallState, h: float):
            nonlocal prev, r_prev
            cur = arm.paddle_state_raw()
            st["steps"] += 1
            c0, R0, v0, w0_ = prev
            c1, R1, v1, w1_ = cur
            prev = cur
            if abs(tn - plan.t_c) < 0.5 * h:
                pp, _ = self.kin.fk(plan.at(plan.t_c)[0])
                st["track"] = float(np.linalg.norm(np.array(c1) - pp))
            k = min(st["steps"] + 1, n_steps)
            arm.command(Ql[k], QDl[k])
            if st["hit"] is not None:
                return None
            r0, r1 = r_prev, to_paddle_frame(tuple(after.pos), c1, R1)
            r_prev = r1
            gap = disc_distance_local(r1, radius) - BALL_RADIUS
            if gap < st["closest"]:
                st["closest"] = gap
            res = slab_crossing(r0, r1, h_slab, radius)
            if res is None:
                return None
            s, face = res
            c0, c1 = np.array(c0), np.array(c1)
            R0, R1 = np.array(R0).reshape(3, 3), np.array(R1).reshape(3, 3)
            v0, v1, w0_, w1_ = np.array(v0), np.array(v1), np.array(w0_), np.array(w1_)
            c_s = c0 + s * (c1 - c0)
            R_s = R0 if s < 0.5 else R1
            ev, p_end, v_end, w_end = apply_contact(
                s,
                face,
                tn - h,
                h,
                before.pos,
                before.vel,
                after.pos,
                after.vel,
                after.spin,
                c_s,
                R_s,
                v0 + s * (v1 - v0),
                w0_ + s * (w1_ - w0_),
                pc,
                BALL_RADIUS,
                cfg.world.aero.g_eff,
            )
            st["hit"] = ev
            st["closest"] = 0.0
            return BallState(p_end, v_end, w_end), ev

        tw, final = self.world.fly(state, w0, w1, stop_on=("floor", "paddle"), on_step=on_step)
        hit_ev: ContactEvent | None = st["hit"]
        t_end = float(tw.t[-1])
        after, _ = self.world.fly(
            final,
            t_end,
            t_end + cfg.return_duration,
            stop_on=("table", "floor", OFF_TABLE),
            dt=cfg.return_dt,
            clear_steps=cfg.clear_steps,
        )
        window_events = [e for e in tw.events if e.kind != "paddle"]
        landing = None
        landing_t = None
        landing_err = math.nan
        if hit_ev is not None:
            post = [e for e in tw.events if e.t > hit_ev.t and e.kind in ("table", "floor")] + [
                e for e in after.events if e.kind in ("table", "floor")
            ]
            nets = [e for e in tw.events if e.t > hit_ev.t and e.kind == "net"] + [
                e for e in after.events if e.kind == "net"
            ]
            land = post[0] if post else None
            if land is not None:
                landing, landing_t = land.pos.copy(), float(land.t)
            elif after.stop_reason == OFF_TABLE:
                landing, landing_t = after.pos[-1].copy(), float(after.t[-1])
            if landing is not None:
                landing_err = float(np.hypot(landing[0] - ep.target[0], landing[1] - ep.target[1]))
            if land is not None and land.kind == "table" and land.pos[0] < 0.0:
                outcome = "return"
            elif nets or (land is not None and land.kind == "table"):
                outcome = "net"
            else:
                outcome = "out"
        else:
            tables = (
                prior_table
                + [e for e in window_events if e.kind == "table"]
                + [e for e in after.events if e.kind == "table"]
            )
            outcome = "double_bounce" if len(tables) >= 2 else "miss"
        closest = st["closest"]
        if not math.isfinite(closest):
            closest = disc_distance(final.pos, *arm.paddle_state()[:2], pc.radius) - BALL_RADIUS
        return StrokeResult(
            outcome=outcome,
            hit=hit_ev is not None,
            landing=landing,
            landing_error_m=landing_err,
            landing_t=landing_t,
            closest_m=float(max(closest, 0.0)),
            contact=hit_ev,
            plan=plan,
            window=(w0, t_end),
            traj_window=tw,
            traj_after=after,
            tracking_error_m=st["track"],
            physics_steps=st["steps"],
        )

    def reward(self, r: StrokeResult) -> tuple[float, dict[str, float]]:
        """Total reward and its terms (see the module docstring)."""
        c = self.config.reward
        terms = {
            "return": c.w_return * float(r.outcome == "return"),
            "hit": c.w_hit * float(r.hit),
            "landing": 0.0,
            "miss_distance": 0.0,
        }
        if r.hit and math.isfinite(r.landing_error_m):
            terms["landing"] = float(landing_term(r.landing_error_m, c))
        if not r.hit:
            terms["miss_distance"] = -c.w_miss * min(r.closest_m / c.miss_scale, 1.0)
        return float(sum(terms.values())), terms


# ------------------------------------------------------------------------------- settings by dotted path

#: The sensing settings an accuracy sweep varies (each a dotted path into :class:`TaskConfig`).
ACCURACY_KEYS: tuple[str, ...] = (
    "camera.noise_std",
    "camera.rate_hz",
    "camera.latency",
    "camera.dropout",
    "camera.outlier_prob",
    "decision_x",
)


#: Dotted names accepted for a TaskConfig field whose own name differs (``--set serve.file=PATH``).
SETTING_ALIASES: dict[str, str] = {"serve.file": "serve_file"}
#: Settings taken as text as given (a path is not parsed as YAML).
TEXT_SETTINGS: frozenset[str] = frozenset({"serve_file"})


def _is_config(value: Any) -> bool:
    import dataclasses

    return dataclasses.is_dataclass(value) and not isinstance(value, type)


def task_config_keys(base: TaskConfig | None = None) -> list[str]:
    """Every settable leaf of :class:`TaskConfig` as a dotted path (``camera.noise_std``, ``decision_x``, ...)."""
    import dataclasses

    def walk(obj: Any, prefix: str) -> list[str]:
        out: list[str] = []
        for f in dataclasses.fields(obj):
            value = getattr(obj, f.name)
            out.extend(walk(value, f"{prefix}{f.name}.") if _is_config(value) else [prefix + f.name])
        return out

    return walk(base or TaskConfig(), "")


def parse_setting_value(text: str) -> Any:
    """A command line's value, parsed as YAML (``1e-3``, ``[64, 64]``, ``true``, ``null``; text that is no YAML stays
    text). YAML 1.1 reads ``1e-3`` as a string: a string that is a float is taken as the number the user meant."""
    import yaml

    try:
        value = yaml.safe_load(text)
    except yaml.YAMLError:
        value = text
    if isinstance(value, str):
        try:
            value = float(value)
        except ValueError:
            pass
    return value


def parse_task_settings(items: list[str] | None) -> dict[str, Any]:
    """``--set KEY=VALUE`` items (task settings, ``arm.rail_limit=1.2``, ``stroke.fastest_posture=false``) as a flat
    mapping, each value parsed by :func:`parse_setting_value`; ValueError naming a malformed item or an unknown key
    (with the keys accepted), and each value checked against its field's range (:func:`task_config_with`) before
    anything is simulated."""
    settings: dict[str, Any] = {}
    for item in items or []:
        if "=" not in item or not item.split("=", 1)[0].strip():
            raise ValueError(
                f"--set {item!r}: expected KEY=VALUE with a task setting as KEY (e.g. stroke.fastest_posture=false)"
            )
        key, text = item.split("=", 1)
        key = SETTING_ALIASES.get(key.strip(), key.strip())
        if key in TEXT_SETTINGS:  # a path as given; empty, null or none: unset
            settings[key] = None if text.strip().lower() in ("", "null", "none", "~") else text.strip()
        else:
            settings[key] = parse_setting_value(text)
    unknown = sorted(k for k in set(settings) - set(task_config_keys()) if not k.startswith("randomize."))
    if unknown:
        raise ValueError(
            f"--set: unknown task setting(s) {', '.join(unknown)}; accepted: {', '.join(task_config_keys())}"
        )
    task_config_with(settings)
    return settings


def task_config_with(settings: dict[str, Any], base: TaskConfig | None = None) -> TaskConfig:
    """``base`` (default ``TaskConfig()``) with ``settings`` applied: a mapping of dotted paths
    (``{"camera.noise_std": 0.002, "decision_x": -0.2}``), or of nested mappings (``{"camera": {"noise_std":
    0.002}}``, as a YAML file's ``env_kwargs: {config: ...}`` gives it). Every changed config is rebuilt with
    ``dataclasses.replace``, so its own ``__post_init__`` checks the value. ValueError naming the path and the
    accepted names for an unknown key (or a key that names a group such as ``camera``), and the dataclass's own
    message (field and range) for a value of the wrong type or out of range. ``randomize`` (a value: a mapping
    of ranges, ``"default"`` or null) replaces the randomisation; ``randomize.KEY`` (``randomize.world.aero.c_d:
    [0.40, 0.50]``) adds or replaces one range of it; both are applied after the other settings, whose values
    their ranges are checked against (:func:`check_randomize`)."""
    if not isinstance(settings, dict):
        raise ValueError(f"task settings must be a mapping of dotted TaskConfig paths to values, got {settings!r}")
    flat: dict[str, Any] = {}
    rand_entries: dict[str, Any] = {}  # randomize.KEY=[low, high]: one entry of the randomisation, added or replaced

    def flatten(d: dict[str, Any], prefix: str) -> None:
        for k, v in d.items():
            if not isinstance(k, str) or not k:
                raise ValueError(f"task setting keys must be non-empty strings, got {k!r}")
            if prefix + k == "randomize":  # a value (a mapping of ranges, "default", null), not a group
                flat["randomize"] = v
            elif (prefix + k).startswith("randomize.") and not isinstance(v, dict):
                rand_entries[(prefix + k)[len("randomize.") :]] = v
            elif isinstance(v, dict):
                flatten(v, f"{prefix}{k}.")
            else:
                flat[prefix + k] = v

    flatten(settings, "")
    flat = {SETTING_ALIASES.get(k, k): v for k, v in flat.items()}

    def apply(obj: Any, path: list[str], value: Any, done: str) -> Any:
        names = [f.name for f in dataclasses.fields(obj)]
        cls = type(obj).__name__
        head = path[0]
        if head not in names:
            where = f"{done}{head}"
            raise ValueError(f"unknown TaskConfig setting {where!r}: {cls} has {', '.join(names)}")
        cur = getattr(obj, head)
        if len(path) == 1:
            if _is_config(cur):
                raise ValueError(
                    f"TaskConfig setting {done + head!r} is a group ({type(cur).__name__}); name one "
                    f"of its fields: {', '.join(done + head + '.' + f.name for f in dataclasses.fields(cur))}"
                )
            if isinstance(value, list):  # YAML gives lists; the configs keep tuples
                value = tuple(value)
            return dataclasses.replace(obj, **{head: value})
        if not _is_config(cur):
            raise ValueError(
                f"unknown TaskConfig setting {'.'.join([done + head, *path[1:]])!r}: "
                f"{done + head} is a value, not a group"
            )
        return dataclasses.replace(obj, **{head: apply(cur, path[1:], value, f"{done}{head}.")})

    cfg = base or TaskConfig()
    set_rand = "randomize" in flat or bool(rand_entries)
    rand = flat.pop("randomize", cfg.randomize)
    for key, value in flat.items():
        try:
            cfg = apply(cfg, key.split("."), value, "")
        except TypeError as exc:  # a comparison inside a check on a value of the wrong type
            raise ValueError(f"TaskConfig setting {key!r}: bad value {value!r} ({exc})") from None
    if set_rand:  # after the fields: its ranges are checked against them
        if rand_entries:
            ranges = {k: (lo, hi) for k, lo, hi in check_randomize(rand, cfg)}
            ranges.update(rand_entries)
            rand = ranges
        cfg = dataclasses.replace(cfg, randomize=rand)
    return cfg


# ------------------------------------------------------------------------------- randomised physics and sensing

#: The settings a :attr:`TaskConfig.randomize` may draw per episode (dotted paths, as ``--set`` takes them): the
#: ball's aerodynamics and mass, the table's and the rubber's rebound, the camera. Each is applied to the world the
#: episode is played in, never to the robot's model (the predictor, the observation's scaling, the scripted
#: controller's planning read the nominal fields). ``camera.noise_std`` draws one value for all three axes.
RANDOMIZABLE_KEYS: tuple[str, ...] = (
    "world.aero.c_d",
    "world.aero.c_l",
    "world.aero.rho",
    "world.aero.mass",
    "world.aero.spin_decay",
    "world.table_rebound.restitution",
    "world.table_rebound.friction",
    "world.table_rebound.tangential_restitution",
    "paddle.restitution_slow",
    "paddle.restitution_fast",
    "paddle.friction",
    "camera.noise_std",
    "camera.rate_hz",
    "camera.latency",
    "camera.dropout",
    "camera.jitter_std",
    "camera.outlier_prob",
)

#: ``randomize: default``: ranges [low, high] around the identified values (physics.md; nominal in brackets).
DEFAULT_RANDOMIZATION: dict[str, tuple[float, float]] = {
    # [0.47] the drag coefficients identified across the field: 0.4378 (PACE sim), 0.445 (French 2006), 0.47
    # (MPI-IS; DeepMind's MuJoCo ball ~0.47), ~0.50 (Koc, MPI)
    "world.aero.c_d": (0.40, 0.50),
    # [1.47] MPI-IS's lift coefficient +-30 %: measured C_L is not monotonic in the spin ratio (Miyazaki 2017's
    # lift crisis near SP 0.5) and the published values spread widely (DeepMind's ball ~2.7)
    "world.aero.c_l": (1.03, 1.91),
    # [2.7 g] the ITTF's tolerance on the ball's mass (Technical Leaflet T3: 2.67-2.77 g)
    "world.aero.mass": (0.00267, 0.00277),
    # [0.946] the table's restitution calibrated on the MPI-IS bounces +-0.03 (the ITTF's 0.89-0.92 on steel,
    # Nakashima's 0.93, Koc's 0.88: the spread between tables and balls)
    "world.table_rebound.restitution": (0.916, 0.976),
    # [0.26] the calibrated table friction +-20 % (Nakashima 2010: 0.25)
    "world.table_rebound.friction": (0.21, 0.31),
    # [0.25] the calibrated tangential restitution +-0.1
    "world.table_rebound.tangential_restitution": (0.15, 0.35),
    # [0.90, 0.75] the rubber's restitution at slow and fast impacts +-0.05 (physics.md: 0.7-0.9 by speed)
    "paddle.restitution_slow": (0.85, 0.95),
    "paddle.restitution_fast": (0.70, 0.80),
    # [0.8] the rubber's friction (physics.md: 0.4-1.0 and more for worn to fresh rubbers)
    "paddle.friction": (0.6, 1.0),
    # [3 mm] per-axis position noise: 2-4 mm (the paper's static error is at most 9 mm, 3 sigma)
    "camera.noise_std": (0.002, 0.004),
    # [120 Hz] the frame rate +-10 %
    "camera.rate_hz": (108.0, 132.0),
    # [0 s] a vision pipeline's delay from capture to the consumer: up to 20 ms
    "camera.latency": (0.0, 0.02),
    # [0] up to 10 % of the frames lost
    "camera.dropout": (0.0, 0.1),
    # [0 s] up to 1 ms of capture-time jitter (an eighth of the 8.3 ms frame period)
    "camera.jitter_std": (0.0, 0.001),
}

RANDOMIZE_RULE = (
    '"default" (DEFAULT_RANDOMIZATION), null or {} (off), or a mapping of randomisable keys to [low, high] '
    "(finite numbers, low <= high, both accepted by the field itself)"
)


def _range_pair(key: str, value: Any) -> tuple[float, float]:
    """(low, high) as floats (a string that is a float, as YAML 1.1 reads 1e-3, taken as the number); ValueError
    naming ``key`` unless it is 2 finite numbers with low <= high."""
    items = list(value) if isinstance(value, (list, tuple, np.ndarray)) else None
    if items is not None:
        items = [float(v) if isinstance(v, str) and _is_float_text(v) else v for v in items]
    ok = items is not None and len(items) == 2 and all(is_real(v) and math.isfinite(float(v)) for v in items)
    if not ok or float(items[0]) > float(items[1]):
        raise ValueError(
            f"TaskConfig.randomize[{key!r}] must be [low, high]: 2 finite numbers with low <= high, got {value!r}"
        )
    return float(items[0]), float(items[1])


def _is_float_text(s: str) -> bool:
    try:
        float(s)
    except ValueError:
        return False
    return True


def check_randomize(value: Any, config: TaskConfig) -> tuple[tuple[str, float, float], ...]:
    """``value`` as the sorted tuple of (key, low, high) that :attr:`TaskConfig.randomize` keeps: ``None``, ``()``,
    ``{}`` (off), ``"default"`` (:data:`DEFAULT_RANDOMIZATION`), a mapping {key: [low, high]} (nested mappings are
    read as dotted keys) or a sequence of (key, low, high). ValueError naming the key and the accepted keys for a
    key not in :data:`RANDOMIZABLE_KEYS`, naming the key for a range that is not 2 finite numbers with low <= high
    (low = high: that value in every episode, a world shifted from the robot's model), and naming the key with the
    field's own message (field and range) when either end is outside what the field accepts in ``config``."""
    if value is None or (isinstance(value, (tuple, list, dict)) and len(value) == 0):
        return ()
    if isinstance(value, str):
        if value != "default":
            raise ValueError(f"TaskConfig.randomize must be {RANDOMIZE_RULE}, got {value!r}")
        value = DEFAULT_RANDOMIZATION
    pairs: dict[str, Any] = {}
    if isinstance(value, dict):

        def flatten(d: dict[Any, Any], prefix: str) -> None:
            for k, v in d.items():
                if isinstance(v, dict):
                    flatten(v, f"{prefix}{k}.")
                else:
                    pairs[f"{prefix}{k}"] = v

        flatten(value, "")
    elif isinstance(value, (tuple, list)) and all(isinstance(e, (tuple, list)) and len(e) == 3 for e in value):
        pairs = {e[0]: (e[1], e[2]) for e in value}
    else:
        raise ValueError(f"TaskConfig.randomize must be {RANDOMIZE_RULE}, got {value!r}")
    bare = dataclasses.replace(config, randomize=())
    out = []
    for key in sorted(pairs, key=str):
        if key not in RANDOMIZABLE_KEYS:
            near = [k for k in RANDOMIZABLE_KEYS if isinstance(key, str) and k.endswith("." + key)]
            hint = f" (did you mean {near[0]!r}?)" if near else ""
            raise ValueError(
                f"TaskConfig.randomize: {key!r} cannot be randomised{hint}; randomisable keys: "
                f"{', '.join(RANDOMIZABLE_KEYS)}"
            )
        lo, hi = _range_pair(key, pairs[key])
        for end in dict.fromkeys((lo, hi)):
            try:
                task_config_with({key: end}, bare)
            except ValueError as exc:
                raise ValueError(f"TaskConfig.randomize[{key!r}] = [{lo:g}, {hi:g}]: {exc}") from None
        out.append((key, lo, hi))
    return tuple(out)


def draw_randomization(config: TaskConfig, rng: np.random.Generator) -> dict[str, float]:
    """One episode's draws of ``config.randomize``: {key: value}, each uniform in its [low, high], from ``rng`` (one
    call of ``rng.uniform`` for all keys in sorted order; nothing is drawn when randomisation is off)."""
    if not config.randomize:
        return {}
    lo = np.array([r[1] for r in config.randomize])
    hi = np.array([r[2] for r in config.randomize])
    u = rng.uniform(lo, hi)
    return {k: float(v) for (k, _, _), v in zip(config.randomize, u)}


def with_draws(config: TaskConfig, draws: dict[str, float]) -> TaskConfig:
    """``config`` with ``draws`` ({dotted key: value}, keys of :data:`RANDOMIZABLE_KEYS`) set: each nested config
    rebuilt once with all of its draws (the per-episode path; :func:`task_config_with` gives the same config and
    checks each key on its own)."""
    tree: dict[str, Any] = {}
    for key, value in draws.items():
        *groups, leaf = key.split(".")
        node = tree
        for g in groups:
            node = node.setdefault(g, {})
        node[leaf] = value

    def rebuild(obj: Any, sub: dict[str, Any]) -> Any:
        return dataclasses.replace(
            obj, **{k: rebuild(getattr(obj, k), v) if isinstance(v, dict) else v for k, v in sub.items()}
        )

    return rebuild(config, tree)
