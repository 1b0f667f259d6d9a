"""The interface every trajectory predictor offers, so the environment can swap them.

A predictor is fed camera frames one at a time with :meth:`TrajectoryPredictor.update` and asked for the
predicted bounce and hit-plane state with :meth:`TrajectoryPredictor.predict`. Times are on the caller's
clock (seconds), positions in the world frame (metres): origin at the centre of the table surface, z up,
x towards the robot's end (x = +1.37 m), y across.
"""

from __future__ import annotations

import abc
import math
from dataclasses import dataclass, field

import numpy as np

#: Hit plane: where the robot hits the ball, x = 1.5 m, 0.13 m behind the robot's end line x = +1.37 [m].
DEFAULT_HIT_PLANE_X = 1.5


@dataclass(frozen=True)
class BouncePrediction:
    """Predicted table contact: time [s], ball-centre position [m], velocity just before/after [m/s]."""

    t: float
    pos: np.ndarray
    vel_in: np.ndarray
    vel_out: np.ndarray


@dataclass(frozen=True)
class HitPrediction:
    """Predicted crossing of the hit plane x = hit_plane_x: time [s], position [m], velocity [m/s] and, from a
    predictor with a spin model, the spin there [rad/s] (world frame; after the predicted bounce's rebound)."""

    t: float
    pos: np.ndarray
    vel: np.ndarray
    spin: np.ndarray | None = None


@dataclass(frozen=True)
class Prediction:
    """A predictor's answer.

    ``ready`` is False until enough frames have arrived (then ``bounce`` and ``hit`` are None and ``reason``
    says why). ``bounce`` is None when no table contact is ahead (already bounced, or the ball misses the
    table: its centre comes down to table height over one ball radius beyond an edge, ``flight.BOUNCE_EDGE_MARGIN``);
    ``hit`` is None when the ball is not predicted to reach the hit plane (``reason`` says so).
    ``params`` are the model parameters used (names depend on the method). ``spin`` [rad/s] (3,) is the estimated
    spin in the world frame and ``spin_sd`` (3,) its standard deviation, NaN for a component the frames do not
    reveal (the spin about the direction of flight bends nothing); both None for a predictor without a spin model.
    """

    ready: bool
    bounce: BouncePrediction | None = None
    hit: HitPrediction | None = None
    params: dict[str, float] = field(default_factory=dict)
    reason: str = ""
    spin: np.ndarray | None = None
    spin_sd: np.ndarray | None = None


def check_frame(t: float, xyz, last_t: float | None) -> tuple[float, tuple[float, float, float] | None]:
    """Validate one frame: time t [s] (finite, after ``last_t``) and position xyz (3 numbers [m]); returns (t, xyz,
    or None for a dropped frame: a NaN/inf coordinate). ValueError for a bad time or shape."""
    try:
        t = float(t)
    except (TypeError, ValueError) as exc:
        raise ValueError(f"frame time must be a number [s], got {t!r}") from exc
    if not math.isfinite(t):
        raise ValueError(f"frame time must be finite [s], got {t}")
    if last_t is not None and not t > last_t:
        raise ValueError(f"frame timestamps must strictly increase: got t={t!r} s after t={last_t!r} s")
    try:
        if isinstance(xyz, np.ndarray):
            vals = xyz.astype(float).ravel().tolist()
        else:
            vals = [float(v) for v in xyz]
    except (TypeError, ValueError) as exc:
        raise ValueError(f"frame position must be 3 numbers (x, y, z) [m], got {xyz!r}") from exc
    if len(vals) != 3:
        raise ValueError(f"frame position must be 3 numbers (x, y, z) [m], got {len(vals)} values")
    x, y, z = vals
    if not (math.isfinite(x) and math.isfinite(y) and math.isfinite(z)):
        return t, None
    return t, (x, y, z)


class TrajectoryPredictor(abc.ABC):
    """The base class of every predictor: :meth:`update` (t, xyz) / :meth:`predict` / :meth:`reset`, so the
    environment can swap them (:func:`predictor.make_predictor` builds one by name).

    It also holds the frame bookkeeping every method shares: validation and strictly increasing time
    (:func:`check_frame`), the count of dropped frames ``n_dropped``, the checks of the hit plane and the minimum
    frame count, and (for the methods that fit the frames themselves) the kept frames ``_t``, ``_p``.
    """

    #: x of the hit plane [m], in (0, 4]
    hit_plane_x: float

    @abc.abstractmethod
    def reset(self) -> None:
        """Forget the current ball; the next update starts a new trajectory."""

    @abc.abstractmethod
    def update(self, t: float, xyz: np.ndarray) -> None:
        """Feed one frame: time [s] (strictly increasing) and position (3,) [m]; NaN/inf = dropped frame."""

    @abc.abstractmethod
    def predict(self) -> Prediction:
        """Predict the bounce and the hit-plane state from the frames so far."""

    @staticmethod
    def _checked_hit_plane(hit_plane_x: float) -> float:
        """hit_plane_x as a float; ValueError unless it is in (0, 4] m."""
        x = float(hit_plane_x)
        if not (math.isfinite(x) and 0.0 < x <= 4.0):
            raise ValueError(f"hit_plane_x must be in (0, 4] m (robot's end line at x=+1.37), got {x}")
        return x

    @staticmethod
    def _checked_min_frames(min_frames: int) -> int:
        """min_frames as an int; ValueError unless it is >= 3."""
        if int(min_frames) < 3:
            raise ValueError(f"min_frames must be >= 3, got {min_frames}")
        return int(min_frames)

    def _reset_frames(self) -> None:
        self._last_t: float | None = None
        self.n_dropped = 0

    def _accept(self, t: float, xyz) -> tuple[float, tuple[float, float, float] | None]:
        """(t, xyz), or (t, None) for a dropped frame (counted); ValueError for bad time or shape."""
        t, z = check_frame(t, xyz, self._last_t)
        self._last_t = t
        if z is None:
            self.n_dropped += 1
        return t, z

    def _reset_buffer(self) -> None:
        """Forget the kept frames (for the predictors that fit the frames themselves) and the time check."""
        self._t: list[float] = []
        self._p: list[tuple[float, float, float]] = []
        self._reset_frames()

    def _keep(self, t: float, xyz) -> bool:
        """:meth:`_accept` a frame and keep it in ``_t``, ``_p``; False for a dropped frame."""
        t, z = self._accept(t, xyz)
        if z is None:
            return False
        self._t.append(t)
        self._p.append(z)
        return True
