"""Independent reference flights for the predictor tests: scipy solve_ivp of drag + Magnus + gravity with a
simple per-axis rebound at the table (not the project's world, so the tests do not depend on it)."""

from __future__ import annotations

import numpy as np
from scipy.integrate import solve_ivp

R = 0.020
KD = 0.5 * 1.2 * 0.47 * np.pi * R**2 / 0.0027  # drag: a = -KD |v| v   [1/m]
KM = 0.5 * 1.2 * 1.47 * np.pi * R**2 * R / 0.0027  # Magnus: a = KM (w x v)
G = 9.81


def _rhs(t, y, w):
    v = y[3:]
    a = -KD * np.linalg.norm(v) * v + KM * np.cross(w, v)
    a[2] -= G
    return np.concatenate([v, a])


def _hit_table(t, y, w):
    return y[2] - R


_hit_table.terminal = True
_hit_table.direction = -1


def simulate(pos0, vel0, spin=(0.0, 0.0, 0.0), t_end=1.2, rate=1000.0, eta=(0.75, -0.9)):
    """True flight sampled at ``rate`` [Hz]: returns t, pos (T,3), vel (T,3), bounce (t, pos, v_in, v_out) or None."""
    w = np.asarray(spin, dtype=float)
    y0 = np.concatenate([pos0, vel0]).astype(float)
    s1 = solve_ivp(_rhs, (0, t_end), y0, args=(w,), events=_hit_table, rtol=1e-10, atol=1e-12, dense_output=True)
    bounce = None
    segs = [(s1, 0.0, s1.t[-1])]
    if s1.status == 1:
        tb = s1.t_events[0][0]
        yb = s1.y_events[0][0]
        pb, vin = yb[:3], yb[3:]
        if abs(pb[0]) <= 1.37 and abs(pb[1]) <= 0.7625:
            vout = vin * np.array([eta[0], eta[0], eta[1]])
            s2 = solve_ivp(
                _rhs, (tb, t_end), np.concatenate([pb, vout]), args=(w,), rtol=1e-10, atol=1e-12, dense_output=True
            )
            segs.append((s2, tb, t_end))
            bounce = (tb, pb, vin, vout)
    t = np.arange(0.0, t_end, 1.0 / rate)
    Y = np.empty((t.size, 6))
    for sol, a, b in segs:
        m = (t >= a) & (t <= b)
        Y[m] = sol.sol(t[m]).T
    if bounce is None and s1.status == 1:
        t = t[t <= s1.t[-1]]
        Y = Y[: t.size]
    return t, Y[:, :3], Y[:, 3:], bounce


def camera(t, pos, fps=120.0, sigma=0.003, rng=None):
    """Noisy frames at ``fps`` by interpolating the true track."""
    rng = rng or np.random.default_rng(0)
    tf = np.arange(t[0], t[-1], 1.0 / fps)
    p = np.stack([np.interp(tf, t, pos[:, k]) for k in range(3)], axis=1)
    return tf, p + rng.normal(0.0, sigma, p.shape)


def serve(rng, speed=(4.4, 8.3), angle_deg=(3.2, 20.9)):
    """A paper-like serve from behind the opponent's end towards the robot."""
    sp = rng.uniform(*speed)
    el = np.deg2rad(rng.uniform(*angle_deg))
    az = rng.uniform(-0.08, 0.08)
    pos = np.array([-1.6, rng.uniform(-0.3, 0.3), rng.uniform(0.15, 0.35)])
    vel = sp * np.array([np.cos(el) * np.cos(az), np.cos(el) * np.sin(az), -np.sin(el) * 0 + np.sin(el)])
    return pos, vel


_CACHE: dict = {}


def world_dataset(n: int = 40, preset: str = "paper", seed: int = 7):
    """A small dataset collected from the project's world (cached per process)."""
    key = (n, preset, seed)
    if key not in _CACHE:
        from pingpong_env.world.dataset import collect

        _CACHE[key] = collect(n, preset, seed)
    return _CACHE[key]
