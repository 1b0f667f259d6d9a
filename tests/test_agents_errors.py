"""evaluate / train --resume refuse what cannot work, with messages that name the problem: an env whose observation
space is not the one the model was trained on, a run whose config no longer gives the checkpoint's env, --env on
--resume, a corrupt state.json."""

from __future__ import annotations

import json
import shutil
from pathlib import Path

import pytest
import yaml
from test_agents_harness import ENV_ID, HP  # registers the one-step bandit env

from agents.cli import main as cli_main
from agents.config import TrainConfig, load_hyperparams
from agents.evaluation import evaluate
from agents.training import train

RAW_SPACE = "Box(-10.0, 10.0, (42,), float32)"  # obs_mode raw: 8 frames x 5 numbers + the target
PRED_SPACE = "Box(-10.0, 10.0, (18,), float32)"  # PingPong-v0 and the other predictor modes


@pytest.fixture(scope="module")
def raw_run(tmp_path_factory) -> Path:
    """A SAC run on PingPong-v0 with raw frames, 40 steps (just enough to have a model and a checkpoint)."""
    hp = load_hyperparams("sac", "PingPong-v0", obs_mode="raw")
    hp.update(learning_starts=10, batch_size=16, policy_kwargs={"net_arch": [16, 16]})
    out = tmp_path_factory.mktemp("raw") / "run"
    res = train(
        TrainConfig(
            env_id="PingPong-v0",
            obs_mode="raw",
            algo="sac",
            timesteps=40,
            out=str(out),
            hyperparams=hp,
            eval_episodes=0,
            progress=False,
        )
    )
    assert res.finished and (out / "model.zip").is_file() and (out / "checkpoints" / "ckpt_40.zip").is_file()
    return out


@pytest.fixture(scope="module")
def bandit_run(tmp_path_factory) -> Path:
    out = tmp_path_factory.mktemp("bandit") / "run"
    res = train(
        TrainConfig(
            env_id=ENV_ID,
            algo="sac",
            seed=1,
            out=str(out),
            hyperparams=dict(HP, n_timesteps=100),
            eval_episodes=0,
            progress=False,
        )
    )
    assert res.finished and res.num_timesteps == 100
    return out


def _copy(run: Path, tmp_path: Path) -> Path:
    return Path(shutil.copytree(run, tmp_path / run.name))


def _cli(capsys, argv: list[str], as_json: bool) -> tuple[int, str]:
    rc = cli_main(argv + (["--json"] if as_json else []))
    out, err = capsys.readouterr()
    if rc == 2:
        return rc, json.loads(out)["error"] if as_json else err
    return rc, out + err


@pytest.mark.parametrize("as_json", [True, False], ids=["json", "plain"])
def test_evaluate_on_an_env_with_another_observation_space_exits_2(raw_run, capsys, as_json):
    rc, err = _cli(capsys, ["evaluate", str(raw_run), "--obs-mode", "adaptive", "--episodes", "2"], as_json)
    assert rc == 2, err
    assert f"trained on PingPong-v0 obs_mode=raw with observation space {RAW_SPACE}" in err
    assert f"PingPong-v0 obs_mode=adaptive has observation space {PRED_SPACE}" in err
    assert str(raw_run / "model.zip") in err
    # the run's own env works (so the refusal above is about the space, not about the run)
    rc, out = _cli(capsys, ["evaluate", str(raw_run), "--episodes", "2"], True)
    assert rc == 0, out
    assert json.loads(out)["episodes"] == 2 and json.loads(out)["env_kwargs"]["obs_mode"] == "raw"


def test_evaluate_with_other_raw_frames_names_both_spaces(raw_run):
    with pytest.raises(ValueError) as exc:
        evaluate(raw_run, episodes=2, env_kwargs={"raw_frames": 4})
    msg = str(exc.value)
    assert f"trained on PingPong-v0 obs_mode=raw with observation space {RAW_SPACE}" in msg
    assert "PingPong-v0 obs_mode=raw with raw_frames=4 has observation space Box(-10.0, 10.0, (22,), float32)" in msg


def test_resume_refuses_a_config_that_no_longer_gives_the_checkpoints_env(raw_run, tmp_path):
    run = _copy(raw_run, tmp_path)
    cfg = yaml.safe_load((run / "config.yaml").read_text())
    cfg["env_kwargs"] = {"raw_frames": 4}
    (run / "config.yaml").write_text(yaml.safe_dump(cfg))
    with pytest.raises(ValueError) as exc:
        train(resume=run, extra_timesteps=10)
    msg = str(exc.value)
    assert f"checkpoints/ckpt_40.zip was trained on the env of this run with observation space {RAW_SPACE}" in msg
    assert "PingPong-v0 obs_mode=raw with raw_frames=4 has observation space Box(-10.0, 10.0, (22,), float32)" in msg
    assert f"cannot resume: {run / 'config.yaml'}" in msg and "corrupt" not in msg
    assert json.loads((run / "state.json").read_text())["num_timesteps"] == 40  # nothing was trained


def test_train_resume_with_another_env_exits_2(raw_run, tmp_path, capsys):
    run = _copy(raw_run, tmp_path)
    for opt, value, own in (
        ("--env", "PingPongReplan-v0", "PingPong-v0"),
        ("--obs-mode", "adaptive", "raw"),
        ("--serve", "topspin", None),
    ):
        for as_json in (True, False):
            rc, err = _cli(capsys, ["train", "--resume", str(run), opt, value, "--no-progress"], as_json)
            assert rc == 2, err
            assert f"{opt} {value}: train --resume {run} continues the run's own environment ({opt} {own}" in err
    # naming the run's own env is fine: it resumes
    rc, out = _cli(
        capsys,
        [
            "train",
            "--resume",
            str(run),
            "--env",
            "PingPong-v0",
            "--obs-mode",
            "raw",
            "--timesteps",
            "4",
            "--no-progress",
        ],
        True,
    )
    assert rc == 0, out
    assert json.loads((run / "state.json").read_text())["num_timesteps"] == 44


def _truncated(text: str) -> str:
    return text[: len(text) // 2]


def _edit(**changes):
    def f(text: str) -> str:
        d = json.loads(text)
        for k, v in changes.items():
            if v is KeyError:
                del d[k]
            else:
                d[k] = v
        return json.dumps(d)

    return f


CORRUPT_STATES = {
    "truncated": (_truncated, "not valid JSON"),
    "empty": (lambda text: "", "not valid JSON"),
    "a list": (lambda text: "[1, 2, 3]", "expected a JSON mapping"),
    "steps a string": (_edit(num_timesteps="100"), "key 'num_timesteps' must be an int >= 0, got '100'"),
    "steps negative": (_edit(num_timesteps=-5), "key 'num_timesteps' must be an int >= 0, got -5"),
    "episodes a float": (_edit(episodes=12.5), "key 'episodes' must be an int >= 0, got 12.5"),
    "episodes a bool": (_edit(episodes=True), "key 'episodes' must be an int >= 0, got True"),
    "finished a string": (_edit(finished="yes"), "key 'finished' must be true or false, got 'yes'"),
    "timing a list": (_edit(timing=[1, 2]), "key 'timing' must be a mapping"),
    "timing with a string": (_edit(timing={"total_s": "slow"}), "key 'timing' must be a mapping"),
    "no num_timesteps": (_edit(num_timesteps=KeyError), "missing key 'num_timesteps'"),
    "no episodes": (_edit(episodes=KeyError), "missing key 'episodes'"),
    "no interrupted": (_edit(interrupted=KeyError), "missing key 'interrupted'"),
}


@pytest.mark.parametrize("name", list(CORRUPT_STATES))
def test_corrupt_state_json_on_resume_is_a_clear_error(bandit_run, tmp_path, name):
    run = _copy(bandit_run, tmp_path)
    corrupt, needle = CORRUPT_STATES[name]
    path = run / "state.json"
    path.write_text(corrupt(path.read_text()))
    with pytest.raises(ValueError, match=r"run state .*state.json is corrupt") as exc:
        train(resume=run, extra_timesteps=10)
    assert needle in str(exc.value) and str(path) in str(exc.value)


def test_corrupt_state_json_exits_2_and_the_intact_file_resumes(bandit_run, tmp_path, capsys):
    run = _copy(bandit_run, tmp_path)
    good = (run / "state.json").read_text()
    (run / "state.json").write_text(_truncated(good))
    rc, err = _cli(capsys, ["train", "--resume", str(run), "--timesteps", "10", "--no-progress"], True)
    assert rc == 2 and f"run state {run / 'state.json'} is corrupt" in err
    (run / "state.json").write_text(good)  # the file the harness wrote passes the checks
    rc, out = _cli(capsys, ["train", "--resume", str(run), "--timesteps", "10", "--no-progress"], True)
    assert rc == 0, out
    state = json.loads((run / "state.json").read_text())
    assert state["num_timesteps"] == 110 and state["episodes"] == 110 and state["finished"]


def test_evaluate_names_the_space_of_a_checkpoint_from_before_the_spin_task(tmp_path, capsys):
    """A policy saved for the 10-value observation of before the spin and the target entered it (as the committed
    small policy was until then), with its run config naming PingPong-v0: evaluate refuses it, naming the env id
    and the space it was trained on and the space the env has now."""
    import gymnasium as gym
    import numpy as np
    from stable_baselines3 import SAC

    class OldSpaces(gym.Env):
        observation_space = gym.spaces.Box(-10.0, 10.0, (10,), np.float32)
        action_space = gym.spaces.Box(-1.0, 1.0, (6,), np.float32)

    model = SAC("MlpPolicy", OldSpaces(), learning_starts=0, policy_kwargs={"net_arch": [8]}, device="cpu")
    model.save(tmp_path / "old_policy.zip")
    (tmp_path / "old_policy.yaml").write_text(yaml.safe_dump({"env_id": "PingPong-v0", "algo": "sac"}))
    rc, err = _cli(capsys, ["evaluate", str(tmp_path / "old_policy.zip"), "--episodes", "1"], True)
    assert rc == 2
    assert "was trained on PingPong-v0 with observation space Box(-10.0, 10.0, (10,), float32)" in err
    assert f"has observation space {PRED_SPACE}" in err
