"""Serves from the ball launcher: an exact serve (:class:`Serve`) or seeded distributions (:class:`ServeSampler`).

A sampled serve starts behind the opponent's end line (x < -1.37) and is aimed at the robot's half. It is
legal when it touches nothing before its first table contact, that contact is on the robot's half of the
playing surface (0 < x <= 1.37, on the top or its edges, not the side faces below), and the ball then leaves
the table (its next contact is the floor, or none within 3 s):
it crosses the net and bounces once. Illegal draws are rejected and resampled; ``acceptance_rate`` reports
the fraction kept.

Presets (speeds m/s, elevations deg, spins rad/s; the spin axis is relative to the horizontal direction d of
the launch: topspin about z x d, backspin about -(z x d), sidespin about +-z). The launcher aims at a point
x in [0.25, 1.25], |y| <= 0.6 on the robot's half: it turns the azimuth to correct the sideways curve (all
presets) and, for the spin presets, solves the elevation within the given range for the aim's x (the paper
preset keeps its uniformly drawn elevation). Launch from 5-30 cm behind the opponent's end line, 10-45 cm
above the table, |y| <= 0.35.

- ``paper``: speed 4.37-8.32, elevation 3.24-20.92 (the paper's ranges, drawn uniformly), no spin: a launcher
  set to no spin (the MPI launcher records such a set). The paper learns its parameters from the ball's
  velocity alone because "the spinning velocity is hardly perceptible" (section 4), which holds only if the
  serves' spin is small or fixed by their velocity; random spin is not predictable from the state at the
  virtual plane (``paper_spin`` measures what it costs).
- ``paper_spin``: ``paper`` with a random spin of 0-20 rad/s about a uniformly random axis.
- ``topspin``: speed 4-9, topspin 100-600, elevation solved in -10..40.
- ``backspin``: speed 3.5-7, backspin 50-300, elevation solved in -15..30. (With the constant C_L = 1.47 lift,
  600 rad/s of backspin at 5 m/s lifts the ball with 2.5 g and it never comes down on the table.)
- ``sidespin``: speed 5-8, sidespin 100-600 either way, elevation solved in -10..35.
- ``mixed``: speed 3.5-9, spin 0-600 about a uniformly random axis, elevation solved in -15..40.
- ``rally``: modelled on human rally shots: speed 4.5-9, spin 15-110 rad/s, topspin (70 %) or backspin about an
  axis tilted towards the vertical (sidespin) by up to 30 degrees, elevation solved in -10..35. The ranges: human
  strokes carry 50-500 rad/s (SpinDOE, Gossard et al. 2023: median 204 rad/s, 95th percentile about 510); a human
  rally set of another lab (about 180 Hz, 138 balls; ../shared/reference/physics.md) needs spin parameters
  SP = r|w|/|v| of 0.17 median and up to 0.47, topspin and backspin; this preset's serves launch within that range
  of SP. Its speeds are those of legal serves from behind the opponent's end line, not of drives (up to 30 m/s), so
  its spins are the lower part of the strokes' range.

Real play (:mod:`pingpong_env.world.realplay`): the states of balls just after a hit in real games, Google
DeepMind's (CC-BY 4.0; shipped in ``pingpong_env/data/deepmind_ball_states``), mapped to the world frame:

- ``dm_serve``: real serves, flown through their own bounce on the server's half (the episode starts 20 ms
  after it).
- ``dm_rally``: real rally shots, as hit.

Each draws a row uniformly (the held-out half of its file) and keeps it if it is legal, like the other
presets; ``ServeSampler(..., file=PATH)`` draws from a user's file of such states instead.

``pingpong bench`` reports each preset's acceptance rate (the share of draws that are legal serves).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from pingpong_env.world import realplay
from pingpong_env.world.bounce import rebound_scalar

# Serve and its bounds live with the flight (the world simulates a Serve); re-exported here, where serves are drawn.
from pingpong_env.world.flight import MAX_SPEED, MAX_SPIN, POS_RANGE, FlightIntegrator, Serve, WorldConfig  # noqa: F401
from pingpong_env.world.realplay import REAL_PRESETS
from pingpong_env.world.scene import (
    BALL_RADIUS,
    HALF_WIDTH,
    NET_HALF_SPAN,
    NET_HEIGHT,
    OPPONENT_END_X,
    ROBOT_END_X,
    TABLE_Z,
)


@dataclass(frozen=True)
class ServePreset:
    """A serve distribution: uniform speed [m/s], elevation [deg], spin magnitude [rad/s] and spin kind
    ('random', 'top', 'back', 'side', 'rally'); launch x behind the end line [m], height above the table [m], lateral y
    [m], and the aim point's x range on the robot's half and |y| bound [m]."""

    speed: tuple[float, float]
    elevation_deg: tuple[float, float]
    spin: tuple[float, float]
    spin_kind: str
    launch_x: tuple[float, float] = (OPPONENT_END_X - 0.30, OPPONENT_END_X - 0.05)
    launch_z: tuple[float, float] = (0.10, 0.45)
    launch_y: tuple[float, float] = (-0.35, 0.35)
    aim_x: tuple[float, float] = (0.25, 1.25)
    aim_y: float = 0.6
    aim_elevation: bool = False


PRESET_TABLE: dict[str, ServePreset] = {
    "paper": ServePreset((4.37, 8.32), (3.24, 20.92), (0.0, 0.0), "random"),
    "paper_spin": ServePreset((4.37, 8.32), (3.24, 20.92), (0.0, 20.0), "random"),
    "topspin": ServePreset((4.0, 9.0), (-10.0, 40.0), (100.0, 600.0), "top", aim_elevation=True),
    "backspin": ServePreset((3.5, 7.0), (-15.0, 30.0), (50.0, 300.0), "back", aim_elevation=True),
    "sidespin": ServePreset((5.0, 8.0), (-10.0, 35.0), (100.0, 600.0), "side", aim_elevation=True),
    "mixed": ServePreset((3.5, 9.0), (-15.0, 40.0), (0.0, 600.0), "random", aim_elevation=True),
    "rally": ServePreset((4.5, 9.0), (-10.0, 35.0), (15.0, 110.0), "rally", aim_elevation=True),
}
PRESETS: tuple[str, ...] = (*PRESET_TABLE, *REAL_PRESETS)


def is_legal(events: list) -> bool:
    """True if the contact list (from a flight launched behind the opponent's end) is a legal serve: the first
    contact is on the robot's half of the playing surface (its contact point on the top plane z = 0, edges
    included; a hit on the table's side face below it is not a bounce) with the ball centre at 0 < x <= 1.37,
    and the next contact, if any, is the floor."""
    if not events:
        return False
    first = events[0]
    if first.kind != "table" or not (0.0 < first.pos[0] <= ROBOT_END_X):
        return False
    if first.point is not None and first.point[2] < TABLE_Z - 1e-6:
        return False
    return len(events) == 1 or events[1].kind == "floor"


def _hermite(p0: float, v0: float, p1: float, v1: float, h: float, u: float) -> float:
    """Cubic Hermite interpolant of one coordinate over a step of h [s] (values p, rates v) at u = tau / h."""
    u2 = u * u
    u3 = u2 * u
    return (2 * u3 - 3 * u2 + 1) * p0 + (u3 - 2 * u2 + u) * h * v0 + (3 * u2 - 2 * u3) * p1 + (u3 - u2) * h * v1


def _hermite_rate(p0: float, v0: float, p1: float, v1: float, h: float, u: float) -> float:
    """Time derivative [per s] of :func:`_hermite` at u."""
    u2 = u * u
    return ((6 * u2 - 6 * u) * (p0 - p1) + (3 * u2 - 4 * u + 1) * h * v0 + (3 * u2 - 2 * u) * h * v1) / h


def _hermite_root(p0: float, v0: float, p1: float, v1: float, h: float, target: float) -> float:
    """u in [0, 1] where the cubic Hermite interpolant crosses ``target`` (p0, p1 on either side): Newton from
    the linear estimate, three steps."""
    u = (p0 - target) / (p0 - p1) if p0 != p1 else 1.0
    for _ in range(3):
        d = h * _hermite_rate(p0, v0, p1, v1, h, u)  # d/du
        if d == 0.0:
            break
        u = min(max(u - (_hermite(p0, v0, p1, v1, h, u) - target) / d, 0.0), 1.0)
    return u


def coarse_flight(flight, s: tuple, steps: int) -> tuple[tuple[float, float] | None, tuple | None]:
    """Coarse flight of state tuple s (x, y, z, v, w) with ``flight``'s RK4 (a
    :class:`~pingpong_env.world.flight.FlightIntegrator`), no contacts: 10 ms steps, crossings located on each step's
    cubic Hermite interpolant (accurate to about 1e-7 m against an adaptive RK45 integration). Returns the (z, y)
    [m] of the net-plane crossing x = 0 (or None) and the state where the centre first comes down to table height z = r
    (or None within ``steps`` steps)."""
    rk4 = flight.rk4
    r, h = BALL_RADIUS, 0.01
    net = None
    for _ in range(steps):
        n = rk4(s, h)
        if s[0] < 0.0 <= n[0]:
            u = _hermite_root(s[0], s[3], n[0], n[3], h, 0.0)
            net = (_hermite(s[2], s[5], n[2], n[5], h, u), _hermite(s[1], s[4], n[1], n[4], h, u))
        if n[2] <= r and n[5] < 0.0:
            u = _hermite_root(s[2], s[5], n[2], n[5], h, r)
            pos = [_hermite(s[i], s[i + 3], n[i], n[i + 3], h, u) for i in range(2)]
            vel = [_hermite_rate(s[i], s[i + 3], n[i], n[i + 3], h, u) for i in range(3)]
            spin = [s[i] + u * (n[i] - s[i]) for i in range(6, 9)]
            return net, (*pos, r, *vel, *spin)
        s = n
    return net, None


def _state(serve: Serve) -> tuple:
    return (*serve.pos.tolist(), *serve.vel.tolist(), *serve.spin.tolist())


def coarse_first_descent(serve: Serve, flight) -> tuple[float | None, float | None, float | None, float | None]:
    """(z, y) of the ball centre where ``serve`` crosses the net plane x = 0 and (x, y) where it first comes down
    to table height z = r [m], ignoring every contact (None where it does not within 3 s): :func:`coarse_flight`."""
    net, d = coarse_flight(flight, _state(serve), 300)
    return (*(net or (None, None)), *((d[0], d[1]) if d else (None, None)))


def surely_illegal(serve: Serve, flight) -> bool:
    """Cheap pre-check before the exact flight: True only if the coarse flight (:func:`coarse_flight`) shows the
    serve cannot be legal (:func:`is_legal`), each test by more than a 2 mm margin, over 1e4 times the coarse
    flight's error: it passes the net plane below the net top (within the net's span); it first comes down to
    table height beyond the end line or short of the centre line, or beyond a side line by more than the ball
    radius while not moving back towards the table (no contact with the playing surface is possible before
    that descent, and after it only within a radius of its edges); or, bouncing on the top face (``flight``'s
    table rebound applied), it comes down on the table a second time. No legal serve is rejected
    (``tests/test_world_serves.py`` checks against an independent integration and the exact legality)."""
    r, m = BALL_RADIUS, 0.002
    net, d = coarse_flight(flight, _state(serve), 300)
    if net is not None and r < net[0] < NET_HEIGHT + r - m and abs(net[1]) < NET_HALF_SPAN + r:
        return True
    if d is None:
        return False
    x, y = d[0], d[1]
    if x < 0.0 - m or x > ROBOT_END_X + m or (abs(y) > HALF_WIDTH + r + m and y * d[4] >= 0.0):
        return True
    if 2 * r < x < ROBOT_END_X - 2 * r and abs(y) < HALF_WIDTH - 2 * r:  # a top-face bounce: normal +z
        rp = flight.params["table"]
        out = rebound_scalar(
            *d[3:9], 0.0, 0.0, 1.0, rp.restitution, rp.friction, rp.inertia, r, rp.tangential_restitution
        )
        if out[2] > 0.2:
            _, d2 = coarse_flight(flight, (x, y, r, *out), 150)
            if d2 is not None and m < d2[0] < ROBOT_END_X - m and abs(d2[1]) < HALF_WIDTH - m:
                return True
    return False


class ServeSampler:
    """Seeded legal serves of a preset: ``ServeSampler('paper', np.random.default_rng(0)).sample()``.

    Legality is checked by flying each draw with the world's flight integrator (``config``: a
    :class:`~pingpong_env.world.flight.WorldConfig`, default physics). ``acceptance_rate`` = accepted / drawn.
    ``file``: a CSV of real ball states (:func:`pingpong_env.world.realplay.load_file`) to draw from instead of
    the preset. ``real``: the :class:`~pingpong_env.world.realplay.RealServes` drawn from (None for the launcher
    presets, whose parameters are ``spec``)."""

    def __init__(
        self, preset: str, rng: np.random.Generator, config=None, max_tries: int = 1000, file: str | None = None
    ) -> None:
        if file is None and preset not in PRESETS:
            raise ValueError(f"unknown serve preset {preset!r}; accepted: {list(PRESETS)}")
        if not isinstance(rng, np.random.Generator):
            raise ValueError("rng must be a numpy.random.Generator (e.g. np.random.default_rng(seed))")
        self.preset = preset
        self.spec = PRESET_TABLE.get(preset) if file is None else None
        self.real = None
        if file is not None or preset in REAL_PRESETS:
            self.real = realplay.RealServes(realplay.load_file(file)) if file else realplay.RealServes.preset(preset)
        self.rng = rng
        self.flight = FlightIntegrator(config or WorldConfig())
        self.max_tries = max_tries
        self.drawn = 0
        self.accepted = 0

    @property
    def acceptance_rate(self) -> float:
        """Fraction of draws that were legal (nan before the first draw)."""
        return self.accepted / self.drawn if self.drawn else float("nan")

    def _landing(self, pos: np.ndarray, vel: np.ndarray, spin: np.ndarray) -> tuple[float, float]:
        """Where the ball centre first comes down to table height z = r, ignoring every contact (x, y) [m].
        For aiming only: RK4 at 4 ms (position error ~1e-7 m), linear interpolation of the crossing."""
        fl = self.flight
        s = (*pos.tolist(), *vel.tolist(), *spin.tolist())
        r = fl.r
        h = 0.004
        for _ in range(int(2.0 / h)):
            n = fl.rk4(s, h)
            if n[2] <= r and n[5] < 0:
                f = (s[2] - r) / (s[2] - n[2]) if s[2] != n[2] else 1.0
                return s[0] + f * (n[0] - s[0]), s[1] + f * (n[1] - s[1])
            s = n
        return s[0], s[1]

    def _solve_elevation(self, pos: np.ndarray, launch, az: float, ax: float) -> float:
        """Elevation [rad] in the preset's range whose landing x is ``ax`` (Illinois regula falsi, 5 mm);
        the nearer end of the range if none lands there."""
        lo, hi = (math.radians(v) for v in self.spec.elevation_deg)
        flo = self._landing(pos, *launch(lo, az))[0] - ax
        if flo >= 0:
            return lo
        fhi = self._landing(pos, *launch(hi, az))[0] - ax
        if fhi <= 0:
            return hi
        side = 0
        mid = 0.5 * (lo + hi)
        for _ in range(10):
            mid = hi - fhi * (hi - lo) / (fhi - flo)
            fm = self._landing(pos, *launch(mid, az))[0] - ax
            if abs(fm) < 0.005:
                break
            if fm < 0:
                lo, flo = mid, fm
                if side == -1:
                    fhi *= 0.5
                side = -1
            else:
                hi, fhi = mid, fm
                if side == 1:
                    flo *= 0.5
                side = 1
        return mid

    def draw(self) -> Serve:
        """One serve from the preset's distribution (or a real state: ``real``), not checked for legality."""
        if self.real is not None:
            return self.real.draw(self.rng, self.flight)
        p, rng = self.spec, self.rng
        x0 = rng.uniform(*p.launch_x)
        y0 = rng.uniform(*p.launch_y)
        z0 = rng.uniform(*p.launch_z)
        ax = rng.uniform(*p.aim_x)
        ay = rng.uniform(-p.aim_y, p.aim_y)
        speed = rng.uniform(*p.speed)
        elev = math.radians(rng.uniform(*p.elevation_deg))
        mag = rng.uniform(*p.spin)
        u = rng.normal(size=3)
        sign = 1.0 if rng.random() < 0.5 else -1.0
        pos = np.array([x0, y0, z0])
        az = math.atan2(ay - y0, ax - x0)

        def launch(el: float, azi: float) -> tuple[np.ndarray, np.ndarray]:
            d = np.array([math.cos(azi), math.sin(azi), 0.0])
            vel = speed * np.array([math.cos(el) * d[0], math.cos(el) * d[1], math.sin(el)])
            if p.spin_kind == "random":
                axis = u / np.linalg.norm(u)
            elif p.spin_kind == "top":
                axis = np.cross([0.0, 0.0, 1.0], d)
            elif p.spin_kind == "back":
                axis = -np.cross([0.0, 0.0, 1.0], d)
            elif p.spin_kind == "rally":
                # topspin (70 %) or backspin about an axis tilted towards the vertical by up to 30 degrees (drawn
                # from the same normals as a random axis, so the other presets' draws are unchanged)
                top = np.cross([0.0, 0.0, 1.0], d) * (1.0 if u[1] > -0.5244 else -1.0)
                tilt = math.radians(30.0) * math.tanh(u[0])
                axis = math.cos(tilt) * top + math.sin(tilt) * np.array([0.0, 0.0, 1.0])
            else:
                axis = np.array([0.0, 0.0, sign])
            return vel, mag * axis

        vel, spin = launch(elev, az)
        if mag == 0.0 and not p.aim_elevation:
            # a spinless ball flies in the vertical plane of its launch: no sideways curve to correct (the
            # loop below would stop after one landing with the same azimuth)
            return Serve(pos, vel, spin)
        # The launcher aims at (ax, ay): the azimuth corrects the sideways curve of spin (all presets); with
        # ``aim_elevation`` the elevation is solved in the preset's range for the aim's x.
        for _ in range(3):
            if p.aim_elevation:
                elev = self._solve_elevation(pos, launch, az, ax)
            vel, spin = launch(elev, az)
            lx, ly = self._landing(pos, vel, spin)
            turn = math.atan2(ay - y0, ax - x0) - math.atan2(ly - y0, lx - x0)
            if abs(turn) < 1e-3:
                break
            az += max(-0.5, min(0.5, turn))
        vel, spin = launch(elev, az)
        return Serve(pos, vel, spin)

    def check(self, serve: Serve) -> bool:
        """Fly ``serve`` and tell whether it is legal (see the module docstring); :func:`surely_illegal` first
        throws out most illegal draws without the exact flight."""
        if surely_illegal(serve, self.flight):
            return False
        _, _, events, _ = self.flight.run(_state(serve), 0.0, 3.0, ("second_bounce", "net", "floor"))
        return is_legal(events)

    def sample(self) -> Serve:
        """The next legal serve (draws and rejects until one is legal; RuntimeError after max_tries)."""
        for _ in range(self.max_tries):
            s = self.draw()
            self.drawn += 1
            if self.check(s):
                self.accepted += 1
                return s
        raise RuntimeError(f"no legal serve of preset {self.preset!r} in {self.max_tries} draws")

    def sample_many(self, n: int) -> list[Serve]:
        """n legal serves."""
        return [self.sample() for _ in range(n)]


def real_play_counts(source: str, part: str = "all", legal: bool = True) -> dict[str, int]:
    """How real states fare as serves: ``source`` 'serves' or 'rallies' (a shipped file, its ``part``: 'eval',
    'fit' or 'all') or a path (a user's file, :func:`pingpong_env.world.realplay.load_file`). Keys: rows (read),
    mapped (flying towards the robot as given: rotated only), mirrored (turned by 180 degrees about z first),
    dropped (not starting on the opponent's side of the net), kept; with ``legal``: own_bounce (flown through a
    bounce on the opponent's half: :func:`~pingpong_env.world.realplay.own_bounce`) and legal (legal serves by
    :meth:`ServeSampler.check`; each kept state flown once, about 1 ms each)."""
    st = realplay.load_dm(source, part) if source in realplay.KINDS else realplay.load_file(source)
    out = {
        "rows": st.rows,
        "mapped": st.rows - st.mirrored_rows,
        "mirrored": st.mirrored_rows,
        "dropped": st.dropped,
        "kept": len(st),
    }
    if legal:
        sampler = ServeSampler("paper", np.random.default_rng(0))
        n_own = n_legal = 0
        for i in range(len(st)):
            s0 = st.serve(i)
            s = realplay.own_bounce(s0, sampler.flight)
            n_own += s is not s0
            n_legal += sampler.check(s)
        out["own_bounce"] = n_own
        out["legal"] = n_legal
    return out


def launch_stats(serves: list[Serve]) -> dict[str, tuple[float, float, float]]:
    """Median and 5th-95th percentiles (median, p5, p95) of the serves' speed |v| [m/s], spin |w| [rad/s] and spin
    parameter r|w|/|v| at t = 0 (e.g. of ``ServeSampler(preset, rng).sample_many(300)``)."""
    v = np.array([np.linalg.norm(s.vel) for s in serves])
    w = np.array([np.linalg.norm(s.spin) for s in serves])
    out = {}
    for name, x in (("speed", v), ("spin", w), ("spin_parameter", BALL_RADIUS * w / np.maximum(v, 1e-12))):
        p5, p50, p95 = np.percentile(x, [5, 50, 95])
        out[name] = (float(p50), float(p5), float(p95))
    return out
