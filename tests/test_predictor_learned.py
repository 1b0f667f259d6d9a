"""The learned predictor (predictor/learned.py): accuracy against the adaptive predictor on held-out simulated
paper serves, the interface's bad-input behaviour, the model file, and the training command."""

import json
import math

import numpy as np
import pytest

from predictor import make_predictor
from predictor.evaluate import errors_at
from predictor.flight import PAPER_TABLE1, propagate
from predictor.methods.learned import (
    DEFAULT_LEARNED_PATH,
    N_FEATURES,
    N_OUT,
    LearnedConfig,
    LearnedModel,
    LearnedPredictor,
    fit_features,
    load_learned,
    train_learned,
)
from predictor.model import DEFAULT_MODEL_PATH, load_model

T = np.arange(0, 0.25, 1 / 120)
POS, _ = propagate(np.array([-1.5, 0.1, 0.3]), np.array([6.0, -0.2, 1.0]), PAPER_TABLE1.before, T)


@pytest.fixture(scope="module")
def paper_serves():
    """Held-out paper serves (seed 777: the shipped model was trained on seed 1) with their true events."""
    from pingpong_env.world.dataset import collect

    return collect(40, "paper", 777)


def _median_2d(err):
    e = err[np.all(np.isfinite(err), axis=1)]
    return float(np.median(np.linalg.norm(e, axis=1)))


def test_learned_hit_point_within_twice_the_adaptive_error_on_held_out_paper_serves(paper_serves):
    """At the virtual plane (the eval-predictor protocol): the learned predictor's median hit-point (y, z) and
    bounce-point (x, y) errors are under twice the adaptive predictor's on the same serves, and under 15 mm."""
    ds = paper_serves
    a = ds.arrays
    frames = [(ds[i].frame_t, ds[i].frame_pos) for i in range(len(ds))]
    res = {
        m: errors_at(lambda m=m: make_predictor(m), frames, a["v_t"], a["r_pos"], a["h_pos"])
        for m in ("learned", "adaptive")
    }
    for kind in ("hit", "bounce"):
        assert np.all(np.isfinite(res["learned"][kind])), kind  # a prediction for every serve
        learned, adaptive = _median_2d(res["learned"][kind]), _median_2d(res["adaptive"][kind])
        assert learned < 2.0 * adaptive and learned < 0.015, (kind, learned, adaptive)


def test_learned_hit_point_holds_from_a_noise_free_to_a_10_mm_camera(paper_serves):
    """The same held-out serves re-observed with fresh camera noise (0, 3 and 10 mm about the true frames): a better
    camera never makes the shipped network worse (within 20 %), and a 10 mm one keeps its median hit-point error
    under 4 cm (trained on the dataset's 3 mm alone it was 12.4 mm off at 0 mm against 7.0 at 2 mm)."""
    ds = paper_serves
    a = ds.arrays
    rng = np.random.default_rng(5)
    med = {}
    for sd in (0.0, 0.003, 0.01):
        frames = [
            (ds[i].frame_t, ds[i].frame_true + rng.normal(0.0, sd, ds[i].frame_true.shape)) for i in range(len(ds))
        ]
        med[sd] = _median_2d(
            errors_at(lambda: make_predictor("learned"), frames, a["v_t"], a["r_pos"], a["h_pos"])["hit"]
        )
    assert med[0.0] < 1.2 * med[0.003] and med[0.01] < 0.04, med


def test_noise_augmentation_draws_its_sd_from_the_range():
    """A noise range of (0, 0) makes each augmented copy the true frames themselves; a bad range is refused."""
    from pingpong_env.world.dataset import collect
    from predictor.methods.learned import dataset_samples, flight_samples

    ds = collect(3, "paper", 3)
    cfg = LearnedConfig(noise_range=(0.0, 0.0), dropout=0.0)
    X, Y = dataset_samples(ds, np.arange(len(ds)), cfg, np.random.default_rng(0), augment=1)
    want = [
        flight_samples(ds[i].frame_t, p, ds[i].events, cfg)[0]
        for i in range(len(ds))
        for p in (ds[i].frame_pos, ds[i].frame_true)
    ]
    np.testing.assert_array_equal(X, np.concatenate(want))
    assert len(X) > 0 and not np.array_equal(want[0], want[1])  # the recorded frames carry noise, the copy none
    for bad in ((0.01, 0.0), (-0.001, 0.01), (0.0, math.nan), (0.0, 0.2)):
        with pytest.raises(ValueError, match="noise_range"):
            LearnedConfig(noise_range=bad)


def test_learned_prediction_is_consistent_in_time(paper_serves):
    """Frame by frame (as in the re-planning envs): the predicted hit time stays near the truth from the decision
    plane on, the bounce disappears once the frames show it, and the hit stays predicted after it."""
    r = paper_serves[0]
    ev = r.events
    p = make_predictor("learned")
    seen_after = False
    for t, xyz in zip(r.frame_t, r.frame_pos):
        if t > ev["h_t"] - 0.02:
            break
        p.update(float(t), xyz)
        pr = p.predict()
        if xyz[0] < -0.3 or not pr.ready:
            continue
        assert pr.hit is not None and abs(pr.hit.t - ev["h_t"]) < 0.01
        assert pr.hit.pos[0] == 1.5 and pr.spin is None and pr.spin_sd is None
        if t > ev["r_t"] + 0.05:
            assert pr.bounce is None
            seen_after = True
        elif t < ev["r_t"] - 0.05:
            assert pr.bounce is not None and abs(pr.bounce.t - ev["r_t"]) < 0.01 and pr.bounce.pos.shape == (3,)
    assert seen_after


def test_nan_frames_are_dropped_and_bad_frames_raise():
    p = make_predictor("learned")
    for k, (t, x) in enumerate(zip(T, POS)):
        p.update(t, [math.nan, 0, 0] if k % 5 == 2 else x)
    p.update(T[-1] + 0.008, [np.inf, 1, 1])
    pr = p.predict()
    assert p.n_dropped == len(range(2, len(T), 5)) + 1 and p.n_outliers == 0
    assert pr.ready and pr.bounce is not None and pr.hit is not None
    assert np.all(np.isfinite(pr.bounce.pos)) and np.all(np.isfinite(pr.hit.pos)) and np.all(np.isfinite(pr.hit.vel))
    p.reset()
    p.update(0.1, POS[0])
    with pytest.raises(ValueError, match="strictly increase"):
        p.update(0.1, POS[1])
    with pytest.raises(ValueError, match="3 numbers"):
        p.update(0.2, [1.0, 2.0])
    with pytest.raises(ValueError, match="3 numbers"):
        p.update(0.2, np.zeros((2, 3)))
    with pytest.raises(ValueError, match="finite"):
        p.update(math.nan, POS[1])


def test_too_few_frames_is_not_ready_and_reset_forgets():
    p = make_predictor("learned")
    assert not p.predict().ready
    for t, x in zip(T[:4], POS[:4]):
        p.update(t, x)
    pr = p.predict()
    assert not pr.ready and "4 of 5" in pr.reason and pr.bounce is None and pr.hit is None
    p.update(T[4], POS[4])
    assert p.predict().ready
    p.reset()
    assert not p.predict().ready and p.n_dropped == 0
    p.update(0.0, POS[0])  # time may start over after reset


def test_hit_plane_and_settings_are_checked():
    with pytest.raises(ValueError, match="hit_plane_x"):
        make_predictor("learned", hit_plane_x=-1.0)
    with pytest.raises(ValueError, match="trained for"):
        make_predictor("learned", hit_plane_x=2.5)
    with pytest.raises(ValueError, match="min_frames"):
        make_predictor("learned", min_frames=2)
    with pytest.raises(TypeError, match="learned model file"):
        make_predictor("learned", model=load_model())
    # a nearby plane: the crossing there, later and carried by the flight
    a, b = make_predictor("learned"), make_predictor("learned", hit_plane_x=1.6)
    for t, x in zip(T, POS):
        a.update(t, x)
        b.update(t, x)
    ha, hb = a.predict().hit, b.predict().hit
    assert hb.pos[0] == 1.6 and hb.t > ha.t and abs(hb.pos[1] - ha.pos[1] - ha.vel[1] * (hb.t - ha.t)) < 1e-9


def test_model_file_round_trips_and_bad_files_are_named(tmp_path):
    m = load_learned()
    assert DEFAULT_LEARNED_PATH.stat().st_size < 1_000_000
    out = m.save(tmp_path / "m.npz")
    m2 = load_learned(out)
    x = np.stack([fit_features(T[:k], POS[:k], m.n_frames) for k in (6, 12, 30)])
    assert x.shape == (3, N_FEATURES)
    np.testing.assert_allclose(m2(x), m(x), rtol=1e-6, atol=1e-9)
    assert m(x).shape == (3, N_OUT) and m(x[0]).shape == (N_OUT,)
    assert m2.n_frames == m.n_frames and m2.hit_plane_x == m.hit_plane_x and m2.meta == m.meta
    with pytest.raises(ValueError, match="pingpong-learned-predictor"):
        load_learned(DEFAULT_MODEL_PATH)  # the adaptive predictor's model
    with pytest.raises(FileNotFoundError):
        load_learned(tmp_path / "missing.npz")
    (tmp_path / "junk.npz").write_bytes(b"not a zip")
    with pytest.raises(ValueError, match="not a readable"):
        load_learned(tmp_path / "junk.npz")
    z = dict(np.load(out))
    z["W1"] = z["W1"][:, :3]
    np.savez(tmp_path / "bad.npz", **z)
    with pytest.raises(ValueError, match="layer 1"):
        load_learned(tmp_path / "bad.npz")
    with pytest.raises(ValueError, match="n_frames"):
        LearnedModel(m.lin_W, m.lin_b, m.weights, m.biases, m.in_mean, m.in_std, m.out_mean, m.out_std, 2)
    p = make_predictor("learned", model=out)
    assert isinstance(p, LearnedPredictor)


def test_training_is_seeded_and_the_command_writes_a_model(tmp_path, capsys):
    from agents.cli import main
    from pingpong_env.world.dataset import collect, save_dataset

    ds = collect(12, "paper", 3)
    cfg = LearnedConfig(epochs=2, hidden=(8,), seed=4)
    m1, rep = train_learned(ds, cfg)
    m2, _ = train_learned(ds, cfg)
    for w1, w2 in zip(m1.weights + [m1.lin_W], m2.weights + [m2.lin_W]):
        np.testing.assert_array_equal(w1, w2)
    assert rep["n_val_flights"] >= 1 and rep["n_train_samples"] > 100 and set(rep["val_median_abs"]) >= {"hit_y"}
    data = tmp_path / "d.npz"
    save_dataset(ds, data)
    out = tmp_path / "l.npz"
    assert main(["train-learned", "--data", str(data), "--epochs", "2", "--out", str(out), "--json"]) == 0
    r = json.loads(capsys.readouterr().out)
    assert r["out"] == str(out) and r["best_epoch"] in (0, 1) and load_learned(out).meta["data"] == ["d.npz"]
    assert main(["train-learned", "--episodes", "3", "--out", str(out), "--json"]) == 2
    assert ">= 6" in json.loads(capsys.readouterr().out)["error"]
    with pytest.warns(FutureWarning, match="'--flights' is deprecated .* use '--episodes'"):
        assert main(["train-learned", "--flights", "3", "--out", str(out), "--json"]) == 2
    assert ">= 6" in json.loads(capsys.readouterr().out)["error"]
    assert main(["train-learned", "--data", str(data), "--epochs", "0", "--out", str(out), "--json"]) == 2
    with pytest.raises(SystemExit):
        main(["train-learned", "--help"])
    help_text = capsys.readouterr().out
    assert "--episodes" in help_text and "--flights" not in help_text
