"""Moved to :mod:`predictor.methods.adaptive` (SpinPredictor, the method ``adaptive``).

``predictor.spinpredictor`` stays importable until 0.3.0: each name looked up here warns (FutureWarning) with its new
module.
"""

from .compat import moved_module

__getattr__ = moved_module("predictor.spinpredictor", "predictor.methods.adaptive")
