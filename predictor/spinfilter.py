"""Moved to :mod:`predictor.filters.spin` (the spin EKF).

``predictor.spinfilter`` stays importable until 0.3.0: each name looked up here warns (FutureWarning) with its new
module.
"""

from .compat import moved_module

__getattr__ = moved_module("predictor.spinfilter", "predictor.filters.spin")
