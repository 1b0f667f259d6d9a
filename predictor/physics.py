"""Moved to :mod:`predictor.methods.physics` (PhysicsPredictor) and :mod:`predictor.filters.physics`
(PhysicsFilter).

``predictor.physics`` stays importable until 0.3.0: each name looked up here warns (FutureWarning) with its new
module.
"""

from .compat import moved_module

__getattr__ = moved_module("predictor.physics", "predictor.methods.physics", "predictor.filters.physics")
