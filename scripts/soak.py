"""Soak the environments: 10,000 seeded episodes of every observation mode with random actions, memory at each
thousand, physics clients open, and every exception (a benchmark, not a test; see pingpong_env.cli.soak).

    .venv/bin/python scripts/soak.py [--episodes 10000] [--every 1000] [--jobs 2] [--env PingPong-v0 ...] \
        [--obs-mode adaptive raw ...] [--set KEY=VALUE ...] [--out results/soak/soak.json] [--json]
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from pingpong_env.cli.soak import soak  # noqa: E402
from pingpong_env.observations import OBS_MODES  # noqa: E402
from pingpong_env.registration import ENTRY_POINTS  # noqa: E402
from pingpong_env.task import parse_task_settings  # noqa: E402
from predictor.compat import renamed_flag  # noqa: E402


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--episodes", type=int, default=10_000, help="episodes per env, 1-10000000 (default 10000)")
    p.add_argument("--every", type=int, default=1000, help="sample memory and clients every N episodes (default 1000)")
    p.add_argument("--jobs", type=int, default=2, help="worker processes, one env each, 1-64 (default 2)")
    p.add_argument("--seed", type=int, default=0, help="seed of the random actions (default 0)")
    p.add_argument("--env", nargs="+", default=None, help=f"env ids: {', '.join(ENTRY_POINTS)} (default PingPong-v0)")
    renamed_flag(p, "--ids", "--env")
    p.add_argument(
        "--obs-mode",
        nargs="+",
        default=None,
        help=f"observation modes: {', '.join(OBS_MODES)} (default each id's own; all without --env)",
    )
    p.add_argument(
        "--set",
        action="append",
        default=None,
        metavar="KEY=VALUE",
        help="task setting, repeatable, e.g. arm.rail_limit=1.2 (keys: pingpong_env.task.task_config_keys())",
    )
    p.add_argument("--out", default=None, help="also write the full result to this JSON file")
    p.add_argument("--json", action="store_true", help="print one JSON object")
    a = p.parse_args(argv)
    if a.env is None:
        a.env = ["PingPong-v0"]
        a.obs_mode = a.obs_mode or list(OBS_MODES)
    try:
        r = soak(a.env, a.episodes, a.every, a.seed, a.jobs, a.obs_mode, parse_task_settings(a.set))
    except ValueError as exc:
        print(f"soak: error: {exc}", file=sys.stderr)
        return 2
    if a.out:
        Path(a.out).parent.mkdir(parents=True, exist_ok=True)
        Path(a.out).write_text(json.dumps(r, indent=1))
    if a.json:
        print(json.dumps(r))
        return 0
    print(f"{a.episodes} episodes per env, random actions; memory [MB] every {a.every} episodes")
    for e in r["per_id"]:
        mem = " ".join(f"{s['rss_mb']:.0f}" for s in e["samples"][1:])
        name = f"{e['env_id']} {e['obs_mode']}"
        print(
            f"  {name:27s} RSS {mem}  (growth after the first {a.every}: {e['rss_growth_after_first_mb']:+.1f})"
            f"; clients max {e['clients_max']}, after close {e['clients_after_close']}; exceptions {len(e['errors'])};"
            f" {e['wall_s']:.0f} s"
        )
    print(
        f"exceptions {r['exceptions']}, clients open at most {r['clients_max']} per process, "
        f"{r['clients_after_close']} after close; wall {r['wall_s']:.0f} s"
    )
    return 0


if __name__ == "__main__":
    sys.exit(main())
