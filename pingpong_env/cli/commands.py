"""Subcommands contributed by ``pingpong_env``; see :mod:`agents.cli` for the protocol.

Each concern keeps its commands in its own module with a ``register(add)`` function: :mod:`.world` (simulate),
:mod:`.data` (collect, eval-predictor on simulated and real balls), :mod:`.learned` (train-learned). The commands
that run a policy (render, returnable) are in :mod:`policies.commands`.
"""

from __future__ import annotations

import argparse
import importlib
from collections.abc import Callable

_MODULES = ("pingpong_env.cli.world", "pingpong_env.cli.data", "pingpong_env.cli.learned")


def register(add: Callable[..., argparse.ArgumentParser]) -> None:
    for name in _MODULES:
        importlib.import_module(name).register(add)
