"""Helpers for running the environments in worker processes (SubprocVecEnv)."""

from __future__ import annotations

import os


def pin_worker(rank: int) -> int | None:
    """Pin the calling process to one CPU of those it may use (the rank-th, cyclically); returns the CPU or None
    where the platform has no affinity control or refuses.

    Two workers on two cores then stay on their own core instead of being moved around with the parent. Results
    do not depend on it (the episodes are seeded)."""
    if not hasattr(os, "sched_setaffinity"):
        return None
    try:
        cpus = sorted(os.sched_getaffinity(0))
        cpu = cpus[rank % len(cpus)]
        os.sched_setaffinity(0, {cpu})
        return cpu
    except (OSError, ValueError):
        return None
