"""``pingpong returnable``: which seeded episodes some stroke of the action space returns, checked in the world."""

from __future__ import annotations

import json
import warnings

import gymnasium as gym
import numpy as np
import pytest

import pingpong_env  # noqa: F401
from agents.cli import main
from policies.returnable import ReturnableConfig, returnable


@pytest.fixture(scope="module")
def replan_oracle():
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)
        env = gym.make("PingPongReplan-v0", obs_mode="oracle", serve="mixed")
    yield env.unwrapped
    env.close()


def _constant_action(env, seed: int, stroke) -> np.ndarray:
    """The action that commands ``stroke`` (pitch, yaw, speed, contact point) at every decision of the true-state
    env (its estimate is the truth, so the command, and the plan, stay the same)."""
    pitch, yaw, u, c = stroke
    sc = env.scale
    env.reset(seed=seed)
    est = env._estimate
    return np.array(
        [
            0.0,
            (c[1] - est.hit_pos[1]) / sc.dy_pred,
            (c[2] - est.hit_pos[2]) / sc.dz_pred,
            pitch / sc.max_angle,
            yaw / sc.max_angle,
            2.0 * u / sc.max_speed - 1.0,
        ],
        np.float32,
    )


@pytest.mark.parametrize("seed", [65, 48])
def test_the_stroke_found_returns_the_ball_in_the_world_where_the_search_said(replan_oracle, seed):
    """The stroke the search returns, commanded at every decision, is swung by the planner and the PyBullet arm
    and returns the ball within a centimetre of the landing the search's rubber and flight model gave. Seed 48
    crosses 0.87 m to the side, beyond the rail's end: the true-state controller misses it (``late``), the
    search's constant stroke does not."""
    env = replan_oracle
    r = returnable(env, seed)
    assert r.returnable and r.reason == "" and r.in_time and r.stroke is not None
    a = _constant_action(env, seed, r.stroke)
    done = False
    while not done:
        _, _, done, _, info = env.step(a)
    assert info["outcome"] == "return" and info["plans"] == 1
    assert np.linalg.norm(np.asarray(info["landing"][:2]) - r.landing) < 0.01


def test_balls_out_of_reach_are_unreturnable_and_a_wider_rail_brings_one_in(replan_oracle):
    """Seed 66 crosses 1.52 m to the side, where no face of the paddle reaches (``reach``); seed 28 1.35 m to the
    side, where the arm reaches some faces but none of them can send the ball onto the opponent's half
    (``landing``); with the rail at +-1.2 m it is returnable, as the true-state controller finds (returned there,
    missed on the packaged rail: tests/test_env_replan.py)."""
    r66 = returnable(replan_oracle, 66)
    assert not r66.returnable and r66.reason == "reach" and r66.reachable_faces == 0 and abs(r66.hit_pos[1]) > 1.5
    r28 = returnable(replan_oracle, 28)
    assert not r28.returnable and r28.reason == "landing" and r28.reachable_faces > 0 and r28.landing_strokes == 0
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)
        wide = gym.make("PingPongReplan-v0", obs_mode="oracle", serve="mixed", config={"arm.rail_limit": 1.2}).unwrapped
    try:
        w28 = returnable(wide, 28)
        assert w28.returnable and w28.hit_pos == r28.hit_pos
        a = _constant_action(wide, 28, w28.stroke)
        done = False
        while not done:
            _, _, done, _, info = wide.step(a)
        assert info["outcome"] == "return"
    finally:
        wide.close()


@pytest.mark.parametrize("serve,seed,in_time", [("mixed", 20, False), ("topspin", 238, True), ("backspin", 9, True)])
def test_a_ball_the_controller_returns_is_returnable(serve, seed, in_time):
    """The ceiling holds what a policy achieves. Mixed seed 20 (crossing 1.16 m to the side) is returned by the
    true-state re-planning controller, whose last plan starts from a moving arm, though no stroke that lands it is
    swung in time from the ready pose at the first decision: returnable, not in time. Topspin seed 238 is returned
    with a still paddle at a face between the grid's points (pitch -17.7 deg), found by the stroke solver. Backspin
    seed 9, met 12 cm below the table's height, is lobbed back just over the table's end edge (the controller's own
    3 cm margin is no part of the ceiling)."""
    from policies.scripted import ScriptedController

    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)
        env = gym.make("PingPongReplan-v0", obs_mode="oracle", serve=serve).unwrapped
    try:
        ctl = ScriptedController(env)
        obs, _ = env.reset(seed=seed)
        done = False
        while not done:
            obs, _, done, _, info = env.step(ctl.act(obs))
        assert info["outcome"] == "return"
        r = returnable(env, seed)
        assert r.returnable and r.in_time == in_time
    finally:
        env.close()


@pytest.mark.parametrize(
    "kw,msg",
    [
        ({"faces": 4}, "odd integer"),
        ({"faces": 1}, "odd integer"),
        ({"speeds": 1}, ">= 2"),
        ({"offset_fractions": (0.5, 1.0)}, "(0, 1)"),
        ({"flight_s": 0.0}, "(0, 3]"),
    ],
)
def test_returnable_config_rejects_bad_grids(kw, msg):
    with pytest.raises(ValueError, match=msg.replace("[", r"\[").replace("(", r"\(").replace(")", r"\)")):
        ReturnableConfig(**kw)


def test_cli_counts_the_returnable_episodes(capsys):
    assert main(["returnable", "--episodes", "3", "--seed", "65", "--faces", "7", "--speeds", "9", "--json"]) == 0
    out = json.loads(capsys.readouterr().out.strip().splitlines()[-1])
    assert out["episodes"] == 3 and out["returnable"] == 2 and out["ceiling"] == pytest.approx(2 / 3)
    assert out["unreturnable_by_reason"] == {"reach": 1, "landing": 0, "no_crossing": 0}
    assert [r["seed"] for r in out["unreturnable"]] == [66] and out["in_time"] == 2
    for args, msg in (
        (["--episodes", "0"], "--episodes"),
        (["--jobs", "0"], "--jobs"),
        (["--env", "Nope-v0"], "unknown env"),
        (["--serve", "nope"], "unknown serve"),
        (["--set", "nope=1"], "unknown task"),
    ):
        assert main(["returnable", *args]) == 2
        assert msg in capsys.readouterr().err
