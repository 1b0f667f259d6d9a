"""Validation of the environment's configuration dataclasses: every documented range is refused just outside
(and for NaN, infinities, wrong types and wrong-length tuples) with a ValueError naming the field and the
accepted range, and accepted at its boundary values.

The ranges are written out here from the docstrings / error contracts (not imported from the code), so a
changed bound or a check that lets NaN or a string through fails a test."""

import math

import numpy as np
import pytest

from pingpong_env.robot.arm import ArmConfig
from pingpong_env.robot.paddle import PaddleConfig
from pingpong_env.robot.stroke import StrokeConfig
from pingpong_env.task import RewardConfig, TaskConfig
from pingpong_env.world.camera import CameraConfig
from pingpong_env.world.flight import WorldConfig
from pingpong_env.world.serves import PRESETS

NAN, INF = math.nan, math.inf
WRONG_TYPES = ["1", None, True, [0.5]]  # a string, nothing, a bool, a list: never a number

# (class, field, values refused, boundary values accepted, regex the message must match: field then range)
CASES = [
    # RewardConfig: weights in [0, 100], scales in (0, 10] m
    *[
        (RewardConfig, f, [-1e-9, 100.0 + 1e-9, NAN, INF, *WRONG_TYPES], [0.0, 100.0, 0, 100], rf"{f}\b.*\[0, 100\]")
        for f in ("w_return", "w_hit", "w_landing", "w_miss")
    ],
    *[
        (RewardConfig, f, [0.0, -0.1, 10.0 + 1e-9, NAN, INF, *WRONG_TYPES], [1e-9, 10.0], rf"{f}\b.*\(0, 10\] m")
        for f in ("landing_scale", "miss_scale")
    ],
    # TaskConfig
    (
        TaskConfig,
        "hit_plane_x",
        [1.4 - 1e-9, 2.0 + 1e-9, NAN, -INF, *WRONG_TYPES],
        [1.4, 2.0],
        r"hit_plane_x\b.*\[1\.4, 2(\.0)?\] m",
    ),
    (
        TaskConfig,
        "decision_x",
        [-1.2 - 1e-9, 1.2 + 1e-9, NAN, INF, *WRONG_TYPES],
        [-1.2, 1.2],
        r"decision_x\b.*\[-1\.2, 1\.2\] m",
    ),
    *[
        (TaskConfig, f, [0.005 - 1e-9, 0.2 + 1e-9, NAN, *WRONG_TYPES], [0.005, 0.2], rf"{f}\b.*\[0\.005, 0\.2\] s")
        for f in ("window_pre", "window_post")
    ],
    (
        TaskConfig,
        "return_duration",
        [0.5 - 1e-9, 5.0 + 1e-9, NAN, *WRONG_TYPES],
        [0.5, 5.0],
        r"return_duration\b.*\[0\.5, 5\] s",
    ),
    *[
        (TaskConfig, f, [0.0, -0.001, 0.002 + 1e-9, NAN, *WRONG_TYPES], [1e-6, 0.002], rf"{f}\b.*\(0, 0\.002\] s")
        for f in ("return_dt", "incoming_dt")
    ],
    (
        TaskConfig,
        "clear_steps",
        [0, -1, 3, 2.0, True, "2", None],
        [1, 2],
        r"clear_steps must be an integer >= 1 with clear_steps \* max\(return_dt, incoming_dt\) <= 0\.004 s",
    ),
    (TaskConfig, "serve", ["bogus", "", None, 3, ["paper"]], list(PRESETS), r"serve preset.*accepted: paper"),
    (
        TaskConfig,
        "full_physics",
        ["no", 1, 0, None],
        [True, False, np.bool_(True)],
        r"full_physics must be True or False",
    ),
    (
        TaskConfig,
        "target",
        [
            (-1.37, 0.0),
            (0.0, 0.0),
            (0.5, 0.0),
            (-0.8, 0.7625 + 1e-9),
            (-0.8, -0.7625 - 1e-9),
            (NAN, 0.0),
            (-0.8, NAN),
            (-0.8,),
            (-0.8, 0.0, 0.0),
            "ab",
            -0.8,
            (True, 0.0),
        ],
        [(-1.37 + 1e-9, 0.7625), (-1e-9, -0.7625), [-0.8, 0.0], np.array([-0.5, 0.1])],
        r"target\b.*\(-1\.37 < x < 0, \|y\| <= 0\.7625\)",
    ),
    (
        TaskConfig,
        "target_region",
        [
            (-1.37, -0.1, -0.5, 0.5),
            (-1.2, 0.0, -0.5, 0.5),
            (-0.5, -0.6, -0.5, 0.5),
            (-1.2, -0.2, 0.5, 0.4),
            (-1.2, -0.2, -0.8, 0.5),
            (-1.2, -0.2, -0.5, 0.77),
            (NAN, -0.2, -0.5, 0.5),
            (-1.2, -0.2, -0.5),
            None,
            "abcd",
        ],
        [(-1.2, -0.2, -0.5, 0.5), (-0.8, -0.8, 0.0, 0.0), [-1.36, -0.01, -0.7625, 0.7625]],
        r"target_region must be 4 finite numbers \(x_min, x_max, y_min, y_max\) \[m\] with x_min <= x_max, "
        r"y_min <= y_max, on the opponent's half \(-1\.37 < x < 0, \|y\| <= 0\.7625\)",
    ),
    (TaskConfig, "reach_hit_plane", ["no", 1, None], [True, False], r"reach_hit_plane must be True or False"),
    (TaskConfig, "min_hit_plane_vx", [-0.1, 5.1, NAN, None, "1"], [0.0, 1.0, 5.0], r"min_hit_plane_vx\b.*\[0, 5\] m/s"),
    *[
        (TaskConfig, f, [{}, None, "default", wrong()], [right()], rf"TaskConfig\.{f} must be an? {right.__name__}")
        for f, right, wrong in (
            ("reward", RewardConfig, StrokeConfig),
            ("arm", ArmConfig, RewardConfig),
            ("stroke", StrokeConfig, PaddleConfig),
            ("paddle", PaddleConfig, ArmConfig),
            ("camera", CameraConfig, WorldConfig),
            ("world", WorldConfig, CameraConfig),
        )
    ],
    # CameraConfig
    (
        CameraConfig,
        "rate_hz",
        [1.0 - 1e-9, 10000.0 + 1e-6, NAN, INF, *WRONG_TYPES],
        [1.0, 10000.0],
        r"rate_hz\b.*\[1, 10000\] Hz",
    ),
    (
        CameraConfig,
        "noise_std",
        [
            (0.003, 0.003),
            (0.003,) * 4,
            (NAN, 0.0, 0.0),
            (-1e-9, 0.0, 0.0),
            (0.0, 0.0, 1.0 + 1e-9),
            "0.003",
            None,
            -0.1,
            NAN,
            (True, 0.0, 0.0),
        ],
        [(0.0, 0.0, 0.0), (1.0, 1.0, 1.0), 0.003, [0.001, 0.002, 0.003]],
        r"noise_std\b.*\[0, 1\] m",
    ),
    *[
        (CameraConfig, f, [-1e-9, 1.0, NAN, *WRONG_TYPES], [0.0, 1.0 - 1e-9], rf"{f}\b.*\[0, 1\)")
        for f in ("dropout", "outlier_prob")
    ],
    (CameraConfig, "jitter_std", [-1e-9, 0.1 + 1e-9, NAN, *WRONG_TYPES], [0.0, 0.1], r"jitter_std\b.*\[0, 0\.1\]"),
    *[
        (CameraConfig, f, [-1e-9, 10.0 + 1e-9, NAN, INF, *WRONG_TYPES], [0.0, 10.0], rf"{f}\b.*\[0, 10\]")
        for f in ("latency", "outlier_scale")
    ],
    (
        CameraConfig,
        "phase",
        [-1e-9, 1.0 / 120.0, NAN, *WRONG_TYPES],
        [0.0, 1.0 / 120.0 - 1e-9],
        r"phase\b.*\[0, 0\.00833\d*\) s",
    ),
    # StrokeConfig
    *[
        (StrokeConfig, f, [0.02 - 1e-9, 1.0 + 1e-9, NAN, *WRONG_TYPES], [0.02, 1.0], rf"{f}\b.*\[0\.02, 1\] s")
        for f in ("follow_through", "min_swing")
    ],
    (StrokeConfig, "limit_margin", [0.0, 1.0 + 1e-9, NAN, *WRONG_TYPES], [1e-9, 1.0], r"limit_margin\b.*\(0, 1\]"),
    (
        StrokeConfig,
        "blade_half_thickness",
        [0.0, -0.001, 0.01 + 1e-9, NAN, *WRONG_TYPES],
        [1e-6, 0.01],
        r"blade_half_thickness\b.*\(0, 0\.01\] m",
    ),
    (
        StrokeConfig,
        "samples",
        [1, 0, -3, 41.0, True, "41", None],
        [2, 41, np.int64(5)],
        r"samples must be an integer >= 2",
    ),
    # PaddleConfig
    (
        PaddleConfig,
        "radius",
        [0.05 - 1e-9, 0.10 + 1e-9, NAN, *WRONG_TYPES],
        [0.05, 0.10],
        r"radius\b.*\[0\.05, 0\.1\] m",
    ),
    (
        PaddleConfig,
        "half_thickness",
        [0.0, 0.01 + 1e-9, NAN, *WRONG_TYPES],
        [1e-6, 0.01],
        r"half_thickness\b.*\(0, 0\.01\] m",
    ),
    *[
        (PaddleConfig, f, [-1e-9, 1.0 + 1e-9, NAN, *WRONG_TYPES], [0.0, 1.0], rf"{f}\b.*\[0, 1\]")
        for f in ("restitution_slow", "restitution_fast")
    ],
    (
        PaddleConfig,
        "speed_slow",
        [-1e-9, 20.0, 25.0, NAN, *WRONG_TYPES],
        [0.0, 20.0 - 1e-9],
        r"speed_slow and speed_fast must be finite numbers with 0 <= speed_slow < speed_fast \[m/s\]",
    ),
    (
        PaddleConfig,
        "speed_fast",
        [2.0, 1.0, INF, NAN, *WRONG_TYPES],
        [2.0 + 1e-9, 1e6],
        r"speed_slow and speed_fast must be finite numbers with 0 <= speed_slow < speed_fast \[m/s\]",
    ),
    (PaddleConfig, "friction", [-1e-9, 5.0 + 1e-9, NAN, *WRONG_TYPES], [0.0, 5.0], r"friction\b.*\[0, 5\]"),
    # ArmConfig
    (
        ArmConfig,
        "base_pos",
        [(1.37, 0.0, -0.3), (0.0, 0.0, 0.0), (NAN, 0.0, -0.3), (2.4, 0.0), (2.4, 0.0, -0.3, 0.0), "abc", None, 2.4],
        [(1.37 + 1e-9, 0.0, -0.3), [2.4, 0.0, -0.3]],
        r"base_pos\b.*(3 finite numbers|x > 1\.37 m)",
    ),
    (ArmConfig, "base_yaw", [NAN, INF, *WRONG_TYPES], [0.0, -math.pi, math.pi], r"base_yaw\b.*finite number"),
    (
        ArmConfig,
        "ready_pos",
        [(NAN, 0.0, 0.15), (1.65, 0.0), (1.65, 0.0, 0.15, 0.0), "abc", None],
        [(1.65, 0.0, 0.15), [1.6, 0.1, 0.2]],
        r"ready_pos\b.*3 finite numbers",
    ),
    (
        ArmConfig,
        "ready_pitch",
        [NAN, math.pi / 2 + 1e-6, -math.pi / 2 - 1e-6, *WRONG_TYPES],
        [-math.pi / 2, math.pi / 2],
        r"ready_pitch\b.*\[-1\.5708, 1\.5708\] rad",
    ),
    *[
        (ArmConfig, f, [0.0, 1.0 + 1e-9, NAN, *WRONG_TYPES], [1e-9, 1.0], rf"{f}\b.*\(0, 1\]")
        for f in ("position_gain", "velocity_gain")
    ],
    (ArmConfig, "urdf", [None, 3], ["", "arm.urdf"], r"urdf must be a path"),
    # WorldConfig
    (WorldConfig, "dt", [1e-5 - 1e-12, 1e-3 + 1e-12, NAN, INF], [1e-5, 1e-3], r"dt\b.*\[1e-5, 1e-3\] s"),
    (WorldConfig, "max_duration", [0.0, -1.0, 60.0 + 1e-9, NAN, INF], [1e-9, 60.0], r"max_duration\b.*\(0, 60\] s"),
    (WorldConfig, "rest_speed", [-1e-9, 1.0 + 1e-9, NAN, INF, "0.02"], [0.0, 1.0], r"rest_speed\b.*\[0, 1\] m/s"),
    (WorldConfig, "aero", [None, "x"], [], r"aero must be an AeroParams"),
    (WorldConfig, "table_rebound", [None, "x"], [], r"table_rebound must be a ReboundParams"),
]


def _ids():
    for cls, field, *_ in CASES:
        yield f"{cls.__name__}.{field}"


@pytest.mark.parametrize("cls, field, bad, good, match", CASES, ids=list(_ids()))
def test_out_of_range_values_are_refused_naming_field_and_range(cls, field, bad, good, match):
    for value in bad:
        with pytest.raises(ValueError, match=match):
            cls(**{field: value})


@pytest.mark.parametrize("cls, field, bad, good, match", CASES, ids=list(_ids()))
def test_boundary_values_are_accepted(cls, field, bad, good, match):
    for value in good:
        cfg = cls(**{field: value})
        assert getattr(cfg, field) is not None


def test_clear_steps_boundary_depends_on_the_flight_steps():
    """clear_steps * max(return_dt, incoming_dt) <= 4 ms: 4 steps of 1 ms are the most, 5 are refused."""
    assert TaskConfig(return_dt=0.001, incoming_dt=0.001, clear_steps=4).clear_steps == 4
    with pytest.raises(ValueError, match=r"clear_steps must be an integer >= 1.*<= 0\.004 s"):
        TaskConfig(return_dt=0.001, incoming_dt=0.001, clear_steps=5)
    with pytest.raises(ValueError, match=r"clear_steps must be an integer >= 1.*<= 0\.004 s"):
        TaskConfig(return_dt=0.001, incoming_dt=0.002, clear_steps=3)  # the larger step decides


def test_camera_phase_range_follows_the_rate():
    """phase must lie in [0, 1 / rate_hz): at 200 Hz, 4.9 ms passes and 5 ms is refused."""
    assert CameraConfig(rate_hz=200.0, phase=0.0049).phase == 0.0049
    with pytest.raises(ValueError, match=r"phase\b.*\[0, 0\.005\) s"):
        CameraConfig(rate_hz=200.0, phase=0.005)


def test_camera_noise_std_is_stored_as_three_floats():
    assert CameraConfig(noise_std=0.002).noise_std == (0.002, 0.002, 0.002)
    assert CameraConfig(noise_std=[0.001, 0.002, 0.003]).noise_std == (0.001, 0.002, 0.003)


def test_paddle_speed_pair_is_checked_together():
    """speed_slow < speed_fast is a relation, not two ranges: moving both keeps a valid pair valid."""
    assert PaddleConfig(speed_slow=30.0, speed_fast=40.0).restitution(35.0) == pytest.approx(0.825)
    with pytest.raises(ValueError, match=r"0 <= speed_slow < speed_fast \[m/s\], got speed_slow 5.0, speed_fast 5.0"):
        PaddleConfig(speed_slow=5.0, speed_fast=5.0)


def test_defaults_build():
    """The defaults themselves pass every check (each nested config included)."""
    cfg = TaskConfig()
    assert isinstance(cfg.reward, RewardConfig) and isinstance(cfg.camera, CameraConfig)
    assert cfg.target is None and cfg.reach_hit_plane  # None: a target drawn per episode from the region
    np.testing.assert_allclose(cfg.target_region, (-1.22, -0.15, -0.6125, 0.6125), atol=1e-12)


# --- settings by dotted path (the accuracy axes of an ablation sweep)


def test_task_config_with_sets_nested_fields_and_checks_them():
    from pingpong_env.task import ACCURACY_KEYS, task_config_keys, task_config_with

    cfg = task_config_with({"camera.noise_std": 0.002, "decision_x": -0.2, "camera": {"rate_hz": 60}})
    assert cfg.camera.noise_std == (0.002, 0.002, 0.002) and cfg.camera.rate_hz == 60 and cfg.decision_x == -0.2
    assert cfg.camera.dropout == CameraConfig().dropout and cfg.arm == TaskConfig().arm  # the rest untouched
    assert set(ACCURACY_KEYS) <= set(task_config_keys())
    with pytest.raises(ValueError, match=r"unknown TaskConfig setting 'camera.nois'.*noise_std, dropout"):
        task_config_with({"camera.nois": 0.1})
    with pytest.raises(ValueError, match=r"unknown TaskConfig setting 'foo'.*decision_x"):
        task_config_with({"foo": 1})
    with pytest.raises(ValueError, match=r"'camera' is a group.*camera\.noise_std"):
        task_config_with({"camera": 0.1})
    with pytest.raises(ValueError, match=r"CameraConfig\.dropout must be in \[0, 1\)"):
        task_config_with({"camera.dropout": 1.0})
    with pytest.raises(ValueError, match=r"CameraConfig\.rate_hz must be in \[1, 10000\] Hz"):
        task_config_with({"camera.rate_hz": "fast"})


def test_env_takes_config_as_a_mapping_and_reports_both_prediction_errors():
    import gymnasium as gym

    import pingpong_env  # noqa: F401 - registers the ids

    env = gym.make("PingPong-v0", config={"camera.noise_std": 0.02, "camera.latency": 0.01})
    try:
        assert env.unwrapped.config.camera.noise_std == (0.02,) * 3 and env.unwrapped.config.camera.latency == 0.01
        env.reset(seed=3)
        _, _, _, _, info = env.step(np.zeros(env.action_space.shape, np.float32))
        assert info["prediction_error_m"] > 0 and info["prediction_bounce_error_m"] > 0
    finally:
        env.close()
    oracle = gym.make("PingPong-v0", obs_mode="oracle")
    try:
        oracle.reset(seed=3)
        _, _, _, _, info = oracle.step(np.zeros(oracle.action_space.shape, np.float32))
        assert info["prediction_error_m"] == 0.0 and info["prediction_bounce_error_m"] == 0.0
    finally:
        oracle.close()
    with pytest.raises(ValueError, match=r"CameraConfig\.outlier_prob must be in \[0, 1\)"):
        gym.make("PingPong-v0", config={"camera.outlier_prob": 2})
