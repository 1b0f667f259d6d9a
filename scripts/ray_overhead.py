"""What Ray Tune costs an ablation: tiny trials run directly (train + evaluate in this process, as a trial does)
against the same trials as a sweep through ``run_ablation`` on a local Ray (start, Tune, one worker per trial,
shutdown), for 1 and for N trials, each repeated.

    python scripts/ray_overhead.py --reps 3 --trials 3     # prints one JSON object; seconds of wall time

The sweep runs one trial at a time (``jobs=1``) so that both sides do the same work in sequence: the fixed
cost is the 1-trial sweep less the 1-trial direct run; the per-trial cost is the slope difference between
1 and N trials.
"""

from __future__ import annotations

import argparse
import json
import statistics
import sys
import tempfile
import time
import warnings
from pathlib import Path

TINY = dict(
    episodes=12,
    eval_episodes=6,
    curve_points=2,
    curve_eval_episodes=3,
    overrides={"learning_starts": 4, "policy_kwargs": {"net_arch": [16, 16]}},
)


def _direct(root: Path, n: int) -> float:
    import torch

    from agents.ablation import ENV_ID, run_name, trial_summary

    torch.set_num_threads(1)
    job = dict(root=str(root), env_id=ENV_ID, algo="sac", serve="paper", eval_seed=0, hyperparams_file=None, **TINY)
    t0 = time.perf_counter()
    for s in range(n):
        trial_summary(job, "oracle", s, {}, root / "runs" / run_name("oracle", s))
    return time.perf_counter() - t0


def _sweep(root: Path, n: int) -> float:
    from agents.ablation import AblationConfig, run_ablation

    t0 = time.perf_counter()
    rep = run_ablation(
        AblationConfig(modes=("oracle",), seeds=tuple(range(n)), jobs=1, out=str(root), **TINY), progress=False
    )
    assert rep["runs"] == n and not rep["trials_failed"], rep
    return time.perf_counter() - t0


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--reps", type=int, default=3)
    ap.add_argument("--trials", type=int, default=3, help="N of the longer sweep (default 3)")
    a = ap.parse_args(argv)
    warnings.simplefilter("ignore")
    times: dict[str, list[float]] = {k: [] for k in ("direct_1", f"direct_{a.trials}", "ray_1", f"ray_{a.trials}")}
    with tempfile.TemporaryDirectory() as tmp:
        _direct(Path(tmp) / "warm", 1)  # imports and first-use costs out of the direct figures
        for r in range(a.reps):
            for n in (1, a.trials):
                times[f"direct_{n}"].append(_direct(Path(tmp) / f"d{r}_{n}", n))
                times[f"ray_{n}"].append(_sweep(Path(tmp) / f"r{r}_{n}", n))
    med = {k: statistics.median(v) for k, v in times.items()}
    n = a.trials
    per_trial = ((med[f"ray_{n}"] - med["ray_1"]) - (med[f"direct_{n}"] - med["direct_1"])) / (n - 1)
    out = {
        "runs_s": times,
        "median_s": med,
        "ray_fixed_overhead_s": med["ray_1"] - med["direct_1"] - per_trial,
        "ray_per_trial_overhead_s": per_trial,
        "direct_trial_s": (med[f"direct_{n}"] - med["direct_1"]) / (n - 1),
    }
    print(json.dumps(out, indent=1))
    return 0


if __name__ == "__main__":
    sys.exit(main())
