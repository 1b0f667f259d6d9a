"""Aerodynamics of a table-tennis ball in flight: the force laws as pure, vectorised functions.

All forces in newtons, velocities in m/s, spins in rad/s; arrays broadcast over leading axes (..., 3).
Defaults are the MPI-IS identification (physics.md): C_D = 0.47, C_L = 1.47, rho = 1.18 kg/m^3,
spin decay 0.005 1/s. The full equation of motion (paper eq. (1)-(2) generalised with Magnus) is

    m dv/dt = -1/2 rho C_D A |v| v + 1/2 rho C_L A r (w x v) + rho V g z_hat - m g z_hat
    dw/dt   = -c w

The lift law (:attr:`AeroParams.model`, one of :data:`AERO_MODELS`). In the usual form the Magnus force is
F_L = 1/2 rho A C_L(SP, Re) |v|^2 along w x v / |w x v|, with the spin parameter SP = r |w_perp| / |v| (w_perp: the
spin's component across the flight, |w_perp| |v| = |w x v|; the component along v makes no force) and the Reynolds
number Re = rho |v| 2r / mu. The linear law above is C_L(SP) = c_l SP in that form: its slope dC_L/dSP is the
code-form coefficient itself, 1.47 (MPI-IS), so 600 rad/s at 5 m/s (SP 2.4) gives C_L 3.5 where the coefficients
measured on spinning balls stay well below 1.

- ``constant`` (the default): C_L = c_l SP, today's force, bit for bit.
- ``sp_valley``: C_L = L x / (1 + x^4)^(1/4) (1 - D(Re) exp(-((SP - SP_v) / sigma)^2)), x = c_l SP / L: the
  identified slope c_l at small SP, saturating at L = ``lift_max``, times a dip at SP_v = 0.5 whose depth
  D(Re) = 1 - exp(-(Re / Re_v)^2) grows with Re to 0.99 at Re = 9e4. See :func:`lift_coefficient` for the sources.
- ``mujoco``: Google DeepMind's system-identified MuJoCo ball, fluidcoef="0.235 0.25 0.0 1.0 1.0" (blunt drag 0.235,
  Magnus coefficient 1.0; github google-deepmind/competitive_robot_table_tennis). MuJoCo's fluid model gives
  F_D = -C_blunt rho A |v| v (C_D = 2 x 0.235 = 0.47, the same as the default c_d) and F_M = C_M rho V (w x v),
  i.e. C_L = (8/3) C_M SP in the usual form: the linear law with slope 8/3 (scaled by c_l / 1.47, so that a
  perturbed c_l scales every law alike).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from predictor.constants import AIR_DENSITY, AIR_VISCOSITY, BALL_MASS, BALL_RADIUS, C_D, C_L, GRAVITY, SPIN_DECAY

#: The lift laws :attr:`AeroParams.model` accepts (see the module docstring).
AERO_MODELS = ("constant", "sp_valley", "mujoco")
#: DeepMind's MuJoCo ball: Magnus coefficient C_M = 1.0 in F_M = C_M rho V (w x v), V = 4/3 pi r^3; in the usual
#: form C_L = (8/3) C_M SP. Its blunt drag 0.235 is C_D = 0.47 (F_D = -C_blunt rho A |v| v), the default c_d.
MUJOCO_LIFT_SLOPE = 8.0 / 3.0
#: ``sp_valley``'s dip: centre SP_v and Gaussian width sigma in SP (Miyazaki et al., "Lift crisis of a spinning
#: table tennis ball", Eur. J. Phys. 38 (2017), abstract: a deep valley near SP ~0.5, lift almost vanishing at
#: Re = 9.0e4 for 0.48 < SP < 0.5; the width is an assumption, the abstract gives none).
VALLEY_SP = 0.5
VALLEY_WIDTH = 0.1
#: The dip's depth D(Re) = 1 - exp(-(Re / VALLEY_RE)^2), 0.99 at Re = 9e4 (Tanaka, UEC master's thesis 2014, and
#: "Aerodynamic properties of a table tennis ball", same launcher, abstracts: C_L ~0 at Re = 9e4, SP = 0.5; no
#: negative lift for 2e4 <= Re <= 9e4). The Gaussian in Re is an assumption: the valley deepens with Re.
VALLEY_RE = 9.0e4 / math.sqrt(math.log(100.0))
#: ``sp_valley``'s bound L on C_L [-], fitted on the MPI-IS topspin and backspin flights (scripts/sim_vs_real.py
#: --fit-law; calibration.fit_lift_max: the smallest L within 0.25 mm of the best mean 300 ms error; 0.5 on the
#: topspin set alone, 0.6 on the backspin set and on both). The flights' SP <= 0.22 bound it from below only.
LIFT_MAX = 0.6
#: ``sp_valley``'s drag C_D(SP) = c_d (f0 + (f1 - f0)(1 - exp(-SP / DRAG_SP))): the MPI-IS flights' per-ball drag,
#: fitted together with the spin, rises with the spin parameter (scripts/sim_vs_real.py --fit-law: median C_D 0.32
#: at SP 0.01, 0.40 at 0.11, 0.53 at 0.15 and at 0.20 on its four sets). f0 = DRAG_F0 and f1 = DRAG_F1 fitted
#: there on all four sets (C_D 0.29 without spin, 0.54 at SP 0.2, at most 0.73); the scale DRAG_SP is an
#: assumption (0.1-0.5 fit these recordings about alike, SP 0.001-0.22).
DRAG_F0 = 0.623
DRAG_F1 = 1.561
DRAG_SP = 0.25


@dataclass(frozen=True)
class AeroParams:
    """Air and ball constants. Set ``drag``/``magnus``/``buoyancy`` False to switch a force off.

    rho [kg/m^3], c_d, c_l [-], spin_decay c [1/s] (dw/dt = -c w), g [m/s^2], mass [kg], radius [m].
    ``model``: the lift law, one of :data:`AERO_MODELS` (module docstring); ``lift_max`` [-]: the bound of
    ``sp_valley``'s C_L, in (0, 5]; ``drag_f0``, ``drag_f1`` [-]: ``sp_valley``'s C_D / c_d without spin and at
    SP >~ 0.15, each in [0.25, 4] (:func:`drag_factor`); ``viscosity`` mu [Pa s] of the air (Re = rho |v| 2r / mu).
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
    model: str = "constant"
    lift_max: float = LIFT_MAX
    drag_f0: float = DRAG_F0
    drag_f1: float = DRAG_F1
    viscosity: float = AIR_VISCOSITY

    def __post_init__(self) -> None:
        if not (isinstance(self.model, str) and self.model in AERO_MODELS):
            raise ValueError(f"AeroParams.model must be one of {', '.join(AERO_MODELS)}, got {self.model!r}")
        if not (isinstance(self.lift_max, (int, float)) and 0.0 < self.lift_max <= 5.0):
            raise ValueError(f"AeroParams.lift_max must be in (0, 5], got {self.lift_max!r}")
        for name in ("drag_f0", "drag_f1"):
            val = getattr(self, name)
            if not (isinstance(val, (int, float)) and 0.25 <= val <= 4.0):
                raise ValueError(f"AeroParams.{name} must be in [0.25, 4], got {val!r}")
        if not (isinstance(self.viscosity, (int, float)) and 0.0 < self.viscosity < 1.0):
            raise ValueError(f"AeroParams.viscosity must be in (0, 1) Pa s, got {self.viscosity!r}")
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
    def lift_slope(self) -> float:
        """dC_L/dSP [-] of the law at small SP in the usual form: c_l (constant, sp_valley), or the MuJoCo
        ball's 8/3 scaled by c_l / 1.47 (mujoco)."""
        return MUJOCO_LIFT_SLOPE * (self.c_l / C_L) if self.model == "mujoco" else self.c_l

    @property
    def k_m(self) -> float:
        """Magnus constant k_m = rho C_L A r / (2 m) [-] (0 when off), C_L the law's small-SP slope
        (:attr:`lift_slope`): a_magnus = k_m (w x v), exactly for the linear laws (constant, mujoco)."""
        return 0.5 * self.rho * self.lift_slope * self.area * self.radius / self.mass if self.magnus else 0.0

    @property
    def re_per_speed(self) -> float:
        """Re / |v| = rho 2r / mu [s/m]."""
        return self.rho * 2.0 * self.radius / self.viscosity

    @property
    def g_eff(self) -> float:
        """Net downward acceleration of gravity less buoyancy [m/s^2]."""
        return self.g - (self.rho * self.volume * self.g / self.mass if self.buoyancy else 0.0)


def drag_factor(sp: np.ndarray | float, p: AeroParams = AeroParams()) -> np.ndarray:
    """C_D(SP) / c_d [-]: 1 for the linear laws; ``sp_valley``: f0 + (f1 - f0)(1 - exp(-SP / DRAG_SP)) (f0, f1:
    ``drag_f0``, ``drag_f1``)."""
    sp = np.asarray(sp, dtype=float)
    if p.model != "sp_valley":
        return np.ones_like(sp)
    return p.drag_f0 + (p.drag_f1 - p.drag_f0) * (1.0 - np.exp(-sp / DRAG_SP))


def drag_coefficient(sp: np.ndarray | float, p: AeroParams = AeroParams()) -> np.ndarray:
    """C_D(SP) [-] of ``p.model``: c_d for the linear laws (constant; mujoco, whose 2 x 0.235 = 0.47 is the default
    c_d), c_d times :func:`drag_factor` for ``sp_valley``."""
    return p.c_d * drag_factor(sp, p)


def drag_force(v: np.ndarray, p: AeroParams = AeroParams(), w: np.ndarray | None = None) -> np.ndarray:
    """Quadratic drag F = -1/2 rho C_D A |v| v [N]; zero if ``p.drag`` is False. ``w``: the spin [rad/s] (only
    ``sp_valley``'s C_D depends on it, :func:`drag_coefficient`; None: no spin)."""
    v = np.asarray(v, dtype=float)
    if not p.drag:
        return np.zeros_like(v)
    speed = np.linalg.norm(v, axis=-1, keepdims=True)
    if p.model != "sp_valley":
        return -0.5 * p.rho * p.c_d * p.area * speed * v
    sp = spin_parameter(v, np.zeros_like(v) if w is None else w, p.radius)
    return -0.5 * p.rho * p.c_d * p.area * speed * v * drag_factor(sp, p)[..., None]


def spin_parameter(v: np.ndarray, w: np.ndarray, r: float = BALL_RADIUS) -> np.ndarray:
    """SP = r |w_perp| / |v| = r |w x v| / |v|^2 [-] (..., ) (w_perp: the spin across the flight; 0 where v = 0)."""
    v = np.asarray(v, dtype=float)
    w = np.asarray(w, dtype=float)
    v2 = np.sum(v * v, axis=-1)
    c = np.linalg.norm(np.cross(w, v), axis=-1)
    return np.where(v2 > 0, r * c / np.where(v2 > 0, v2, 1.0), 0.0)


def reynolds(v: np.ndarray, p: AeroParams = AeroParams()) -> np.ndarray:
    """Re = rho |v| 2r / mu [-] (..., )."""
    return p.re_per_speed * np.linalg.norm(np.asarray(v, dtype=float), axis=-1)


def valley_depth(re: np.ndarray | float) -> np.ndarray:
    """``sp_valley``'s dip depth D(Re) = 1 - exp(-(Re / VALLEY_RE)^2) in [0, 1): 0.99 at Re = 9e4."""
    return 1.0 - np.exp(-((np.asarray(re, dtype=float) / VALLEY_RE) ** 2))


def lift_coefficient(sp: np.ndarray | float, re: np.ndarray | float, p: AeroParams = AeroParams()) -> np.ndarray:
    """C_L(SP, Re) [-] of ``p.model`` in the usual form F_L = 1/2 rho A C_L |v|^2 (module docstring).

    ``sp_valley``: C_L = L x / (1 + x^4)^(1/4) (1 - D(Re) G(SP)), x = c_l SP / L, G = exp(-((SP - 0.5) / 0.1)^2).
    Its anchors (abstracts): slope c_l = 1.47 at small SP (the MPI-IS identification, the code's C_L, which is
    dC_L/dSP in this form); bounded by L = ``lift_max`` (spinning-ball coefficients stay below 1; L fitted on the
    MPI-IS spin flights, whose SP <= 0.22 want the rise linear: the knee's power 4 is an assumption that lets a
    bound below 1 keep it so); a valley at SP 0.5 that almost closes (C_L ~0) at Re = 9e4 (Miyazaki et al., Eur. J.
    Phys. 38 (2017), flights at 3e4 < Re < 9e4, 0 < SP < 1; Tanaka, UEC 2014: C_L ~0 at Re = 9e4, SP = 0.5) and
    never below 0 (Tanaka and "Aerodynamic properties of a table tennis ball": no negative lift for
    2e4 <= Re <= 9e4): D < 1 everywhere. ``constant``: c_l SP; ``mujoco``: (8/3)(c_l / 1.47) SP."""
    sp = np.asarray(sp, dtype=float)
    if p.model != "sp_valley":
        return p.lift_slope * sp
    x = p.c_l * sp / p.lift_max
    dip = valley_depth(re) * np.exp(-(((sp - VALLEY_SP) / VALLEY_WIDTH) ** 2))
    return p.lift_max * x / np.sqrt(np.sqrt(1.0 + (x * x) ** 2)) * (1.0 - dip)


def lift_factor(v: np.ndarray, w: np.ndarray, p: AeroParams = AeroParams()) -> np.ndarray:
    """C_L(SP, Re) / (lift_slope SP) [-] (..., ): the law's lift over the linear law's, 1 for the linear laws;
    ``sp_valley``: (1 - D(Re) G(SP)) / (1 + (c_l SP / L)^4)^(1/4), 1 at SP = 0 and Re = 0."""
    sp = spin_parameter(v, w, p.radius)
    if p.model != "sp_valley":
        return np.ones_like(sp)
    dip = valley_depth(reynolds(v, p)) * np.exp(-(((sp - VALLEY_SP) / VALLEY_WIDTH) ** 2))
    return (1.0 - dip) / np.sqrt(np.sqrt(1.0 + (p.c_l * sp / p.lift_max) ** 4))


def magnus_force(v: np.ndarray, w: np.ndarray, p: AeroParams = AeroParams()) -> np.ndarray:
    """Magnus lift F [N]; zero if ``p.magnus`` is False. ``constant``: 1/2 rho C_L A r (w x v) (C_L = c_l);
    otherwise 1/2 rho A C_L(SP, Re) |v|^2 along w x v / |w x v| (:func:`lift_coefficient`), i.e. the linear
    force with the law's slope times :func:`lift_factor`."""
    v = np.asarray(v, dtype=float)
    w = np.asarray(w, dtype=float)
    if not p.magnus:
        return np.zeros(np.broadcast_shapes(v.shape, w.shape))
    if p.model == "constant":
        return 0.5 * p.rho * p.c_l * p.area * p.radius * np.cross(w, v)
    lin = 0.5 * p.rho * p.lift_slope * p.area * p.radius * np.cross(w, v)
    return lin * lift_factor(v, w, p)[..., None]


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
    f = drag_force(v, p, w) + magnus_force(v, w, p) + buoyancy_force(p) + gravity_force(p)
    return f / p.mass


def spin_derivative(w: np.ndarray, p: AeroParams = AeroParams()) -> np.ndarray:
    """Spin decay dw/dt = -c w [rad/s^2]."""
    return -p.spin_decay * np.asarray(w, dtype=float)
