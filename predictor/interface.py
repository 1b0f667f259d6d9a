"""The interface every trajectory predictor offers, so the environment can swap them.

A predictor is fed camera frames one at a time with :meth:`TrajectoryPredictor.update` and asked for the
predicted bounce and hit-plane state with :meth:`TrajectoryPredictor.predict`. Times are on the caller's
clock (seconds), positions in the world frame (metres): origin at the centre of the table surface, z up,
x towards the robot's end (x = +1.37 m), y across.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Protocol, runtime_checkable

import numpy as np

# Hit plane: where the robot hits the ball, x = 1.5 m, 0.13 m behind the robot's end line x = +1.37 [m]
# (measured: the scripted stroke returns more paper serves here than at 1.6 m, where more balls have dropped
# below table height and clip the end edge on the way back).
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


@runtime_checkable
class TrajectoryPredictor(Protocol):
    """update(t, xyz) / predict() / reset(): the one interface of all predictors."""

    hit_plane_x: float

    def reset(self) -> None:
        """Forget the current ball; the next update starts a new trajectory."""

    def update(self, t: float, xyz: np.ndarray) -> None:
        """Feed one frame: time [s] (strictly increasing) and position (3,) [m]; NaN/inf = dropped frame."""

    def predict(self) -> Prediction:
        """Predict the bounce and the hit-plane state from the frames so far."""
