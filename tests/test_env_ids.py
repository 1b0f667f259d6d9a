"""The three Gymnasium ids take ``obs_mode=``; the per-mode ids of 0.1 make the same environments with a warning
naming the new id and mode; an unknown id or mode is an error listing the accepted ones."""

import re
import warnings

import gymnasium as gym
import numpy as np
import pytest

import pingpong_env  # noqa: F401  (registers the ids)
from pingpong_env.observations import OBS_MODES
from pingpong_env.registration import (
    ACCEPTED_IDS,
    DEPRECATED_IDS,
    ENTRY_POINTS,
    ENV_IDS,
    GOAL_ENV_IDS,
    REPLAN_ENV_IDS,
    resolve_id,
)

warnings.filterwarnings("ignore", category=RuntimeWarning)

#: the ids of 0.1, written out here (not derived from the registration module under test)
OLD_IDS = {
    "PingPongFixed-v0": ("PingPong-v0", "fixed"),
    "PingPongPoly-v0": ("PingPong-v0", "poly"),
    "PingPongLearned-v0": ("PingPong-v0", "learned"),
    "PingPongOracle-v0": ("PingPong-v0", "oracle"),
    "PingPongRaw-v0": ("PingPong-v0", "raw"),
    "PingPongReplanFixed-v0": ("PingPongReplan-v0", "fixed"),
    "PingPongReplanPoly-v0": ("PingPongReplan-v0", "poly"),
    "PingPongReplanLearned-v0": ("PingPongReplan-v0", "learned"),
    "PingPongReplanOracle-v0": ("PingPongReplan-v0", "oracle"),
    "PingPongReplanRaw-v0": ("PingPongReplan-v0", "raw"),
}


def test_three_ids_and_every_old_one_registered():
    assert tuple(ENTRY_POINTS) == ("PingPong-v0", "PingPongReplan-v0", "PingPongGoal-v0")
    assert DEPRECATED_IDS == OLD_IDS
    for env_id in (*ENTRY_POINTS, *OLD_IDS):
        assert env_id in gym.registry, env_id
    # the names code outside imports keep their meaning: id -> the obs_mode it makes by default
    assert ENV_IDS == {"PingPong-v0": "adaptive", **{k: m for k, (n, m) in OLD_IDS.items() if n == "PingPong-v0"}}
    assert REPLAN_ENV_IDS == {
        "PingPongReplan-v0": "adaptive",
        **{k: m for k, (n, m) in OLD_IDS.items() if n == "PingPongReplan-v0"},
    }
    assert GOAL_ENV_IDS == {"PingPongGoal-v0": "PingPongGoalEnv"}


@pytest.mark.parametrize("old", list(OLD_IDS))
def test_a_deprecated_id_makes_the_new_id_with_its_obs_mode_and_warns(old):
    new, mode = OLD_IDS[old]
    with pytest.warns(FutureWarning) as record:
        a = gym.make(old, serve="mixed")
    msgs = [str(w.message) for w in record if issubclass(w.category, FutureWarning)]
    assert len(msgs) == 1 and old in msgs[0] and f"{new} with obs_mode={mode!r}" in msgs[0], msgs
    assert record[0].filename == __file__  # the warning points at the caller's gym.make
    with warnings.catch_warnings():
        warnings.simplefilter("error", FutureWarning)  # the new id and kwarg warn about nothing
        b = gym.make(new, obs_mode=mode, serve="mixed")
    try:
        assert type(a.unwrapped) is type(b.unwrapped) and a.unwrapped.obs_mode == mode
        assert a.observation_space == b.observation_space and a.action_space == b.action_space
        oa, ia = a.reset(seed=7)
        ob, ib = b.reset(seed=7)
        np.testing.assert_array_equal(oa, ob)
        assert ia == ib
    finally:
        a.close()
        b.close()


def test_an_obs_mode_given_to_a_deprecated_id_wins():
    with pytest.warns(FutureWarning, match="PingPong-v0 with obs_mode='fixed'"):
        env = gym.make("PingPongFixed-v0", obs_mode="oracle")
    assert env.unwrapped.obs_mode == "oracle"
    env.close()


@pytest.mark.parametrize("env_id", list(ENTRY_POINTS))
def test_an_unknown_obs_mode_lists_the_accepted_ones(env_id):
    with pytest.raises(ValueError, match="unknown obs_mode 'bogus'; accepted: " + re.escape(", ".join(OBS_MODES))):
        gym.make(env_id, obs_mode="bogus")


def test_resolve_id_maps_old_ids_and_refuses_unknown_ones_listing_the_accepted():
    assert resolve_id("PingPongReplan-v0", "raw") == ("PingPongReplan-v0", "raw")
    assert resolve_id("PingPong-v0") == ("PingPong-v0", None)
    with pytest.warns(FutureWarning, match="PingPongReplan-v0 with obs_mode='oracle'"):
        assert resolve_id("PingPongReplanOracle-v0") == ("PingPongReplan-v0", "oracle")
    with pytest.warns(FutureWarning):
        assert resolve_id("PingPongReplanOracle-v0", "raw") == ("PingPongReplan-v0", "raw")
    with pytest.raises(ValueError) as exc:
        resolve_id("PingPongBogus-v0")
    msg = str(exc.value)
    assert "unknown env id 'PingPongBogus-v0'" in msg
    assert all(env_id in msg for env_id in (*ENTRY_POINTS, *OLD_IDS)) and ACCEPTED_IDS[0] == "PingPong-v0"
    with pytest.raises(gym.error.Error):  # gymnasium's own error for an id nobody registered
        gym.make("PingPongBogus-v0")


def test_no_subclass_only_sets_the_obs_mode():
    import pingpong_env.envs as envs
    import pingpong_env.replan as replan

    classes = {
        name
        for mod in (envs, replan)
        for name, obj in vars(mod).items()
        if isinstance(obj, type) and issubclass(obj, gym.Env) and obj.__module__ == mod.__name__
    }
    assert classes == {"PingPongEnv", "PingPongGoalEnv", "PingPongReplanEnv"}


@pytest.mark.parametrize(
    "argv, msg",
    [
        (["--env", "PingPongBogus-v0"], "unknown env id 'PingPongBogus-v0'; accepted: PingPong-v0, PingPongReplan-v0"),
        (["--obs-mode", "bogus"], "unknown obs_mode 'bogus'; accepted: " + ", ".join(OBS_MODES)),
        (["--serve", "lob"], "unknown serve preset 'lob'; accepted: paper"),
    ],
)
@pytest.mark.parametrize("command", ["render", "returnable"])
def test_the_policy_commands_refuse_unknown_names_listing_the_accepted(command, argv, msg, capsys):
    import json

    from agents.cli import main

    assert main([command, *argv, "--episodes", "1", "--json"]) == 2
    assert msg in json.loads(capsys.readouterr().out)["error"]


def test_the_policy_commands_take_a_deprecated_id_as_the_new_one(capsys, tmp_path):
    import json

    from agents.cli import main

    argv = ["returnable", "--episodes", "1", "--faces", "3", "--speeds", "2", "--seed", "4", "--json"]
    with pytest.warns(FutureWarning, match="PingPongReplan-v0 with obs_mode='oracle'"):
        assert main([*argv, "--env", "PingPongReplanOracle-v0"]) == 0
    old = json.loads(capsys.readouterr().out)
    assert main([*argv, "--env", "PingPongReplan-v0", "--obs-mode", "oracle"]) == 0
    new = json.loads(capsys.readouterr().out)
    assert old == new and new["env_id"] == "PingPongReplan-v0" and new["obs_mode"] == "oracle"
