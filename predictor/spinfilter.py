"""Moved to :mod:`predictor.filters.spin` (the spin EKF).

``predictor.spinfilter`` stays importable until 0.3.0: each name looked up here warns (FutureWarning) with its new
module.
"""

from __future__ import annotations

import importlib
from typing import Any

from .compat import warn_renamed

_MODULES = ("predictor.filters.spin",)


def __getattr__(name: str) -> Any:
    if name.startswith("__"):
        raise AttributeError(name)
    for mod in _MODULES:
        m = importlib.import_module(mod)
        if hasattr(m, name):
            warn_renamed("name", f"predictor.spinfilter.{name}", f"{mod}.{name}")
            return getattr(m, name)
    raise AttributeError(
        f"module 'predictor.spinfilter' has no attribute {name!r} (it moved to predictor.filters.spin)"
    )
