"""What the predictors on a fitted model share: :class:`ModelBasedPredictor` (the model, its parameter bounds and
stacked maps) and :func:`stacked_map_step`, one query of the three maps (section 4, steps 1-5).

The frame bookkeeping every predictor shares is in the base class :class:`predictor.interface.TrajectoryPredictor`.
"""

from __future__ import annotations

import math

import numpy as np

from ..constants import BALL_RADIUS
from ..flight import collision_time_scalar, propagate_scalar
from ..interface import TrajectoryPredictor
from ..model import PredictorModel, stack_maps

#: ``Prediction.reason`` when the ball is not predicted to come down to the table's height
NO_BOUNCE_REASON = "no bounce: the ball does not reach the table height"


def off_table_reason(x: float, y: float, margin: float) -> str:
    """``Prediction.reason`` when the ball reaches the table's height at (x, y) [m], over ``margin`` [m] beyond an
    edge of the table."""
    return (
        f"no bounce: the ball misses the table (reaches table height at x={x:.3f}, y={y:.3f} m, over {margin} m "
        "beyond an edge); no hit"
    )


class ModelBasedPredictor(TrajectoryPredictor):
    """What the predictors on a fitted model (:class:`predictor.model.PredictorModel`) share, the paper's
    (:class:`predictor.methods.paper.ModelPredictor`) and the spin-aware one
    (:class:`predictor.methods.adaptive.SpinPredictor`): the model, the checks of their arguments, the parameter
    bounds and stacked maps, and the filter's outlier count."""

    def _init_model(self, model: PredictorModel, adaptive: bool, hit_plane_x: float, min_frames: int) -> None:
        """Check and keep the model and the arguments; ValueError for adaptive on a model without maps, a hit plane
        outside (0, 4] m or min_frames < 3."""
        if adaptive and not model.adaptive:
            raise ValueError(
                "adaptive prediction needs a model with trained maps; this model has none "
                "(train one with `pingpong fit-predictor`, or use method='fixed')"
            )
        self.hit_plane_x = self._checked_hit_plane(hit_plane_x)
        self.min_frames = self._checked_min_frames(min_frames)
        self.model = model
        self.adaptive = bool(adaptive)
        self.virtual_plane_x = float(model.virtual_plane_x)
        if model.param_lo is not None:
            self._lo, self._hi = model.param_lo.tolist(), model.param_hi.tolist()
        else:
            self._lo, self._hi = None, None
        self._stack = stack_maps(model.maps) if model.maps is not None else None

    @property
    def n_outliers(self) -> int:
        """Frames the filter gated as outliers since the last reset."""
        return self.filter.n_outliers

    def _clip(self, v: list[float]) -> list[float]:
        """Parameters clipped to the model's bounds (unchanged without bounds)."""
        if self._lo is None:
            return v
        return [min(max(x, lo), hi) for x, lo, hi in zip(v, self._lo, self._hi)]


def stacked_map_step(stack: tuple, cur: list[float], sv: list[float], vv: list[float]) -> list[float] | None:
    """One Jacobi step of section 4's steps 1-5 with the maps stacked block-diagonally (one numpy pass): from the
    state (sv, vv) at the virtual plane to the bounce with the current parameters ``cur`` (ModelParams.NAMES
    order), then all three maps at once. None when that flight does not reach the table."""
    tc = collision_time_scalar(sv[2], vv[2], cur[1], cur[2], BALL_RADIUS)
    if math.isnan(tc):
        return None
    _, vin = propagate_scalar(sv, vv, (cur[0], cur[1], cur[2]), tc)
    vout = [vin[0] * cur[6], vin[1] * cur[6], vin[2] * cur[7]]  # (20)
    x = np.array([sv[1], sv[2], vv[0], vv[1], vv[2], *vin, *vout])
    return (np.tanh(x @ stack[0] + stack[1]) @ stack[2] + stack[3]).tolist()
