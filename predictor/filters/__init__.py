"""The state estimators, one module each: :mod:`.kalman` (the paper's per-axis Kalman filter, section 5.1, eqs
(21)-(23)), :mod:`.spin` (the spin EKF: the paper's flight model with the spin and a drag offset in the state) and
:mod:`.physics` (the spin EKF on the aerodynamic model, for the physics baseline)."""

from __future__ import annotations

from .kalman import FILTER_PRESETS, BallFilter, FilterConfig
from .physics import PhysicsFilter
from .spin import SpinFilter, SpinFilterConfig

__all__ = ["FILTER_PRESETS", "BallFilter", "FilterConfig", "PhysicsFilter", "SpinFilter", "SpinFilterConfig"]
