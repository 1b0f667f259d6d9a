"""Moved to :mod:`policies.scripted`: a name imported from here is that module's (until 0.3.0, with a FutureWarning)."""

from predictor.compat import moved_module

# the one import of a higher layer (on first use): this alias for old code
__getattr__ = moved_module("pingpong_env.scripted", "policies.scripted")
