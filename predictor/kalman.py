"""Moved to :mod:`predictor.filters.kalman` (the paper's per-axis Kalman filter).

``predictor.kalman`` stays importable until 0.3.0: each name looked up here warns (FutureWarning) with its new
module.
"""

from .compat import moved_module

__getattr__ = moved_module("predictor.kalman", "predictor.filters.kalman")
