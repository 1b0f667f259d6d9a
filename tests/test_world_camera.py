"""The simulated stereo camera: rate, noise statistics, dropouts, jitter, latency, outliers."""

import numpy as np
import pytest

from pingpong_env.world.camera import Camera, CameraConfig
from pingpong_env.world.flight import BallState, BallWorld


@pytest.fixture(scope="module")
def traj():
    with BallWorld() as w:
        t, _ = w.fly(BallState([-3.0, 0.0, 8.0], [5.0, 0.5, 2.0], [0, 100, 0]), 0.0, 1.0, stop_on=())
    return t


def test_rate_and_noise_statistics(traj):
    fr = Camera(CameraConfig(), np.random.default_rng(0)).observe(traj)
    assert len(fr) == 121 and np.allclose(np.diff(fr.t), 1 / 120)
    err = fr.pos - traj.at(fr.t)[0]
    assert np.allclose(err.std(axis=0), 0.003, rtol=0.25)
    assert np.abs(err.mean(axis=0)).max() < 0.001
    # the largest static error is about the paper's 0.9 cm (3 sigma per axis)
    big = Camera(CameraConfig(rate_hz=2000), np.random.default_rng(1)).observe(traj)
    e = np.abs(big.pos - traj.at(big.t)[0])
    assert 0.007 < np.quantile(e, 0.997) < 0.011


def test_dropout_jitter_latency_outliers(traj):
    cfg = CameraConfig(
        rate_hz=200,
        dropout=0.3,
        jitter_std=5e-4,
        latency=0.02,
        outlier_prob=0.1,
        outlier_scale=0.2,
        noise_std=(0.0, 0.0, 0.0),
    )
    fr = Camera(cfg, np.random.default_rng(2)).observe(traj)
    n = 201
    assert 0.6 * n < len(fr) < 0.8 * n
    assert np.all(np.isfinite(fr.pos)) and np.all(np.diff(fr.t) > 0)
    assert np.allclose(fr.arrival - fr.t, 0.02)
    off = np.abs(fr.t - np.round(fr.t * 200) / 200)
    assert 2e-4 < off.std() < 8e-4
    err = np.linalg.norm(fr.pos - traj.at(fr.t)[0], axis=1)
    frac = np.mean(err > 1e-9)
    assert 0.04 < frac < 0.18  # outliers only (no noise)


def test_camera_bad_config():
    with pytest.raises(ValueError, match="rate_hz"):
        CameraConfig(rate_hz=0)
    with pytest.raises(ValueError, match="dropout"):
        CameraConfig(dropout=1.5)
    with pytest.raises(ValueError, match="rng"):
        Camera(CameraConfig(), None)
