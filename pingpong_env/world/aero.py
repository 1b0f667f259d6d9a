"""Aerodynamics of a table-tennis ball in flight: the force laws as pure, vectorised functions.

All forces in newtons, velocities in m/s, spins in rad/s; arrays broadcast over leading axes (..., 3).
Defaults are the MPI-IS identification (physics.md): C_D = 0.47, C_L = 1.47, rho = 1.18 kg/m^3,
spin decay 0.005 1/s. The full equation of motion (paper eq. (1)-(2) generalised with Magnus) is

    m dv/dt = -1/2 rho C_D A |v| v + 1/2 rho C_L A r (w x v) + rho V g z_hat - m g z_hat
    dw/dt   = -c w
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from predictor.constants import AIR_DENSITY, BALL_MASS, BALL_RADIUS, C_D, C_L, GRAVITY, SPIN_DECAY


@dataclass(frozen=True)
class AeroParams:
    """Air and ball constants. Set ``drag``/``magnus``/``buoyancy`` False to switch a force off.

    rho [kg/m^3], c_d, c_l [-], spin_decay c [1/s] (dw/dt = -c w), g [m/s^2], mass [kg], radius [m].
    """

    rho: float = AIR_DENSITY
    c_d: float = C_D
    c_l: float = C_L
    spin_decay: float = SPIN_DECAY
    g: float = GRAVITY
    mass: float = BALL_MASS
    radius: float = BALL_RADIUS
    drag: bool = True
    magnus: bool = True
    buoyancy: bool = True

    def __post_init__(self) -> None:
        for name in ("rho", "c_d", "c_l", "spin_decay", "g", "mass", "radius"):
            val = getattr(self, name)
            if not math.isfinite(val) or val < 0:
                raise ValueError(f"AeroParams.{name} must be finite and >= 0, got {val}")
        if self.mass <= 0 or self.radius <= 0:
            raise ValueError(f"AeroParams.mass and radius must be > 0, got {self.mass}, {self.radius}")

    @property
    def area(self) -> float:
        """Cross-section A = pi r^2 [m^2]."""
        return math.pi * self.radius**2

    @property
    def volume(self) -> float:
        """Ball volume 4/3 pi r^3 [m^3]."""
        return 4.0 / 3.0 * math.pi * self.radius**3

    @property
    def k_d(self) -> float:
        """Drag constant k_d = rho C_D A / (2 m) [1/m] (0 when drag is off): a_drag = -k_d |v| v."""
        return 0.5 * self.rho * self.c_d * self.area / self.mass if self.drag else 0.0

    @property
    def k_m(self) -> float:
        """Magnus constant k_m = rho C_L A r / (2 m) [-] (0 when off): a_magnus = k_m (w x v)."""
        return 0.5 * self.rho * self.c_l * self.area * self.radius / self.mass if self.magnus else 0.0

    @property
    def g_eff(self) -> float:
        """Net downward acceleration of gravity less buoyancy [m/s^2]."""
        return self.g - (self.rho * self.volume * self.g / self.mass if self.buoyancy else 0.0)


def drag_force(v: np.ndarray, p: AeroParams = AeroParams()) -> np.ndarray:
    """Quadratic drag F = -1/2 rho C_D A |v| v [N]; zero if ``p.drag`` is False."""
    v = np.asarray(v, dtype=float)
    if not p.drag:
        return np.zeros_like(v)
    speed = np.linalg.norm(v, axis=-1, keepdims=True)
    return -0.5 * p.rho * p.c_d * p.area * speed * v


def magnus_force(v: np.ndarray, w: np.ndarray, p: AeroParams = AeroParams()) -> np.ndarray:
    """Magnus lift F = 1/2 rho C_L A r (w x v) [N]; zero if ``p.magnus`` is False."""
    v = np.asarray(v, dtype=float)
    w = np.asarray(w, dtype=float)
    if not p.magnus:
        return np.zeros(np.broadcast_shapes(v.shape, w.shape))
    return 0.5 * p.rho * p.c_l * p.area * p.radius * np.cross(w, v)


def buoyancy_force(p: AeroParams = AeroParams()) -> np.ndarray:
    """Archimedes' lift rho V g, pointing up (+z) [N], shape (3,); zero if ``p.buoyancy`` is False."""
    f = p.rho * p.volume * p.g if p.buoyancy else 0.0
    return np.array([0.0, 0.0, f])


def gravity_force(p: AeroParams = AeroParams()) -> np.ndarray:
    """Weight -m g z_hat [N], shape (3,)."""
    return np.array([0.0, 0.0, -p.mass * p.g])


def acceleration(v: np.ndarray, w: np.ndarray, p: AeroParams = AeroParams()) -> np.ndarray:
    """Total acceleration dv/dt [m/s^2] (gravity + drag + Magnus + buoyancy) of a ball with velocity v, spin w."""
    v = np.asarray(v, dtype=float)
    w = np.asarray(w, dtype=float)
    f = drag_force(v, p) + magnus_force(v, w, p) + buoyancy_force(p) + gravity_force(p)
    return f / p.mass


def spin_derivative(w: np.ndarray, p: AeroParams = AeroParams()) -> np.ndarray:
    """Spin decay dw/dt = -c w [rad/s^2]."""
    return -p.spin_decay * np.asarray(w, dtype=float)
