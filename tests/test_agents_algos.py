"""TD3 and PPO through the harness on PingPong-v0 with their YAML configs and tiny budgets: the run folder, the
counts in state.json, checkpoints (a replay buffer only for off-policy TD3), and the saved model loads and
evaluates through `pingpong evaluate` to the same numbers as the run's own periodic evaluation."""

from __future__ import annotations

import csv
import json
from pathlib import Path

import pytest
import yaml

from agents.cli import main as cli_main
from agents.config import TrainConfig, load_hyperparams
from agents.models import detect_algo, load_model
from agents.training import train

# (algo, overrides of agents/configs/ALGO.yaml[PingPong-v0], budget, eval_every, checkpoint_every)
RUNS = {
    "td3": ({"learning_starts": 20, "batch_size": 16, "policy_kwargs": {"net_arch": [16, 16]}}, 60, 30, 30),
    # PPO: rollouts of n_steps * n_envs = 32 steps, so a budget of 64 is exactly two rollouts
    "ppo": (
        {"n_steps": 32, "batch_size": 16, "n_epochs": 2, "policy_kwargs": {"net_arch": [16, 16], "log_std_init": -1.0}},
        64,
        32,
        32,
    ),
}
EVAL_EPISODES = 6


@pytest.mark.parametrize("algo", list(RUNS))
def test_short_run_writes_its_files_and_the_model_evaluates(tmp_path, capsys, algo):
    over, budget, every, ckpt_every = RUNS[algo]
    hp = load_hyperparams(algo, "PingPong-v0")
    hp.update(over)
    cfg = TrainConfig(
        env_id="PingPong-v0",
        algo=algo,
        seed=2,
        timesteps=budget,
        out=str(tmp_path / algo),
        hyperparams=hp,
        eval_every=every,
        eval_episodes=EVAL_EPISODES,
        checkpoint_every=ckpt_every,
        progress=False,
    )
    res = train(cfg)
    run = Path(res.run_dir)
    assert res.finished and not res.interrupted and res.num_timesteps == budget and res.episodes == budget
    for name in (
        "config.yaml",
        "versions.json",
        "model.zip",
        "best_model.zip",
        "evaluations.csv",
        "train_episodes.csv",
        "timing.json",
        "state.json",
    ):
        assert (run / name).is_file(), name
    assert yaml.safe_load((run / "config.yaml").read_text())["algo"] == algo
    state = json.loads((run / "state.json").read_text())
    assert state["finished"] and not state["interrupted"]
    assert state["num_timesteps"] == budget and state["episodes"] == budget  # one-step episodes
    rows = list(csv.DictReader((run / "train_episodes.csv").open()))
    assert len(rows) == budget and [int(r["episode"]) for r in rows] == list(range(1, budget + 1))
    assert {r["outcome"] for r in rows} <= {"return", "net", "out", "miss", "double_bounce"}
    assert state["train_returns"] == sum(r["outcome"] == "return" for r in rows)
    evals = list(csv.DictReader((run / "evaluations.csv").open()))
    assert [int(r["timesteps"]) for r in evals] == list(range(0, budget + 1, every))
    ckpts = {p.name for p in (run / "checkpoints").iterdir()}
    steps = list(range(ckpt_every, budget + 1, ckpt_every))
    assert {f"ckpt_{n}.zip" for n in steps} <= ckpts
    replay = {p for p in ckpts if p.endswith("_replay.pkl")}
    assert replay == ({f"ckpt_{budget}_replay.pkl"} if algo == "td3" else set())  # PPO has no replay buffer

    assert detect_algo(run / "model.zip") == algo
    model = load_model(run / "model.zip")
    assert type(model).__name__ == algo.upper() and model.num_timesteps == budget
    # `pingpong evaluate` on the run's own evaluation seeds gives the run's last periodic evaluation: the final
    # model, evaluated in another process path (resolve the run, make the env from its config, load the zip)
    rc = cli_main(
        [
            "evaluate",
            str(run),
            "--which",
            "final",
            "--episodes",
            str(EVAL_EPISODES),
            "--seed",
            str(cfg.eval_seed),
            "--json",
        ]
    )
    out = json.loads(capsys.readouterr().out)
    assert rc == 0, out
    assert out["env_id"] == "PingPong-v0" and out["policy"] == str(run / "model.zip")
    assert out["episodes"] == EVAL_EPISODES and sum(out["outcomes"].values()) == EVAL_EPISODES
    last = evals[-1]
    assert out["mean_reward"] == pytest.approx(float(last["mean_reward"]), abs=1e-9)
    assert out["return_rate"] == pytest.approx(float(last["return_rate"]), abs=1e-12)
    assert len(list(csv.DictReader(Path(out["csv"]).read_text().splitlines()))) == EVAL_EPISODES
