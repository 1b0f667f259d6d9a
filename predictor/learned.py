"""Moved to :mod:`predictor.methods.learned` (the learned predictor, its model file and its training).

``predictor.learned`` stays importable until 0.3.0: each name looked up here warns (FutureWarning) with its new
module.
"""

from .compat import moved_module

__getattr__ = moved_module("predictor.learned", "predictor.methods.learned")
