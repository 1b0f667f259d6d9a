"""Which balls any policy could return: a search over every stroke the action space can command.

A hitting policy commands a contact at the hit plane (the ball's crossing point, up to the paddle's own offset),
a face (pitch, yaw within +-``ActionScale.max_angle``) and a paddle speed along the face normal (0 to
``ActionScale.max_speed``), and the arm first moves at the first decision. :func:`returnable` asks, for one
seeded episode, whether some such stroke returns the ball:

1. the arm reaches the contact pose (the ball met at the blade's centre or up to ``offset_fraction`` of the
   blade's radius off it, in the blade's plane) with that face: :meth:`pingpong_env.robot.arm.Kinematics.ik`;
2. the world's rubber model (:meth:`pingpong_env.scripted.ScriptedController.stroke`'s, the same as the world's
   paddle rebound) and flight (RK4 with drag, the Magnus force and the spin's decay) send the ball over the net,
   clear of the robot's end of the table, onto the opponent's half;
3. the stroke planner swings it from the ready pose at the first decision in time, at that speed (no ``ik``,
   ``late`` or ``speed`` clip: :func:`pingpong_env.robot.stroke.plan_stroke`).

The episode's own truth gives the ball at the hit plane (its crossing point, velocity, spin and time), as it
will be: the answer holds for every observation mode, and the share of returnable episodes bounds the return
rate of any policy on those seeds (up to the grids' resolution: ``faces`` x ``faces`` faces, ``speeds`` speeds).
A ball is unreturnable ``"reach"`` (no face reachable at its crossing), ``"landing"`` (no reachable face and speed
lands it) or ``"time"`` (those that land cannot be swung in time from the first decision).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from pingpong_env.observations import face_normal
from pingpong_env.robot.stroke import PaddleCommand, plan_stroke
from pingpong_env.world.scene import BALL_RADIUS, HALF_WIDTH, OPPONENT_END_X


@dataclass(frozen=True)
class ReturnableConfig:
    """faces: grid points per face angle (pitch and yaw over +-max_angle), an odd integer >= 3; speeds: grid
    points of the paddle speed over [0, max_speed], >= 2; offset_fraction: where off the blade's centre the ball
    may be met, as a fraction of the blade's radius in [0, 1) (0: at the centre only; else also 6 points on that
    circle); flight_s: how long [s] the return's flight is followed, in (0, 3]."""

    faces: int = 13
    speeds: int = 17
    offset_fraction: float = 0.6
    flight_s: float = 1.5

    def __post_init__(self) -> None:
        if not (isinstance(self.faces, int) and self.faces >= 3 and self.faces % 2 == 1):
            raise ValueError(f"ReturnableConfig.faces must be an odd integer >= 3, got {self.faces!r}")
        if not (isinstance(self.speeds, int) and self.speeds >= 2):
            raise ValueError(f"ReturnableConfig.speeds must be an integer >= 2, got {self.speeds!r}")
        if not (0.0 <= self.offset_fraction < 1.0):
            raise ValueError(f"ReturnableConfig.offset_fraction must be in [0, 1), got {self.offset_fraction!r}")
        if not (0.0 < self.flight_s <= 3.0):
            raise ValueError(f"ReturnableConfig.flight_s must be in (0, 3] s, got {self.flight_s!r}")


@dataclass
class Returnable:
    """One episode's answer: ``returnable``; ``reason`` ("" if returnable, else "reach", "landing", "time" or
    "no_crossing"); the ball's crossing (``hit_pos`` [m], ``hit_t`` [s]); ``stroke``: a returning stroke as
    (pitch [rad], yaw [rad], paddle speed [m/s], contact point [m]) and ``landing`` (x, y) [m] where it lands;
    ``reachable_faces`` / ``landing_strokes``: how many faces the arm reaches there / (face, speed) pairs land
    (counted until the first returning stroke is found)."""

    seed: int
    returnable: bool
    reason: str
    hit_pos: list[float] | None = None
    hit_t: float | None = None
    stroke: tuple[float, float, float, list[float]] | None = None
    landing: list[float] | None = None
    reachable_faces: int = 0
    landing_strokes: int = 0
    extra: dict[str, Any] = field(default_factory=dict)

    def as_dict(self) -> dict[str, Any]:
        return {"seed": self.seed, "returnable": self.returnable, "reason": self.reason, "hit_pos": self.hit_pos,
                "hit_t": self.hit_t, "stroke": None if self.stroke is None else list(self.stroke),
                "landing": self.landing, "reachable_faces": self.reachable_faces,
                "landing_strokes": self.landing_strokes}


def _landing(ctl, pos: np.ndarray, v: np.ndarray, w: np.ndarray, flight_s: float) -> np.ndarray | None:
    """Where the return's flight first comes down to the table's height, if on the opponent's half, over the net
    and clear of the robot's end (:meth:`ScriptedController._clears`); else None."""
    n = max(10, int(round(flight_s / 0.01)))
    path = ctl._fly(pos, v, flight_s, True, n=n, spin=w)
    down = np.nonzero((path[1:, 2] <= BALL_RADIUS) & (path[:-1, 2] > BALL_RADIUS))[0]
    if len(down) == 0:
        return None
    k = int(down[0]) + 1
    a, b = path[k - 1], path[k]
    f = (a[2] - BALL_RADIUS) / (a[2] - b[2])
    p = a + f * (b - a)
    if not (OPPONENT_END_X <= p[0] < 0.0 and abs(p[1]) <= HALF_WIDTH):
        return None
    return p if ctl._clears(path[: k + 1]) else None


def returnable(env: Any, seed: int, config: ReturnableConfig | None = None) -> Returnable:
    """Whether some stroke the action space can command returns episode ``seed`` of ``env`` (a pingpong env,
    one-step or re-planning, any observation mode; it is reset with that seed). See the module docstring."""
    from pingpong_env.scripted import ScriptedController

    cfg = config or ReturnableConfig()
    base = env.unwrapped
    base.reset(seed=int(seed))
    ep = base._episode
    truth = ep.truth
    if truth.hit_pos is None or truth.hit_t is None or truth.hit_vel is None:
        return Returnable(int(seed), False, "no_crossing")
    ctl = ScriptedController(base)
    kin = base.task.kin
    stroke_cfg = base.config.stroke
    pos = np.asarray(truth.hit_pos, float)
    v_in = np.asarray(truth.hit_vel, float)
    w_in = np.zeros(3) if truth.hit_spin is None else np.asarray(truth.hit_spin, float)
    t_hit, t_first = float(truth.hit_t), float(ep.t_d)
    out = Returnable(int(seed), False, "reach", hit_pos=pos.tolist(), hit_t=t_hit)
    scale = base.scale
    grid = np.linspace(-scale.max_angle, scale.max_angle, cfg.faces)
    faces = sorted(((p, y) for p in grid for y in grid), key=lambda f: (abs(f[0]) + abs(f[1]), f))
    speeds = np.linspace(0.0, scale.max_speed, cfg.speeds)
    offset = BALL_RADIUS + stroke_cfg.blade_half_thickness
    r_off = cfg.offset_fraction * base.config.paddle.radius
    rail = np.concatenate([[float(np.clip(pos[1], kin.lower[0], kin.upper[0]))], kin.home[1:]])
    lands_somewhere = False
    for pitch, yaw in faces:
        n = face_normal(float(pitch), float(yaw))
        # the blade's plane: two unit vectors across the normal, for the ball met off the blade's centre
        e1 = np.cross(n, [0.0, 0.0, 1.0])
        e1 = e1 / (np.linalg.norm(e1) or 1.0)
        e2 = np.cross(n, e1)
        points = [pos] + ([pos + r_off * (math.cos(a) * e1 + math.sin(a) * e2)
                           for a in np.arange(6) * math.pi / 3] if r_off > 0 else [])
        contacts = [c for c in points if any(kin.ik(c - offset * n, n, q_seed=s).ok for s in (kin.home, rail))]
        if not contacts:
            continue
        out.reachable_faces += 1
        for u in speeds:
            v_out, w_out = ctl._rebound(v_in, w_in, np.array([pitch, yaw, u]))
            land = _landing(ctl, pos, v_out, w_out, cfg.flight_s)
            if land is None:
                continue
            out.landing_strokes += 1
            lands_somewhere = True
            for c in contacts:
                plan = plan_stroke(kin, PaddleCommand(t_hit, c, n, float(u)), t_first, kin.home, stroke_cfg,
                                   BALL_RADIUS)
                if not any(r in plan.reasons for r in ("ik", "late", "speed")):
                    out.returnable, out.reason = True, ""
                    out.stroke = (float(pitch), float(yaw), float(u), c.tolist())
                    out.landing = [float(land[0]), float(land[1])]
                    return out
    out.reason = "time" if lands_somewhere else ("landing" if out.reachable_faces else "reach")
    return out


def returnable_block(env_id: str, seeds: list[int], env_kwargs: dict[str, Any],
                     config: ReturnableConfig | None = None) -> list[dict[str, Any]]:
    """:func:`returnable` for each seed in one env made here (a worker process's block)."""
    import warnings

    import gymnasium as gym

    import pingpong_env  # noqa: F401  (registers the ids)

    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)
        env = gym.make(env_id, **env_kwargs)
        try:
            return [returnable(env, s, config).as_dict() for s in seeds]
        finally:
            env.close()
