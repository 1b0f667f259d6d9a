"""Subcommands contributed by ``pingpong_env``; see :mod:`agents.cli` for the protocol.

Each concern keeps its commands in its own module with a ``register(add)`` function:
``cli_world`` (simulate), ``cli_data`` (collect, fit/eval of the predictor on simulated data), ``cli_env``
(render).
"""

from __future__ import annotations

import argparse
import importlib
from typing import Callable

_MODULES = ("pingpong_env.cli_world", "pingpong_env.cli_data", "pingpong_env.cli_env")


def register(add: Callable[..., argparse.ArgumentParser]) -> None:
    for name in _MODULES:
        try:
            mod = importlib.import_module(name)
        except ModuleNotFoundError as exc:
            if exc.name == name:  # not written yet
                continue
            raise
        mod.register(add)
