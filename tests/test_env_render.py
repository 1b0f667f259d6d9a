"""``pingpong render`` writes an animated GIF of scripted episodes; bad arguments are clear errors."""

import json

import imageio.v3 as iio
import pytest

from agents.cli import main


def test_render_writes_gif(tmp_path, capsys):
    out = tmp_path / "ep.gif"
    code = main(
        [
            "render",
            "--env",
            "PingPong-v0",
            "--obs-mode",
            "oracle",
            "--episodes",
            "1",
            "--width",
            "80",
            "--height",
            "60",
            "--out",
            str(out),
            "--json",
        ]
    )
    assert code == 0
    data = json.loads(capsys.readouterr().out.strip().splitlines()[-1])
    frames = iio.imread(out, index=None)
    # (the GIF writer may merge identical consecutive frames)
    assert 10 < frames.shape[0] <= data["frames"] and frames.shape[1:3] == (60, 80)
    assert data["episodes"][0]["outcome"] in ("return", "net", "out", "miss", "double_bounce")


def test_render_a_replanning_episode_draws_the_arm_along_its_replans(tmp_path, capsys):
    """``pingpong render --env PingPongReplan-v0``: the episode is played decision by decision to its end, and
    the arm drawn at each frame time is the plan in force then (the ready pose before the first decision)."""
    import gymnasium as gym
    import numpy as np

    from policies.scripted import ScriptedController

    out = tmp_path / "replan.gif"
    assert (
        main(
            [
                "render",
                "--env",
                "PingPongReplan-v0",
                "--serve",
                "mixed",
                "--episodes",
                "1",
                "--width",
                "64",
                "--height",
                "48",
                "--out",
                str(out),
                "--json",
            ]
        )
        == 0
    )
    data = json.loads(capsys.readouterr().out.strip().splitlines()[-1])
    assert data["frames"] > 10 and out.is_file()
    env = gym.make("PingPongReplan-v0", serve="mixed")
    ctl = ScriptedController(env)
    obs, _ = env.reset(seed=0)
    done = False
    while not done:
        obs, _, done, _, info = env.step(ctl.act(obs))
    assert data["episodes"][0]["outcome"] == info["outcome"]
    u = env.unwrapped
    plans = u._plans
    assert len(plans) >= 2
    np.testing.assert_array_equal(u._arm_q(plans[0].t0 - 0.01), u.task.arm.kin.home)
    t = 0.5 * (plans[0].t0 + plans[1].t0)
    np.testing.assert_array_equal(u._arm_q(t), plans[0].at(t)[0])
    t = plans[-1].t0 + 0.01
    np.testing.assert_array_equal(u._arm_q(t), plans[-1].at(t)[0])
    env.close()


def test_render_takes_task_settings_as_evaluate_does(tmp_path, capsys):
    """``--set arm.rail_limit=1.2``: mixed seed 28 crosses the hit plane 1.35 m to the side, out of the packaged
    rail's reach (missed by the true-state controller) and within the wider rail's (returned)."""
    outcomes = []
    for extra in ([], ["--set", "arm.rail_limit=1.2"]):
        assert (
            main(
                [
                    "render",
                    "--env",
                    "PingPong-v0",
                    "--obs-mode",
                    "oracle",
                    "--serve",
                    "mixed",
                    "--seed",
                    "28",
                    "--episodes",
                    "1",
                    "--width",
                    "32",
                    "--height",
                    "24",
                    "--out",
                    str(tmp_path / "r.gif"),
                    "--json",
                    *extra,
                ]
            )
            == 0
        )
        outcomes.append(json.loads(capsys.readouterr().out.strip().splitlines()[-1])["episodes"][0]["outcome"])
    assert outcomes == ["miss", "return"]


@pytest.mark.parametrize(
    "args,msg",
    [
        (["--episodes", "0"], "episodes"),
        (["--out", "x.avi"], ".gif"),
        (["--env", "Nope-v0"], "unknown env"),
        (["--policy", "/no/such.zip"], "not found"),
        (["--set", "arm.rail_limit=9"], "(0, 3] m"),
        (["--set", "nope=1"], "unknown task"),
        (["--set", "=1"], "expected KEY=VALUE"),
    ],
)
def test_render_bad_arguments(args, msg, capsys):
    assert main(["render", *args]) == 2
    assert msg in capsys.readouterr().err


def test_human_render_without_a_display_raises_at_once_and_check_env_finishes():
    """Without a display, render_mode='human' is a clear error in the caller's process (PyBullet's GUI would wait
    for ever or end the process), and gymnasium's checker with its render checks finishes with that error."""
    import os
    import subprocess
    import sys

    code = (
        "import gymnasium as gym, pingpong_env\n"
        "from gymnasium.utils.env_checker import check_env\n"
        "from pingpong_env.world.client import DisplayUnavailableError\n"
        "try:\n"
        "    check_env(gym.make('PingPong-v0').unwrapped)\n"
        "    print('PASSED')\n"
        "except DisplayUnavailableError as e:\n"
        "    print('ERROR', e)\n"
    )
    env = {k: v for k, v in os.environ.items() if k not in ("DISPLAY", "WAYLAND_DISPLAY")}
    out = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True, timeout=300)
    assert out.returncode == 0, out.stderr[-2000:]
    assert "ERROR render_mode='human' needs a display" in out.stdout, out.stdout
    assert "rgb_array" in out.stdout and "pingpong render" in out.stdout


@pytest.mark.parametrize("display,msg", [(None, "DISPLAY is not set"), (":97", "cannot connect to the X server")])
def test_human_render_errors_name_the_problem(monkeypatch, display, msg):
    import gymnasium as gym

    import pingpong_env  # noqa: F401
    from pingpong_env.world.client import DisplayUnavailableError

    if display is None:
        monkeypatch.delenv("DISPLAY", raising=False)
    else:
        monkeypatch.setenv("DISPLAY", display)  # no X server listens there
    with pytest.raises(DisplayUnavailableError, match=msg):
        gym.make("PingPong-v0", render_mode="human")


def test_render_writes_mp4(tmp_path, capsys):
    out = tmp_path / "ep.mp4"
    assert (
        main(
            [
                "render",
                "--env",
                "PingPong-v0",
                "--obs-mode",
                "oracle",
                "--episodes",
                "1",
                "--width",
                "96",
                "--height",
                "72",
                "--out",
                str(out),
                "--json",
            ]
        )
        == 0
    )
    data = json.loads(capsys.readouterr().out.strip().splitlines()[-1])
    frames = iio.imread(out, index=None)
    assert frames.shape == (data["frames"], 72, 96, 3)


def test_markers_are_drawn_where_the_points_are():
    """The render camera's projection puts a world point on the pixels where PyBullet draws a body at that point
    (checked with the orange ball itself), and the predicted hit marker is drawn there, only with markers on."""
    import gymnasium as gym
    import numpy as np

    import pingpong_env  # noqa: F401
    from pingpong_env.render import HIT_COLOUR

    envs = [
        gym.make("PingPong-v0", obs_mode="oracle", render_mode="rgb_array", render_size=(320, 240), render_markers=m)
        for m in (False, True)
    ]
    try:
        for e in envs:
            e.reset(seed=4)
        u = envs[0].unwrapped
        world = u.task.world
        p = np.array([0.4, 0.1, 0.25])
        world.client.resetBasePositionAndOrientation(world.ball_id, [0.0, 0.0, -5.0], [0, 0, 0, 1])  # under the floor
        without = u._frame().astype(int)
        world.client.resetBasePositionAndOrientation(world.ball_id, p.tolist(), [0, 0, 0, 1])
        ys, xs = np.nonzero(np.abs(u._frame().astype(int) - without).sum(axis=-1) > 60)  # the ball's pixels
        assert len(xs) > 3
        px = u._camera.project(p[None])[0][0]
        assert abs(xs.mean() + 0.5 - px[0]) < 1.5 and abs(ys.mean() + 0.5 - px[1]) < 1.5, (
            xs.mean(),
            ys.mean(),
            px,
        )  # pixel i spans [i, i + 1)
        hit = envs[1].unwrapped.estimate.hit_pos
        hx, hy = envs[1].unwrapped._camera.project(np.asarray(hit)[None])[0][0]
        plain, marked = envs[0].unwrapped._frame(), envs[1].unwrapped._frame()
        r = 7  # the square's outline lies within 5-7 px of its centre at 240 px height
        win = (slice(int(hy) - r, int(hy) + r + 1), slice(int(hx) - r, int(hx) + r + 1))
        is_hit_colour = np.all(np.abs(marked[win].astype(int) - HIT_COLOUR) < 10, axis=-1)
        assert is_hit_colour.sum() >= 10
        assert not np.all(np.abs(plain[win].astype(int) - HIT_COLOUR) < 10, axis=-1).any()
    finally:
        for e in envs:
            e.close()
