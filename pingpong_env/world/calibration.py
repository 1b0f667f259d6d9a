"""The world against real recorded balls: fit a flight's state to its frames, measure its bounce, calibrate the table.

:func:`fit_state` finds the launch state (position, velocity and, optionally, the spin components across the
flight) whose simulated flight best reproduces a recording's frames (least squares through the world's own
flight integrator). :func:`measure_bounce` reads a bounce off a sequence of frames, real or simulated, in one
way: quadratic fits of each coordinate to the frames just before and just after the lowest frame, evaluated
where their z reaches contact height; the normal COR is -vz_out/vz_in and the tangential ratio vx_out/vx_in.
:func:`model_bounce` flies a fitted state through the world with given table rebound parameters, samples it at
the recording's own frame times and measures it the same way, so the measurement's own bias (drag, Magnus and
the fits' curvature over ~65 ms) is the same for the model as for the recording. :func:`calibrate_table`
fits the table's restitution, friction and tangential restitution (:class:`~pingpong_env.world.bounce.ReboundParams`)
to a set of recorded bounces by least squares of those measured outgoing velocities.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, replace

import numpy as np

from pingpong_env.world.bounce import LEGACY_TABLE_REBOUND, ReboundParams
from pingpong_env.world.flight import FlightIntegrator, WorldConfig, _to_trajectory
from predictor.evaluate import contact_time

#: Frames of each side of the bounce that the measurement fits (about 65 ms at the MPI rig's ~180 Hz), and the
#: fewest it accepts after the bounce (the spin sets' recordings end a few frames after it).
BOUNCE_FIT_FRAMES = 12
BOUNCE_MIN_POST = 5


def fly_at(flight: FlightIntegrator, x: np.ndarray, times: np.ndarray, t_end: float | None = None) -> np.ndarray:
    """Positions (N, 3) at ``times`` (from 0, increasing) of the flight from state x = (pos, vel, spin) at t = 0,
    with the world's table, net and floor contacts."""
    end = float(times[-1]) + 1e-3 if t_end is None else t_end
    ts, ss, ev, reason = flight.run(tuple(float(v) for v in x), 0.0, end, ())
    return _to_trajectory(ts, ss, ev, reason).at(np.minimum(times, ts[-1]))[0]


def topspin_axis(v: np.ndarray) -> np.ndarray:
    """The unit topspin axis z x d for a flight whose horizontal direction is d, that of v (3,) [any units]
    projected on the table (z x 0 = 0 for a vertical v)."""
    d = np.asarray(v, float) * np.array([1.0, 1.0, 0.0])
    return np.cross([0.0, 0.0, 1.0], d / (np.linalg.norm(d) or 1.0))


def fit_state(
    t: np.ndarray, pos: np.ndarray, flight: FlightIntegrator, spin: bool = True, start: np.ndarray | None = None
) -> np.ndarray:
    """Least-squares launch state (pos0, vel0, spin0) (9,) at t[0] from frames (t, pos) of one free flight (no
    contact among them). ``spin``: also fit the spin components across the flight (about the vertical and the
    horizontal axis normal to the launch direction; the component along the flight does not bend it and stays
    0). Start: ``start`` (a state (9,)) or a quadratic fit per axis, no spin; unweighted residuals of the 3-D
    positions (scipy)."""
    return _fit(t, pos, flight, spin, start)[0]


def _fit(
    t: np.ndarray,
    pos: np.ndarray,
    flight: FlightIntegrator,
    spin: bool,
    start: np.ndarray | None,
    drag: bool = False,
    along: bool = False,
) -> tuple[np.ndarray, float, FlightIntegrator]:
    """:func:`fit_state`, its cost (half the sum of squared residuals [m^2]) and the flight it was fitted through:
    ``flight`` itself, or with ``drag`` its drag coefficient scaled by a fitted factor too. ``along`` (with
    ``spin``): the spin about the horizontal direction of flight fitted as well (the corkscrew, which bends a flight
    only through its vertical velocity: m x v across it)."""
    from scipy.optimize import least_squares

    t = np.asarray(t, float) - float(t[0])
    p = np.asarray(pos, float)
    A = np.stack([np.ones_like(t), t, t**2], axis=1)
    coef, *_ = np.linalg.lstsq(A, p, rcond=None)
    x0 = np.concatenate([coef[0], coef[1], np.zeros(3)]) if start is None else np.asarray(start, float).copy()
    side = topspin_axis(x0[3:6])
    fwd = np.cross(side, [0.0, 0.0, 1.0])  # the horizontal direction of flight
    along = spin and along

    def state(q: np.ndarray) -> np.ndarray:
        x = x0.copy()
        x[0:6] = q[0:6]
        x[6:9] = q[6] * side + q[7] * np.array([0.0, 0.0, 1.0]) + (q[8] * fwd if along else 0.0) if spin else 0.0
        return x

    def flight_of(q: np.ndarray) -> FlightIntegrator:
        if not drag:
            return flight
        cfg = flight.config
        return FlightIntegrator(replace(cfg, aero=replace(cfg.aero, c_d=cfg.aero.c_d * float(q[-1]))))

    def resid(q: np.ndarray) -> np.ndarray:
        return (fly_at(flight_of(q), state(q), t) - p).ravel()

    q0 = np.concatenate(
        [
            x0[0:6],
            [float(x0[6:9] @ side), float(x0[8])] if spin else [],
            [float(x0[6:9] @ fwd)] if along else [],
            [1.0] if drag else [],
        ]
    )
    scale = (
        [0.01] * 3 + [0.1] * 3 + ([50.0, 50.0] if spin else []) + ([50.0] if along else []) + ([0.1] if drag else [])
    )
    sol = least_squares(resid, q0, x_scale=scale, diff_step=1e-6, xtol=1e-10, ftol=1e-10)
    return state(sol.x), float(sol.cost), flight_of(sol.x)


def predict_by_fit(
    t: np.ndarray,
    pos: np.ndarray,
    flight: FlightIntegrator,
    hit_plane_x: float,
    max_s: float = 3.0,
    drag: bool = False,
    along: bool = False,
) -> tuple[np.ndarray | None, np.ndarray | None]:
    """The world's own model as a predictor: the state fitted to the frames (t, pos) (:func:`fit_state`, spin
    across the flight), flown on through the world (contacts included, up to ``max_s`` [s] after the first
    frame). Returns (first table contact's ball-centre position, position where the flight then crosses x =
    ``hit_plane_x`` moving +x), each None where the flight has none. ``drag``: the ball's drag coefficient
    fitted too (a factor on the world's: real balls' drag differs from ball to ball). On simulated serves whose
    spin has no component along the horizontal direction of flight (topspin, backspin, sidespin) this is a batch
    least-squares fit of all the frames through the exact model: the reference a filter fed the same frames can
    at best reach. ``along``: the spin about the horizontal direction of flight fitted too (all three components:
    the exact model for serves that carry it, e.g. ``mixed``; each start with it at 0)."""
    from pingpong_env.world.dataset import crossing_after

    t = np.asarray(t, float)
    # several starts, the best fit kept: the quadratic (as fit_state), and the spinless fit of the flight with no
    # spin and with 150 rad/s of topspin and of backspin. A strong spin's fit from one start can end in the
    # mirrored minimum (a ball launched upwards with the opposite spin, its rms residual 45-55 mm against the
    # camera's 3): from the quadratic alone on 6 of the first 20 backspin serves of seed 4242, from the first
    # two starts on 3 of its 200
    spinless = _fit(t, pos, flight, False, None)[0]
    side = topspin_axis(spinless[3:6])
    fits = [_fit(t, pos, flight, True, None, drag, along)]
    for w in (0.0, 150.0, -150.0):
        fits.append(_fit(t, pos, flight, True, np.concatenate([spinless[0:6], w * side]), drag, along))
    x, _, fitted = min(fits, key=lambda f: f[1])
    ts, ss, ev, reason = fitted.run(tuple(float(v) for v in x), 0.0, max_s, ("floor",))
    bounce = next((e for e in ev if e.kind == "table"), None)
    if bounce is None:
        return None, None
    hit = crossing_after(_to_trajectory(ts, ss, ev, reason), hit_plane_x, bounce.t)
    return np.asarray(bounce.pos, float), (None if hit is None else hit[1])


@dataclass(frozen=True)
class BounceMeasure:
    """A bounce read off frames: contact time [s], velocity just before and after (3,) [m/s] at contact height,
    normal COR -vz_out/vz_in and tangential ratio vx_out/vx_in."""

    t: float
    vel_in: np.ndarray
    vel_out: np.ndarray

    @property
    def cor(self) -> float:
        return float(-self.vel_out[2] / self.vel_in[2])

    @property
    def vx_ratio(self) -> float:
        return float(self.vel_out[0] / self.vel_in[0])


def measure_bounce(
    t: np.ndarray,
    pos: np.ndarray,
    k: int,
    r: float = 0.02,
    n_fit: int = BOUNCE_FIT_FRAMES,
    min_post: int = BOUNCE_MIN_POST,
) -> BounceMeasure | None:
    """The bounce around the lowest frame k (see the module docstring): up to ``n_fit`` frames on each side (the
    lowest frame itself left out), at least ``min_post`` after it; None without enough frames or when a fit of
    z does not reach the contact height r [m] near frame k."""
    n_post = min(n_fit, len(t) - k - 1)
    if k < n_fit or n_post < min_post:
        return None
    pre, post = slice(k - n_fit, k), slice(k + 1, k + 1 + n_post)
    out = []
    for sl in (pre, post):
        tc = contact_time(t, pos, sl, k, r)
        if tc is None:
            return None
        tt = t[sl] - t[k]
        deg = 2 if len(tt) >= 6 else 1
        v = [np.polyval(np.polyder(np.polyfit(tt, pos[sl, i], deg if i < 2 else 2)), tc) for i in range(3)]
        out.append((tc, np.array(v)))
    (t_in, v_in), (t_out, v_out) = out
    if not (v_in[2] < 0 < v_out[2]):
        return None
    return BounceMeasure(float(t[k] + 0.5 * (t_in + t_out)), v_in, v_out)


@dataclass
class RecordedBounce:
    """One recording's bounce, ready for calibration: the name and spin label of the ball, its frames, the index
    of the lowest frame, the bounce read off the frames, and the state fitted to the frames before it."""

    name: str
    spin: str
    t: np.ndarray
    pos: np.ndarray
    k: int
    measured: BounceMeasure
    state: np.ndarray


def recorded_bounces(balls: Sequence, flight: FlightIntegrator | None = None) -> list[RecordedBounce]:
    """The balls (:class:`~pingpong_env.world.realdata.RealBall`) whose first bounce can be measured, each with
    the state (spin included) fitted to its frames before the bounce (to 10 ms before the lowest frame)."""
    flight = flight or FlightIntegrator(WorldConfig())
    out = []
    for b in balls:
        k = b.bounce_index()
        if k is None:
            continue
        m = measure_bounce(b.t, b.pos, k)
        if m is None:
            continue
        pre = b.t < m.t - 0.01
        if pre.sum() < 20:
            continue
        x = fit_state(b.t[pre], b.pos[pre], flight, spin=True)
        out.append(RecordedBounce(b.name, b.spin, b.t - b.t[0], b.pos, k, m, x))
    return out


def model_bounce(rb: RecordedBounce, config: WorldConfig) -> BounceMeasure | None:
    """The bounce of ``rb``'s fitted state flown in a world with ``config``, sampled at the recording's frame
    times and measured like the recording (:func:`measure_bounce` at the same lowest-frame index)."""
    flight = FlightIntegrator(config)
    sim = fly_at(flight, rb.state, rb.t)
    return measure_bounce(rb.t, sim, rb.k)


def with_table(config: WorldConfig, restitution: float, friction: float, tangential: float) -> WorldConfig:
    """``config`` with the table rebound's restitution, friction and tangential restitution replaced."""
    return replace(
        config,
        table_rebound=replace(
            config.table_rebound, restitution=restitution, friction=friction, tangential_restitution=tangential
        ),
    )


def calibrate_table(train: Sequence[RecordedBounce], config: WorldConfig | None = None) -> tuple[ReboundParams, dict]:
    """Table restitution e, friction mu and tangential restitution e_t fitted to the training bounces: robust
    least squares (soft-L1, scale 0.02: per-bounce scatter of the recorded ratios is ~0.03) of the model's
    measured normal COR and vx ratio (:func:`model_bounce`) against the recording's, each bounce weighted alike.
    The search starts from :data:`~pingpong_env.world.bounce.LEGACY_TABLE_REBOUND` (e 0.9, mu 0.25, e_t 0).
    Returns the fitted rebound and a report (bounces used, rms of the residuals)."""
    from scipy.optimize import least_squares

    base = config or WorldConfig()
    tb = base.table_rebound

    def resid(q: np.ndarray) -> np.ndarray:
        cfg = with_table(base, *q)
        res = []
        for rb in train:
            m = model_bounce(rb, cfg)
            mm = rb.measured
            res.extend((m.cor - mm.cor, m.vx_ratio - mm.vx_ratio) if m is not None else (1.0, 1.0))
        return np.array(res)

    start = LEGACY_TABLE_REBOUND  # a fixed start: the fit does not depend on the current defaults
    q0 = np.array([start.restitution, start.friction, start.tangential_restitution])
    sol = least_squares(
        resid, q0, bounds=([0.5, 0.0, 0.0], [1.0, 2.0, 1.0]), diff_step=1e-3, xtol=1e-8, loss="soft_l1", f_scale=0.02
    )
    fitted = replace(tb, restitution=float(sol.x[0]), friction=float(sol.x[1]), tangential_restitution=float(sol.x[2]))
    rms = float(math.sqrt(np.mean(sol.fun**2)))
    return fitted, {"n_bounces": len(train), "rms_residual": rms}


def compare(bounces: Sequence[RecordedBounce], config: WorldConfig) -> dict:
    """Medians of the recorded and the model's COR and vx ratio over ``bounces`` (the model's measured like the
    recording's), per spin label and overall."""
    rows: dict[str, list[tuple[float, float, float, float]]] = {}
    for rb in bounces:
        m = model_bounce(rb, config)
        if m is None:
            continue
        for lab in (rb.spin, "all"):
            rows.setdefault(lab, []).append((rb.measured.cor, m.cor, rb.measured.vx_ratio, m.vx_ratio))
    out = {}
    for lab, v in rows.items():
        a = np.array(v)
        out[lab] = {
            "n": len(a),
            "real_cor": float(np.median(a[:, 0])),
            "model_cor": float(np.median(a[:, 1])),
            "real_vx_ratio": float(np.median(a[:, 2])),
            "model_vx_ratio": float(np.median(a[:, 3])),
        }
    return out


# ------------------------------------------------------------------------------------------------------
# The lift and drag laws (:mod:`pingpong_env.world.aero`) against the recorded flights

#: Horizons [s] after the first frame at which :func:`flight_errors` measures a fitted flight.
HORIZONS = (0.1, 0.2, 0.3)
#: The bounds L of ``sp_valley``'s lift coefficient :func:`fit_lift_max` tries.
LIFT_MAX_GRID = (0.3, 0.35, 0.4, 0.45, 0.5, 0.55, 0.6, 0.7, 0.8, 1.0, 1.5, 2.0, 3.0, 5.0)


def flight_errors(balls: Sequence, config: WorldConfig, fit_s: float = 0.2, fit_spin_all: bool = False) -> list[dict]:
    """Per ball (:class:`~pingpong_env.world.realdata.RealBall`, pre-bounce frames, at least 10): the launch state
    fitted to the frames of the first ``fit_s`` [s] through ``config``'s flight (:func:`fit_state`; the spin for the
    topspin/backspin sets, or for all with ``fit_spin_all``), flown on, and |sim - real| [m] at the recorded frame
    nearest each of :data:`HORIZONS` (keys ``err_100ms`` ...; a horizon past the ball's last pre-bounce frame is
    left out)."""
    flight = FlightIntegrator(config)
    per = []
    for b in balls:
        t, pos = b.pre_bounce()
        if len(t) < 10:
            continue
        fit_spin = fit_spin_all or b.spin in ("topspin", "backspin")
        m = t <= fit_s + 1e-9
        x = fit_state(t[m], pos[m], flight, fit_spin)
        err = np.linalg.norm(fly_at(flight, x, t) - pos, axis=1)
        row = {
            "name": b.name,
            "set": b.set,
            "spin": b.spin,
            "fitted_spin": x[6:9].tolist(),
            "n_frames": int(len(t)),
            "pre_bounce_s": float(t[-1]),
        }
        for h in HORIZONS:
            if t[-1] >= h - 0.003:
                row[f"err_{int(h * 1000)}ms"] = float(err[int(np.argmin(np.abs(t - h)))])
        per.append(row)
    return per


def mean_errors(rows: Sequence[dict]) -> dict[str, float]:
    """Mean of each horizon's error over ``rows`` (:func:`flight_errors`) [m], keys ``err_100ms`` ...; NaN if none."""
    out = {}
    for h in HORIZONS:
        key = f"err_{int(h * 1000)}ms"
        vals = [r[key] for r in rows if key in r]
        out[key] = float(np.mean(vals)) if vals else float("nan")
    return out


def drag_vs_spin(balls: Sequence, config: WorldConfig | None = None) -> list[dict]:
    """Per ball: its drag coefficient and spin fitted together (a factor on ``config``'s c_d, :func:`_fit` with
    drag and spin, all its pre-bounce frames, at least 20) and the spin parameter SP = r |w x v| / |v|^2 of the
    fitted launch state: keys name, set, spin, c_d, sp, speed [m/s]."""
    from pingpong_env.world.aero import spin_parameter

    config = config or WorldConfig()
    flight = FlightIntegrator(config)
    out = []
    for b in balls:
        t, pos = b.pre_bounce()
        if len(t) < 20:
            continue
        x, _, fitted = _fit(t, pos, flight, True, None, drag=True)
        out.append(
            {
                "name": b.name,
                "set": b.set,
                "spin": b.spin,
                "c_d": float(fitted.config.aero.c_d),
                "sp": float(spin_parameter(x[3:6], x[6:9], config.aero.radius)),
                "speed": float(np.linalg.norm(x[3:6])),
            }
        )
    return out


def fit_drag_law(rows: Sequence[dict], c_d: float) -> tuple[float, float]:
    """``sp_valley``'s drag factors (f0, f1) (:func:`~pingpong_env.world.aero.drag_factor`, its scale DRAG_SP fixed):
    linear least squares of the per-ball C_D / c_d (:func:`drag_vs_spin`) on f0 + (f1 - f0)(1 - exp(-SP / DRAG_SP)),
    each ball weighted alike."""
    from pingpong_env.world.aero import DRAG_SP

    sp = np.array([r["sp"] for r in rows])
    g = 1.0 - np.exp(-sp / DRAG_SP)
    (f0, f1), *_ = np.linalg.lstsq(np.stack([1.0 - g, g], axis=1), np.array([r["c_d"] / c_d for r in rows]), rcond=None)
    return float(f0), float(f1)


def fit_lift_max(
    balls: Sequence,
    config: WorldConfig,
    grid: Sequence[float] = LIFT_MAX_GRID,
    fit_s: float = 0.2,
    tol: float = 2.5e-4,
) -> tuple[float, dict[float, float]]:
    """``sp_valley``'s bound L of C_L on ``balls``: each value of ``grid`` flown (``config`` with ``model='sp_valley'``
    and that ``lift_max``) and judged by the mean error at the last horizon (300 ms: a 100 ms extrapolation with the
    default ``fit_s``; :func:`flight_errors`); L is the smallest value within ``tol`` [m] of the best. The launcher's
    flights (SP <= 0.22) bound L from below only (a lift that stays linear over their range fits them best), so the
    rule takes the most saturating law they allow. Returns L and the mean error [m] at each grid value."""
    key = f"err_{int(HORIZONS[-1] * 1000)}ms"
    table = {}
    for L in grid:
        cfg = replace(config, aero=replace(config.aero, model="sp_valley", lift_max=float(L)))
        table[float(L)] = mean_errors(flight_errors(balls, cfg, fit_s))[key]
    best = min(table.values())
    return min(L for L, e in table.items() if e <= best + tol), table
