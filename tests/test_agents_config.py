"""Hyperparameter files and overrides: bad configs give errors that name the key."""

from __future__ import annotations

import json

import pytest
import yaml

from agents.config import (
    ALGOS,
    CONFIG_DIR,
    TrainConfig,
    hyperparam_key,
    load_hyperparams,
    parse_overrides,
    split_env_id,
    validate_hyperparams,
)

MODES = ("adaptive", "fixed", "poly", "learned", "oracle", "raw")
PINGPONG_IDS = ("PingPong-v0", "PingPongReplan-v0")


@pytest.mark.parametrize("algo", ALGOS)
def test_shipped_files_have_every_pingpong_id_and_mode_and_validate(algo):
    doc = yaml.safe_load((CONFIG_DIR / f"{algo}.yaml").read_text())
    for env_id in PINGPONG_IDS:
        for mode in MODES:
            hp = load_hyperparams(algo, env_id, obs_mode=mode)
            assert hp["n_timesteps"] >= 1 and hp["policy"] == "MlpPolicy"
            assert set(hp) == set(doc.get(hyperparam_key(env_id, mode)) or doc[env_id])
    assert all(" obs_mode=" in k or k in PINGPONG_IDS or not k.startswith("PingPong") for k in doc)


def test_an_old_per_mode_key_still_works_and_warns_naming_the_new_one(tmp_path):
    f = tmp_path / "sac.yaml"
    f.write_text(
        "PingPong-v0:\n  n_timesteps: 10\n  policy: MlpPolicy\n"
        "PingPongOracle-v0:\n  n_timesteps: 20\n  policy: MlpPolicy\n"
    )
    with pytest.warns(FutureWarning, match=r"'PingPongOracle-v0' is deprecated.*use 'PingPong-v0 obs_mode=oracle'"):
        assert load_hyperparams("sac", "PingPong-v0", f, obs_mode="oracle")["n_timesteps"] == 20
    with pytest.warns(FutureWarning, match=r"'PingPongOracle-v0' is deprecated"):  # the old id on the command line
        assert load_hyperparams("sac", "PingPongOracle-v0", f)["n_timesteps"] == 20
    f.write_text(f.read_text() + "PingPong-v0 obs_mode=oracle:\n  n_timesteps: 30\n  policy: MlpPolicy\n")
    assert load_hyperparams("sac", "PingPongOracle-v0", f)["n_timesteps"] == 30  # the new key wins, no warning
    assert load_hyperparams("sac", "PingPong-v0", f, obs_mode="fixed")["n_timesteps"] == 10  # the id's own
    assert split_env_id("PingPongReplanRaw-v0") == ("PingPongReplan-v0", "raw")
    assert split_env_id("Pendulum-v1") == ("Pendulum-v1", None)


def test_unknown_algo_is_named():
    with pytest.raises(ValueError, match=r"unknown algorithm 'a2c'.*sac, td3, ppo"):
        load_hyperparams("a2c", "PingPong-v0")


def test_missing_env_key_is_named(tmp_path):
    f = tmp_path / "sac.yaml"
    f.write_text("Other-v0:\n  n_timesteps: 10\n  policy: MlpPolicy\n")
    with pytest.raises(ValueError, match=r"missing key 'PingPong-v0'.*present: Other-v0"):
        load_hyperparams("sac", "PingPong-v0", f)


def test_missing_required_key_is_named():
    with pytest.raises(ValueError, match=r"missing key 'n_timesteps'"):
        validate_hyperparams("sac", {"policy": "MlpPolicy"})


@pytest.mark.parametrize(
    "key,value,msg",
    [
        ("batch_size", "big", r"key 'batch_size' must be an int"),
        ("batch_size", 25.5, r"key 'batch_size' must be an int"),
        ("learning_rate", "fast", r"key 'learning_rate' must be a number or 'lin_<number>'"),
        ("gamma", True, r"key 'gamma' must be a number"),
        ("policy_kwargs", [64, 64], r"key 'policy_kwargs' must be a mapping"),
        ("train_freq", [1, "week"], r"key 'train_freq'"),
        ("n_timesteps", "many", r"key 'n_timesteps' must be int or float"),
        ("noise_type", "pink", r"key 'noise_type' must be one of normal, ornstein-uhlenbeck"),
    ],
)
def test_wrong_type_is_named(key, value, msg):
    hp = {"n_timesteps": 100, "policy": "MlpPolicy", key: value}
    with pytest.raises(ValueError, match=msg):
        validate_hyperparams("td3", hp)


def test_unknown_key_is_named_with_accepted_list():
    with pytest.raises(ValueError, match=r"unknown key 'n_epochs' for SAC; accepted: .*batch_size"):
        validate_hyperparams("sac", {"n_timesteps": 100, "policy": "MlpPolicy", "n_epochs": 3})
    # the same key is fine for PPO
    validate_hyperparams("ppo", {"n_timesteps": 100, "policy": "MlpPolicy", "n_epochs": 3})


def test_bad_yaml_file_is_reported(tmp_path):
    f = tmp_path / "sac.yaml"
    f.write_text("PingPong-v0: [unclosed\n")
    with pytest.raises(ValueError, match="not valid YAML"):
        load_hyperparams("sac", "PingPong-v0", f)


def test_overrides_parse_yaml_values():
    got = parse_overrides(
        ["learning_rate=1e-3", "batch_size=64", "policy_kwargs={net_arch: [32, 32]}", "use_sde=true", "ent_coef=auto"]
    )
    assert got == {
        "learning_rate": 1e-3,
        "batch_size": 64,
        "policy_kwargs": {"net_arch": [32, 32]},
        "use_sde": True,
        "ent_coef": "auto",
    }
    with pytest.raises(ValueError, match="expected KEY=VALUE"):
        parse_overrides(["batch_size"])


def test_train_config_ranges():
    hp = {"n_timesteps": 100, "policy": "MlpPolicy"}
    with pytest.raises(ValueError, match=r"n_envs must be in 1..64"):
        TrainConfig(env_id="X-v0", n_envs=0, hyperparams=hp).validate()
    with pytest.raises(ValueError, match=r"episodes must be >= 1"):
        TrainConfig(env_id="X-v0", episodes=0, hyperparams=hp).validate()
    with pytest.raises(ValueError, match=r"eval_every_episodes must be >= 1 episode, got 0"):
        TrainConfig(env_id="X-v0", eval_every_episodes=0, hyperparams=hp).validate()
    with pytest.raises(ValueError, match=r"unknown key\(s\) bogus"):
        TrainConfig.from_dict({"env_id": "X-v0", "bogus": 1})
    with pytest.raises(ValueError, match=r"unknown key\(s\) bogus; accepted: .*env_id.*obs_mode"):
        TrainConfig.from_dict({"env_id": "X-v0", "bogus": 1})
    with pytest.raises(ValueError, match=r"counts episodes.*--n-envs 1"):
        TrainConfig(env_id="X-v0", algo="sac", n_envs=2, hyperparams=dict(hp, train_freq=[1, "episode"])).validate()


def test_residual_file_validates_for_the_predictor_ids_and_wraps_the_scripted_controller():
    """sac_residual.yaml (the main job's): every predictor observation mode, SAC settings of sac.yaml plus the
    ResidualScripted wrapper; raw mode is left out on purpose (its scripted controller runs its own predictor)."""
    path = CONFIG_DIR / "sac_residual.yaml"
    base = load_hyperparams("sac", "PingPong-v0")
    for mode in MODES[:5]:
        hp = load_hyperparams("sac", "PingPong-v0", path, obs_mode=mode)
        assert hp["env_wrapper"][0] == {"agents.wrappers.ResidualScripted": {"scale": 0.3}}
        assert {k: v for k, v in hp.items() if k != "env_wrapper"} == {
            k: v for k, v in base.items() if k != "env_wrapper"
        }
    with pytest.raises(ValueError, match="'PingPong-v0 obs_mode=raw' is null"):
        load_hyperparams("sac", "PingPong-v0", path, obs_mode="raw")


@pytest.mark.parametrize(
    "path,expected",
    [
        ("runs/x", "runs/x"),
        ("{run}", "."),
        ("{run}/model.zip", "model.zip"),
        ("{repo}/agents/configs/sac.yaml", "<repo>/agents/configs/sac.yaml"),
        ("/elsewhere/data/flights.npz", "<outside>/flights.npz"),
    ],
)
def test_recorded_paths_are_portable(tmp_path, path, expected):
    from agents.training import REPO_ROOT, portable_argv, portable_path

    run = tmp_path / "run"
    p = path.format(run=run, repo=REPO_ROOT)
    assert portable_path(p, run) == expected
    assert portable_argv(["pingpong", "train", "--out", p, f"--config={p}"], run) == [
        "pingpong",
        "train",
        "--out",
        expected,
        f"--config={expected}",
    ]


@pytest.mark.parametrize("name, base_name", [("sac_spin.yaml", None), ("sac_residual_spin.yaml", "sac_residual.yaml")])
def test_spin_files_train_on_mixed_serves_with_the_settings_of_their_paper_files(name, base_name):
    """The spin-task files: env_kwargs {serve: mixed}, a 10,000-episode budget, SAC settings as their paper
    counterparts otherwise; the env kwargs reach gymnasium.make, the command line's serve wins over them."""
    path = CONFIG_DIR / name
    base = load_hyperparams("sac", "PingPong-v0", CONFIG_DIR / base_name if base_name else None)
    hp = load_hyperparams("sac", "PingPong-v0", path)
    assert hp["env_kwargs"] == {"serve": "mixed"} and hp["n_timesteps"] == 10000
    skip = ("env_kwargs", "n_timesteps")
    assert {k: v for k, v in hp.items() if k not in skip} == {k: v for k, v in base.items() if k not in skip}
    assert TrainConfig(env_id="PingPong-v0", hyperparams=hp).make_env_kwargs() == {"serve": "mixed"}
    assert TrainConfig(env_id="PingPong-v0", hyperparams=hp, serve="topspin").make_env_kwargs() == {"serve": "topspin"}


def test_the_residual_spin_file_has_every_replan_mode_and_raw_frames_train_sac_alone():
    """sac_residual_spin.yaml serves `pingpong ablate --replan` for all six modes: the five with a prediction train
    the residual on the scripted controller; raw frames (no prediction for the controller) train SAC alone with
    sac_spin.yaml's re-planning settings."""
    from agents.ablation import ABLATION_MODES, REPLAN_ENV_ID

    path = CONFIG_DIR / "sac_residual_spin.yaml"
    for mode in ABLATION_MODES:
        wrappers = [next(iter(w)) for w in load_hyperparams("sac", REPLAN_ENV_ID, path, obs_mode=mode)["env_wrapper"]]
        assert ("agents.wrappers.ResidualScripted" in wrappers) == (mode != "raw"), (mode, wrappers)
    assert load_hyperparams("sac", REPLAN_ENV_ID, path, obs_mode="raw") == load_hyperparams(
        "sac", REPLAN_ENV_ID, CONFIG_DIR / "sac_spin.yaml", obs_mode="raw"
    )


def test_env_kwargs_must_be_a_mapping_of_keyword_names():
    with pytest.raises(ValueError, match=r"key 'env_kwargs' must be dict, got"):
        validate_hyperparams("sac", {"n_timesteps": 10, "policy": "MlpPolicy", "env_kwargs": ["serve", "mixed"]})
    with pytest.raises(ValueError, match=r"key 'env_kwargs' must map keyword names to values, got keys \[3\]"):
        validate_hyperparams("sac", {"n_timesteps": 10, "policy": "MlpPolicy", "env_kwargs": {3: "mixed"}})


def test_an_unknown_env_kwarg_is_an_error_listing_the_accepted_ones(tmp_path, capsys):
    """A YAML's env_kwargs (here through --hp) with a key the env does not take: exit 2 before the run folder is
    made, naming the key and the env's keywords; evaluate refuses it the same way."""
    from agents.cli import main
    from agents.config import check_env_kwargs, env_keywords
    from agents.evaluation import evaluate

    run = tmp_path / "run"
    assert main(["train", "--hp", "env_kwargs={serv: mixed}", "--episodes", "2", "--out", str(run), "--json"]) == 2
    err = json.loads(capsys.readouterr().out)["error"]
    assert "unknown keyword(s) 'serv' for PingPong-v0; accepted: " in err and "obs_mode" in err and "serve" in err
    assert not run.exists()
    with pytest.raises(ValueError, match=r"unknown keyword\(s\) 'frames' for PingPongReplan-v0; accepted: .*replan"):
        evaluate(policy="scripted", env_id="PingPongReplan-v0", episodes=1, env_kwargs={"frames": 3})
    check_env_kwargs("PingPong-v0", {"serve": "mixed", "config": {}, "obs_mode": "raw", "max_episode_steps": 1})
    assert "g" in env_keywords("Pendulum-v1")
