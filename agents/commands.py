"""Subcommands contributed by ``agents`` (and the cross-layer ``bench``); see :mod:`agents.cli`."""

from __future__ import annotations

import argparse
import importlib
from collections.abc import Callable
from typing import Any

# Each entry: module with ``bench(quick: bool) -> dict[str, float]``; the results are merged into one JSON object.
BENCH_MODULES: tuple[str, ...] = (
    "pingpong_env.cli.bench",
    "predictor.bench",
    "pingpong_env.cli.bench_env",
    "policies.bench",
)
# Modules with ``register(add)`` for the training harness's subcommands (train, evaluate, ablate).
_MODULES = ("agents.cli_train",)


def _import_optional(name: str):
    try:
        return importlib.import_module(name)
    except ModuleNotFoundError as exc:
        if exc.name == name:  # not written yet
            return None
        raise


def _bench(args: argparse.Namespace):
    from agents.cli import CommandResult

    data: dict[str, Any] = {}
    for name in BENCH_MODULES:
        mod = _import_optional(name)
        if mod is not None:
            data.update(mod.bench(quick=args.quick))
    lines = [f"{k:32s} {v:,.3f}" if isinstance(v, float) else f"{k:32s} {v}" for k, v in data.items()]
    return CommandResult(data=data, text="\n".join(lines))


def register(add: Callable[..., argparse.ArgumentParser]) -> None:
    """Add ``bench`` and the training harness's subcommands."""
    p = add("bench", _bench, "measure throughput: physics steps/s, serves/s, predictor and environment speed")
    p.add_argument("--quick", action="store_true", help="shorter runs (noisier figures)")
    for name in _MODULES:
        mod = _import_optional(name)
        if mod is not None:
            mod.register(add)
