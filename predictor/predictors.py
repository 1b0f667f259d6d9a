"""Moved to :mod:`predictor.methods.paper` (ModelPredictor, AdaptConfig, predict_from_state) and
:mod:`predictor.methods.poly` (PolyPredictor, PolyConfig).

``predictor.predictors`` stays importable until 0.3.0: each name looked up here warns (FutureWarning) with its new
module.
"""

from .compat import moved_module

__getattr__ = moved_module(
    "predictor.predictors", "predictor.methods.paper", "predictor.methods.poly", "predictor.methods.base"
)
