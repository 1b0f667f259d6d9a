"""The physical constants of the ball, the table and the air: one home, imported by the predictor, the world and
the robot.

SI units throughout (m, kg, s). World frame: origin at the centre of the playing surface, z up, x towards the
robot's end. Sources are in brackets; /work/shared/reference/physics.md (``physics.md``) collects them.
"""

from __future__ import annotations

import math

# -- ball [ITTF Technical Leaflet T3: 40 mm, 2.7 g] ----------------------------------------------------------------
BALL_RADIUS = 0.020  # [m]; the ball centre is at z = BALL_RADIUS at table contact (the paper's eq 24)
BALL_MASS = 0.0027  # [kg]
SHELL_INERTIA = 2.0 / 3.0  # I / (m r^2) [-] of a thin spherical shell, the ball's moment of inertia

# -- table and net [ITTF: 2.74 m x 1.525 m, surface 0.76 m above the floor, net 15.25 cm high] -----------------------
TABLE_LENGTH = 2.74  # [m], along x
TABLE_WIDTH = 1.525  # [m], along y
TABLE_HEIGHT = 0.76  # [m], playing surface above the floor
TABLE_HALF_LENGTH = 1.37  # [m]: end lines at x = +-1.37
TABLE_HALF_WIDTH = 0.7625  # [m]: side lines at y = +-0.7625
FLOOR_Z = -0.76  # [m]: the floor, TABLE_HEIGHT below the playing surface (z = 0)
NET_HEIGHT = 0.1525  # [m]
NET_OVERHANG = 0.1525  # [m]: the net posts stand this far outside the side lines

# -- air and gravity [physics.md: rho 1.18-1.27 kg/m^3, the MPI-IS identification's 1.18; g 9.81 m/s^2] -----------
GRAVITY = 9.81  # [m/s^2]
AIR_DENSITY = 1.18  # [kg/m^3]
AIR_VISCOSITY = 1.8e-5  # [Pa s], dynamic, at about 20 C [physics.md: the DeepMind MuJoCo ball's 1.8e-5]

# -- the identified aerodynamic coefficients [MPI-IS identification, physics.md] ----------------------------------
C_D = 0.47  # drag coefficient [-]: F_D = -1/2 rho C_D A |v| v, A = pi r^2
C_L = 1.47  # Magnus (lift) coefficient [-]: F_M = 1/2 rho C_L A r (w x v)
SPIN_DECAY = 0.005  # spin decay rate c [1/s]: dw/dt = -c w

# -- the table rebound, calibrated on the 57 spin-free recorded bounces of the MPI-IS launcher set --------------
# [pingpong_env.world.calibration, scripts/sim_vs_real.py; the model's form: Nakashima et al. 2010, physics.md]
TABLE_RESTITUTION = 0.946  # normal coefficient of restitution [-]
TABLE_FRICTION = 0.26  # Coulomb friction mu [-]
TABLE_TANGENTIAL_RESTITUTION = 0.25  # tangential restitution e_t [-]

# -- derived: the acceleration laws' constants, as the predictor uses them --------------------------------------
#: k_d = rho C_D A / (2 m) [1/m]: the drag deceleration a = -k_d |v| v
K_DRAG = 0.5 * AIR_DENSITY * C_D * math.pi * BALL_RADIUS**2 / BALL_MASS
#: k_m = rho C_L A r / (2 m) [-]: the Magnus rate of a spin w [rad/s] is m = k_m w [1/s], a = m x v
K_MAGNUS = 0.5 * AIR_DENSITY * C_L * math.pi * BALL_RADIUS**2 * BALL_RADIUS / BALL_MASS
#: gravity less buoyancy (the paper's eq 3, F_g + F_b over m) [m/s^2], positive (downward)
G_EFF = GRAVITY * (1.0 - AIR_DENSITY * 4.0 / 3.0 * math.pi * BALL_RADIUS**3 / BALL_MASS)
