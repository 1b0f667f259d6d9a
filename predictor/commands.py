"""Subcommands contributed by ``predictor`` (predict, fit-predictor); see :mod:`agents.cli` for the protocol."""

from __future__ import annotations

import argparse
from typing import Callable


def register(add: Callable[..., argparse.ArgumentParser]) -> None:
    """Add this layer's subcommands."""
