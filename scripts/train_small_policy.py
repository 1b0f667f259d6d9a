"""Train the small SAC policy committed as agents/policies/small_sac.zip (used by the golden CI test).

How it was made (this script is the record): SAC, ``PingPong-v0`` (adaptive-predictor observations), ``paper``
serves, seed 0, one env, the hyperparameters of agents/configs/sac.yaml with a [64, 64] network so that the file
stays well under 2 MB, EPISODES training episodes (default 1500). The best model of the periodic evaluation is
kept. Afterwards regenerate the golden file::

    .venv/bin/python scripts/train_small_policy.py [--episodes 1500]
    .venv/bin/python scripts/regen_golden.py
"""

from __future__ import annotations

import argparse
import shutil
import sys
import tempfile
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

import yaml  # noqa: E402

from agents.config import TrainConfig, load_hyperparams  # noqa: E402
from agents.golden import SMALL_POLICY  # noqa: E402
from agents.training import train  # noqa: E402

ENV_ID = "PingPong-v0"


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--episodes", type=int, default=1500)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--out", default=str(SMALL_POLICY))
    args = ap.parse_args()
    hp = load_hyperparams("sac", ENV_ID)
    hp["policy_kwargs"] = {"net_arch": [64, 64]}
    hp["buffer_size"] = max(args.episodes, 1000)
    with tempfile.TemporaryDirectory() as tmp:
        cfg = TrainConfig(
            env_id=ENV_ID,
            algo="sac",
            serve="paper",
            seed=args.seed,
            episodes=args.episodes,
            out=str(Path(tmp) / "run"),
            hyperparams=hp,
            eval_episodes=100,
            eval_every=max(1, args.episodes // 6),
        )
        res = train(cfg)
        out = Path(args.out)
        out.parent.mkdir(parents=True, exist_ok=True)
        shutil.copyfile(Path(res.run_dir) / "best_model.zip", out)
        meta = {
            "env_id": ENV_ID,
            "algo": "sac",
            "obs_mode": None,
            "serve": "paper",
            "seed": args.seed,
            "episodes": args.episodes,
            "best_eval_score": res.best_score,
            "made_by": f"scripts/train_small_policy.py --episodes {args.episodes} --seed {args.seed}",
            "hyperparams": hp,
        }
        out.with_suffix(".yaml").write_text(yaml.safe_dump(meta, sort_keys=False))
    print(
        f"wrote {out} ({out.stat().st_size / 1024:.0f} KiB), best periodic-eval score {res.best_score:.4f} "
        "(return rate minus 0.01 x landing error [m])"
    )
    return 0


if __name__ == "__main__":
    sys.exit(main())
