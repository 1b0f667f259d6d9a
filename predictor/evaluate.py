"""Error statistics of the predictors on recorded flights (the paper's Tables 2 and 4, Figs 5-7).

Pure numpy: the caller supplies camera frames and the true events (from a simulated dataset or real data).
A prediction "at the virtual plane" feeds the frames captured up to the moment the true ball crosses the
virtual plane and asks once. Errors are absolute per axis in mm: bounce point (x, y), hit point (y, z) (the two
axes in the hit plane x = const). ``mean_mm`` is the mean absolute error; ``var_mm`` is the paper's "variance"
column, which the paper prints in mm: we give the standard deviation of the absolute error (the square root of
the variance) so that units match.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from .interface import Prediction


@dataclass(frozen=True)
class BatchFit:
    """A method that fits a ball's seen frames at once instead of filtering them frame by frame (for
    :func:`errors_at` and :func:`real_errors` in place of a predictor factory): ``predict(t, pos)`` -> (bounce
    position (3,) or None, hit-plane position (3,) or None) [m] from the frames (t, pos) seen so far."""

    predict: Callable[[np.ndarray, np.ndarray], tuple[np.ndarray | None, np.ndarray | None]]


def feed_and_predict(pred, t: np.ndarray, pos: np.ndarray, t_until: float) -> Prediction:
    """Reset ``pred``, feed frames with t <= t_until, return its prediction."""
    pred.reset()
    for tt, pp in zip(t, pos):
        if tt > t_until:
            break
        pred.update(float(tt), pp)
    return pred.predict()


def stats(err: np.ndarray) -> dict[str, Any]:
    """{"mean_mm": [..], "var_mm": [..], "median_mm": [..], "n": ..., "n_failed": ...} from absolute errors (n, k)
    [m] (NaN = failed); ``median_mm`` is the median absolute error per axis."""
    err = np.asarray(err, dtype=float)
    ok = np.all(np.isfinite(err), axis=1)
    e = np.abs(err[ok]) * 1000.0
    if len(e) == 0:
        return {
            "mean_mm": [math.nan] * err.shape[1],
            "var_mm": [math.nan] * err.shape[1],
            "median_mm": [math.nan] * err.shape[1],
            "n": 0,
            "n_failed": int((~ok).sum()),
        }
    return {
        "mean_mm": e.mean(0).round(3).tolist(),
        "var_mm": e.std(0).round(3).tolist(),
        "median_mm": np.median(e, 0).round(3).tolist(),
        "n": int(ok.sum()),
        "n_failed": int((~ok).sum()),
    }


def errors_at(
    make: Callable[[], Any] | BatchFit,
    frames: Sequence[tuple[np.ndarray, np.ndarray]],
    t_until: Sequence[float],
    bounce_true: np.ndarray,
    hit_true: np.ndarray | None = None,
) -> dict[str, np.ndarray]:
    """Signed errors per trajectory: bounce (n, 2) [x, y], hit (n, 2) [y, z] (NaN where no prediction), of a
    predictor (``make``: its factory) or a :class:`BatchFit` fed the frames with t <= t_until."""
    pred = None if isinstance(make, BatchFit) else make()
    eb = np.full((len(frames), 2), np.nan)
    eh = np.full((len(frames), 2), np.nan)
    for i, ((t, p), tu) in enumerate(zip(frames, t_until)):
        if not np.isfinite(tu):
            continue
        if pred is None:
            seen = np.asarray(t) <= tu
            bounce, hit = make.predict(np.asarray(t)[seen], np.asarray(p)[seen])
        else:
            pr = feed_and_predict(pred, t, p, tu)
            bounce = None if pr.bounce is None else pr.bounce.pos
            hit = None if pr.hit is None else pr.hit.pos
        if bounce is not None and np.all(np.isfinite(bounce_true[i])):
            eb[i] = bounce[:2] - bounce_true[i][:2]
        if hit_true is not None and hit is not None and np.all(np.isfinite(hit_true[i])):
            eh[i] = hit[1:3] - hit_true[i][1:3]
    return {"bounce": eb, "hit": eh}


def successive(make: Callable[[], Any], t: np.ndarray, pos: np.ndarray, t_stop: float) -> list[dict[str, Any]]:
    """Fig. 6: the prediction after each frame up to t_stop: frame time, bounce point and params."""
    pred = make()
    pred.reset()
    out = []
    for tt, pp in zip(t, pos):
        if tt > t_stop:
            break
        pred.update(float(tt), pp)
        pr = pred.predict()
        out.append(
            {
                "t": float(tt),
                "ready": pr.ready,
                "bounce": None if pr.bounce is None else pr.bounce.pos.tolist(),
                "hit": None if pr.hit is None else pr.hit.pos.tolist(),
                "params": pr.params,
            }
        )
    return out


def real_bounce(
    t: np.ndarray, pos: np.ndarray, k: int, n_fit: int = 6, z_contact: float = 0.02
) -> tuple[float, np.ndarray] | None:
    """Bounce time and point of a real recording around its lowest frame k: intersect quadratic fits of the
    n_fit frames before and after the contact (z) and take x, y from the pre-contact fits (x quadratic, y
    linear). None when there are too few frames or the fits meet more than 15 mm from ``z_contact`` [m]."""
    if k < n_fit or k + n_fit >= len(t):
        return None
    a = slice(k - n_fit, k)  # the lowest frame may lie on either side; leave it out
    b = slice(k + 1, k + 1 + n_fit)
    ta, tb = t[a], t[b]
    ca = np.polyfit(ta, pos[a, 2], 2)
    cb = np.polyfit(tb, pos[b, 2], 2)
    roots = np.roots(ca - cb)
    roots = roots[np.isreal(roots)].real
    roots = roots[(roots > ta[0]) & (roots < tb[-1])]
    if len(roots) == 0:
        return None
    tc = float(roots[np.argmin(np.abs(roots - t[k]))])
    cx = np.polyfit(ta, pos[a, 0], 2)
    cy = np.polyfit(ta, pos[a, 1], 1)
    p = np.array([np.polyval(cx, tc), np.polyval(cy, tc), np.polyval(ca, tc)])
    if abs(p[2] - z_contact) > 0.015:
        return None  # not a clean table contact (the fits meet far from the ball-centre contact height)
    return tc, p


# ---- real recorded balls: the protocol of the "predictor on real balls" figures -------------------------------
#: Fraction of the frames before the lowest frame that a predictor sees, and the frames the true bounce is fitted on.
REAL_SEEN_FRACTION = 0.6
REAL_FIT_FRAMES = 6


def lowest_frame(z: np.ndarray, z_max: float = 0.06) -> int | None:
    """Index of the lowest frame of the first table bounce: the first local minimum of z below ``z_max`` [m] that
    the next two frames rise from (a clear bounce), or None."""
    for i in range(REAL_FIT_FRAMES, len(z) - 2):
        if z[i] < z_max and z[i] <= z[i - 1] and z[i] < z[i + 1] < z[i + 2]:
            return i
    return None


def contact_time(t: np.ndarray, pos: np.ndarray, sl: slice, k: int, z_contact: float = 0.02) -> float | None:
    """When a quadratic fit of z over the frames ``sl`` reaches the contact height ``z_contact`` [m]: the time [s]
    relative to frame k (the root nearest it), or None when it does not within two frame intervals of frame k."""
    tt = t[sl] - t[k]
    roots = np.roots(np.polyfit(tt, pos[sl, 2], 2) - [0.0, 0.0, z_contact])
    roots = roots[np.abs(np.imag(roots)) < 1e-12].real
    if len(roots) == 0:
        return None
    tc = float(roots[np.argmin(np.abs(roots))])
    return None if abs(tc) > 2.0 * (t[k + 1] - t[k - 1]) else tc


def real_protocol(t: np.ndarray, pos: np.ndarray, z_contact: float = 0.02) -> tuple[float, np.ndarray] | None:
    """For one recorded ball (world frame, t strictly increasing): the time up to which a predictor may see frames
    (the first :data:`REAL_SEEN_FRACTION` of the frames before the lowest frame) and the true bounce point (x, y):
    where quadratic fits of the :data:`REAL_FIT_FRAMES` frames before the lowest frame reach the contact height
    ``z_contact`` [m] (the root nearest the lowest frame). None without a clear bounce, or when the fit does not
    reach the contact height within two frame intervals of the lowest frame."""
    t = np.asarray(t, float)
    pos = np.asarray(pos, float)
    k = lowest_frame(pos[:, 2])
    if k is None:
        return None
    sl = slice(k - REAL_FIT_FRAMES, k)
    tc = contact_time(t, pos, sl, k, z_contact)
    if tc is None:
        return None
    tt = t[sl] - t[k]
    xy = np.array([np.polyval(np.polyfit(tt, pos[sl, i], 2), tc) for i in (0, 1)])
    n_seen = int(REAL_SEEN_FRACTION * k)
    return float(t[n_seen - 1]), xy


def naive_fit_bounce(t: np.ndarray, pos: np.ndarray) -> np.ndarray | None:
    """The naive baseline: the paper's flight model (9)-(12) fitted per axis to the frames by least squares (x and
    y share p_x; no filter, no maps, no spin), then its table contact (24). Returns the bounce point (x, y) or
    None."""
    from scipy.optimize import least_squares

    from .flight import collision_time, propagate

    t = np.asarray(t, float) - float(t[-1])
    pos = np.asarray(pos, float)
    if len(t) < 6:
        return None
    A = np.stack([np.ones_like(t), t, t**2], axis=1)
    c, *_ = np.linalg.lstsq(A, pos, rcond=None)

    def model(q: np.ndarray) -> np.ndarray:
        return propagate(q[0:3], q[3:6], (q[6], q[7], q[8]), t)[0]

    q0 = np.concatenate([c[0], c[1], [-0.7, -0.7, -9.7]])
    sol = least_squares(lambda q: (model(q) - pos).ravel(), q0, x_scale=[0.01] * 3 + [0.1] * 3 + [0.1, 0.1, 0.5])
    q = sol.x
    tc = float(collision_time(q[2], q[5], q[7], q[8]))
    if not np.isfinite(tc):
        return None
    pc, _ = propagate(q[0:3], q[3:6], (q[6], q[7], q[8]), tc)
    return np.asarray(pc)[:2]


def real_errors(
    make: Callable[[], Any] | BatchFit | None, balls: Sequence[tuple[np.ndarray, np.ndarray]]
) -> np.ndarray:
    """Signed bounce errors (n, 2) [m] (predicted minus true, x and y; NaN where no prediction or no clear
    bounce) of a predictor (``make``: its factory; a :class:`BatchFit`; None: :func:`naive_fit_bounce`) on
    recorded balls (t, pos) under :func:`real_protocol`."""
    out = np.full((len(balls), 2), np.nan)
    pred = make() if make is not None and not isinstance(make, BatchFit) else None
    for i, (t, p) in enumerate(balls):
        proto = real_protocol(t, p)
        if proto is None:
            continue
        t_until, xy = proto
        if pred is None:
            seen = np.asarray(t) <= t_until
            ts, ps = np.asarray(t)[seen], np.asarray(p)[seen]
            b = naive_fit_bounce(ts, ps) if make is None else make.predict(ts, ps)[0]
            if b is not None:
                out[i] = b[:2] - xy
            continue
        pr = feed_and_predict(pred, t, p, t_until)
        if pr.bounce is not None:
            out[i] = pr.bounce.pos[:2] - xy
    return out


def real_stats(err: np.ndarray, clear: np.ndarray) -> dict[str, Any]:
    """Median 2-D error, mean |ex|, |ey| [mm] and failures (no prediction) over the balls with a clear bounce."""
    e = np.asarray(err, float)[np.asarray(clear, bool)]
    ok = np.all(np.isfinite(e), axis=1)
    d = np.linalg.norm(e[ok], axis=1) * 1000.0
    return {
        "n": int(len(e)),
        "failed": int((~ok).sum()),
        "median_2d_mm": float(np.median(d)) if len(d) else math.nan,
        "mean_abs_mm": (np.abs(e[ok]).mean(axis=0) * 1000.0).round(3).tolist() if len(d) else [math.nan] * 2,
    }


def real_table(
    makers: dict[str, Callable[[], Any] | None], balls: Sequence[tuple[np.ndarray, np.ndarray]], labels: Sequence[str]
) -> dict[str, Any]:
    """The real-ball protocol per method and per set: {method: {"all": stats, label: stats, ...}} with
    :func:`real_stats` over the balls that have a clear bounce (:func:`real_protocol`); ``makers`` maps a method
    name to a predictor factory, a :class:`BatchFit` or None (:func:`naive_fit_bounce`); ``labels`` gives each
    ball's set (e.g. its spin)."""
    labels = np.asarray(labels, dtype=object)
    clear = np.array([real_protocol(t, p) is not None for t, p in balls], dtype=bool)
    out: dict[str, Any] = {}
    for name, make in makers.items():
        err = real_errors(make, balls)
        out[name] = {"all": real_stats(err, clear)}
        for lab in sorted(set(labels.tolist())):
            out[name][str(lab)] = real_stats(err, clear & (labels == lab))
    return out


def spin_errors(
    pred,
    frames: Sequence[tuple[np.ndarray, np.ndarray]],
    t_until: Sequence[float],
    spin_true: np.ndarray,
    vel_true: np.ndarray,
) -> np.ndarray:
    """The spin estimate against the truth, per trajectory (n, 2) [rad/s]: the error of the estimated spin's part
    across the true velocity (the part the flight reveals) and that part's true magnitude; NaN where the predictor
    gives no spin. ``pred``: a predictor with a spin estimate (``Prediction.spin``); ``spin_true``, ``vel_true``
    (n, 3): the true spin and velocity at ``t_until``."""
    out = np.full((len(frames), 2), np.nan)
    for i, ((t, p), tu) in enumerate(zip(frames, t_until)):
        if not np.isfinite(tu):
            continue
        pr = feed_and_predict(pred, t, p, tu)
        v = np.asarray(vel_true[i], float)
        u = v / np.linalg.norm(v)
        w = np.asarray(spin_true[i], float)
        w_perp = w - (w @ u) * u
        out[i, 1] = np.linalg.norm(w_perp)
        if pr.spin is not None:
            we = np.asarray(pr.spin, float)
            out[i, 0] = np.linalg.norm(we - (we @ u) * u - w_perp)
    return out


def spin_stats(e: np.ndarray, small: float = 30.0, rel: float = 0.2) -> dict[str, Any]:
    """Summary of :func:`spin_errors`: median error [rad/s], median true magnitude, the median relative error over
    the balls spinning at >= ``small`` rad/s across the flight, and the fraction of balls within
    max(``rel`` x magnitude, ``small``)."""
    e = np.asarray(e, float)
    ok = np.isfinite(e[:, 0])
    err, mag = e[ok, 0], e[ok, 1]
    big = mag >= small
    within = err <= np.maximum(rel * mag, small)
    return {
        "n": int(ok.sum()),
        "median_err_rad_s": float(np.median(err)) if ok.any() else math.nan,
        "median_spin_rad_s": float(np.median(mag)) if ok.any() else math.nan,
        "median_rel_err": float(np.median(err[big] / mag[big])) if big.any() else math.nan,
        "n_spinning": int(big.sum()),
        "within": float(within.mean()) if ok.any() else math.nan,
    }
