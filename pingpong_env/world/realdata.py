"""The MPI-IS launcher recordings shipped with the package (pingpong_env/data/mpi_launcher), in the world frame.

Lab -> world transform (an assumption, stated): the lab's table surface is at z = 0.74 m and its x axis is the
shooting direction with the launcher near x = 0; we put the launcher on the opponent's end line and the balls'
line of flight along y = 0, i.e. world = lab + (-1.37, 0, -0.74). The recorded bounces then fall at world
x = 0.6-1.1 m on the robot's half. The axes are not rotated (both frames are right-handed, z up, x along the
shot).
"""

from __future__ import annotations

import re
from dataclasses import dataclass
from importlib import resources
from pathlib import Path

import numpy as np

LAB_TO_WORLD = np.array([-1.37, 0.0, -0.74])
SETS = ("mn5008_backspin", "mn5008_no_spin", "mn5008_topspin", "no_spin_robot_simple")
SPIN_LABEL = {
    "mn5008_backspin": "backspin",
    "mn5008_no_spin": "none",
    "mn5008_topspin": "topspin",
    "no_spin_robot_simple": "none",
}


@dataclass
class RealBall:
    """One recorded flight: ``name`` (file stem), ``spin`` label, times t (N,) [s] from the first frame,
    positions pos (N, 3) [m, world frame], the tracker's velocities vel (N, 3) [m/s] (zeros where it had none),
    and the launch parameters (phi, theta, motor_tl, motor_tr, motor_b)."""

    name: str
    set: str
    spin: str
    t: np.ndarray
    pos: np.ndarray
    vel: np.ndarray
    launch_param: tuple[float, ...]

    def bounce_index(self, z_max: float = 0.06) -> int | None:
        """Index of the lowest frame of the first table bounce (first local minimum of z below z_max m), or None."""
        z = self.pos[:, 2]
        for i in range(1, len(z) - 1):
            if z[i] < z_max and z[i] <= z[i - 1] and z[i] < z[i + 1]:
                return i
        return None

    def pre_bounce(self) -> tuple[np.ndarray, np.ndarray]:
        """(t, pos) of the frames before the first bounce's lowest frame (all frames if no bounce)."""
        i = self.bounce_index()
        n = len(self.t) if i is None else i
        return self.t[:n], self.pos[:n]


def data_dir() -> Path:
    """The folder holding LICENSE, README.md and csv/."""
    return Path(str(resources.files("pingpong_env") / "data" / "mpi_launcher"))


def load_ball(path: Path) -> RealBall:
    """Load one csv file into a :class:`RealBall` (world frame, t from 0)."""
    path = Path(path)
    with open(path) as f:
        header = f.readline()
    m = re.search(r"=([-0-9.eE,+ ]+)$", header.strip())
    launch = tuple(float(v) for v in m.group(1).split(",")) if m else ()
    arr = np.loadtxt(path, delimiter=",", skiprows=1, ndmin=2)
    t = arr[:, 0] - arr[0, 0]
    stem = path.stem
    set_name = stem.rsplit("_", 1)[0]
    return RealBall(
        stem, set_name, SPIN_LABEL.get(set_name, "unknown"), t, arr[:, 1:4] + LAB_TO_WORLD, arr[:, 4:7].copy(), launch
    )


def load_mpi(sets: tuple[str, ...] | str | None = None) -> list[RealBall]:
    """All shipped balls, or those of the named set(s) (see :data:`SETS`), sorted by name."""
    if sets is None:
        sets = SETS
    if isinstance(sets, str):
        sets = (sets,)
    bad = [s for s in sets if s not in SETS]
    if bad:
        raise ValueError(f"unknown MPI data set(s) {bad}; accepted: {list(SETS)}")
    files = sorted(p for p in (data_dir() / "csv").glob("*.csv") if p.stem.rsplit("_", 1)[0] in sets)
    return [load_ball(p) for p in files]
