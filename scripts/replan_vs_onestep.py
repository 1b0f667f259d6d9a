"""What re-planning adds per predictor, with the scripted controller: the same seeded episodes in the one-step env
(one decision before the net) and in the re-planning env (one per camera frame until the commit), for each
observation mode the controller reads (adaptive, fixed, [14] = poly, the learned predictor = learned, the true state
= oracle; in raw mode it runs the adaptive predictor itself, so raw is left out).

    python scripts/replan_vs_onestep.py [--serve mixed] [--episodes 200] [--seed 0] [--jobs 2] [--out DIR]

Writes DIR/results.md (the table) and DIR/results.json (every evaluation summary); default DIR
results/replan_scripted_<serve>.
"""

from __future__ import annotations

import argparse
import json
import warnings
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

from agents.evaluation import evaluate
from predictor.compat import renamed_flag

#: The observation modes compared (the scripted controller runs its own adaptive predictor on raw frames).
MODES = ("adaptive", "fixed", "poly", "learned", "oracle")
#: The one-step env and the re-planning env.
ENV_IDS = ("PingPong-v0", "PingPongReplan-v0")


def _evaluate(env_id: str, obs_mode: str, serve: str, episodes: int, seed: int) -> dict:
    """One scripted evaluation's summary (its own process with ``--jobs`` > 1)."""
    warnings.simplefilter("ignore", RuntimeWarning)
    s, _ = evaluate(policy="scripted", env_id=env_id, obs_mode=obs_mode, serve=serve, episodes=episodes, seed=seed)
    s.pop("policy", None)
    return s


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--serve", default="mixed")
    ap.add_argument("--episodes", type=int, default=200)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--obs-mode", nargs="+", default=list(MODES), help="observation modes, of " + ", ".join(MODES))
    ap.add_argument("--jobs", type=int, default=1, help="evaluations run at once, one process each (default 1)")
    ap.add_argument("--out", default=None)
    renamed_flag(ap, "--modes", "--obs-mode")
    args = ap.parse_args()
    if args.jobs < 1:
        ap.error(f"--jobs must be an integer >= 1, got {args.jobs}")
    modes = [m.strip() for item in args.obs_mode for m in item.split(",") if m.strip()]
    bad = [m for m in modes if m not in MODES]
    if bad:
        ap.error(f"unknown mode(s) {', '.join(bad)}: accepted {', '.join(MODES)}")
    out = Path(args.out or f"results/replan_scripted_{args.serve}")
    out.mkdir(parents=True, exist_ok=True)
    warnings.simplefilter("ignore", RuntimeWarning)
    rows, record = [], {}
    cases = {f"{e} obs_mode={m}": (e, m) for m in modes for e in ENV_IDS}
    with ProcessPoolExecutor(args.jobs) as pool:  # the same seeded episodes whichever process runs them
        futures = {k: pool.submit(_evaluate, *c, args.serve, args.episodes, args.seed) for k, c in cases.items()}
        for k in cases:
            record[k] = futures[k].result()
            print(f"{k}: return rate {100 * record[k]['return_rate']:.1f} %", flush=True)
    for m in modes:
        one, rep = (record[f"{e} obs_mode={m}"] for e in ENV_IDS)
        err = one.get("prediction_error_m_mean")

        def cell(s):
            lo, hi = s["return_rate_ci95"]
            le = s.get("landing_error_returned_mean_m")
            return f"{100 * s['return_rate']:.1f} ({100 * lo:.1f}-{100 * hi:.1f}), " + (
                "n/a" if le is None else f"{100 * le:.1f} cm"
            )

        rows.append(
            f"| {m} | {'n/a' if err is None else f'{1000 * err:.0f}'} | {cell(one)} | {cell(rep)} | "
            f"{100 * (rep['return_rate'] - one['return_rate']):+.1f} |"
        )
    modes_arg = "" if modes == list(MODES) else f" --obs-mode {' '.join(modes)}"
    lines = [
        f"# The scripted controller, one decision vs re-planning ({args.serve} serves, random targets)",
        "",
        f"{args.episodes} seeded episodes (seeds {args.seed}..{args.seed + args.episodes - 1}), the same in "
        "both envs. Return rate [%] (95 % CI), landing error of the returns; hit-point error of the "
        "observation at the one-step decision (the re-planning env's first decision is the same).",
        "",
        f"Command: `python scripts/replan_vs_onestep.py --serve {args.serve} --episodes {args.episodes} "
        f"--seed {args.seed}{modes_arg} --jobs {args.jobs}`",
        "",
        "| mode | hit-point error at the decision [mm] | one decision | re-planning | gain [points] |",
        "|---|---|---|---|---|",
        *rows,
    ]
    (out / "results.md").write_text("\n".join(lines) + "\n")
    (out / "results.json").write_text(json.dumps(record, indent=1, default=str))
    print("\n".join(lines))


if __name__ == "__main__":
    main()
