"""The sweep's progress lines as a Ray Tune callback (imported only where Ray runs: it imports ``ray.tune``).

Tune pickles its RunConfig, callbacks included, into the experiment folder and restores them with the
experiment; so the callback keeps no state of its own: :data:`PROGRESS` (set by :func:`start` in the driver
for each invocation of the sweep) says whether and what to print.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from typing import Any

from ray import tune

#: This invocation's progress: ``on`` (print or not), ``total`` trials, ``done`` so far, ``t0`` [s, perf_counter],
#: ``name``: a trial's name from its config.
PROGRESS: dict[str, Any] = {"on": False, "total": 0, "done": 0, "t0": 0.0, "name": str}


def start(on: bool, total: int, done: int, name: Callable[[dict[str, Any]], str]) -> None:
    """Reset the progress of this invocation (``done``: trials already finished before it; ``name(config)``: the
    trial's name in the lines)."""
    PROGRESS.update(on=on, total=total, done=done, t0=time.perf_counter(), name=name)


class TrialProgress(tune.Callback):
    """One line per finished or failed trial: ``[k/n] <run name>: return rate X % (T s)``."""

    def _line(self, trial: Any, what: str) -> None:
        PROGRESS["done"] += 1
        if PROGRESS["on"]:
            print(
                f"[{PROGRESS['done']}/{PROGRESS['total']}] {PROGRESS['name'](trial.config)}: {what} "
                f"({time.perf_counter() - PROGRESS['t0']:.0f} s)",
                flush=True,
            )

    def on_trial_complete(self, iteration: int, trials: list, trial: Any, **info: Any) -> None:
        rr = (trial.last_result or {}).get("return_rate")
        self._line(trial, "return rate " + ("n/a" if rr is None or math.isnan(rr) else f"{100 * rr:.1f} %"))

    def on_trial_error(self, iteration: int, trials: list, trial: Any, **info: Any) -> None:
        self._line(trial, "FAILED (see the table)")
