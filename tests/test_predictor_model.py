"""Model file (maps exported to numpy) and dataset file: round trips and clear errors for bad files."""

import numpy as np
import pytest
from predictor_refsim import world_dataset as _world_dataset

from predictor.data import load_dataset, save_dataset
from predictor.model import MODEL_VERSION, MLPMap, PredictorModel, load_model
from predictor.train import TrainConfig, train_map


@pytest.fixture(scope="module")
def world_dataset():
    return _world_dataset(12)


def small_model():
    rng = np.random.default_rng(0)
    maps = {}
    for name, (ni, no) in {"flight": (5, 3), "bounce": (3, 2), "after": (3, 3)}.items():
        maps[name] = MLPMap(
            [rng.normal(size=(8, ni)), rng.normal(size=(no, 8))],
            [rng.normal(size=8), rng.normal(size=no)],
            rng.normal(size=ni),
            rng.uniform(0.5, 2, ni),
            rng.normal(size=no),
            rng.uniform(0.5, 2, no),
        )
    return PredictorModel(maps=maps, virtual_plane_x=-0.25, meta={"a": 1}, param_lo=-np.ones(8), param_hi=np.ones(8))


def test_save_load_round_trip(tmp_path):
    m = small_model()
    m.save(tmp_path / "m.npz")
    m2 = load_model(tmp_path / "m.npz")
    x = np.random.default_rng(1).normal(size=(10, 5))
    np.testing.assert_allclose(m2.maps["flight"](x), m.maps["flight"](x))
    # the folded normalisation equals the plain formula
    w, b = m.maps["flight"].weights, m.maps["flight"].biases
    mm = m.maps["flight"]
    ref = (
        w[1] @ np.tanh(w[0] @ ((x - mm.in_mean) / mm.in_std).T + b[0][:, None]) + b[1][:, None]
    ).T * mm.out_std + mm.out_mean
    np.testing.assert_allclose(m2.maps["flight"](x), ref, atol=1e-12)
    assert m2.virtual_plane_x == -0.25 and m2.meta == {"a": 1}
    np.testing.assert_array_equal(m2.fixed.as_array(), m.fixed.as_array())


def test_packaged_default_model_loads_and_is_adaptive():
    m = load_model()
    assert m.adaptive and m.fixed.before.p_x < 0


def test_corrupt_and_mismatched_model_files_give_clear_errors(tmp_path):
    bad = tmp_path / "bad.npz"
    bad.write_bytes(b"not a zip at all")
    with pytest.raises(ValueError, match="not a readable predictor model"):
        load_model(bad)
    m = small_model()
    p = m.save(tmp_path / "m.npz")
    z = dict(np.load(p))
    z["version"] = np.array(MODEL_VERSION + 1)
    np.savez(tmp_path / "v.npz", **z)
    with pytest.raises(ValueError, match="version"):
        load_model(tmp_path / "v.npz")
    z = dict(np.load(p))
    z["flight/W0"] = np.zeros((8, 4))
    np.savez(tmp_path / "s.npz", **z)
    with pytest.raises(ValueError, match="flight"):
        load_model(tmp_path / "s.npz")
    with pytest.raises(FileNotFoundError):
        load_model(tmp_path / "missing.npz")


def test_train_map_learns_a_smooth_function_and_holds_out_data():
    rng = np.random.default_rng(0)
    X = rng.uniform(-1, 1, (400, 3))
    Y = np.column_stack([np.sin(2 * X[:, 0]) + X[:, 1] ** 2, X[:, 2]])
    mp, st = train_map(X, Y, TrainConfig(max_epochs=300, patience=30, hidden=(16, 16)), progress=False)
    assert st["n_val"] == 80 and st["n_train"] == 320
    assert np.all(np.array(st["val_rmse"]) < 0.25 * np.array(st["target_std"]))


def test_dataset_round_trip_and_bad_files(tmp_path, world_dataset):
    p = save_dataset(world_dataset, tmp_path / "d.npz")
    d = load_dataset(p)
    assert len(d) == len(world_dataset)
    np.testing.assert_array_equal(d[3].frame_pos, world_dataset[3].frame_pos)
    z = dict(np.load(p))
    z["version"] = np.array(99)
    np.savez(tmp_path / "v.npz", **z)
    with pytest.raises(ValueError, match="version 99"):
        load_dataset(tmp_path / "v.npz")
    z = dict(np.load(p))
    z["frame_pos"] = z["frame_pos"][:, :2]
    np.savez(tmp_path / "s.npz", **z)
    with pytest.raises(ValueError, match="frame_pos"):
        load_dataset(tmp_path / "s.npz")
    (tmp_path / "c.npz").write_bytes(b"\x00" * 100)
    with pytest.raises(ValueError, match="not a readable dataset"):
        load_dataset(tmp_path / "c.npz")
