"""The simulated arm: a KR 6 R900-class 6-axis arm on a linear rail with a paddle (``urdf/kr6_rail.urdf``).

Two views of the same robot, kept consistent by a test:

* :class:`Kinematics` -- the serial chain read from the URDF, with forward kinematics, the geometric Jacobian
  and a damped-least-squares inverse kinematics for a paddle *position + face normal* (5 constraints, 7 joints),
  in numpy (no simulator state is touched, so planning never disturbs the physics).
* :class:`Arm` -- the same URDF loaded into a PyBullet client, with collisions switched off (the ball-paddle
  contact is computed exactly by :mod:`pingpong_env.robot.paddle`), joint-state reset, motor commands and the paddle
  link's measured pose and velocity.

World frame (see the project README): origin at the centre of the table surface, z up, x towards the robot's
end (x = +1.37 m). The rail runs along y behind the end line; the arm faces -x (towards the table).
"""

from __future__ import annotations

import functools
import hashlib
import math
import os
import tempfile
import xml.etree.ElementTree as ET
from dataclasses import dataclass, field
from importlib import resources
from typing import Any

import numpy as np

from pingpong_env.world.checks import check_real, check_reals

URDF_NAME = "kr6_rail.urdf"
PADDLE_LINK = "paddle"


def default_urdf_path() -> str:
    """Absolute path of the packaged arm URDF."""
    return str(resources.files("pingpong_env.robot") / "urdf" / URDF_NAME)


@dataclass(frozen=True)
class ArmConfig:
    """Where the arm stands and how its motors track.

    base_pos: world position [m] of the rail's centre (rail top), 3 finite numbers; must be behind the end line
    (x > 1.37).
    base_yaw: yaw [rad] of the robot's base frame (finite); pi makes the arm's forward (+x) face the table (-x).
    position_gain, velocity_gain: PyBullet POSITION_CONTROL gains (dimensionless error-reduction factors), each in
    (0, 1].
    ready_pos, ready_pitch: the ready pose's paddle centre [m] (3 finite numbers) and face pitch [rad] in
    [-pi/2, pi/2] (face towards -x, opened upward by the pitch); every stroke starts from rest there.
    urdf: path of the URDF (default: the packaged KR 6 class arm on a rail).
    rail_limit: the rail's travel [m] either side of its centre, in (0, 3]; None (default): the URDF's own (+-0.80 m
    for the packaged arm). Another value loads the URDF with that joint limit and a rail body that long
    (:func:`rail_urdf`): a wider rail meets balls that cross the hit plane far to the side, as a ``mixed`` serve
    kicked sideways at its bounce can.
    """

    base_pos: tuple[float, float, float] = (2.40, 0.0, -0.30)
    base_yaw: float = float(np.pi)
    # the ready pose sits near the middle of where the serves of all presets cross the hit plane (z 0.14-0.45 m
    # median from backspin to topspin), face opened 10 deg: from there the arm reaches a fast topspin ball rising
    # at z 0.5-0.6 m in time
    ready_pos: tuple[float, float, float] = (1.65, 0.0, 0.30)
    ready_pitch: float = float(np.radians(10.0))
    position_gain: float = 0.6
    velocity_gain: float = 1.0
    urdf: str = ""
    rail_limit: float | None = None

    def __post_init__(self) -> None:
        """ValueError naming the field and the accepted values for a value out of range, NaN, a wrong type or a
        wrong-length position."""
        base = check_reals(self.base_pos, "ArmConfig.base_pos", 3, unit="m")
        if base[0] <= 1.37:
            raise ValueError(f"ArmConfig.base_pos x must be behind the robot's end line (x > 1.37 m), got {base[0]}")
        check_real(self.base_yaw, "ArmConfig.base_yaw", unit="rad")
        check_reals(self.ready_pos, "ArmConfig.ready_pos", 3, unit="m")
        check_real(self.ready_pitch, "ArmConfig.ready_pitch", -math.pi / 2, math.pi / 2, unit="rad")
        for name in ("position_gain", "velocity_gain"):
            check_real(getattr(self, name), f"ArmConfig.{name}", 0.0, 1.0, lo_open=True)
        if not isinstance(self.urdf, (str, os.PathLike)):
            raise ValueError(f"ArmConfig.urdf must be a path (str; '' for the packaged arm), got {self.urdf!r}")
        if self.rail_limit is not None:
            check_real(self.rail_limit, "ArmConfig.rail_limit", 0.0, 3.0, lo_open=True, unit="m")

    @property
    def urdf_path(self) -> str:
        """The URDF the arm is loaded from: ``urdf`` (or the packaged one), with the rail of ``rail_limit``."""
        path = str(self.urdf or default_urdf_path())
        return path if self.rail_limit is None else rail_urdf(path, float(self.rail_limit))


@functools.lru_cache(maxsize=16)
def rail_urdf(path: str, limit: float) -> str:
    """A copy of the URDF at ``path`` whose prismatic joint (the rail) travels +-``limit`` [m], with the rail link's
    box as long as that travel plus the carriage (the joint's child link's box along the rail), written once per
    process into the temporary directory (named by the source's content and the limit, so processes share it;
    relative mesh file names made absolute) and returned. The source must have exactly one prismatic joint."""
    with open(path, "rb") as f:
        text = f.read()
    root = ET.fromstring(text)
    rails = [j for j in root.findall("joint") if j.get("type") == "prismatic"]
    if len(rails) != 1:
        raise ValueError(
            f"ArmConfig.rail_limit needs a URDF with exactly one prismatic joint (the rail), {path} has {len(rails)}"
        )
    joint = rails[0]
    lim = joint.find("limit")
    if lim is None:
        lim = ET.SubElement(joint, "limit")
    lim.set("lower", f"{-limit:.6f}")
    lim.set("upper", f"{limit:.6f}")
    ax = joint.find("axis")
    axis = [abs(float(v)) for v in (ax.get("xyz") if ax is not None else "1 0 0").split()]
    along = axis.index(max(axis))
    links = {link.get("name"): link for link in root.findall("link")}
    carriage = links[joint.find("child").get("link")].find("visual/geometry/box")
    width = float(carriage.get("size").split()[along]) if carriage is not None else 0.0
    for box in links[joint.find("parent").get("link")].findall("visual/geometry/box"):
        size = box.get("size").split()
        size[along] = f"{2.0 * limit + width:.6f}"
        box.set("size", " ".join(size))
    for el in root.iter():  # meshes named relative to the source stay found from the copy's folder
        name = el.get("filename")
        if name and "://" not in name and not os.path.isabs(name):
            el.set("filename", os.path.join(os.path.dirname(os.path.abspath(path)), name))
    digest = hashlib.sha1(text + f"{limit:.6f}".encode()).hexdigest()[:16]
    out_dir = os.path.join(tempfile.gettempdir(), "pingpong_urdf")
    os.makedirs(out_dir, exist_ok=True)
    out = os.path.join(out_dir, f"{os.path.splitext(os.path.basename(path))[0]}_rail{limit:.3f}_{digest}.urdf")
    if not os.path.exists(out):
        tmp = f"{out}.{os.getpid()}.tmp"
        ET.ElementTree(root).write(tmp, encoding="utf-8", xml_declaration=True)
        os.replace(tmp, out)  # atomic: a process reading it never sees it half written
    return out


def _rpy_matrix(rpy: np.ndarray) -> np.ndarray:
    r, p, y = rpy
    cr, sr, cp, sp, cy, sy = np.cos(r), np.sin(r), np.cos(p), np.sin(p), np.cos(y), np.sin(y)
    # URDF convention: R = Rz(yaw) Ry(pitch) Rx(roll)
    return np.array(
        [
            [cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr],
            [sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr],
            [-sp, cp * sr, cp * cr],
        ]
    )


def _axis_angle(axis: np.ndarray, angle: float) -> np.ndarray:
    x, y, z = axis
    c, s = np.cos(angle), np.sin(angle)
    C = 1.0 - c
    return np.array(
        [
            [c + x * x * C, x * y * C - z * s, x * z * C + y * s],
            [y * x * C + z * s, c + y * y * C, y * z * C - x * s],
            [z * x * C - y * s, z * y * C + x * s, c + z * z * C],
        ]
    )


def _mat(R: tuple) -> np.ndarray:
    return np.array(R).reshape(3, 3)


def _compile(j: JointSpec) -> tuple:
    """A joint as plain floats for :func:`_chain_fk`: (offset or None, rotation (row-major 9) or None for the
    identity, kind code 0 fixed / 1 prismatic / 2 revolute, coordinate-axis index or -1, axis sign, unit axis)."""
    xyz = tuple(float(v) for v in j.xyz)
    rot = None if np.array_equal(j.rot, np.eye(3)) else tuple(float(v) for v in j.rot.ravel())
    kind = {"fixed": 0, "prismatic": 1}.get(j.kind, 2)
    axis = tuple(float(v) for v in j.axis)
    nz = [i for i, v in enumerate(axis) if v != 0.0]
    idx, sign = (nz[0], axis[nz[0]]) if len(nz) == 1 and abs(axis[nz[0]]) == 1.0 else (-1, 1.0)
    return (None if xyz == (0.0, 0.0, 0.0) else xyz), rot, kind, idx, sign, axis


def _matmul(A: tuple, B: tuple) -> tuple:
    a0, a1, a2, a3, a4, a5, a6, a7, a8 = A
    b0, b1, b2, b3, b4, b5, b6, b7, b8 = B
    return (
        a0 * b0 + a1 * b3 + a2 * b6,
        a0 * b1 + a1 * b4 + a2 * b7,
        a0 * b2 + a1 * b5 + a2 * b8,
        a3 * b0 + a4 * b3 + a5 * b6,
        a3 * b1 + a4 * b4 + a5 * b7,
        a3 * b2 + a4 * b5 + a5 * b8,
        a6 * b0 + a7 * b3 + a8 * b6,
        a6 * b1 + a7 * b4 + a8 * b7,
        a6 * b2 + a7 * b5 + a8 * b8,
    )


def _chain_fk(steps: list, base: tuple, q: list) -> tuple[list, list, tuple, tuple]:
    """Forward kinematics of a compiled chain in plain floats (the planner's hot path): the world axis and origin
    of every moving joint, the tool position and its rotation (row-major 9). Same composition as the URDF:
    T = T_base prod_j (Trans(xyz_j) Rot(rot_j) Joint_j(q_j))."""
    p0, R = base
    px, py, pz = p0
    axes, origins = [], []
    k = 0
    for xyz, rot, kind, idx, sign, axis in steps:
        if xyz is not None:
            x, y, z = xyz
            px += R[0] * x + R[1] * y + R[2] * z
            py += R[3] * x + R[4] * y + R[5] * z
            pz += R[6] * x + R[7] * y + R[8] * z
        if rot is not None:
            R = _matmul(R, rot)
        if kind == 0:
            continue
        if idx >= 0:
            a = (sign * R[idx], sign * R[3 + idx], sign * R[6 + idx])
        else:
            x, y, z = axis
            a = (R[0] * x + R[1] * y + R[2] * z, R[3] * x + R[4] * y + R[5] * z, R[6] * x + R[7] * y + R[8] * z)
        axes.append(a)
        origins.append((px, py, pz))
        qk = q[k]
        k += 1
        if kind == 1:
            px += a[0] * qk
            py += a[1] * qk
            pz += a[2] * qk
            continue
        if idx < 0:
            R = _matmul(R, tuple(_axis_angle(np.array(axis), qk).ravel()))
            continue
        c, s = math.cos(sign * qk), math.sin(sign * qk)
        r = list(R)
        # right-multiplying by an elementary rotation mixes two columns of R
        i, j = ((1, 2), (2, 0), (0, 1))[idx]
        for row in (0, 3, 6):
            ci, cj = R[row + i], R[row + j]
            r[row + i] = c * ci + s * cj
            r[row + j] = c * cj - s * ci
        R = tuple(r)
    return axes, origins, (px, py, pz), R


@dataclass(frozen=True)
class JointSpec:
    """One joint of the chain: name, type ('revolute' | 'prismatic' | 'fixed'), origin and axis in the parent."""

    name: str
    kind: str
    xyz: np.ndarray
    rot: np.ndarray
    axis: np.ndarray
    lower: float = 0.0
    upper: float = 0.0
    velocity: float = 0.0
    effort: float = 0.0


def read_chain(urdf_path: str, tip: str = PADDLE_LINK) -> list[JointSpec]:
    """The joints from the URDF's root link to ``tip``, root first."""
    root = ET.parse(urdf_path).getroot()
    by_child: dict[str, ET.Element] = {j.find("child").get("link"): j for j in root.findall("joint")}
    chain: list[JointSpec] = []
    link = tip
    while link in by_child:
        j = by_child[link]
        org = j.find("origin")
        xyz = np.array([float(v) for v in (org.get("xyz", "0 0 0") if org is not None else "0 0 0").split()])
        rpy = np.array([float(v) for v in (org.get("rpy", "0 0 0") if org is not None else "0 0 0").split()])
        ax = j.find("axis")
        axis = np.array([float(v) for v in (ax.get("xyz") if ax is not None else "1 0 0").split()])
        lim = j.find("limit")
        kw: dict[str, float] = {}
        if lim is not None:
            kw = {k: float(lim.get(k, 0.0)) for k in ("lower", "upper", "velocity", "effort")}
        chain.append(JointSpec(j.get("name"), j.get("type"), xyz, _rpy_matrix(rpy), axis / np.linalg.norm(axis), **kw))
        link = j.find("parent").get("link")
    return chain[::-1]


@dataclass
class IKResult:
    """Inverse-kinematics answer: joints [rad, m], residual position error [m] and normal error [rad]."""

    q: np.ndarray
    pos_error: float
    normal_error: float
    iterations: int

    @property
    def ok(self) -> bool:
        return self.pos_error < 2e-3 and self.normal_error < 2e-2


@dataclass
class Kinematics:
    """Numpy forward/inverse kinematics of the rail + 6-axis arm, paddle centre as the tool point.

    Joint vector q = (rail [m], A1..A6 [rad]). The tool frame's z axis is the paddle's face normal.
    ``compiled`` (a bool): :meth:`ik`, :meth:`fastest_pose` and :meth:`joint_velocity` run as the compiled kernels
    of :mod:`pingpong_env.robot.kernels` (the same arithmetic, equal to rounding); False, or the environment
    variable ``PINGPONG_COMPILED=0``: the plain numpy path, the reference.
    """

    config: ArmConfig = field(default_factory=ArmConfig)
    compiled: bool = True

    def __post_init__(self) -> None:
        chain = read_chain(self.config.urdf_path)
        self.joints = [j for j in chain if j.kind != "fixed"]
        self.names = [j.name for j in self.joints]
        self.lower = np.array([j.lower for j in self.joints])
        self.upper = np.array([j.upper for j in self.joints])
        self.vel_limit = np.array([j.velocity for j in self.joints])
        self.effort = np.array([j.effort for j in self.joints])
        self.prismatic = np.array([j.kind == "prismatic" for j in self.joints])
        self._prismatic = [bool(v) for v in self.prismatic]
        yaw = self.config.base_yaw
        self.base_rot = _axis_angle(np.array([0.0, 0.0, 1.0]), yaw)
        self.base_pos = np.asarray(self.config.base_pos, dtype=float)
        self._base = (tuple(float(v) for v in self.base_pos), tuple(float(v) for v in self.base_rot.ravel()))
        self._steps = [_compile(j) for j in chain]
        from pingpong_env.robot.kernels import chain_array

        # the chain as the compiled kernels take it (pingpong_env.robot.kernels)
        self._kargs = (
            chain_array(self._steps),
            np.array(self._base[0]),
            np.array(self._base[1]),
            np.array(self._prismatic),
        )
        # the ready pose: IK from a folded posture to the configured paddle pose
        self.home = np.clip(np.array([0.0, 0.0, -1.0, 1.0, 0.0, 0.0, 0.0]), self.lower, self.upper)
        pitch = self.config.ready_pitch
        # (on the plain path: once per arm, and a process that only plans compiles no inverse-kinematics entry)
        ready = self.ik(
            np.asarray(self.config.ready_pos, float),
            np.array([-np.cos(pitch), 0.0, np.sin(pitch)]),
            max_iter=80,
            _plain=True,
        )
        if not ready.ok:
            raise ValueError(
                f"ArmConfig.ready_pos {self.config.ready_pos} is not reachable from base {self.config.base_pos}"
            )
        self.home = ready.q

    def joint_velocity(self, q: np.ndarray, v_lin: np.ndarray) -> np.ndarray:
        """Joint velocities giving the paddle centre velocity ``v_lin`` [m/s] with no tilt of the face normal.

        The rotation about the normal is left free; among the solutions the one with the smallest
        velocity-limit-weighted norm sum (qd_i / qd_max_i)^2 is taken (weighted pseudo-inverse).
        """
        if self._use_kernels():
            from pingpong_env.robot import kernels

            return kernels.joint_velocity(
                *self._kargs, self.vel_limit, np.asarray(q, dtype=float), np.asarray(v_lin, dtype=float)
            )
        J, _, R = self._jac_fk(np.asarray(q, dtype=float))
        n = R[:, 2]
        P = np.eye(3) - np.outer(n, n)
        A = np.vstack([J[:3], P @ J[3:]]) * self.vel_limit
        return self.vel_limit * (np.linalg.pinv(A, rcond=1e-6) @ np.concatenate([v_lin, np.zeros(3)]))

    @property
    def n(self) -> int:
        return len(self.joints)

    def _use_kernels(self) -> bool:
        """True when the compiled kernels run (``compiled`` and not ``PINGPONG_COMPILED=0``)."""
        from pingpong_env.robot.kernels import use_compiled

        return use_compiled(self.compiled)

    def frames(self, q: np.ndarray) -> tuple[list[np.ndarray], list[np.ndarray], np.ndarray, np.ndarray]:
        """Joint axes and origins in the world for ``q``, and the tool position and rotation."""
        axes, origins, p, R = _chain_fk(self._steps, self._base, [float(v) for v in q])
        return [np.array(a) for a in axes], [np.array(o) for o in origins], np.array(p), _mat(R)

    def fk(self, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Paddle centre [m] and rotation matrix (column 2 = face normal) in the world frame."""
        _, _, p, R = _chain_fk(self._steps, self._base, [float(v) for v in q])
        return np.array(p), _mat(R)

    def jacobian(self, q: np.ndarray) -> np.ndarray:
        """Geometric Jacobian (6 x n): rows 0-2 linear velocity of the paddle centre, 3-5 angular velocity."""
        return self._jac_fk(np.asarray(q, dtype=float))[0]

    def _jac_fk(self, q: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        axes, origins, p, R = _chain_fk(self._steps, self._base, [float(v) for v in q])
        px, py, pz = p
        cols = []
        for (ax, ay, az), (ox, oy, oz), prismatic in zip(axes, origins, self._prismatic):
            if prismatic:  # v = a qd, no rotation
                cols.append((ax, ay, az, 0.0, 0.0, 0.0))
            else:  # v = a x (p - o) qd, w = a qd
                dx, dy, dz = px - ox, py - oy, pz - oz
                cols.append((ay * dz - az * dy, az * dx - ax * dz, ax * dy - ay * dx, ax, ay, az))
        return np.array(cols).T, np.array(p), _mat(R)

    def ik(
        self,
        pos: np.ndarray,
        normal: np.ndarray,
        q_seed: np.ndarray | None = None,
        max_iter: int = 40,
        tol: float = 1e-5,
        _plain: bool = False,
    ) -> IKResult:
        """Joints that put the paddle centre at ``pos`` [m] with face normal ``normal`` (5 constraints).

        Damped least squares with joint-limit clamping; the free rotation about the normal and the redundancy
        are resolved towards the seed (default: the ready pose) while far from the target, so the answer is
        deterministic. Converges to ``tol`` (m and rad) in a few iterations inside the workspace; stops early when
        the error falls by less than 5 % in 8 iterations (the pose is out of reach: the answer is the nearest the
        descent found).
        """
        pos = np.asarray(pos, dtype=float)
        n_t = np.asarray(normal, dtype=float)
        if not _plain and self._use_kernels():
            from pingpong_env.robot import kernels

            seed = self.home if q_seed is None else np.asarray(q_seed, dtype=float)
            q, ep, en = kernels.ik(
                *self._kargs, self.lower, self.upper, self.vel_limit, pos, n_t, seed, int(max_iter), float(tol)
            )
            return IKResult(q=q, pos_error=float(ep), normal_error=float(en), iterations=0)
        n_t = n_t / np.linalg.norm(n_t)
        q = (self.home if q_seed is None else np.asarray(q_seed, dtype=float)).copy()
        q_ref = q.copy()
        it = 0
        ep, en = np.inf, np.inf
        eye6 = np.eye(6)
        W = self.vel_limit**2 / np.max(self.vel_limit**2)
        hist: list[float] = []
        tx, ty, tz = (float(v) for v in n_t)
        for _it in range(1, max_iter + 1):
            J, p, R = self._jac_fk(q)
            n = R[:, 2]
            nx, ny, nz = (float(v) for v in n)
            e_p = pos - p
            # rotation axis turning n towards n_t, |e_w| = sin(angle)
            e_w = (ny * tz - nz * ty, nz * tx - nx * tz, nx * ty - ny * tx)
            ep = math.sqrt(float(e_p @ e_p))
            en = math.acos(min(max(nx * tx + ny * ty + nz * tz, -1.0), 1.0))
            if ep < tol and en < tol:
                break
            # only the two rotation components perpendicular to the normal are constrained: P = I - n n^T
            Jw = J[3:]
            A = np.vstack([J[:3], Jw - np.outer(n, n @ Jw)])
            s = math.sqrt(e_w[0] ** 2 + e_w[1] ** 2 + e_w[2] ** 2)
            f = en / s if s > 1e-12 else 0.0
            e = np.array([*e_p, e_w[0] * f, e_w[1] * f, e_w[2] * f])
            err = ep + 0.2 * en
            hist.append(err)
            if len(hist) > 8 and err > 0.95 * hist[-9]:
                break  # stalled (an unreachable pose): less than 5 % better in 8 iterations
            lam2 = min(1e-2, (0.5 * err) ** 2) + 1e-8
            # weighted DLS: joints share the motion in proportion to their speed (W = diag(qd_max^2))
            AW = A * W
            AAt_inv = np.linalg.inv(AW @ A.T + lam2 * eye6)
            dq = AW.T @ (AAt_inv @ e)
            if err > 1e-3:  # far away: also drift towards the seed posture in the null space
                dq += (q_ref - q - AW.T @ (AAt_inv @ (A @ (q_ref - q)))) * 0.2
            step = np.max(np.abs(dq))
            if step > 0.5:
                dq *= 0.5 / step
            q = np.clip(q + dq, self.lower, self.upper)
        return IKResult(q=q, pos_error=ep, normal_error=en, iterations=it)

    def swing_cost(self, q: np.ndarray, q_from: np.ndarray) -> float:
        """max_i |q_i - q_from_i| / qd_max_i [s]: the time a joint at its velocity limit needs for the move q_from
        -> q; a rest-to-rest quintic peaks at 15/8 of its mean velocity, so it needs 15/8 of this."""
        return float(np.max(np.abs(np.asarray(q, float) - np.asarray(q_from, float)) / self.vel_limit))

    def fastest_pose(
        self,
        pos: np.ndarray,
        normal: np.ndarray,
        q: np.ndarray,
        q_from: np.ndarray,
        rounds: int = 6,
        power: int = 16,
        max_step: float = 0.3,
        goal: float = 0.0,
    ) -> IKResult:
        """Among the joint vectors that put the paddle centre at ``pos`` [m] with face normal ``normal`` (the 5
        constraints of :meth:`ik`; the arm has 7 joints, so 2 are free), the one that the arm reaches soonest from
        ``q_from``: the least :meth:`swing_cost`, found from a solution ``q`` of those constraints.

        Each round descends a smooth stand-in of that max norm, sum_i ((q_i - q_from_i) / qd_max_i)^power, in the
        two coordinates of the constraints' null space at q (a few Newton steps, each at most ``max_step`` rad on a
        joint), then puts the pose back on the constraints with :meth:`ik` seeded there. Returns the best pose met
        (``q``'s own if no round improves on it); the redundancy :meth:`ik` resolves towards its seed is resolved
        here for the swing's time instead. ``goal`` [s]: stop as soon as the cost is at most this (the swing is
        feasible: no need to look further)."""
        pos = np.asarray(pos, dtype=float)
        n_t = np.asarray(normal, dtype=float)
        n_t = n_t / np.linalg.norm(n_t)
        q_from = np.asarray(q_from, dtype=float)
        if self._use_kernels():
            from pingpong_env.robot import kernels

            bq, bep, ben, br = kernels.fastest_pose(
                *self._kargs,
                self.lower,
                self.upper,
                self.vel_limit,
                pos,
                n_t,
                np.asarray(q, dtype=float),
                q_from,
                int(rounds),
                int(power),
                float(max_step),
                float(goal),
            )
            return IKResult(q=bq, pos_error=float(bep), normal_error=float(ben), iterations=int(br))
        vmax = self.vel_limit
        p, R = self.fk(q)
        best = IKResult(
            q=np.asarray(q, float).copy(),
            pos_error=float(np.linalg.norm(pos - p)),
            normal_error=float(math.acos(min(max(float(R[:, 2] @ n_t), -1.0), 1.0))),
            iterations=0,
        )
        best_cost = self.swing_cost(best.q, q_from)
        cur = best.q
        proj = np.eye(3) - np.outer(n_t, n_t)
        for r in range(1, rounds + 1):
            if best_cost <= goal:
                break
            J = self.jacobian(cur)
            A = np.vstack([J[:3], proj @ J[3:]])
            N = np.linalg.svd(A)[2][5:].T  # (7, 2): the joint motions that keep the paddle's centre and normal
            M = N / vmax[:, None]
            d = (cur - q_from) / vmax
            z = np.zeros(2)
            for _ in range(4):  # Newton on the p-norm, scaled by the current max so nothing overflows
                e = d + M @ z
                s = float(np.max(np.abs(e)))
                if s <= 0.0:
                    break
                u = e / s
                g = M.T @ u ** (power - 1)
                H = (M * ((power - 1) * u ** (power - 2))[:, None]).T @ M + 1e-9 * np.eye(2)
                z = z - np.linalg.solve(H, g) * s
                step = float(np.max(np.abs(N @ z)))
                if step > max_step:
                    z *= max_step / step
            if not np.any(z):
                break
            ik = self.ik(pos, n_t, q_seed=np.clip(cur + N @ z, self.lower, self.upper))
            cost = self.swing_cost(ik.q, q_from)
            if not ik.ok or cost >= best_cost - 1e-6:
                break
            best, best_cost, cur = IKResult(ik.q, ik.pos_error, ik.normal_error, r), cost, ik.q
        return best


class _ClientById:
    """Adapter: call ``pybullet`` functions with a fixed ``physicsClientId``."""

    def __init__(self, cid: int) -> None:
        import pybullet

        self._pb = pybullet
        self._cid = cid

    def __getattr__(self, name: str) -> Any:
        attr = getattr(self._pb, name)
        if callable(attr):
            return lambda *a, **kw: attr(*a, physicsClientId=self._cid, **kw)
        return attr


def as_client(client: Any) -> Any:
    """A BulletClient-like object for a BulletClient or a raw physics client id."""
    return client if hasattr(client, "loadURDF") else _ClientById(int(client))


class Arm:
    """The arm in a PyBullet client: reset, motor commands, and the paddle's measured state.

    Collisions of every arm link are disabled: the only interaction with the ball is the exact swept contact of
    :mod:`pingpong_env.robot.paddle`, computed from the paddle link's pose and velocity reported here.
    """

    def __init__(self, client: Any, config: ArmConfig | None = None, kinematics: Kinematics | None = None) -> None:
        self.config = config or ArmConfig()
        self.kin = kinematics or Kinematics(self.config)
        self.p = as_client(client)
        import pybullet

        quat = pybullet.getQuaternionFromEuler([0.0, 0.0, self.config.base_yaw])
        self.body = self.p.loadURDF(
            self.config.urdf_path,
            basePosition=list(self.config.base_pos),
            baseOrientation=quat,
            useFixedBase=True,
            flags=pybullet.URDF_USE_INERTIA_FROM_FILE,
        )
        names = {}
        for i in range(self.p.getNumJoints(self.body)):
            info = self.p.getJointInfo(self.body, i)
            names[info[1].decode()] = i
            if info[12].decode() == PADDLE_LINK:
                self.paddle_link = i
        self.joint_ids = [names[n] for n in self.kin.names]
        for link in range(-1, self.p.getNumJoints(self.body)):
            self.p.setCollisionFilterGroupMask(self.body, link, 0, 0)
            self.p.changeDynamics(self.body, link, linearDamping=0.0, angularDamping=0.0)
        # release the default velocity motors so commanded motors are the only actuation
        self.p.setJointMotorControlArray(
            self.body, self.joint_ids, pybullet.VELOCITY_CONTROL, forces=[0.0] * len(self.joint_ids)
        )
        self._pb = pybullet
        # bound once, with the motor limits as lists (called every physics step of a stroke)
        self._set_motors = self.p.setJointMotorControlArray
        self._link_state = self.p.getLinkState
        self._forces = self.kin.effort.tolist()
        self._kp = [float(self.config.position_gain)] * self.kin.n
        self._kv = [float(self.config.velocity_gain)] * self.kin.n
        self.reset(self.kin.home)

    def reset(self, q: np.ndarray, qd: np.ndarray | None = None) -> None:
        """Teleport the joints to ``q`` [rad, m] with velocities ``qd`` (default 0)."""
        qd = np.zeros(self.kin.n) if qd is None else qd
        for jid, qi, vi in zip(self.joint_ids, q, qd):
            self.p.resetJointState(self.body, jid, float(qi), float(vi))

    def command(self, q: np.ndarray | list[float], qd: np.ndarray | list[float]) -> None:
        """Position+velocity motor targets for the next physics step, force-limited by the URDF efforts."""
        self._set_motors(
            self.body,
            self.joint_ids,
            self._pb.POSITION_CONTROL,
            targetPositions=q.tolist() if isinstance(q, np.ndarray) else [float(v) for v in q],
            targetVelocities=qd.tolist() if isinstance(qd, np.ndarray) else [float(v) for v in qd],
            forces=self._forces,
            positionGains=self._kp,
            velocityGains=self._kv,
        )

    def joint_state(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Measured joint positions, velocities and applied motor torques/forces."""
        st = self.p.getJointStates(self.body, self.joint_ids)
        return (
            np.array([s[0] for s in st]),
            np.array([s[1] for s in st]),
            np.array([s[3] for s in st]),
        )

    def paddle_state(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """Paddle centre [m], rotation matrix (z = face normal), linear [m/s] and angular [rad/s] velocity."""
        c, R, v, w = self.paddle_state_raw()
        return np.array(c), np.array(R).reshape(3, 3), np.array(v), np.array(w)

    def paddle_state_raw(self) -> tuple[tuple, tuple, tuple, tuple]:
        """:meth:`paddle_state` as float tuples (the rotation row-major, 9 numbers): the stroke window's hot path."""
        ls = self._link_state(self.body, self.paddle_link, computeLinkVelocity=1, computeForwardKinematics=1)
        return ls[4], self._pb.getMatrixFromQuaternion(ls[5]), ls[6], ls[7]
