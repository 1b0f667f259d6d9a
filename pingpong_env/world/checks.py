"""Field checks of the configuration dataclasses: each raises ValueError naming the field and the accepted values.

A number must be a finite real number (int, float or a NumPy scalar; not a bool, a string or None) inside its
bounds: :func:`check_real` (NaN, which fails every comparison, and a string, which makes a comparison raise
TypeError, are both refused with the same clear message). Tuples of numbers: :func:`check_reals`; integers:
:func:`check_int`; flags: :func:`check_bool`.
"""

from __future__ import annotations

import math
import numbers
from typing import Any

import numpy as np


def is_real(v: Any) -> bool:
    """True for a real number (int, float, NumPy scalar), False for a bool, a string, None, an array, ..."""
    return isinstance(v, numbers.Real) and not isinstance(v, (bool, np.bool_))


def interval(lo: float, hi: float, lo_open: bool = False, hi_open: bool = False) -> str:
    """The interval as text, e.g. ``[0, 1)``; infinite ends are written ``-inf`` / ``inf``."""
    return f"{'(' if lo_open or lo == -math.inf else '['}{lo:g}, {hi:g}{')' if hi_open or hi == math.inf else ']'}"


def check_real(
    value: Any,
    name: str,
    lo: float = -math.inf,
    hi: float = math.inf,
    *,
    lo_open: bool = False,
    hi_open: bool = False,
    unit: str = "",
) -> float:
    """``value`` as a float if it is a finite real number in the interval (lo, hi with open or closed ends), else
    ValueError "``name`` must be in [lo, hi] ``unit`` (a finite number), got ...". Infinite bounds mean unbounded
    (the value must still be finite)."""
    ok = is_real(value) and math.isfinite(float(value))
    if ok:
        v = float(value)
        ok = (v > lo if lo_open else v >= lo) and (v < hi if hi_open else v <= hi)
    if not ok:
        unit_txt = f" {unit}" if unit else ""
        if lo == -math.inf and hi == math.inf:
            raise ValueError(f"{name} must be a finite number{unit_txt}, got {value!r}")
        raise ValueError(
            f"{name} must be in {interval(lo, hi, lo_open, hi_open)}{unit_txt} (a finite number), got {value!r}"
        )
    return float(value)


def check_reals(value: Any, name: str, n: int, unit: str = "") -> tuple[float, ...]:
    """``value`` as a tuple of n finite floats if it is a sequence of n real numbers, else ValueError naming the
    field and the expected length."""
    items = None
    if not isinstance(value, (str, bytes)):
        try:
            items = list(value)
        except TypeError:
            items = None
    if items is None or len(items) != n or not all(is_real(v) and math.isfinite(float(v)) for v in items):
        unit_txt = f" [{unit}]" if unit else ""
        raise ValueError(f"{name} must be {n} finite numbers{unit_txt}, got {value!r}")
    return tuple(float(v) for v in items)


def check_int(value: Any, name: str, lo: int, hi: int | None = None) -> int:
    """``value`` if it is an integer (int or NumPy integer, not a bool) in [lo, hi] (hi None: unbounded), else
    ValueError naming the field and the range."""
    ok = isinstance(value, (int, np.integer)) and not isinstance(value, (bool, np.bool_))
    if ok:
        ok = lo <= int(value) and (hi is None or int(value) <= hi)
    if not ok:
        rng = f">= {lo}" if hi is None else f"in [{lo}, {hi}]"
        raise ValueError(f"{name} must be an integer {rng}, got {value!r}")
    return int(value)


def check_bool(value: Any, name: str) -> bool:
    """``value`` if it is a bool (or NumPy bool), else ValueError."""
    if not isinstance(value, (bool, np.bool_)):
        raise ValueError(f"{name} must be True or False, got {value!r}")
    return bool(value)
