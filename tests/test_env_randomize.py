"""Randomised physics and sensing (``TaskConfig.randomize``): off by default, drawn per episode from the reset's
seed, applied to the world the episode is played in (checked against an independent integration and against the
same settings fixed), never to the robot's model; bad keys and ranges are errors naming them."""

from __future__ import annotations

import math

import gymnasium as gym
import numpy as np
import pytest
from scipy.integrate import solve_ivp

import pingpong_env  # noqa: F401  (registers the ids)
from pingpong_env.envs import prediction_estimate, predictor_settings
from pingpong_env.observations import estimate_obs
from pingpong_env.task import (
    DEFAULT_RANDOMIZATION,
    RANDOMIZABLE_KEYS,
    HittingTask,
    TaskConfig,
    parse_task_settings,
    task_config_with,
)
from pingpong_env.world.aero import AeroParams
from pingpong_env.world.camera import CameraConfig

ACTION = np.array([0.0, 0.0, 0.0, 0.2, 0.0, 0.3])


def _env(config=None, obs_mode="oracle", **kw):
    return gym.make("PingPong-v0", obs_mode=obs_mode, config=config, **kw).unwrapped


def _serve():
    """A legal serve of the default preset (with its spin)."""
    env = _env()
    env.reset(seed=3)
    s = env.episode.serve
    env.close()
    return s


# -------------------------------------------------------------------------------------------- off by default


def test_off_by_default_draws_nothing_and_plays_the_default_episodes():
    """The default config randomises nothing; an env with randomize null or {} plays the default env's episodes
    (obs, outcome, reward equal) and its info has no "randomized" key."""
    assert TaskConfig().randomize == () and TaskConfig().randomize_ranges == {}
    envs = [_env(), _env({"randomize": None}), _env({"randomize": {}})]
    try:
        for seed in (0, 1):
            got = []
            for env in envs:
                obs, info0 = env.reset(seed=seed)
                _, r, _, _, info = env.step(ACTION)
                assert "randomized" not in info0 and "randomized" not in info
                got.append((obs.tolist(), r, info["outcome"], info["landing"]))
            assert got[0] == got[1] == got[2]
    finally:
        for env in envs:
            env.close()


def test_draws_at_the_nominal_values_are_the_nominal_world():
    """Point ranges [v, v] at the nominal values: the episode is the nominal task's episode of the same seed (the
    draws come from a child stream, the episode's own stream is left as it is)."""
    nominal = TaskConfig()
    a = nominal.world.aero
    ranges = {"world.aero.c_d": [a.c_d, a.c_d], "world.aero.c_l": [a.c_l, a.c_l], "camera.latency": [0.0, 0.0]}
    rand = HittingTask(task_config_with({"randomize": ranges}))
    plain = HittingTask(nominal)
    try:
        rng = np.random.default_rng(7)
        ep = rand.new_episode(rng)
        ref = plain.new_episode(np.random.default_rng(7))
        assert ep.randomized == {"camera.latency": 0.0, "world.aero.c_d": a.c_d, "world.aero.c_l": a.c_l}
        np.testing.assert_array_equal(ep.traj_in.pos, ref.traj_in.pos)
        np.testing.assert_array_equal(ep.frames.pos, ref.frames.pos)
        assert ep.t_d == ref.t_d and ep.target == ref.target
    finally:
        rand.close()
        plain.close()


def test_a_seed_draws_the_same_serve_in_a_shifted_world():
    """Paired worlds: a seed's serve is the default env's (a narrow C_D range keeps each first serve legal in
    both); the flight differs."""
    plain, shifted = _env(), _env({"randomize": {"world.aero.c_d": [0.46, 0.48]}})
    try:
        for seed in (0, 1):
            _, a = plain.reset(seed=seed)
            _, b = shifted.reset(seed=seed)
            assert a["serve"] == b["serve"] and a["serve_draws"] == b["serve_draws"]
            assert np.abs(plain.episode.traj_in.pos[-1] - shifted.episode.traj_in.pos[-1]).max() > 1e-4
    finally:
        plain.close()
        shifted.close()


# ------------------------------------------------------------------------------------------------ the draws


def test_default_draws_lie_in_their_ranges_differ_by_seed_repeat_by_seed_and_are_in_info():
    env = _env({"randomize": "default"})
    try:
        draws = {}
        for seed in (0, 1, 0):
            _, info0 = env.reset(seed=seed)
            _, _, _, _, info = env.step(ACTION)
            assert info0["randomized"] == info["randomized"] == env.episode.randomized
            d = info["randomized"]
            assert set(d) == set(DEFAULT_RANDOMIZATION)
            for k, v in d.items():
                lo, hi = DEFAULT_RANDOMIZATION[k]
                assert lo <= v <= hi, (k, v)
            if seed in draws:
                assert d == draws[seed]
            draws[seed] = d
        assert all(
            draws[0][k] != draws[1][k] for k in draws[0] if DEFAULT_RANDOMIZATION[k][0] < DEFAULT_RANDOMIZATION[k][1]
        )
        # the episode's world carries the draws; the env's (the robot's) config stays nominal
        ep = env.episode
        assert ep.config.world.aero.c_d == d["world.aero.c_d"] and ep.config.paddle.friction == d["paddle.friction"]
        assert env.config.world == TaskConfig().world and env.config.camera == TaskConfig().camera
        assert env.task.world.flight.kd == pytest.approx(ep.config.world.aero.k_d, rel=1e-15)
        # the PyBullet ball body carries the drawn mass
        mass = env.task.world.client.getDynamicsInfo(env.task.world.ball_id, -1)[0]
        assert mass == pytest.approx(d["world.aero.mass"], rel=1e-9)
    finally:
        env.close()


def test_the_replanning_env_reports_the_draws_at_every_step():
    env = gym.make("PingPongReplan-v0", obs_mode="oracle", config={"randomize": {"camera.rate_hz": [100, 140]}})
    try:
        _, info = env.reset(seed=2)
        rate = info["randomized"]["camera.rate_hz"]
        assert 100 <= rate <= 140
        done, steps = False, 0
        while not done:
            _, _, done, _, info = env.step(ACTION)
            assert info["randomized"] == {"camera.rate_hz": rate}
            steps += 1
        assert steps > 1
    finally:
        env.close()


# ------------------------------------------------------------------------------------- the physics they set


def _reference_flight(serve, c_d: float, t: np.ndarray) -> np.ndarray:
    """Positions at times ``t`` before the first bounce: solve_ivp of drag, Magnus with exponentially decaying
    spin, gravity less buoyancy (the aerodynamic law written out here, not the world's integrator)."""
    a = AeroParams()
    area = math.pi * a.radius**2
    kd = 0.5 * a.rho * c_d * area / a.mass
    km = 0.5 * a.rho * a.c_l * area * a.radius / a.mass
    g = a.g * (1.0 - a.rho * (4.0 / 3.0) * math.pi * a.radius**3 / a.mass)
    w0 = np.asarray(serve.spin, float)

    def rhs(tt, y):
        v = y[3:]
        w = w0 * math.exp(-a.spin_decay * tt)
        acc = -kd * np.linalg.norm(v) * v + km * np.cross(w, v)
        acc[2] -= g
        return np.concatenate([v, acc])

    sol = solve_ivp(rhs, (0.0, float(t[-1])), np.concatenate([serve.pos, serve.vel]), t_eval=t, rtol=1e-11, atol=1e-13)
    return sol.y[:3].T


def test_a_drawn_drag_coefficient_flies_the_ball_as_that_drag_does():
    """With randomize {c_d: [0.40, 0.50]} and one serve: the incoming flight up to the bounce is the independent
    integration with the drawn C_D (and not with the nominal one); the same as a task with that C_D fixed; and
    more drag meets the hit plane later and slower."""
    serve = _serve()
    env = _env({"randomize": {"world.aero.c_d": [0.40, 0.50]}})
    rows = []
    try:
        for seed in range(3):
            env.reset(seed=seed, options={"serve": serve})
            ep = env.episode
            c_d = ep.randomized["world.aero.c_d"]
            bounce = next(e for e in ep.traj_in.events if e.kind == "table")
            pre = ep.traj_in.t < bounce.t - 1e-9
            t = ep.traj_in.t[pre]
            ref = _reference_flight(serve, c_d, t)
            assert np.abs(ep.traj_in.pos[pre] - ref).max() < 1e-6
            if abs(c_d - 0.47) > 0.01:
                assert np.abs(ep.traj_in.pos[pre] - _reference_flight(serve, 0.47, t)).max() > 1e-3
            rows.append((c_d, ep.truth.hit_t, float(ep.truth.hit_vel[0]), ep.traj_in))
    finally:
        env.close()
    # the same C_D as a fixed setting: the same flight
    fixed = HittingTask(task_config_with({"world.aero.c_d": rows[0][0]}))
    try:
        ep = fixed.new_episode(np.random.default_rng(0), serve=serve)
        np.testing.assert_allclose(ep.traj_in.pos, rows[0][3].pos, rtol=0, atol=1e-12)
    finally:
        fixed.close()
    rows.sort()
    assert len({r[0] for r in rows}) == 3
    assert rows[0][1] < rows[1][1] < rows[2][1]  # later at the hit plane
    assert rows[0][2] > rows[1][2] > rows[2][2]  # and slower


def test_a_drawn_rubber_restitution_returns_the_ball_faster():
    """Point ranges of the rubber's restitution (the same serve and frames): the livelier rubber sends the ball
    off faster, as the rebound's (1 + e) says."""
    speeds = {}
    for e in (0.6, 0.95):
        env = _env({"randomize": {"paddle.restitution_slow": [e, e], "paddle.restitution_fast": [e, e]}})
        try:
            env.reset(seed=4)
            _, _, _, _, info = env.step(ACTION)
            assert info["hit"], info["outcome"]
            speeds[e] = info["ball_speed_out"]
        finally:
            env.close()
    assert speeds[0.95] > speeds[0.6] + 0.1


def test_the_drawn_latency_and_frame_rate_set_the_frames_timing():
    env = _env({"randomize": {"camera.latency": [0.005, 0.03], "camera.rate_hz": [100.0, 140.0]}})
    try:
        seen = []
        for seed in (0, 1):
            _, info = env.reset(seed=seed)
            ep = env.episode
            lat, rate = info["randomized"]["camera.latency"], info["randomized"]["camera.rate_hz"]
            np.testing.assert_allclose(ep.frames.arrival - ep.frames.t, lat, atol=1e-12)
            np.testing.assert_allclose(np.diff(ep.frames.t)[:-1], 1.0 / rate, rtol=1e-9)
            # the decision waits for the delayed frame; only frames arrived by then are seen
            first = int(np.nonzero(ep.frames.pos[:, 0] >= env.config.decision_x)[0][0])
            assert ep.t_d == pytest.approx(float(ep.frames.t[first]) + lat, abs=1e-12)
            assert ep.n_seen == first + 1 and info["frames_seen"] == first + 1
            seen.append((lat, rate))
        assert seen[0] != seen[1]
    finally:
        env.close()


def test_the_predictor_keeps_its_nominal_settings_and_sees_the_drawn_frames():
    """The observation is a nominal predictor's (the camera's nominal noise as its measurement noise) fed the
    episode's frames, which the drawn camera made (noisier than nominal here)."""
    from predictor import make_predictor

    env = _env({"randomize": {"camera.noise_std": [0.008, 0.012], "world.aero.c_d": [0.40, 0.50]}}, obs_mode="paper")
    try:
        obs, info = env.reset(seed=5)
        ep = env.episode
        assert 0.008 <= ep.config.camera.noise_std[0] <= 0.012
        p = make_predictor("paper", hit_plane_x=env.config.hit_plane_x, **predictor_settings("paper", CameraConfig()))
        for t, xyz in zip(ep.seen_t, ep.seen_pos):
            p.update(float(t), xyz)
        expected = estimate_obs(prediction_estimate(p.predict()), ep.t_d, ep.target)
        np.testing.assert_array_equal(obs, expected)
        # the frames scatter about the true flight by the drawn noise, not the nominal 3 mm
        true_pos, _, _ = ep.traj_in.at(ep.frames.t)
        assert np.std(ep.frames.pos - true_pos) > 0.006
    finally:
        env.close()


# ---------------------------------------------------------------------------------------- settings and errors


def test_the_command_line_forms():
    """--set randomize=default, a whole mapping, and randomize.KEY=[low, high] adding or replacing one range."""
    cfg = task_config_with(parse_task_settings(["randomize=default", "randomize.camera.latency=[0, 3e-2]"]))
    assert cfg.randomize_ranges["camera.latency"] == (0.0, 0.03)
    assert len(cfg.randomize) == len(DEFAULT_RANDOMIZATION)
    cfg = task_config_with(parse_task_settings(["randomize={world.aero.c_d: [0.40, 0.50]}"]))
    assert cfg.randomize == (("world.aero.c_d", 0.40, 0.50),)
    cfg = task_config_with({"randomize": {"world": {"aero": {"c_d": [0.4, 0.5]}}}})  # nested YAML
    assert cfg.randomize_ranges == {"world.aero.c_d": (0.4, 0.5)}
    assert task_config_with({"randomize": None}, cfg).randomize == ()
    assert set(DEFAULT_RANDOMIZATION) <= set(RANDOMIZABLE_KEYS)


@pytest.mark.parametrize(
    "randomize, message",
    [
        (
            {"aero.c_d": [0.4, 0.5]},
            r"'aero.c_d' cannot be randomised \(did you mean 'world.aero.c_d'\?\).*camera.latency",
        ),
        ({"decision_x": [-0.4, -0.2]}, r"'decision_x' cannot be randomised; randomisable keys: world.aero.c_d"),
        ({"world.aero.c_d": [0.5, 0.4]}, r"randomize\['world.aero.c_d'\] must be \[low, high\].*low <= high"),
        ({"world.aero.c_d": [0.5]}, r"randomize\['world.aero.c_d'\] must be \[low, high\]"),
        ({"world.aero.c_d": [0.4, math.nan]}, r"randomize\['world.aero.c_d'\] must be \[low, high\]"),
        ({"world.aero.c_d": [-0.1, 0.5]}, r"randomize\['world.aero.c_d'\] = \[-0.1, 0.5\]: AeroParams.c_d"),
        ({"camera.dropout": [0.0, 1.0]}, r"randomize\['camera.dropout'\].*CameraConfig.dropout must be in \[0, 1\)"),
        ({"world.table_rebound.restitution": [0.9, 1.1]}, r"restitution'\] = \[0.9, 1.1\].*in \[0, 1\]"),
        ("sometimes", r"randomize must be \"default\""),
    ],
)
def test_bad_keys_and_ranges_are_errors_naming_them(randomize, message):
    with pytest.raises(ValueError, match=message):
        TaskConfig(randomize=randomize)
    with pytest.raises(ValueError, match=message):
        _env({"randomize": randomize})


def test_a_range_is_checked_against_the_other_settings():
    """camera.phase must stay below a frame period: a range reaching a rate above 1/phase is refused, naming the key
    (the phase alone is fine at the nominal 100 Hz)."""
    with pytest.raises(ValueError, match=r"randomize\['camera.rate_hz'\].*CameraConfig.phase"):
        task_config_with({"camera.rate_hz": 100, "camera.phase": 0.009, "randomize.camera.rate_hz": [100, 120]})
    with pytest.raises(ValueError, match=r"randomize\['camera.latency'\]"):
        parse_task_settings(["randomize.camera.latency=[0.02,0.01]"])


def test_an_ablation_grid_over_randomize_validates():
    from agents.ablation import AblationConfig, parse_grid, run_name

    grid = parse_grid(["randomize=[null, default, {world.aero.c_d: [0.40, 0.50]}]"])
    cfg = AblationConfig(grid=grid, episodes=10, modes=("paper",), seeds=(0,))
    cfg.validate()
    names = [run_name(t["mode"], t["seed"], t["settings"]) for t in cfg.trials()]
    assert len(set(names)) == 3 and names[2] == "paper_s0_randomize=world.aero.c_d:0.4,0.5"
    AblationConfig(grid=parse_grid(["randomize.world.aero.c_d=[[0.45, 0.49], [0.40, 0.50]]"])).validate()
    with pytest.raises(ValueError, match=r"grid randomize=.*'aero.c_l' cannot be randomised"):
        AblationConfig(grid={"randomize": [None, {"aero.c_l": [1.0, 2.0]}]}).validate()


def test_the_transfer_training_config_is_sac_with_the_default_randomisation():
    from pathlib import Path

    from agents.config import TrainConfig, load_hyperparams

    configs = Path(__file__).resolve().parents[1] / "agents" / "configs"
    base = load_hyperparams("sac", "PingPong-v0", configs / "sac.yaml")
    hp = load_hyperparams("sac", "PingPong-v0", configs / "sac_randomized.yaml")
    assert hp["env_kwargs"] == {"config": {"randomize": "default"}}
    skip = ("env_kwargs", "n_timesteps")
    assert {k: v for k, v in hp.items() if k not in skip} == {k: v for k, v in base.items() if k not in skip}
    kw = TrainConfig(env_id="PingPong-v0", hyperparams=hp).make_env_kwargs()
    env = _env(**kw)
    try:
        _, info = env.reset(seed=0)
        assert set(info["randomized"]) == set(DEFAULT_RANDOMIZATION)
    finally:
        env.close()


def test_a_drawn_dropout_loses_frames():
    """Point ranges of the dropout (the same serve): 40 % lost frames leave
    about 60 % of the lossless camera's frames, each at a capture instant of the lossless ones."""
    frames = {}
    for p in (0.0, 0.4):
        env = _env({"randomize": {"camera.dropout": [p, p]}})
        try:
            env.reset(seed=6)
            frames[p] = env.episode.frames.t
        finally:
            env.close()
    kept = len(frames[0.4]) / len(frames[0.0])
    assert 0.4 < kept < 0.8
    assert np.isin(frames[0.4], frames[0.0]).all()
