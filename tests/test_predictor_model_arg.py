"""make_predictor(model=...): a model file path, a loaded PredictorModel, or None (the packaged default); anything
else is a clear error. A model given explicitly is really the one used: a model with the flight's own parameters
predicts the exact bounce of that flight, which the packaged model does not."""

from __future__ import annotations

import dataclasses
import json

import numpy as np
import pytest

from agents.cli import main
from predictor import make_predictor
from predictor.flight import FlightParams, ModelParams, collision_time, propagate
from predictor.model import DEFAULT_MODEL_PATH, PredictorModel, load_model

T = np.arange(0.0, 0.2, 1 / 120)  # frames until well before the bounce (t = 0.38 s)
P0, V0 = np.array([-1.5, 0.1, 0.3]), np.array([6.0, -0.2, 1.0])
# a flight model unlike the packaged one: weak drag, weak gravity
OWN = ModelParams(FlightParams(-0.25, -0.08, -9.3), FlightParams(-0.5, -0.2, -9.3), 0.8, -0.85)
FRAMES, _ = propagate(P0, V0, OWN.before, T)


def _exact_bounce() -> tuple[float, np.ndarray]:
    """The flight's own table contact (ball centre at z = r), from the closed form, not from a predictor."""
    tc = float(collision_time(P0[2], V0[2], OWN.before.p_z, OWN.before.q_z))
    pos, _ = propagate(P0, V0, OWN.before, tc)
    return tc, pos


def _predict(method: str, frames: np.ndarray = FRAMES, **kw):
    p = make_predictor(method, **kw)
    for t, x in zip(T, frames):
        p.update(t, x)
    return p.predict()


def _same(a, b) -> bool:
    return (
        a.ready == b.ready
        and a.params == b.params
        and np.array_equal(a.bounce.pos, b.bounce.pos)
        and a.bounce.t == b.bounce.t
        and np.array_equal(a.hit.pos, b.hit.pos)
        and np.array_equal(a.hit.vel, b.hit.vel)
    )


@pytest.mark.parametrize("method", ["adaptive", "fixed", "poly"])
def test_the_packaged_model_given_explicitly_predicts_like_the_default(method):
    noisy = FRAMES + np.random.default_rng(1).normal(0, 0.002, FRAMES.shape)
    default = _predict(method, noisy)
    assert default.ready and default.bounce is not None and default.hit is not None
    for model in (DEFAULT_MODEL_PATH, str(DEFAULT_MODEL_PATH), load_model()):
        assert _same(_predict(method, noisy, model=model), default), type(model).__name__


def test_a_model_with_the_flights_own_parameters_predicts_its_exact_bounce(tmp_path):
    tc, pos = _exact_bounce()
    own = PredictorModel(fixed=OWN)  # no maps, no drag reference speed: the plain constant-parameter model
    path = own.save(tmp_path / "own.npz")
    by_object = _predict("fixed", model=own)
    by_path = _predict("fixed", model=path)
    assert _same(by_object, by_path)
    assert abs(by_object.bounce.t - tc) < 1e-4 and np.linalg.norm(by_object.bounce.pos - pos) < 1e-3
    assert by_object.params["p_x"] == pytest.approx(OWN.before.p_x)
    # the packaged model (Table-1-like drag) misses this flight's bounce by centimetres
    default = _predict("fixed")
    assert np.linalg.norm(default.bounce.pos - pos) > 0.02
    # only the fixed parameters differ: the rest of the packaged model changes nothing by itself
    packaged = load_model()
    swapped = dataclasses.replace(packaged, fixed=OWN, meta={})
    assert _same(_predict("fixed", model=swapped), by_object)
    # an adaptive prediction needs the maps that this model lacks
    with pytest.raises(ValueError, match="needs a model with trained maps"):
        make_predictor("adaptive", model=path)


def test_the_poly_baseline_uses_the_models_constants(tmp_path):
    packaged = load_model()
    poly = packaged.poly.copy()
    poly[1] = 7.0  # g of [14]: weaker gravity -> a later, farther bounce
    path = dataclasses.replace(packaged, poly=poly).save(tmp_path / "poly.npz")
    a, b = _predict("poly"), _predict("poly", model=path)
    assert a.params["g"] == pytest.approx(packaged.poly[1]) and b.params["g"] == 7.0
    assert b.bounce.t > a.bounce.t + 0.005 and b.bounce.pos[0] > a.bounce.pos[0] + 0.01


def test_bad_model_arguments_give_clear_errors(tmp_path):
    with pytest.raises(FileNotFoundError, match="predictor model not found") as exc:
        make_predictor("fixed", model=tmp_path / "missing.npz")
    assert exc.value.filename == str(tmp_path / "missing.npz")
    text = tmp_path / "notes.txt"
    text.write_text("not a model\n")
    with pytest.raises(ValueError, match=r"notes.txt: not a readable predictor model file .*not a zip archive"):
        make_predictor("fixed", model=text)
    np.savez(tmp_path / "other.npz", weights=np.zeros(3))
    with pytest.raises(ValueError, match=r"other.npz: not a valid predictor model: missing entry 'format'"):
        make_predictor("fixed", model=tmp_path / "other.npz")
    np.save(tmp_path / "array.npy", np.zeros(3))
    with pytest.raises(ValueError, match=r"array.npy: not a predictor model \(.npz archive expected"):
        make_predictor("fixed", model=tmp_path / "array.npy")
    with pytest.raises(ValueError, match=r"not a readable predictor model file .*not a regular file"):
        make_predictor("fixed", model=tmp_path)
    for wrong in (42, [str(DEFAULT_MODEL_PATH)], {"fixed": OWN}, OWN):
        with pytest.raises(
            TypeError,
            match=r"model must be a model file path \(str or pathlib.Path\), a "
            r"predictor.model.PredictorModel or None .*got " + type(wrong).__name__,
        ):
            make_predictor("fixed", model=wrong)


def test_predict_cli_takes_the_model_file(tmp_path, capsys):
    f = tmp_path / "ball.csv"
    f.write_text("t,x,y,z\n" + "\n".join(",".join(repr(float(v)) for v in (t, *x)) for t, x in zip(T, FRAMES)))
    path = PredictorModel(fixed=OWN).save(tmp_path / "own.npz")
    assert main(["predict", "--csv", str(f), "--obs-mode", "fixed", "--model", str(path), "--json"]) == 0
    d = json.loads(capsys.readouterr().out)
    want = _predict("fixed", model=path)
    assert d["bounce"]["pos"] == want.bounce.pos.tolist() and d["params"]["q_z"] == OWN.before.q_z
    assert main(["predict", "--csv", str(f), "--model", str(tmp_path / "gone.npz"), "--json"]) == 2
    err = json.loads(capsys.readouterr().out)["error"]
    assert "file not found" in err and "gone.npz" in err
    assert main(["predict", "--csv", str(f), "--model", str(f), "--json"]) == 2
    assert "not a readable predictor model file" in json.loads(capsys.readouterr().out)["error"]
