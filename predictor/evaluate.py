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
from typing import Any, Callable, Sequence

import numpy as np

from .interface import Prediction


def feed_and_predict(pred, t: np.ndarray, pos: np.ndarray, t_until: float) -> Prediction:
    """Reset ``pred``, feed frames with t <= t_until, return its prediction."""
    pred.reset()
    for tt, pp in zip(t, pos):
        if tt > t_until:
            break
        pred.update(float(tt), pp)
    return pred.predict()


def stats(err: np.ndarray) -> dict[str, Any]:
    """{"mean_mm": [..], "var_mm": [..], "n": ..., "n_failed": ...} from absolute errors (n, k) [m] (NaN = failed)."""
    err = np.asarray(err, dtype=float)
    ok = np.all(np.isfinite(err), axis=1)
    e = np.abs(err[ok]) * 1000.0
    if len(e) == 0:
        return {"mean_mm": [math.nan] * err.shape[1], "var_mm": [math.nan] * err.shape[1], "n": 0, "n_failed": int((~ok).sum())}
    return {"mean_mm": e.mean(0).round(3).tolist(), "var_mm": e.std(0).round(3).tolist(), "n": int(ok.sum()),
            "n_failed": int((~ok).sum())}


def errors_at(make: Callable[[], Any], frames: Sequence[tuple[np.ndarray, np.ndarray]], t_until: Sequence[float],
              bounce_true: np.ndarray, hit_true: np.ndarray | None = None) -> dict[str, np.ndarray]:
    """Signed errors per trajectory: bounce (n, 2) [x, y], hit (n, 2) [y, z] (NaN where no prediction)."""
    pred = make()
    eb = np.full((len(frames), 2), np.nan)
    eh = np.full((len(frames), 2), np.nan)
    for i, ((t, p), tu) in enumerate(zip(frames, t_until)):
        if not np.isfinite(tu):
            continue
        pr = feed_and_predict(pred, t, p, tu)
        if pr.bounce is not None and np.all(np.isfinite(bounce_true[i])):
            eb[i] = pr.bounce.pos[:2] - bounce_true[i][:2]
        if hit_true is not None and pr.hit is not None and np.all(np.isfinite(hit_true[i])):
            eh[i] = pr.hit.pos[1:3] - hit_true[i][1:3]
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
        out.append({"t": float(tt), "ready": pr.ready,
                    "bounce": None if pr.bounce is None else pr.bounce.pos.tolist(),
                    "hit": None if pr.hit is None else pr.hit.pos.tolist(), "params": pr.params})
    return out


def real_bounce(t: np.ndarray, pos: np.ndarray, k: int, n_fit: int = 6,
                z_contact: float = 0.02) -> tuple[float, np.ndarray] | None:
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
