"""The ``pingpong`` command: one entry point, one subcommand per job.

Every layer contributes its subcommands through a module with a ``register(add)`` function, where
``add(name, func, help)`` returns the subcommand's :class:`argparse.ArgumentParser` (``--json`` already added)
and ``func(args)`` returns a ``(data, text)`` tuple (so the lower layers need not import this module) or a
:class:`CommandResult`. ``data`` is printed as one JSON object with ``--json``; ``text`` is printed for people
otherwise. A :class:`ValueError` (bad input) becomes ``error: ...`` on stderr
(or ``{"error": ...}`` with ``--json``) and exit status 2.
"""

from __future__ import annotations

import argparse
import importlib
import json
import sys
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import numpy as np

# Modules that contribute subcommands, lowest layer first.
COMMAND_MODULES: tuple[str, ...] = (
    "predictor.commands",
    "pingpong_env.cli.commands",
    "policies.commands",
    "agents.commands",
)


@dataclass
class CommandResult:
    """What a subcommand returns: ``data`` for ``--json``, ``text`` for people."""

    data: dict[str, Any]
    text: str = ""
    exit_code: int = 0
    extra: dict[str, Any] = field(default_factory=dict)


def _jsonable(obj: Any) -> Any:
    if isinstance(obj, np.ndarray):
        return obj.tolist()
    if isinstance(obj, (np.floating, np.integer, np.bool_)):
        return obj.item()
    raise TypeError(f"not JSON serialisable: {type(obj).__name__}")


def to_json(data: dict[str, Any]) -> str:
    """One-line JSON with numpy arrays and scalars converted."""
    return json.dumps(data, default=_jsonable)


def build_parser() -> argparse.ArgumentParser:
    """The ``pingpong`` parser with every layer's subcommands (:data:`COMMAND_MODULES`)."""
    parser = argparse.ArgumentParser(
        prog="pingpong",
        description="Table-tennis robot toolkit: ball world, adaptive trajectory predictor, hitting policies.",
    )
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", required=True)

    def add(name: str, func: Callable[[argparse.Namespace], CommandResult], help: str) -> argparse.ArgumentParser:
        p = sub.add_parser(name, help=help, description=help)
        p.add_argument("--json", action="store_true", help="print one JSON object for machines")
        p.set_defaults(func=func)
        return p

    for mod_name in COMMAND_MODULES:
        importlib.import_module(mod_name).register(add)
    return parser


def main(argv: list[str] | None = None) -> int:
    """Run one ``pingpong`` command line; returns the exit status (0, 2 for bad input, 130 when interrupted)."""
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        result = args.func(args)
        if isinstance(result, tuple):
            result = CommandResult(*result)
    except (ValueError, FileNotFoundError) as exc:
        msg = str(exc) if isinstance(exc, ValueError) else f"file not found: {exc.filename or exc}"
        if getattr(args, "json", False):
            print(to_json({"error": msg}))
        else:
            print(f"pingpong {args.command}: error: {msg}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print(f"pingpong {args.command}: interrupted", file=sys.stderr)
        return 130
    if args.json:
        print(to_json(result.data))
    elif result.text:
        print(result.text)
    return result.exit_code


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
