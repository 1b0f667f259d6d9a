"""Moved to :mod:`policies.scripted`: a name imported from here is that module's (until 0.3.0, with a FutureWarning)."""

from __future__ import annotations

from typing import Any


def __getattr__(name: str) -> Any:
    if name.startswith("__"):
        raise AttributeError(name)
    from policies import scripted  # the one import of a higher layer: this alias for old code
    from predictor.compat import warn_renamed

    value = getattr(scripted, name)  # AttributeError for a name it lacks
    warn_renamed("import", f"pingpong_env.scripted.{name}", f"policies.scripted.{name}")
    return value
