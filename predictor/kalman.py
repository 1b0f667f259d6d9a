"""Moved to :mod:`predictor.filters.kalman` (the paper's per-axis Kalman filter).

``predictor.kalman`` stays importable until 0.3.0: each name looked up here warns (FutureWarning) with its new
module.
"""

from __future__ import annotations

import importlib
from typing import Any

from .compat import warn_renamed

_MODULES = ("predictor.filters.kalman",)


def __getattr__(name: str) -> Any:
    if name.startswith("__"):
        raise AttributeError(name)
    for mod in _MODULES:
        m = importlib.import_module(mod)
        if hasattr(m, name):
            warn_renamed("name", f"predictor.kalman.{name}", f"{mod}.{name}")
            return getattr(m, name)
    raise AttributeError(f"module 'predictor.kalman' has no attribute {name!r} (it moved to predictor.filters.kalman)")
