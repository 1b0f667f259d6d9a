"""Real ball states as serves: Google DeepMind's initial ball states of real play (CC-BY 4.0), or a user's file.

The shipped files (``pingpong_env/data/deepmind_ball_states``, see its README.md for the licence and the
citation: D'Ambrosio et al., "Achieving Human Level Competitive Robot Table Tennis", ICRA 2025, arXiv:2408.03906)
hold the state of a ball just after a human or a robot hit it: ``serves.csv`` (2,704 serves) and ``rallies.csv``
(9,162 rally shots). Columns ``id, pos_x, pos_y, pos_z`` [m], ``vel_x, vel_y, vel_z`` [m/s], ``w_vel_x, w_vel_y,
w_vel_z`` [rad/s], in DeepMind's frame: origin at the centre of the playing surface, x across the width, y along
the length, z up (height above the table).

**Mapping** (:data:`DM_TO_WORLD`): world x = -y_dm, y = x_dm, z = z_dm, for position, velocity and spin alike:
a rotation by +90 degrees about z (determinant +1, so the spin, an axial vector, maps like the velocity and
keeps its handedness), under which a ball flying towards -y_dm flies towards +x, the robot. A state flying
the other way (vel_y_dm > 0) is first turned by 180 degrees about z (:data:`MIRROR`: x, y -> -x, -y, again
for position, velocity and spin), which makes it the same shot played from the other end. A mapped state that
does not start on the opponent's side of the net (x < 0) is dropped.

**A serve's own bounce.** A real serve first bounces on the server's half. A state whose first contact (the
world's flight, 1 ms steps) is a bounce on the opponent's half is replaced by its state :data:`OWN_BOUNCE_DT`
(20 ms) after that bounce, so that, as for the launcher presets, the serve's first contact in the episode is its
bounce on the robot's half. (All but one of the DeepMind serves bounce there first, and 9 of the 9,162 rally states.)

**Split** (:func:`held_out`): a state is held out for evaluation when the CRC-32 of its id (decimal text) is odd,
half of each file (serves 1,352 of 2,704; rallies 4,566 of 9,162). The presets ``dm_serve`` and ``dm_rally`` of
:class:`~pingpong_env.world.serves.ServeSampler` draw from the held-out part (``part="eval"``), so a method fitted
or tuned on ``part="fit"`` (:func:`load_dm`) is measured on states it never saw.

**Drawing** (:class:`RealServes`): a row uniformly by the sampler's numpy Generator, mapped as above; the
sampler (or the task) then keeps it only if it is a legal serve (first contact on the robot's half, then the
floor: :func:`~pingpong_env.world.serves.is_legal`), else draws again, as it does for the other presets.
:func:`pingpong_env.world.serves.real_play_counts` reports how many states were mapped, mirrored, dropped
and legal.

**A user's file** (:func:`load_file`, ``TaskConfig.serve_file``, ``--set serve.file=PATH``): a CSV with the same
columns in the same DeepMind frame (``id`` optional: the row number then). A missing column, a value that is no
finite number, a state outside the world's bounds, or one that cannot reach the table (below the playing
surface, or its free flight, contacts ignored, first comes down to table height outside the table) raises a
ValueError naming the row and the column.
"""

from __future__ import annotations

import csv
import math
import os
import zlib
from dataclasses import dataclass
from functools import lru_cache
from importlib import resources
from pathlib import Path

import numpy as np

from pingpong_env.world.flight import MAX_SPEED, MAX_SPIN, POS_RANGE, FlightIntegrator, Serve, WorldConfig
from pingpong_env.world.scene import BALL_RADIUS, HALF_WIDTH, ROBOT_END_X, TABLE_Z

COLUMNS: tuple[str, ...] = (
    "id",
    "pos_x",
    "pos_y",
    "pos_z",
    "vel_x",
    "vel_y",
    "vel_z",
    "w_vel_x",
    "w_vel_y",
    "w_vel_z",
)
#: DeepMind frame -> world frame (rows: world x, y, z): x = -y_dm, y = x_dm, z = z_dm; a proper rotation (det +1).
DM_TO_WORLD = np.array([[0.0, -1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, 1.0]])
#: The 180-degree rotation about z that turns a shot flying away from the robot into one flying towards it.
MIRROR = np.diag([-1.0, -1.0, 1.0])
KINDS: tuple[str, ...] = ("serves", "rallies")
#: The real-play serve presets (:data:`pingpong_env.world.serves.PRESETS`) and the shipped file each draws from.
REAL_PRESETS: dict[str, str] = {"dm_serve": "serves", "dm_rally": "rallies"}
PARTS: tuple[str, ...] = ("fit", "eval", "all")
OWN_BOUNCE_DT = 0.02  # [s] a serve's state this long after its bounce on the opponent's half starts the episode


def data_dir() -> Path:
    """The folder holding the shipped README.md, serves.csv and rallies.csv."""
    return Path(str(resources.files("pingpong_env") / "data" / "deepmind_ball_states"))


def held_out(ids: np.ndarray) -> np.ndarray:
    """Boolean mask: True where a state is held out for evaluation (CRC-32 of the decimal id odd)."""
    return np.array([zlib.crc32(str(int(i)).encode()) % 2 == 1 for i in np.asarray(ids).ravel()], dtype=bool)


def read_rows(path: str | os.PathLike) -> np.ndarray:
    """The file's states as an (N, 10) float array in :data:`COLUMNS` order (DeepMind frame, ``id`` = row number
    when the column is absent; other columns ignored). ValueError naming the row (data rows count from 1, the
    header is line 1) and the column for a missing column, a missing value or one that is no finite number."""
    path = Path(path)
    if not path.is_file():
        raise ValueError(f"serve file {str(path)!r} does not exist (expected a CSV with columns {', '.join(COLUMNS)})")
    with open(path, newline="") as f:
        reader = csv.reader(f)
        header = [h.strip() for h in next(reader, [])]
        missing = [c for c in COLUMNS[1:] if c not in header]
        if missing:
            raise ValueError(
                f"serve file {str(path)!r}: the header (line 1) lacks column(s) {', '.join(missing)}; "
                f"expected {', '.join(COLUMNS)} (id optional)"
            )
        where = {c: header.index(c) for c in COLUMNS if c in header}
        rows = []
        for n, cells in enumerate(reader, start=1):
            if not cells or all(not c.strip() for c in cells):
                continue
            row = []
            for c in COLUMNS:
                if c not in where:
                    row.append(float(n))
                    continue
                j = where[c]
                text = cells[j].strip() if j < len(cells) else ""
                try:
                    v = float(text)
                except ValueError:
                    v = math.nan
                if not math.isfinite(v):
                    raise ValueError(
                        f"serve file {str(path)!r}: row {n} (line {n + 1}), column {c}: {text!r} is not a finite number"
                    )
                row.append(v)
            rows.append(row)
    if not rows:
        raise ValueError(f"serve file {str(path)!r} holds no states")
    return np.array(rows, dtype=float)


@dataclass(frozen=True)
class RealStates:
    """Kept states in the world frame: ids (N,), pos, vel, spin (N, 3) [m, m/s, rad/s], mirrored (N,) bool (turned
    by 180 degrees about z), and the counts over the rows read: ``rows``, ``mirrored_rows`` (flying away from the
    robot as given, so turned), ``dropped`` (not starting on the opponent's side of the net)."""

    source: str
    ids: np.ndarray
    pos: np.ndarray
    vel: np.ndarray
    spin: np.ndarray
    mirrored: np.ndarray
    rows: int
    mirrored_rows: int
    dropped: int

    def __len__(self) -> int:
        return len(self.ids)

    def serve(self, i: int) -> Serve:
        """State i as a :class:`Serve` (world frame, before any own bounce)."""
        return Serve(self.pos[i].copy(), self.vel[i].copy(), self.spin[i].copy())


def to_world(rows: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """(pos, vel, spin, mirrored) in the world frame of (N, 10) rows in DeepMind's frame: :data:`DM_TO_WORLD`,
    after :data:`MIRROR` for the rows flying towards +y_dm (vel_y >= 0: away from the robot)."""
    rows = np.asarray(rows, float).reshape(-1, len(COLUMNS))
    mirrored = rows[:, 5] >= 0.0
    rot = np.where(mirrored[:, None, None], DM_TO_WORLD @ MIRROR, DM_TO_WORLD)  # MIRROR commutes with DM_TO_WORLD
    pos, vel, spin = (np.einsum("nij,nj->ni", rot, rows[:, k : k + 3]) for k in (1, 4, 7))
    return pos, vel, spin, mirrored


def _descent(flight: FlightIntegrator, pos, vel, spin) -> tuple[float, float] | None:
    """(x, y) [m] where the free flight (``flight``'s RK4 at 10 ms, contacts ignored) first comes down to table
    height z = r (linear interpolation of the crossing), or None within 3 s."""
    s = (*(float(v) for v in pos), *(float(v) for v in vel), *(float(v) for v in spin))
    r = BALL_RADIUS
    for _ in range(300):
        n = flight.rk4(s, 0.01)
        if n[2] <= r and n[5] < 0.0:
            f = (s[2] - r) / (s[2] - n[2]) if s[2] != n[2] else 1.0
            return s[0] + f * (n[0] - s[0]), s[1] + f * (n[1] - s[1])
        s = n
    return None


def unreachable(pos, vel, spin, flight: FlightIntegrator) -> str | None:
    """Why a world-frame state cannot reach the table (its centre at or below the playing surface's plane z = r,
    or its free flight, contacts ignored, first coming down to table height beyond the table's edges widened by
    r, or not within 3 s), else None."""
    if pos[2] <= BALL_RADIUS:
        return f"its centre is at or below the playing surface (z = {pos[2]:.4g} m <= r = {BALL_RADIUS} m)"
    d = _descent(flight, pos, vel, spin)
    if d is None:
        return "its flight does not come down to table height within 3 s"
    if abs(d[0]) > ROBOT_END_X + BALL_RADIUS or abs(d[1]) > HALF_WIDTH + BALL_RADIUS:
        return f"its flight first comes down to table height at x = {d[0]:.3f}, y = {d[1]:.3f} m, off the table"
    return None


def _check_bounds(path: str, n: int, row: np.ndarray) -> None:
    """ValueError naming the row and the column for a state outside :class:`Serve`'s bounds (world x = -+pos_y,
    y = +-pos_x, z = pos_z)."""
    (_, x_hi), (_, y_hi), (z_lo, z_hi) = POS_RANGE
    where = f"serve file {path!r}: row {n} (line {n + 1})"
    for col, hi in (("pos_y", x_hi), ("pos_x", y_hi)):
        v = row[COLUMNS.index(col)]
        if abs(v) > hi:
            raise ValueError(f"{where}, column {col}: {v:g} m is out of the world's range [{-hi:g}, {hi:g}] m")
    v = row[COLUMNS.index("pos_z")]
    if not (z_lo < v <= z_hi):
        raise ValueError(f"{where}, column pos_z: {v:g} m is out of the world's range ({z_lo:g}, {z_hi:g}] m")
    speed = float(np.linalg.norm(row[4:7]))
    if speed > MAX_SPEED:
        raise ValueError(
            f"{where}, columns vel_x, vel_y, vel_z: speed {speed:.3f} m/s is out of range [0, {MAX_SPEED}] m/s"
        )
    spin = float(np.linalg.norm(row[7:10]))
    if spin > MAX_SPIN:
        raise ValueError(
            f"{where}, columns w_vel_x, w_vel_y, w_vel_z: spin {spin:.3f} rad/s is out of range [0, {MAX_SPIN}] rad/s"
        )


def _states(source: str, rows: np.ndarray, keep: np.ndarray, strict_path: str | None) -> RealStates:
    """Map ``rows`` (those where ``keep``) to the world frame and drop the states that do not start on the
    opponent's side of the net (x < 0). ``strict_path`` (a user's file): first check every state against the
    world's bounds and that it can reach the table (:func:`unreachable`), a ValueError naming the row and the
    column otherwise (the shipped files are not checked so: the legality check rejects such states at a draw)."""
    pos, vel, spin, mirrored = to_world(rows)
    if strict_path is not None:
        flight = FlightIntegrator(WorldConfig())
        for i in np.nonzero(keep)[0]:
            _check_bounds(strict_path, i + 1, rows[i])
            why = unreachable(pos[i], vel[i], spin[i], flight)
            if why is not None:
                col = "column pos_z" if pos[i][2] <= BALL_RADIUS else "columns vel_x, vel_y, vel_z"
                raise ValueError(
                    f"serve file {strict_path!r}: row {i + 1} (line {i + 2}), {col}: the state cannot reach the "
                    f"table: {why}"
                )
    ok = keep & (pos[:, 0] < 0.0)  # a state already past the net (as mapped) is no serve to the robot
    if not ok.any():
        raise ValueError(f"{source}: no state starts on the opponent's side of the net (x < 0 in the world frame)")
    return RealStates(
        source,
        rows[ok, 0].astype(np.int64),
        pos[ok],
        vel[ok],
        spin[ok],
        mirrored[ok],
        int(keep.sum()),
        int(mirrored[keep].sum()),
        int(keep.sum() - ok.sum()),
    )


@lru_cache(maxsize=8)
def load_dm(kind: str, part: str = "eval") -> RealStates:
    """The shipped states of ``kind`` ('serves' or 'rallies') in the world frame, their ``part`` ('eval': held
    out, what the presets draw; 'fit': the rest; 'all'), less those dropped (see the module docstring). Not
    checked for reachability: a draw that cannot reach the table fails the legality check and is drawn again."""
    if kind not in KINDS:
        raise ValueError(f"unknown DeepMind state file {kind!r}; accepted: {', '.join(KINDS)}")
    if part not in PARTS:
        raise ValueError(f"unknown part {part!r} of the DeepMind states; accepted: {', '.join(PARTS)}")
    rows = read_rows(data_dir() / f"{kind}.csv")
    mask = held_out(rows[:, 0])
    keep = np.ones(len(rows), bool) if part == "all" else (mask if part == "eval" else ~mask)
    return _states(f"DeepMind {kind} ({part})", rows, keep, None)


@lru_cache(maxsize=8)
def _load_file_cached(path: str, mtime_ns: int, size: int) -> RealStates:
    rows = read_rows(path)
    return _states(f"serve file {path!r}", rows, np.ones(len(rows), bool), path)


def load_file(path: str | os.PathLike) -> RealStates:
    """A user's states (DeepMind's columns and frame) in the world frame, all checked (ValueError naming the row
    and the column, see the module docstring); states not starting on the opponent's side of the net are
    dropped. Cached per path and modification time."""
    p = Path(path).expanduser()
    if not p.is_file():
        raise ValueError(f"serve file {str(path)!r} does not exist (expected a CSV with columns {', '.join(COLUMNS)})")
    st = p.stat()
    return _load_file_cached(str(p.resolve()), st.st_mtime_ns, st.st_size)


def own_bounce(serve: Serve, flight: FlightIntegrator) -> Serve:
    """``serve`` itself unless its first contact (the world's flight) is a bounce on the top of the opponent's half;
    then its state :data:`OWN_BOUNCE_DT` after that bounce (or ``serve`` again if anything else touches it before
    then, which the legality check rejects)."""
    s = (*serve.pos.tolist(), *serve.vel.tolist(), *serve.spin.tolist())
    ts, ss, events, _ = flight.run(s, 0.0, 3.0, ("table", "net", "floor"))
    if not events:
        return serve
    e = events[0]
    if e.kind != "table" or e.pos[0] >= 0.0 or (e.point is not None and e.point[2] < TABLE_Z - 1e-6):
        return serve  # not a bounce on the top of the opponent's half
    _, ss2, ev2, _ = flight.run(ss[-1], ts[-1], ts[-1] + OWN_BOUNCE_DT, ("table", "net", "floor"))
    if ev2:
        return serve
    a = np.asarray(ss2[-1], float)
    return Serve(a[0:3], a[3:6], a[6:9])


class RealServes:
    """Draws real states as serves: ``RealServes(load_dm('rallies')).draw(rng, flight)``."""

    def __init__(self, states: RealStates) -> None:
        self.states = states
        self.last_index: int | None = None

    @classmethod
    def preset(cls, name: str) -> RealServes:
        """The states a real-play preset (:data:`REAL_PRESETS`) draws: the held-out part of its file."""
        if name not in REAL_PRESETS:
            raise ValueError(f"unknown real-play preset {name!r}; accepted: {', '.join(REAL_PRESETS)}")
        return cls(load_dm(REAL_PRESETS[name], "eval"))

    def draw(self, rng: np.random.Generator, flight: FlightIntegrator) -> Serve:
        """A state drawn uniformly by ``rng`` (one integer), mapped, through its own bounce (:func:`own_bounce`);
        not checked for legality. ``last_index`` is the row it came from."""
        i = int(rng.integers(len(self.states)))
        self.last_index = i
        return own_bounce(self.states.serve(i), flight)
