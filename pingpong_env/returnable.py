"""Moved to :mod:`policies.returnable`: a name imported from here is that module's (a FutureWarning; until 0.3.0)."""

from predictor.compat import moved_module

# the one import of a higher layer (on first use): this alias for old code
__getattr__ = moved_module("pingpong_env.returnable", "policies.returnable")
