"""Suite-wide set-up. The numba kernels are compiled once into their cache before any test runs. The tests marked
``slow`` run first, in their files' order, then the rest: under ``pytest -n 2`` (scripts/test.sh) the two workers
share the long tests out at the start and finish on short ones together, instead of one worker ending the run alone
on a long test."""

import os
import subprocess
import sys

# Each compiles (or loads from the numba cache) one layer's kernels; run once, in parallel, before the workers start.
_WARM_UP = (
    "from predictor.registry import warm_up_compiled; warm_up_compiled()",
    "from pingpong_env.robot.stroke import warm_up_kernels; warm_up_kernels(entries=True); "
    "from policies.scripted_kernels import warm_up; warm_up()",
)


def pytest_configure(config):
    """On the controlling process (not in an xdist worker): compile the numba kernels into their on-disk cache, so
    that the workers and the processes tests start load them instead of each compiling them again."""
    if hasattr(config, "workerinput") or os.environ.get("PINGPONG_COMPILED", "1") == "0":
        return
    procs = [subprocess.Popen([sys.executable, "-c", code]) for code in _WARM_UP]
    for p in procs:
        if p.wait() != 0:
            raise RuntimeError(
                f"compiling the numba kernels failed (exit {p.returncode}); run {p.args[-1]!r} to see why"
            )


def pytest_collection_modifyitems(config, items):
    items.sort(key=lambda item: item.get_closest_marker("slow") is None)  # a stable sort: the order otherwise kept
