"""Which balls any policy could return: a search over every stroke the action space can command.

A hitting policy commands a contact at the hit plane (the ball's crossing point, met anywhere on the blade), a face
(pitch, yaw within +-``ActionScale.max_angle``) and a paddle speed along the face normal (0 to
``ActionScale.max_speed``). :func:`returnable` asks, for one seeded episode, whether some such stroke can return
the ball:

1. the arm reaches the contact pose with that face (the ball met at the blade's centre or off it, on circles of
   ``offset_fractions`` of the blade's radius in its plane): :meth:`pingpong_env.robot.arm.Kinematics.ik`;
2. the world's rubber model (the scripted controller's, :meth:`policies.scripted.ScriptedController.rebound`,
   the same as the world's paddle rebound) and flight (RK4 with drag, the Magnus force and the spin's decay) send
   the ball over the net, clear of the robot's end of the table, onto the opponent's half.

The strokes tried: a grid of ``faces`` x ``faces`` faces and ``speeds`` speeds, and between its points the scripted
controller's own stroke solver aimed at :data:`AIM_X` x :data:`AIM_Y` on the opponent's half (a fast ball met with a
still paddle lands only within a few degrees of face). A ball that fails 1 (``"reach"``) or 2 (``"landing"``) for
all of them is returned by no policy (up to that search's resolution, and a contact off the hit plane): the share
of returnable episodes is the ceiling of every policy's return rate on those seeds. Of the returnable ones,
``in_time`` says whether one of those strokes is also swung in time from the ready pose at the first decision at its
speed (no
``ik``, ``late`` or ``speed`` clip, :func:`pingpong_env.robot.stroke.plan_stroke`); one that is not may still be
met (a late swing's paddle sweeps through the ball's path, a re-planned one starts from a moving arm). The
episode's own truth gives the ball at the hit plane (crossing point, velocity, spin and time) as it will be, so
the answer holds for every observation mode.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass
from typing import Any

import numpy as np

from pingpong_env.observations import face_normal
from pingpong_env.robot.stroke import PaddleCommand, plan_stroke
from pingpong_env.world.scene import BALL_RADIUS, HALF_WIDTH, OPPONENT_END_X

#: how many of a face's reachable contact points (the blade's centre first) are tried for a swing in time
IN_TIME_CONTACTS = 3
#: the points on the opponent's half [m] the controller's stroke solver aims at, between the grid's faces
AIM_X = (-0.25, -0.6, -1.0, -1.25)
AIM_Y = (-0.6, -0.3, 0.0, 0.3, 0.6)


@dataclass(frozen=True)
class ReturnableConfig:
    """faces: grid points per face angle (pitch and yaw over +-max_angle), an odd integer >= 3; speeds: grid
    points of the paddle speed over [0, max_speed], >= 2; offset_fractions: where off the blade's centre the ball
    may be met, circles of these fractions of the blade's radius (each in (0, 1), 8 points on each; the centre is
    always tried); flight_s: how long [s] the return's flight is followed, in (0, 3]."""

    faces: int = 13
    speeds: int = 17
    offset_fractions: tuple[float, ...] = (0.45, 0.9)
    flight_s: float = 1.5

    def __post_init__(self) -> None:
        if not (isinstance(self.faces, int) and self.faces >= 3 and self.faces % 2 == 1):
            raise ValueError(f"ReturnableConfig.faces must be an odd integer >= 3, got {self.faces!r}")
        if not (isinstance(self.speeds, int) and self.speeds >= 2):
            raise ValueError(f"ReturnableConfig.speeds must be an integer >= 2, got {self.speeds!r}")
        if not all(isinstance(f, (int, float)) and 0.0 < f < 1.0 for f in self.offset_fractions):
            raise ValueError(f"ReturnableConfig.offset_fractions must each be in (0, 1), got {self.offset_fractions!r}")
        if not (0.0 < self.flight_s <= 3.0):
            raise ValueError(f"ReturnableConfig.flight_s must be in (0, 3] s, got {self.flight_s!r}")


@dataclass
class Returnable:
    """One episode's answer: ``returnable``; ``reason`` ("" if returnable, else "reach", "landing" or
    "no_crossing"); ``in_time``: a returning stroke is also swung in time from the first decision; the ball's
    crossing (``hit_pos`` [m], ``hit_t`` [s]); ``stroke``: a returning stroke (in time if one is) as (pitch [rad],
    yaw [rad], paddle speed [m/s], contact point [m]) and ``landing`` (x, y) [m] where it lands;
    ``reachable_faces`` / ``landing_strokes``: how many faces the arm reaches there / (face, speed) pairs land
    (counted until a stroke in time is found)."""

    seed: int
    returnable: bool
    reason: str
    in_time: bool = False
    hit_pos: list[float] | None = None
    hit_t: float | None = None
    stroke: tuple[float, float, float, list[float]] | None = None
    landing: list[float] | None = None
    reachable_faces: int = 0
    landing_strokes: int = 0

    def as_dict(self) -> dict[str, Any]:
        return asdict(self)

    def take(
        self,
        stroke: tuple[float, float, float],
        land: np.ndarray,
        contacts: list[np.ndarray],
        in_time: np.ndarray | None,
    ) -> bool:
        """Note a returning stroke (pitch, yaw, speed) landing at ``land`` from the reachable ``contacts``: the
        first one found, or one swung in time (``in_time``: its contact point, else None), which ends the search
        (True)."""
        if self.returnable and in_time is None:
            return False
        self.returnable, self.reason = True, ""
        c = contacts[0] if in_time is None else in_time
        self.stroke = (float(stroke[0]), float(stroke[1]), float(stroke[2]), c.tolist())
        self.landing = [float(land[0]), float(land[1])]
        self.in_time = in_time is not None
        return self.in_time


def _landing(ctl, pos: np.ndarray, v: np.ndarray, w: np.ndarray, flight_s: float) -> np.ndarray | None:
    """Where the return's flight first comes down to the table's height, if on the opponent's half, over the net
    and clear of the robot's end of the table, just (:meth:`ScriptedController.clears` without the controller's
    safety margin: a ball met below the table's height and lobbed back passes its end edge by less); else None."""
    n = max(10, int(round(flight_s / 0.01)))
    path = ctl.fly(pos, v, flight_s, True, n=n, spin=w)
    down = np.nonzero((path[1:, 2] <= BALL_RADIUS) & (path[:-1, 2] > BALL_RADIUS))[0]
    if len(down) == 0:
        return None
    k = int(down[0]) + 1
    a, b = path[k - 1], path[k]
    f = (a[2] - BALL_RADIUS) / (a[2] - b[2])
    p = a + f * (b - a)
    if not (OPPONENT_END_X <= p[0] < 0.0 and abs(p[1]) <= HALF_WIDTH):
        return None
    return p if ctl.clears(path[: k + 1], clearance=0.0) else None


def returnable(env: Any, seed: int, config: ReturnableConfig | None = None) -> Returnable:
    """Whether some stroke the action space can command returns episode ``seed`` of ``env`` (a pingpong env,
    one-step or re-planning, any observation mode; it is reset with that seed). See the module docstring."""
    from policies.scripted import ScriptedController

    cfg = config or ReturnableConfig()
    base = env.unwrapped
    base.reset(seed=int(seed))
    ep = base.episode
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
    radius = base.config.paddle.radius
    ring = [(f * radius, a) for f in cfg.offset_fractions for a in np.arange(8) * math.pi / 4]
    rail = np.concatenate([[float(np.clip(pos[1], kin.lower[0], kin.upper[0]))], kin.home[1:]])
    for pitch, yaw in faces:
        n = face_normal(float(pitch), float(yaw))
        contacts = _contacts(kin, pos, n, offset, ring, rail)
        if not contacts:
            continue
        out.reachable_faces += 1
        landing = []
        for u in speeds:
            v_out, w_out = ctl.rebound(v_in, w_in, np.array([pitch, yaw, u]))
            land = _landing(ctl, pos, v_out, w_out, cfg.flight_s)
            if land is not None:
                landing.append((float(u), land))
        if not landing:
            continue
        out.landing_strokes += len(landing)
        u, land = landing[0]  # the slowest landing speed: the easiest swing of this face
        if out.take((pitch, yaw, u), land, contacts, _in_time(kin, stroke_cfg, t_hit, t_first, contacts, n, u)):
            return out
    # the faces between the grid's points: the controller's own solver aimed at points all over the opponent's half
    # (a fast ball met with a still paddle lands only within a few degrees of face)
    for tx in AIM_X:
        for ty in AIM_Y:
            pitch, yaw, u = ctl.stroke(pos, v_in, w_in, (tx, ty))
            if not (abs(pitch) <= scale.max_angle and abs(yaw) <= scale.max_angle and 0.0 <= u <= scale.max_speed):
                continue
            v_out, w_out = ctl.rebound(v_in, w_in, np.array([pitch, yaw, u]))
            land = _landing(ctl, pos, v_out, w_out, cfg.flight_s)
            if land is None:
                continue
            n = face_normal(pitch, yaw)
            contacts = _contacts(kin, pos, n, offset, ring, rail)
            if not contacts:
                continue
            if out.take(
                (pitch, yaw, u), land, contacts, _in_time(kin, stroke_cfg, t_hit, t_first, contacts, n, float(u))
            ):
                return out
    if not out.returnable:
        out.reason = "landing" if out.reachable_faces else "reach"
    return out


def _contacts(kin, pos: np.ndarray, n: np.ndarray, offset: float, ring: list, rail: np.ndarray) -> list[np.ndarray]:
    """The ball-centre contact points (the blade's centre at the ball, then off it on ``ring``) whose paddle pose
    with face normal n the arm's IK reaches, from the ready pose or with the rail under the ball."""
    e1 = np.cross(n, [0.0, 0.0, 1.0])
    e1 = e1 / (np.linalg.norm(e1) or 1.0)
    e2 = np.cross(n, e1)
    points = [pos] + [pos + r * (math.cos(a) * e1 + math.sin(a) * e2) for r, a in ring]
    return [c for c in points if any(kin.ik(c - offset * n, n, q_seed=s).ok for s in (kin.home, rail))]


def _in_time(
    kin, stroke_cfg, t_hit: float, t_first: float, contacts: list[np.ndarray], n: np.ndarray, u: float
) -> np.ndarray | None:
    """The first of ``contacts`` (at most :data:`IN_TIME_CONTACTS`) whose stroke at speed u the planner swings from
    the ready pose at t_first in time (no ``ik``, ``late`` or ``speed`` clip), or None."""
    for c in contacts[:IN_TIME_CONTACTS]:
        plan = plan_stroke(kin, PaddleCommand(t_hit, c, n, u), t_first, kin.home, stroke_cfg, BALL_RADIUS)
        if not any(r in plan.reasons for r in ("ik", "late", "speed")):
            return c
    return None


def returnable_block(
    env_id: str, seeds: list[int], env_kwargs: dict[str, Any], config: ReturnableConfig | None = None
) -> list[dict[str, Any]]:
    """:func:`returnable` for each seed in one env made here (a worker process's block)."""
    import warnings

    import gymnasium as gym

    import pingpong_env  # noqa: F401  (registers the ids)

    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)
        env = gym.make(env_id, **env_kwargs)
        try:
            from pingpong_env.progress import progress

            desc = f"returnable, seeds {seeds[0]}-{seeds[-1]}" if seeds else "returnable"
            return [returnable(env, s, config).as_dict() for s in progress(seeds, desc, unit="episodes")]
        finally:
            env.close()
