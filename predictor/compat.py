"""Renamed names that keep working for one version: a :class:`FutureWarning` naming the new one.

Every layer uses these two helpers for what users may have in scripts and configs: command-line flags
(:func:`renamed_flag`), ids, config keys and keyword arguments (:func:`warn_renamed`), and modules
(:func:`moved_module`). A name renamed in
version ``RENAMED_IN`` is removed in ``REMOVED_IN``.
"""

from __future__ import annotations

import argparse
import importlib
import warnings
from collections.abc import Callable
from typing import Any

RENAMED_IN = "0.2.0"
REMOVED_IN = "0.3.0"


def warn_renamed(kind: str, old: str, new: str, stacklevel: int = 3) -> None:
    """Warn (FutureWarning) that the ``kind`` named ``old`` is now ``new``; the old name still works."""
    warnings.warn(
        f"{kind} {old!r} is deprecated since {RENAMED_IN} and will be removed in {REMOVED_IN}; use {new!r}",
        FutureWarning,
        stacklevel=stacklevel,
    )


def moved_module(old: str, *new: str) -> Callable[[str], Any]:
    """The module ``__getattr__`` of a module ``old`` whose names moved to the modules ``new`` (first found wins):
    each name looked up there is the new module's, after a warning naming its new place."""

    def __getattr__(name: str) -> Any:
        if name.startswith("__"):
            raise AttributeError(name)
        for mod_name in new:
            mod = importlib.import_module(mod_name)
            if hasattr(mod, name):
                warn_renamed("import", f"{old}.{name}", f"{mod_name}.{name}")
                return getattr(mod, name)
        raise AttributeError(f"module {old!r} has no attribute {name!r} (it moved to {', '.join(new)})")

    return __getattr__


class _RenamedAction(argparse.Action):
    """Parses a renamed flag as the new one, after a warning."""

    def __init__(self, option_strings: list[str], dest: str, new_action: argparse.Action, **kw: Any) -> None:
        super().__init__(option_strings, dest, nargs=new_action.nargs, help=argparse.SUPPRESS, **kw)
        self.new_action = new_action

    def __call__(self, parser: argparse.ArgumentParser, namespace: argparse.Namespace, values: Any, option=None):
        new = self.new_action.option_strings[0]
        warn_renamed("flag", str(option), new, stacklevel=2)
        self.new_action(parser, namespace, values, new)


def renamed_flag(parser: argparse.ArgumentParser, old: str, new: str) -> None:
    """Accept the flag ``old`` as the already-defined flag ``new`` (same type, nargs, choices), with a warning.

    ``old`` is hidden from ``--help``. ValueError if ``new`` is not a flag of ``parser``.
    """
    new_action = next((a for a in parser._actions if new in a.option_strings), None)
    if new_action is None:
        raise ValueError(f"{new!r} is not a flag of {parser.prog!r}")
    parser.add_argument(
        old,
        dest=new_action.dest,
        action=_RenamedAction,
        new_action=new_action,
        type=new_action.type,
        choices=new_action.choices,
        default=argparse.SUPPRESS,
        metavar=new_action.metavar,
    )
