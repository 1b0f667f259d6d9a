"""The main job's result: a trained policy against the scripted controller, as a table and a figure.

``python -m agents.report RUN POLICY_EVAL.json SCRIPTED_EVAL.json [POLICY_EVAL2.json SCRIPTED_EVAL2.json ...]``
(one pair per evaluated serve preset) prints the comparison and writes ``RUN/result.png`` (learning curve from
``RUN/evaluations.csv`` and the outcome mix of both controllers on the first pair) and ``RUN/result.md``.
"""

from __future__ import annotations

import argparse
import csv
import json
import sys
from pathlib import Path
from typing import Any


def _obs_mode(summary: dict[str, Any]) -> str:
    """`` obs_mode=MODE`` of an evaluation summary's env kwargs ("" when the env's default)."""
    mode = (summary.get("env_kwargs") or {}).get("obs_mode")
    return f" obs_mode={mode}" if mode else ""


def _fmt_row(name: str, s: dict[str, Any]) -> str:
    lo, hi = s["return_rate_ci95"]
    le = s.get("landing_error_mean_m")
    lr = s.get("landing_error_returned_mean_m")
    w20 = s.get("returned_within_20cm")
    serve = (s.get("env_kwargs") or {}).get("serve", "")
    return (
        f"| {name} | {serve} | {s['episodes']} | {100 * s['return_rate']:.1f} ({100 * lo:.1f}-{100 * hi:.1f}) | "
        f"{100 * s['hit_rate']:.1f} | {'n/a' if le is None else f'{100 * le:.1f}'} | "
        f"{'n/a' if lr is None else f'{100 * lr:.1f}'} | {'n/a' if w20 is None else f'{100 * w20:.1f}'} | "
        + " / ".join(str(s["outcomes"].get(k, 0)) for k in ("return", "net", "out", "miss", "double_bounce"))
        + " |"
    )


def report(
    run: str | Path,
    policy_eval: dict[str, Any],
    scripted_eval: dict[str, Any],
    more: list[tuple[dict[str, Any], dict[str, Any]]] | None = None,
) -> str:
    """Write RUN/result.md and RUN/result.png; returns the markdown. ``more``: further (policy, scripted)
    evaluation pairs (other serve presets), one table row each."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    run = Path(run)
    timing = json.loads((run / "timing.json").read_text()) if (run / "timing.json").is_file() else {}
    state = json.loads((run / "state.json").read_text()) if (run / "state.json").is_file() else {}
    lines = [
        f"# {run.name}: trained policy vs scripted controller",
        "",
        f"Evaluation: {policy_eval['episodes']} seeded episodes from seed {policy_eval['seed']} "
        f"on {policy_eval['env_id']}{_obs_mode(policy_eval)} per serve preset; each episode's landing target is its "
        "own.",
        "",
        "| controller | serves | episodes | return rate [%] (95 % CI) | hit rate [%] | landing error mean, all hits "
        "[cm] | landing error mean, returned [cm] | returned within 20 cm [%] | "
        "return / net / out / miss / double bounce |",
        "|---|---|---|---|---|---|---|---|---|",
    ]
    for pol, scr in [(policy_eval, scripted_eval), *(more or [])]:
        lines += [_fmt_row("trained policy", pol), _fmt_row("scripted", scr)]
    lines.append("")
    if state:
        lines.append(
            f"Training: {state.get('episodes')} episodes, {state.get('num_timesteps')} steps, "
            f"{state.get('wall_s', 0):.0f} s wall."
        )
        best = state.get("best_episode")
        if best is not None:
            lines.append(
                f"The trained policy evaluated is the best of the periodic evaluations (best_model.zip), "
                f"saved after {best} training episodes"
                + (": none of the later evaluations beat the policy before training." if best == 0 else ".")
            )
    if timing.get("total_s"):
        tot = timing["total_s"]
        lines.append(
            "Time in training: "
            + ", ".join(
                f"{k[:-2].replace('_', ' ')} {timing[k]:.1f} s ({100 * timing[k] / tot:.0f} %)"
                for k in ("env_s", "learner_update_s", "eval_s", "checkpoint_s", "other_s")
                if k in timing
            )
        )
    md = "\n".join(lines) + "\n"
    (run / "result.md").write_text(md)

    fig, (a1, a2) = plt.subplots(1, 2, figsize=(11, 4))
    path = run / "evaluations.csv"
    if path.is_file():
        rows = [r for r in csv.DictReader(path.open()) if r["return_rate"] != ""]
        ep = [float(r["episodes"]) for r in rows]
        a1.plot(ep, [100 * float(r["return_rate"]) for r in rows], "o-", label="trained policy (periodic eval)")
        a1.fill_between(
            ep,
            [100 * float(r["return_rate_lo"]) for r in rows],
            [100 * float(r["return_rate_hi"]) for r in rows],
            alpha=0.2,
        )
    a1.axhline(
        100 * scripted_eval["return_rate"],
        color="k",
        ls="--",
        label=f"scripted controller ({scripted_eval['episodes']} eval episodes)",
    )
    a1.set_xlabel("training episodes")
    a1.set_ylabel("return rate [%]")
    a1.set_ylim(-2, 102)
    a1.grid(alpha=0.3)
    a1.legend(loc="lower right")
    keys = ("return", "net", "out", "miss", "double_bounce")
    x = range(len(keys))
    w = 0.38
    a2.bar([i - w / 2 for i in x], [policy_eval["outcomes"].get(k, 0) for k in keys], w, label="trained policy")
    a2.bar([i + w / 2 for i in x], [scripted_eval["outcomes"].get(k, 0) for k in keys], w, label="scripted")
    a2.set_xticks(list(x), keys)
    a2.set_ylabel(f"episodes of {policy_eval['episodes']}")
    a2.legend()
    fig.suptitle(
        f"{run.name}: return rate {100 * policy_eval['return_rate']:.1f} % vs scripted "
        f"{100 * scripted_eval['return_rate']:.1f} %"
    )
    fig.tight_layout()
    fig.savefig(run / "result.png", dpi=120)
    plt.close(fig)
    return md


def main(argv: list[str] | None = None) -> int:
    """``python -m agents.report RUN POLICY_EVAL.json SCRIPTED_EVAL.json ...`` (see the module docstring)."""
    ap = argparse.ArgumentParser(description="compare a trained policy with the scripted controller")
    ap.add_argument("run")
    ap.add_argument(
        "evals",
        nargs="+",
        metavar="POLICY_JSON SCRIPTED_JSON",
        help="pairs of evaluation JSONs (policy, scripted), one pair per serve preset",
    )
    a = ap.parse_args(argv)
    if len(a.evals) % 2:
        ap.error(f"expected pairs of evaluation JSONs (policy, scripted), got {len(a.evals)} files")
    docs = [json.loads(Path(p).read_text()) for p in a.evals]
    pairs = list(zip(docs[0::2], docs[1::2]))
    md = report(a.run, *pairs[0], more=pairs[1:])
    print(md)
    print(f"figure: {Path(a.run) / 'result.png'}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
