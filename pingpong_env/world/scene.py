"""Geometry of the ITTF table, net and floor (world frame), and building them into a PyBullet client.

World frame: origin at the centre of the playing surface, z up, x from the opponent's end (x = -1.37) to
the robot's end (x = +1.37), y across. The table is a solid block from the floor (z = -0.76) to the playing
surface (z = 0); the net is a thin plate over x = 0 reaching the posts 15.25 cm outside the side lines.
The same boxes are used analytically by the flight integrator (:data:`CONTACT_BOXES`).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from predictor.constants import (
    BALL_MASS,
    BALL_RADIUS,
    NET_HEIGHT,
    NET_OVERHANG,
    TABLE_HEIGHT,
    TABLE_LENGTH,
    TABLE_WIDTH,
)

NET_THICKNESS = 0.004
NET_HALF_SPAN = TABLE_WIDTH / 2 + NET_OVERHANG  # net plate reaches y = +-0.915
POST_SIZE = 0.02  # square post cross-section [m]
TABLE_Z = 0.0
FLOOR_Z = -TABLE_HEIGHT
ROBOT_END_X = TABLE_LENGTH / 2
OPPONENT_END_X = -TABLE_LENGTH / 2
HALF_WIDTH = TABLE_WIDTH / 2


@dataclass(frozen=True)
class Box:
    """Axis-aligned box [lo, hi] (m) that the ball bounces off; ``kind`` names the contact."""

    kind: str
    lo: tuple[float, float, float]
    hi: tuple[float, float, float]


TABLE_BOX = Box("table", (OPPONENT_END_X, -HALF_WIDTH, FLOOR_Z), (ROBOT_END_X, HALF_WIDTH, TABLE_Z))
NET_BOX = Box(
    "net", (-NET_THICKNESS / 2, -NET_HALF_SPAN, TABLE_Z), (NET_THICKNESS / 2, NET_HALF_SPAN, TABLE_Z + NET_HEIGHT)
)
CONTACT_BOXES: tuple[Box, ...] = (TABLE_BOX, NET_BOX)


def table_side(x: float) -> str:
    """Which half a point over the table is on: 'robot' (x > 0) or 'opponent' (x <= 0)."""
    return "robot" if x > 0 else "opponent"


def on_table(x: float, y: float) -> bool:
    """True if (x, y) lies over the playing surface (lines included)."""
    return abs(x) <= ROBOT_END_X and abs(y) <= HALF_WIDTH


def build_scene(client) -> dict[str, int]:
    """Create floor, table block, net and posts in ``client`` (a :class:`PyBulletClient`); return body ids."""
    ids: dict[str, int] = {}
    plane = client.createCollisionShape(client.GEOM_PLANE)
    ids["floor"] = client.createMultiBody(0, plane, -1, [0, 0, FLOOR_Z])
    half = [TABLE_LENGTH / 2, TABLE_WIDTH / 2, TABLE_HEIGHT / 2]
    col = client.createCollisionShape(client.GEOM_BOX, halfExtents=half)
    vis = client.createVisualShape(client.GEOM_BOX, halfExtents=half, rgbaColor=[0.05, 0.2, 0.45, 1])
    ids["table"] = client.createMultiBody(0, col, vis, [0, 0, FLOOR_Z + TABLE_HEIGHT / 2])
    nhalf = [NET_THICKNESS / 2, NET_HALF_SPAN, NET_HEIGHT / 2]
    ncol = client.createCollisionShape(client.GEOM_BOX, halfExtents=nhalf)
    nvis = client.createVisualShape(client.GEOM_BOX, halfExtents=nhalf, rgbaColor=[0.9, 0.9, 0.9, 0.6])
    ids["net"] = client.createMultiBody(0, ncol, nvis, [0, 0, NET_HEIGHT / 2])
    phalf = [POST_SIZE / 2, POST_SIZE / 2, NET_HEIGHT / 2]
    pcol = client.createCollisionShape(client.GEOM_BOX, halfExtents=phalf)
    pvis = client.createVisualShape(client.GEOM_BOX, halfExtents=phalf, rgbaColor=[0.1, 0.1, 0.1, 1])
    for name, sign in (("post_left", 1.0), ("post_right", -1.0)):
        ids[name] = client.createMultiBody(0, pcol, pvis, [0, sign * (NET_HALF_SPAN + POST_SIZE / 2), NET_HEIGHT / 2])
    for bid in ids.values():
        client.changeDynamics(bid, -1, restitution=0.9, lateralFriction=0.25)
    return ids


def create_ball(
    client, pos: np.ndarray | tuple = (0.0, 0.0, 0.3), radius: float = BALL_RADIUS, mass: float = BALL_MASS
) -> int:
    """Create the ball body: damping off, angular-velocity clamp lifted (spin up to 1000+ rad/s survives)."""
    col = client.createCollisionShape(client.GEOM_SPHERE, radius=radius)
    vis = client.createVisualShape(client.GEOM_SPHERE, radius=radius, rgbaColor=[1.0, 0.55, 0.0, 1])
    bid = client.createMultiBody(mass, col, vis, list(pos))
    # Thin shell: I = 2/3 m r^2.
    inertia = 2.0 / 3.0 * mass * radius**2
    client.changeDynamics(
        bid,
        -1,
        linearDamping=0.0,
        angularDamping=0.0,
        maxJointVelocity=1e4,
        localInertiaDiagonal=[inertia] * 3,
        restitution=0.9,
        lateralFriction=0.25,
    )
    return bid
