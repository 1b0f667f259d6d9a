"""Spin-aware rebound of a ball on a (possibly moving) rigid surface: one impulse at contact.

Model (Nakashima et al. 2010 style, generalised to any normal and a moving surface): with n the unit
surface normal pointing towards the ball, u the surface velocity at the contact point and v, w the ball's
velocity and spin,

- relative normal velocity  v_n = (v - u) . n  (< 0: approaching); after: v_n' = -e v_n;
- slip of the contact point s = (v - u) - v_n n - r (w x n)  (the contact point is at -r n from the centre);
- a tangential impulse per unit mass P = -min(mu (1 + e) |v_n|, (1 + e_t) alpha/(1 + alpha) |s|) s/|s| acts at
  the contact point, with I = alpha m r^2 (alpha = 2/3 for the thin shell of a table-tennis ball). If friction
  can supply it (the second term is the smaller) the ball grips: its contact point leaves with the slip reversed
  and scaled by the tangential restitution e_t (s' = -e_t s; e_t = 0 leaves it rolling, e_t > 0 is the elastic
  recoil of the tangentially compressed ball and surface that sends it off with less forward speed than rolling:
  Nakashima, Ogawa, Kobayashi, Hayakawa, "Modeling of rebound phenomenon of a rigid ball with friction and
  elastic effects", ACC 2010; Cross, "Grip-slip behavior of a bouncing ball", Am. J. Phys. 70, 2002), otherwise
  it slides;
- v' = v + (1 + e)(-v_n) n + P,   w' = w - (n x P) / (alpha r).

So topspin (w_y > 0 for a ball flying to +x) drives the contact point backwards, friction pushes the ball
forwards and it speeds up; backspin slows it.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from predictor.constants import SHELL_INERTIA, TABLE_FRICTION, TABLE_RESTITUTION, TABLE_TANGENTIAL_RESTITUTION

SOLID_INERTIA = 0.4  # I / (m r^2) for a solid sphere


@dataclass(frozen=True)
class ReboundParams:
    """Normal coefficient of restitution ``restitution`` in [0, 1], Coulomb ``friction`` >= 0, inertia factor
    I / (m r^2) in (0, 1], ``tangential_restitution`` e_t in [0, 1] (see the module docstring; 0: a gripping ball
    leaves rolling)."""

    restitution: float = 0.9
    friction: float = 0.25
    inertia: float = SHELL_INERTIA
    tangential_restitution: float = 0.0

    def __post_init__(self) -> None:
        if not (0.0 <= self.restitution <= 1.0):
            raise ValueError(f"ReboundParams.restitution must be in [0, 1], got {self.restitution}")
        if not (0.0 <= self.friction < math.inf):
            raise ValueError(f"ReboundParams.friction must be finite and >= 0, got {self.friction}")
        if not (0.0 < self.inertia <= 1.0):
            raise ValueError(f"ReboundParams.inertia must be in (0, 1], got {self.inertia}")
        if not (0.0 <= self.tangential_restitution <= 1.0):
            raise ValueError(
                f"ReboundParams.tangential_restitution must be in [0, 1], got {self.tangential_restitution}"
            )


# The table, calibrated on the 57 spin-free recorded bounces of the MPI-IS launcher set (scripts/sim_vs_real.py,
# pingpong_env.world.calibration: robust least squares of the measured normal COR and vx ratio, the model's
# bounces measured like the recordings; normal impact speeds 2.8-3.2 m/s, tangential 3.2-4.0 m/s). The ITTF's
# 0.89-0.92 is the COR on a steel block; on the table the recordings give 0.945.
TABLE_REBOUND = ReboundParams(
    restitution=TABLE_RESTITUTION, friction=TABLE_FRICTION, tangential_restitution=TABLE_TANGENTIAL_RESTITUTION
)
# The table before that calibration (e 0.9, Nakashima's mu 0.25, rolling exit): results made with it are
# reproduced with WorldConfig(table_rebound=LEGACY_TABLE_REBOUND).
LEGACY_TABLE_REBOUND = ReboundParams(restitution=0.9, friction=0.25)
# The net is a soft mesh: it absorbs most of the normal speed.
NET_REBOUND = ReboundParams(restitution=0.15, friction=0.3)
# A hard floor (concrete / sports floor).
FLOOR_REBOUND = ReboundParams(restitution=0.8, friction=0.3)


def _cross(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """a x b of two 3-vectors (np.cross's general axis handling costs ten times the arithmetic here)."""
    return np.array([a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]])


def rebound(
    v_in: np.ndarray,
    w_in: np.ndarray,
    normal: np.ndarray = np.array([0.0, 0.0, 1.0]),
    params: ReboundParams = TABLE_REBOUND,
    radius: float = 0.02,
    surface_vel: np.ndarray | None = None,
) -> tuple[np.ndarray, np.ndarray]:
    """Velocity [m/s] and spin [rad/s] just after an impact; see the module docstring for the model.

    ``normal``: surface normal towards the ball (normalised here). ``surface_vel``: velocity of the surface
    AT the contact point (for a rotating paddle pass v_s + w_s x (p_contact - p_origin); see
    :func:`surface_point_velocity`); default at rest. If the ball is not approaching the surface it is
    returned unchanged.
    """
    v = np.asarray(v_in, dtype=float)
    w = np.asarray(w_in, dtype=float)
    n = np.asarray(normal, dtype=float)
    nn = float(np.linalg.norm(n))
    if not math.isfinite(nn) or nn == 0.0:
        raise ValueError(f"rebound: normal must be a finite non-zero vector, got {normal}")
    n = n / nn
    u = np.zeros(3) if surface_vel is None else np.asarray(surface_vel, dtype=float)
    rel = v - u
    vn = float(rel @ n)
    if vn >= 0.0:
        return v.copy(), w.copy()
    e, mu, alpha, et = params.restitution, params.friction, params.inertia, params.tangential_restitution
    slip = rel - vn * n - radius * _cross(w, n)
    slip_mag = float(np.linalg.norm(slip))
    jn = (1.0 + e) * (-vn)  # normal impulse per unit mass
    if slip_mag > 0.0:
        p_mag = min(mu * jn, (1.0 + et) * alpha / (1.0 + alpha) * slip_mag)
        p_t = -p_mag * slip / slip_mag
    else:
        p_t = np.zeros(3)
    v_out = v + jn * n + p_t
    w_out = w - _cross(n, p_t) / (alpha * radius)
    return v_out, w_out


def rebound_scalar(
    vx: float,
    vy: float,
    vz: float,
    wx: float,
    wy: float,
    wz: float,
    nx: float,
    ny: float,
    nz: float,
    e: float,
    mu: float,
    alpha: float,
    radius: float,
    et: float = 0.0,
) -> tuple[float, float, float, float, float, float]:
    """Same model as :func:`rebound` for a resting surface, in plain floats (the flight integrator's hot path);
    ``et``: the tangential restitution."""
    vn = vx * nx + vy * ny + vz * nz
    if vn >= 0.0:
        return vx, vy, vz, wx, wy, wz
    # w x n
    cx = wy * nz - wz * ny
    cy = wz * nx - wx * nz
    cz = wx * ny - wy * nx
    sx = vx - vn * nx - radius * cx
    sy = vy - vn * ny - radius * cy
    sz = vz - vn * nz - radius * cz
    s = math.sqrt(sx * sx + sy * sy + sz * sz)
    jn = (1.0 + e) * (-vn)
    if s > 0.0:
        pm = min(mu * jn, (1.0 + et) * alpha / (1.0 + alpha) * s) / s
        px, py, pz = -pm * sx, -pm * sy, -pm * sz
    else:
        px = py = pz = 0.0
    k = 1.0 / (alpha * radius)
    return (
        vx + jn * nx + px,
        vy + jn * ny + py,
        vz + jn * nz + pz,
        wx - (ny * pz - nz * py) * k,
        wy - (nz * px - nx * pz) * k,
        wz - (nx * py - ny * px) * k,
    )


def surface_point_velocity(
    lin_vel: np.ndarray, ang_vel: np.ndarray, origin: np.ndarray, point: np.ndarray
) -> np.ndarray:
    """Velocity [m/s] of a rigid body's material point ``point`` given its origin's velocity and spin."""
    return np.asarray(lin_vel, float) + np.cross(np.asarray(ang_vel, float), np.asarray(point, float) - origin)
