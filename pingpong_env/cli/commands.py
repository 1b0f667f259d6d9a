"""Subcommands contributed by ``pingpong_env``; see :mod:`agents.cli` for the protocol.

Each concern keeps its commands in its own module with a ``register(add)`` function: :mod:`.world` (simulate),
:mod:`.data` (collect, eval-predictor on simulated and real balls), :mod:`.learned` (train-learned), :mod:`.env`
(render).
"""

from __future__ import annotations

import argparse
import importlib
from collections.abc import Callable

_MODULES = ("pingpong_env.cli.world", "pingpong_env.cli.data", "pingpong_env.cli.learned", "pingpong_env.cli.env")


def register(add: Callable[..., argparse.ArgumentParser]) -> None:
    for name in _MODULES:
        importlib.import_module(name).register(add)
