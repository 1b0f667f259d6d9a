"""The sweep's progress on stderr as a Ray Tune callback (imported only where Ray runs: it imports ``ray.tune``).

One line per finished or failed trial, ``[k/n] <run name>: return rate X % (T s)``, and, between them, a plain
status line (trials done of all, elapsed, an estimate of the time
left, trials running) at most every ``PINGPONG_PROGRESS_INTERVAL`` seconds (default 30). Tune pickles its
RunConfig, callbacks included, into the experiment folder and restores them with the experiment; so the callback
keeps no state of its own: :data:`PROGRESS` (set by :func:`start` in the driver for each invocation of the sweep)
says whether and what to print.
"""

from __future__ import annotations

import math
import sys
import time
from collections.abc import Callable
from typing import Any

from ray import tune

from pingpong_env.progress import format_duration, interval_s

#: This invocation's progress: ``on`` (print or not), ``total`` trials, ``done`` so far (``done0`` of them before
#: this invocation), ``t0`` and ``last`` (the last line) [s, perf_counter], ``name``: a trial's name from its config.
PROGRESS: dict[str, Any] = {"on": False, "total": 0, "done": 0, "done0": 0, "t0": 0.0, "last": 0.0, "name": str}


def start(on: bool, total: int, done: int, name: Callable[[dict[str, Any]], str]) -> None:
    """Reset the progress of this invocation (``done``: trials already finished before it; ``name(config)``: the
    trial's name in the lines)."""
    now = time.perf_counter()
    PROGRESS.update(on=on, total=total, done=done, done0=done, t0=now, last=now, name=name)


def status_line(running: int) -> str:
    """``ablate: 3/12 trials (25 %), 4:10 elapsed, ~12:30 left, 2 running`` (the time left from this
    invocation's pace, once one of its trials finished)."""
    p = PROGRESS
    elapsed = time.perf_counter() - p["t0"]
    parts = [
        f"ablate: {p['done']}/{p['total']} trials ({100 * p['done'] / max(1, p['total']):.0f} %)",
        f"{format_duration(elapsed)} elapsed",
    ]
    new = p["done"] - p["done0"]
    if 0 < new and p["done"] < p["total"]:
        parts.append(f"~{format_duration(elapsed * (p['total'] - p['done']) / new)} left")
    parts.append(f"{running} running")
    return ", ".join(parts)


class TrialProgress(tune.Callback):
    """A line per finished or failed trial, and a status line about every 30 s in between (on stderr)."""

    def _print(self, text: str) -> None:
        PROGRESS["last"] = time.perf_counter()
        print(text, file=sys.stderr, flush=True)

    def _line(self, trial: Any, what: str) -> None:
        PROGRESS["done"] += 1
        if PROGRESS["on"]:
            self._print(
                f"[{PROGRESS['done']}/{PROGRESS['total']}] {PROGRESS['name'](trial.config)}: {what} "
                f"({time.perf_counter() - PROGRESS['t0']:.0f} s)"
            )

    def on_step_end(self, iteration: int, trials: list, **info: Any) -> None:
        if PROGRESS["on"] and time.perf_counter() - PROGRESS["last"] >= interval_s():
            self._print(status_line(sum(getattr(t, "status", "") == "RUNNING" for t in trials)))

    def on_trial_complete(self, iteration: int, trials: list, trial: Any, **info: Any) -> None:
        rr = (trial.last_result or {}).get("return_rate")
        self._line(trial, "return rate " + ("n/a" if rr is None or math.isnan(rr) else f"{100 * rr:.1f} %"))

    def on_trial_error(self, iteration: int, trials: list, trial: Any, **info: Any) -> None:
        self._line(trial, "FAILED (see the table)")
