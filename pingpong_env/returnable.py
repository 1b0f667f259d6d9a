"""Moved to :mod:`policies.returnable`: a name imported from here is that module's (a FutureWarning; until 0.3.0)."""

from __future__ import annotations

from typing import Any


def __getattr__(name: str) -> Any:
    if name.startswith("__"):
        raise AttributeError(name)
    from policies import returnable  # the one import of a higher layer: this alias for old code
    from predictor.compat import warn_renamed

    value = getattr(returnable, name)  # AttributeError for a name it lacks
    warn_renamed("import", f"pingpong_env.returnable.{name}", f"policies.returnable.{name}")
    return value
