"""Moved to :mod:`predictor.methods.paper` (ModelPredictor, AdaptConfig, predict_from_state) and
:mod:`predictor.methods.poly` (PolyPredictor, PolyConfig).

``predictor.predictors`` stays importable until 0.3.0: each name looked up here warns (FutureWarning) with its new
module.
"""

from __future__ import annotations

import importlib
from typing import Any

from .compat import warn_renamed

_MODULES = ("predictor.methods.paper", "predictor.methods.poly", "predictor.methods.base")


def __getattr__(name: str) -> Any:
    if name.startswith("__"):
        raise AttributeError(name)
    for mod in _MODULES:
        m = importlib.import_module(mod)
        if hasattr(m, name):
            warn_renamed("name", f"predictor.predictors.{name}", f"{mod}.{name}")
            return getattr(m, name)
    raise AttributeError(
        f"module 'predictor.predictors' has no attribute {name!r} (it moved to predictor.methods.paper)"
    )
